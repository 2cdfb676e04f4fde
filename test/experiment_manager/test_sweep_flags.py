"""Boolean flags in the usual forms; node logs go to DIR/logs/<run_id>/, not to the terminal.

The sweep tests start real 2-robot classical runs over DDS (worker domain 47) from this tree's
sources.
"""
import csv
import os
import pathlib
import subprocess
import sys

import pytest

from experiment_manager.cli import (
    analyze as analyze_cli,
    replay as replay_cli,
    report as report_cli,
    sweep as sweep_cli,
)
from experiment_manager.run.logs import LogSink, tail
from experiment_manager.spec.arguments import overrides_from_args
from experiment_manager.spec.flags import normalise_bool_argv
from experiment_manager.spec.load import load_sweep

ROOT = pathlib.Path(__file__).resolve().parents[2]
WORKER_DOMAIN = 47  # the sweep gives its one worker ROS_DOMAIN_ID + 1


def sweep_args(argv):
    return sweep_cli.build_parser().parse_args(normalise_bool_argv(sweep_cli.build_parser(), argv))


def record_of(argv, config=None):
    return load_sweep(config, overrides_from_args(sweep_args(argv))).record


@pytest.mark.parametrize("argv, expected", [
    (["--record"], True),
    (["--no-record"], False),
    (["--record", "true"], True),
    (["--record", "false"], False),
    (["--record=yes"], True),
    (["--record", "0"], False),
    (["--record", "null"], None),
    ([], None),
    (["--record", "--robots", "3"], True),  # a bare flag before another flag
])
def test_record_flag_forms(argv, expected):
    assert record_of(argv) is expected


def test_record_flag_overrides_the_yaml_value(tmp_path):
    cfg = tmp_path / "s.yaml"
    cfg.write_text("robots: 3\nrecord: true\n")
    assert record_of([], str(cfg)) is True
    assert record_of(["--no-record"], str(cfg)) is False
    cfg.write_text("robots: 3\nrecord: false\n")
    assert record_of([], str(cfg)) is False
    assert record_of(["--record"], str(cfg)) is True


def test_verbose_flag_forms():
    assert sweep_args([]).verbose is False
    assert sweep_args(["--verbose"]).verbose is True
    assert sweep_args(["--verbose", "false"]).verbose is False
    assert sweep_args(["--no-verbose"]).verbose is False


