"""The calibration against ARGoS: traces from ARGoS TRACE lines and from our bags, the
quantities measured on them, the rows and the table, the calibrate command."""
import math

import numpy as np
import pytest

from bags_helpers import cdr, make_run
from experiment_manager.bags import io as bagio
from experiment_manager.bags.recorder import BagWriter, run_config_dict
from experiment_manager.calibration.compare import (
    CalibrationError,
    calibration_row,
    format_table,
    read_rows,
    write_rows,
)
from experiment_manager.calibration.metrics import METRICS, run_metrics
from experiment_manager.calibration.trace import (
    ARGOS_GEOMETRY,
    BLACK,
    WHITE,
    Geometry,
    RobotTrack,
    Trace,
    TraceError,
    read_argos_trace,
    trace_from_bag,
)
from experiment_manager.cli import calibrate


def _argos_lines(robot, rows):
    """rows: (clock, x, y, yaw, state, heard, quality, opinion) -> TRACE lines of one robot."""
    return [f"TRACE {c} ep{robot} {x} {y} {yaw} {s} {h} {q} {o}\n" for c, x, y, yaw, s, h, q, o in rows]


def test_argos_trace_episodes(tmp_path):
    # robot 0: explores ticks 1-4 (opinion 2 = black), disseminates 5-8 hearing up to 2 senders,
    # then explores again; the dissemination's first tick carries the exploration's quality
    rows = []
    for c in range(1, 12):
        state = 1 if 5 <= c <= 8 else 0
        heard = {5: 0, 6: 1, 7: 2, 8: 2}.get(c, 0)
        quality = 0.4 if c >= 5 else 0.0
        rows.append((c, 0.5 + 0.01 * c, 0.5, 0.0, state, heard, quality, 2))
    p = tmp_path / "rule2_black34_run1_seed134.trace"
    still = [(c, 1.5, 1.5, 0.0, 0, 0, 0.0, 1) for c in range(1, 12)]
    p.write_text("".join(_argos_lines(0, rows) + _argos_lines(1, still)))
    t = read_argos_trace(p)
    assert (t.source, t.rule, t.black_share, sorted(t.tracks)) == ("argos", "dc", 0.34, [0, 1])
    tr = t.tracks[0]
    assert tr.explorations == [(1, 5, 0.4, BLACK)]
    assert tr.disseminations == [(5, 9, 2)]
    assert list(tr.phase) == [0, 0, 0, 0, 1, 1, 1, 1, 0, 0, 0]
    assert t.duration_s == pytest.approx(1.0)


@pytest.mark.parametrize("line, problem", [
    ("TRACE 1 ep0 0.5 0.5 0.0 0 0 0.0\n", "expected 10 fields"),
    ("TRACE 1 ep0 0.5 zero 0.0 0 0 0.0 1\n", "line 1"),
    ("TRACE 1 ep0 0.5 0.5 0.0 3 0 0.0 1\n", "bad robot id, state"),
    ("TRACE 1 ep0 0.5 0.5 0.0 0 0 0.0 7\n", "bad robot id, state"),
    ("TRACE 1 ep0 nan 0.5 0.0 0 0 0.0 1\n", "not finite"),
    ("nothing here\n", "no TRACE lines"),
])
def test_argos_trace_errors_name_the_line(tmp_path, line, problem):
    p = tmp_path / "rule1_black40_run2_seed240.trace"
    p.write_text(line)
    with pytest.raises(TraceError, match=problem) as err:
        read_argos_trace(p)
    assert str(p) in str(err.value)


def test_argos_trace_needs_rule_and_share(tmp_path):
    p = tmp_path / "odd.trace"
    p.write_text("TRACE 1 ep0 0.5 0.5 0.0 0 0 0.0 1\nTRACE 2 ep0 0.5 0.5 0.0 0 0 0.0 1\n")
    with pytest.raises(TraceError, match="cannot tell the rule"):
        read_argos_trace(p)
    assert read_argos_trace(p, rule="dmvd", black_share=0.4).rule == "dmvd"


def _track(xs, ys, thetas, phase=None):
    n = len(xs)
    return RobotTrack(np.arange(n), np.asarray(xs, float), np.asarray(ys, float), np.asarray(thetas, float),
                      np.zeros(n, np.int8) if phase is None else np.asarray(phase, np.int8))


