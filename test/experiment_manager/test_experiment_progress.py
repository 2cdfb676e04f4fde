"""Progress: a line per run when not a TTY, ETA from this session's pace."""
import io

from experiment_manager.sweep.progress import Progress, describe_row, format_duration


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_plain_lines_with_eta():
    out, clock = io.StringIO(), Clock()
    p = Progress(total=10, done_already=4, stream=out, clock=clock)
    assert "4/10 runs already done" in out.getvalue()
    assert p.eta() is None
    clock.t = 30.0
    p.advance({"run_id": "poi-dc-d0.52-b0s5-r00-abc", "correct": 1, "consensus": 1,
               "consensus_time_s": 523.0, "wall_s": 3.2, "realtime_factor": 163.4})
    line = out.getvalue().splitlines()[-1]
    assert line.startswith("[ 5/10] poi-dc-d0.52-b0s5-r00-abc correct t=523.0s")
    assert "eta 0:02:30" in line and "elapsed 0:00:30" in line  # 5 left at 30 s each
    clock.t = 40.0
    p.advance({"run_id": "x", "consensus": 0, "end_reason": "max_time", "sim_time_s": 900})
    assert "x max_time t=900.0s" in out.getvalue().splitlines()[-1]
    p.close()
    p.close()
    assert out.getvalue().splitlines()[-1] == "sweep: 6/10 runs done in 0:00:40"
    assert out.getvalue().count("runs done in") == 1


def test_bar_mode_and_helpers():
    out = io.StringIO()
    with Progress(total=3, stream=out, bar=True) as p:
        p.advance({"run_id": "a", "correct": 0, "consensus": 1, "consensus_opinion": "black"})
        p.write("hello")
    text = out.getvalue()
    assert "hello" in text and "1/3" in text
    assert format_duration(3725) == "1:02:05" and format_duration(None) == "?"
    assert describe_row({"run_id": "r", "correct": "0", "consensus": "1",
                         "consensus_opinion": "black"}) == "r wrong(black)"


ROW = {"run_id": "poi-dc-d0.52-b0s5-r00-abc123", "correct": 1, "consensus": 1, "consensus_time_s": 52.0}


def test_terminal_prints_a_line_per_finished_run_and_a_bar_per_running_run():
    out = io.StringIO()
    with Progress(total=3, stream=out, bar=True) as p:
        p.started("poi-dc-d0.52-b0s5-r00-abc123", 600.0)
        p.started("poi-dc-d0.52-b0s5-r01-abc123", 600.0)
        p.running("poi-dc-d0.52-b0s5-r00-abc123", 120.0)
        assert "poi-dc-d0.52-b0s5-r00 " in out.getvalue()  # the bar names the run (hash dropped)
        assert "120/600 s simulated" in out.getvalue()
        p.advance(ROW)
        assert "[1/3] poi-dc-d0.52-b0s5-r00-abc123 correct t=52.0s" in out.getvalue()
        assert set(p.running_runs) == {"poi-dc-d0.52-b0s5-r01-abc123"}
        p.running("poi-dc-d0.52-b0s5-r00-abc123", 130.0)  # late report of a finished run: ignored
        assert "130/600" not in out.getvalue()
        p.run_failed("poi-dc-d0.52-b0s5-r01-abc123", "sweep: run r01 failed: boom")
        assert "sweep: run r01 failed: boom" in out.getvalue() and not p.running_runs
    assert p.failed == 1


def test_plain_stream_shows_finished_runs_only():
    out = io.StringIO()
    p = Progress(total=2, stream=out)
    p.started("a-abc123", 600.0)
    p.running("a-abc123", 300.0)
    assert out.getvalue() == ""  # no live output in CI logs
    p.advance(dict(ROW, run_id="a-abc123"))
    assert out.getvalue().splitlines()[0].startswith("[1/2] a-abc123 correct")
    assert not p.running_runs