def test_bad_boolean_word_is_refused_naming_flag_and_value(capsys):
    with pytest.raises(SystemExit) as exc:
        sweep_cli.main(["sweep", "--record", "maybe"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "--record" in err and "'maybe'" in err and "true or false" in err


def test_bare_flag_does_not_swallow_a_positional():
    def parse(cli, argv):
        return cli.build_parser().parse_args(normalise_bool_argv(cli.build_parser(), argv))

    args = parse(report_cli, ["-q", "results/x"])
    assert args.quiet is True and args.results_dir == ["results/x"]
    args = parse(report_cli, ["--quiet", "false", "results/x", "results/y"])
    assert args.quiet is False and args.results_dir == ["results/x", "results/y"]
    assert parse(report_cli, ["results/x", "--no-quiet"]).quiet is False
    args = parse(analyze_cli, ["--quiet", "bags/a", "bags/b"])
    assert args.quiet is True and args.paths == ["bags/a", "bags/b"]
    args = parse(replay_cli, ["--loop", "run.mcap"])
    assert args.loop is True and args.bag == "run.mcap"
    args = parse(replay_cli, ["--loop", "no", "run.mcap"])
    assert args.loop is False and args.bag == "run.mcap"
    # after "--" nothing is a flag any more
    assert normalise_bool_argv(report_cli.build_parser(), ["--", "-q"]) == ["--", "-q"]


# -- log capture (the mechanism under the sweep) ----------------------------------------------
CAPTURE_CHILD = """
import os, sys
from experiment_manager.run.logs import captured_output
with captured_output(sys.argv[1], echo=sys.argv[2] == "echo"):
    print("from python", flush=True)
    os.write(2, b"[INFO] [arena]: from C-level stderr\\n")
print("after", flush=True)
"""


def capture_in_child(tmp_path, mode):
    """captured_output in a process of its own, so fds 1 and 2 are real (not pytest's)."""
    log = tmp_path / "logs" / "nodes.log"
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src" / "experiment_manager"))
    res = subprocess.run([sys.executable, "-c", CAPTURE_CHILD, str(log), mode], env=env,
                         capture_output=True, text=True, timeout=60, check=True)
    return res, log.read_text()


def test_captured_output_takes_c_level_and_python_output_and_restores(tmp_path):
    res, text = capture_in_child(tmp_path, "quiet")
    assert res.stdout == "after\n" and res.stderr == ""
    assert "from python" in text and "[INFO] [arena]: from C-level stderr" in text


def test_captured_output_with_echo_writes_file_and_terminal(tmp_path):
    res, text = capture_in_child(tmp_path, "echo")
    assert "[INFO] [arena]: from C-level stderr" in res.stderr and "from python" in res.stderr
    assert res.stdout == "after\n"
    assert "from python" in text and "[INFO] [arena]: from C-level stderr" in text


def test_log_sink_collects_a_child_process_output(tmp_path):
    path = tmp_path / "arena.log"
    with LogSink(path) as sink:
        subprocess.run([sys.executable, "-c", "import sys; print('out'); print('err', file=sys.stderr)"],
                       stdout=sink.fd, stderr=sink.fd, check=True)
    assert path.read_text().split() == ["out", "err"]
    assert tail(path, 1) == "err" and tail(tmp_path / "missing.log") == ""


# -- real sweeps ----------------------------------------------------------------------------------
def run_sweep(tmp_path, *extra):
    env = dict(os.environ, ROS_DOMAIN_ID=str(WORKER_DOMAIN - 1), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONPATH=os.pathsep.join(str(p) for p in sorted((ROOT / "src").iterdir())
                                          if (p / "setup.py").exists()))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "experiment_manager.cli.sweep", "--robots", "2", "--approach", "classical",
           "--rule", "dc", "--difficulty", "0.52", "--repetitions", "2", "--max-time", "20", "--jobs", "1",
           "--out", str(out), *extra]
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    with open(out / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    return res, out, rows


def test_sweep_keeps_node_logs_off_the_terminal(tmp_path):
    res, out, rows = run_sweep(tmp_path, "--no-record")
    assert len(rows) == 2
    terminal = res.stdout + res.stderr
    assert "[arena]" not in terminal and "[INFO]" not in terminal
    progress = [line for line in res.stdout.splitlines() if line.startswith("[")]
    assert len(progress) == 2 and progress[0].startswith("[1/2] ") and progress[1].startswith("[2/2] ")
    for row in rows:
        log = out / "logs" / row["run_id"] / "nodes.log"
        assert "[arena]: all robots up" in log.read_text()
        assert list((out / "logs" / row["run_id"] / "rcl").glob("*.log"))  # rcl's own file, not ~/.ros
    assert not (out / "bags").exists()  # --no-record


def test_sweep_verbose_shows_node_logs_and_still_writes_them(tmp_path):
    res, out, rows = run_sweep(tmp_path, "--verbose", "--record", "false")
    assert res.stderr.count("[arena]: all robots up") == 2
    for row in rows:
        assert "[arena]: all robots up" in (out / "logs" / row["run_id"] / "nodes.log").read_text()


def test_process_isolation_writes_one_log_per_node(tmp_path):
    res, out, rows = run_sweep(tmp_path, "--isolation", "process", "--no-record")
    assert "[arena]" not in res.stdout + res.stderr
    for row in rows:
        logs = out / "logs" / row["run_id"]
        assert {"arena.log", "epuck_0.log", "epuck_1.log", "supervisor.log"} <= {p.name for p in logs.iterdir()}
        assert "[arena]: all robots up" in (logs / "arena.log").read_text()