def test_motion_classes_and_runs():
    g = Geometry(0.0, 2.0, 0.035, 0.22, 0.10, 10)
    v = 0.01  # 0.1 m/s * 0.1 s
    xs, ths = [0.5], [0.0]
    for _ in range(10):          # 10 straight ticks
        xs.append(xs[-1] + v)
        ths.append(0.0)
    for _ in range(5):           # 5 ticks on the spot at 3.8 rad/s
        xs.append(xs[-1])
        ths.append(ths[-1] + 0.38)
    for _ in range(4):           # 4 ticks curving: half speed, 1.9 rad/s
        xs.append(xs[-1] + v / 2)
        ths.append(ths[-1] + 0.19)
    for _ in range(6):           # 6 stalled ticks
        xs.append(xs[-1])
        ths.append(ths[-1])
    for _ in range(5):           # 5 straight again
        xs.append(xs[-1] + v)
        ths.append(ths[-1])
    far = _track([1.8] * len(xs), [1.8] * len(xs), [0.0] * len(xs))
    t = Trace("ours", "synthetic", "dc", 0.34, g, {0: _track(xs, [1.0] * len(xs), ths), 1: far})
    m = run_metrics(t)
    n = 2 * (len(xs) - 1)  # ticks of both robots
    assert m["straight_share"] == pytest.approx(15 / n)
    assert m["turning_share"] == pytest.approx(5 / n)
    assert m["curving_share"] == pytest.approx(4 / n)
    assert m["stalled_share"] == pytest.approx((6 + len(xs) - 1) / n)
    assert m["straight_run_m"] == pytest.approx(np.median([10 * v, 5 * v]))
    minutes = (len(xs) - 1) / 10 / 60
    assert m["distance_m_per_min"] == pytest.approx((15 * v + 4 * v / 2) / (2 * minutes))
    assert m["wall_contacts_per_min"] == 0.0


def test_wall_robot_contacts_and_range_episodes():
    g = Geometry(0.0, 2.0, 0.035, 0.22, 0.10, 10)
    n = 60
    # robot 0 touches the west wall at ticks 10-14 and 30-34; robot 1 passes within range of
    # robot 2 for ticks 20-29 (1.0 s) and touches it at 24-25
    x0 = [0.5] * n
    for k in list(range(10, 15)) + list(range(30, 35)):
        x0[k] = 0.036
    x1 = [1.0] * n
    x2 = [1.5] * n
    for k in range(20, 30):
        x2[k] = 1.2
    for k in (24, 25):
        x2[k] = 1.07
    tracks = {0: _track(x0, [0.5] * n, [0.0] * n), 1: _track(x1, [1.0] * n, [0.0] * n),
              2: _track(x2, [1.0] * n, [0.0] * n)}
    m = run_metrics(Trace("ours", "contacts", "dc", 0.34, g, tracks))
    per = 3 * (n - 1) / 10 / 60  # robot-minutes
    assert m["wall_contacts_per_min"] == pytest.approx(2 / per)
    assert m["robot_contacts_per_min"] == pytest.approx(2 / per)   # one episode, both robots
    assert m["encounters_per_min"] == pytest.approx(2 / per)
    assert m["in_range_s"] == pytest.approx(1.0)


def test_episode_quantities():
    g = ARGOS_GEOMETRY
    n = 40
    tr = _track([1.0] * n, [1.0] * n, [0.0] * n)
    tr.explorations = [(0, 100, 0.8, WHITE), (150, 250, 0.2, BLACK)]
    tr.disseminations = [(100, 150, 3), (250, 300, 1)]
    far = _track([1.5] * n, [1.5] * n, [0.0] * n)
    m = run_metrics(Trace("argos", "episodes", "dmvd", 0.25, g, {0: tr, 1: far}))
    assert m["exploration_s"] == pytest.approx(10.0)
    assert m["dissemination_s"] == pytest.approx(5.0)
    assert m["heard_per_dissemination"] == pytest.approx(2.0)
    # white share 0.75: +0.05; black share 0.25: -0.05
    assert m["quality_bias"] == pytest.approx(0.0)
    assert m["quality_abs_error"] == pytest.approx(0.05)


def test_pose_gaps_are_refused():
    g = ARGOS_GEOMETRY
    tr = RobotTrack(np.array([0, 1, 3]), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3, np.int8))
    with pytest.raises(ValueError, match="2 ticks apart"):
        run_metrics(Trace("ours", "gappy", "dc", 0.3, g, {0: tr}))


def _write_bag(path, period=1, heard_field=True):
    run, plan = make_run(robots=2, max_time=10.0, arena={"observer_period_ticks": period})
    w = BagWriter(path, config=run_config_dict(run, plan))
    for topic, msgtype in bagio.run_topics([0, 1], False, record_clock=False):
        w.add_topic(topic, msgtype)
    RS, PO = bagio.msg_type("RobotState"), bagio.msg_type("Poses")
    msgs = []
    for k in range(0, 31, period):
        msgs.append((k, "/arena/poses", cdr(PO, tick=k, ids=[0, 1], x=[0.5 + 0.01 * k, 1.5], y=[0.5, 1.5],
                                            theta=[0.0, 0.0])))
    msgs.append((30, "/arena/poses", cdr(PO, tick=30, ids=[0, 1], x=[0.8, 1.5], y=[0.5, 1.5], theta=[0.0, 0.0])))
    extra = {"heard": 3} if heard_field else {}
    for rid in (0, 1):
        msgs.append((0, bagio.state_topic(rid), cdr(RS, id=rid, tick=0, opinion=0, phase=0, heard=-1)))
    msgs.append((10, bagio.state_topic(0), cdr(RS, id=0, tick=10, opinion=1, quality=0.6, phase=1, heard=-1)))
    msgs.append((20, bagio.state_topic(0), cdr(RS, id=0, tick=20, opinion=0, quality=0.6, phase=0, **extra)))
    msgs.sort(key=lambda m: m[0])
    for _, topic, data in msgs:
        w.write(topic, data)
    w.close()
    return path


