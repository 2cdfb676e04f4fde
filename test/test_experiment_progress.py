"""Progress: a line per run when not a TTY, ETA from this session's pace."""
import io

from experiment_manager.progress import Progress, describe_row, format_duration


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