def test_trace_from_bag(tmp_path):
    t = trace_from_bag(_write_bag(tmp_path / "bag"))
    assert t.source == "ours" and sorted(t.tracks) == [0, 1]
    tr = t.tracks[0]
    assert len(tr.ticks) == 31  # the repeated last tick is kept once
    assert tr.explorations == [(0, 10, pytest.approx(0.6), BLACK)]
    assert tr.disseminations == [(10, 20, 3)]
    assert list(tr.phase[9:12]) == [0, 1, 1] and tr.phase[20] == 0
    assert t.geometry.hi == 2.0 and t.black_share == pytest.approx(0.52 / 1.52)
    row = calibration_row(t, "ours")
    assert row["heard_per_dissemination"] == 3.0 and row["robots"] == 2


def test_trace_from_bag_needs_a_pose_every_tick(tmp_path):
    with pytest.raises(TraceError, match="observer_period_ticks=1"):
        trace_from_bag(_write_bag(tmp_path / "bag", period=10))


def _rows():
    base = {"rule": "dc", "black_share": 0.34, "robots": 10, "duration_s": 100.0}
    rows = []
    for i in range(5):
        rows.append({"source": "argos", "run": f"a{i}", **base, **{k: 1.0 + i for k in METRICS}})
        rows.append({"source": "ours", "run": f"o{i}", **base, **{k: 10.0 + i for k in METRICS}})
    return rows


def test_rows_round_trip_and_table(tmp_path):
    p = tmp_path / "rows.csv"
    write_rows(p, _rows())
    back = read_rows(p)
    assert len(back) == 10 and back[1]["source"] == "ours" and back[1]["exploration_s"] == 10.0
    table = format_table(back)
    line = next(ln for ln in table.splitlines() if ln.startswith("| mean exploration duration"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[1:4] == ["3", "12", "4.00"]  # medians 3 and 12, ratio 4
    assert 0 < float(cells[4]) < 0.01  # two samples that do not overlap: the exact p is 2/252
    assert "ARGoS (5 runs)" in table and "ours (5 runs)" in table


def test_bad_rows_are_named(tmp_path):
    p = tmp_path / "rows.csv"
    write_rows(p, _rows())
    text = p.read_text().splitlines()
    text[2] = text[2].replace(",100.0,", ",lots,", 1)
    p.write_text("\n".join(text) + "\n")
    with pytest.raises(CalibrationError, match="line 3: duration_s is not a number"):
        read_rows(p)
    (tmp_path / "other.csv").write_text("a,b\n1,2\n")
    with pytest.raises(CalibrationError, match="missing columns"):
        read_rows(tmp_path / "other.csv")
    with pytest.raises(CalibrationError, match="no ARGoS rows"):
        format_table([r for r in _rows() if r["source"] != "argos"])


def test_calibrate_command(tmp_path, capsys):
    traces = tmp_path / "argos"
    traces.mkdir()
    rows = [(c, 0.5 + 0.01 * c, 0.5, 0.0, 1 if 5 <= c <= 8 else 0, 1, 0.5, 1) for c in range(1, 31)]
    (traces / "rule2_black34_run1_seed134.trace").write_text("".join(_argos_lines(0, rows)))
    bags = tmp_path / "bags"
    bags.mkdir()
    _write_bag(bags / "run-a")
    out = tmp_path / "rows.csv"
    assert calibrate.main(["--argos", str(traces), "--ours", str(bags), "--label", "ours-test", "--csv", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "ARGoS (1 runs)" in printed and "ours-test (1 runs)" in printed
    assert [r["source"] for r in read_rows(out)] == ["argos", "ours-test"]
    assert calibrate.main(["--table", str(out)]) == 0
    assert calibrate.main(["--argos", str(tmp_path / "missing"), "--ours", str(bags)]) == 2
    assert "no such file" in capsys.readouterr().err
    assert calibrate.main(["--argos", str(traces)]) == 2


def test_every_metric_is_a_number_on_a_real_shape():
    """A longer synthetic random walk: every quantity comes out finite."""
    rng = np.random.default_rng(3)
    g = Geometry(0.0, 2.0, 0.035, 0.22, 0.10, 10)
    tracks = {}
    for rid in range(4):
        th = np.cumsum(rng.choice([0.0, 0.0, 0.0, 0.38], size=600))
        x = np.clip(1.0 + np.cumsum(0.01 * np.cos(th)) * 0.5, 0.04, 1.96)
        y = np.clip(1.0 + np.cumsum(0.01 * np.sin(th)) * 0.5, 0.04, 1.96)
        tr = _track(x, y, th)
        tr.explorations = [(0, 100, 0.5, WHITE)]
        tr.disseminations = [(100, 200, 1)]
        tracks[rid] = tr
    m = run_metrics(Trace("ours", "walk", "dc", 0.34, g, tracks))
    assert set(m) == set(METRICS)
    assert all(math.isfinite(v) for k, v in m.items() if k != "in_range_s")
