"""``sweep --executor dask --scheduler tcp://HOST:PORT``: the grid on a dask.distributed cluster.

Client (the ``sweep`` process): the only writer of DIR/results.csv and DIR/results.sqlite. It
skips the run ids already done (resume, as with ``--executor local``), keeps as many runs in
flight as the cluster has worker threads (so ``--control`` pause/cancel works between runs),
appends each row as its future completes, and shows on which worker each run runs.

Worker: every task runs one whole run (:func:`experiment_manager.sweep.worker.execute_run`) in a
child process of its own, in a ROS domain leased for the run from a per-host lock directory,
so runs of several workers (or threads) on one host never share a domain. The child dies with
its worker (``PR_SET_PDEATHSIG``), so a killed worker leaves no run behind; the scheduler then
runs the lost worker's run again on another worker (dask reschedules the tasks of a lost
worker; ``retries`` covers a run that raised).

Secret: the client ships DIR/secret.key to the workers once, in a worker plugin. A worker that
sees the same DIR with the same secret (a shared file system) runs in DIR itself; any other
worker runs in a scratch directory of its own holding a 0600 copy of the secret, and sends the
run's trajectory, snapshot and bag back with the row (the client writes them into DIR).
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import os
import pickle
import queue as queue_module
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import ContextManager, Dict, List, Optional, Sequence

from experiment_manager.run.domain_lease import DomainLease
from experiment_manager.run.runner import die_with_parent
from experiment_manager.run.secret import SECRET_FILE, SecretFileError, load_or_create_secret
from experiment_manager.sweep.loop import POLL_S, run_sweep
from experiment_manager.sweep.worker import execute_run

__all__ = ["DaskExecutor", "DaskExecutorError", "RunOnWorkerFailed", "DomainLease", "SweepWorkerSetup",
           "run_on_worker", "run_sweep_on_dask", "sweep_key"]

TASK_RETRIES = 1  # a run that raised on a worker is tried once more (execute_run already retried start-up)
ARTIFACT_DIRS = ("trajectories", "snapshots", "bags")  # what a scratch-directory worker sends back


class DaskExecutorError(RuntimeError):
    """The dask executor cannot start: bad --scheduler, no dask installed, unreachable scheduler."""


class RunOnWorkerFailed(RuntimeError):
    """A run failed in its child process on a worker (the message names run, worker and cause)."""


def sweep_key(out_dir: Path, secret: bytes) -> str:
    """A short id of (results directory, secret): names the plugin, the tasks and the event topic."""
    return hashlib.sha256(b"poi-sweep\0" + secret + b"\0" + str(out_dir.resolve()).encode()).hexdigest()[:12]


# -- worker side ---------------------------------------------------------------------------------
def _install_secret(directory: Path, secret: bytes) -> None:
    """``directory/secret.key`` holds ``secret`` (0600): written if absent, checked if present."""
    path = directory / SECRET_FILE
    directory.mkdir(parents=True, exist_ok=True)
    try:
        fd = os.open(str(path), os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        if load_or_create_secret(directory) != secret:
            raise SecretFileError(f"{path} holds another secret than this sweep's") from None
        return
    try:
        os.fchmod(fd, 0o600)
        os.write(fd, (secret.hex() + "\n").encode("ascii"))
        os.fsync(fd)
    finally:
        os.close(fd)


def _shares_out_dir(out_dir: Path, secret: bytes) -> bool:
    """True when this host sees the client's DIR itself (same path, same secret file)."""
    if not (out_dir / SECRET_FILE).is_file():
        return False  # never create DIR on a host that does not have it
    try:
        return load_or_create_secret(out_dir) == secret
    except SecretFileError:
        return False


def choose_work_dir(out_dir: Path, secret: bytes, scratch: Path):
    """(directory the runs run in, shared?): DIR itself if this host shares it, else ``scratch``."""
    if _shares_out_dir(out_dir, secret):
        return out_dir, True
    _install_secret(scratch, secret)
    return scratch, False


try:  # the plugin base class only where dask is installed (the module imports without it)
    from distributed import WorkerPlugin as _WorkerPlugin
except ImportError:  # pragma: no cover - dask is in requirements.lock
    _WorkerPlugin = object


class SweepWorkerSetup(_WorkerPlugin):
    """On every worker, present and future: where this sweep's runs run, with which secret."""

    def __init__(self, out_dir: str, secret: bytes, key: str, domain_base: int) -> None:
        self.out_dir = out_dir
        self.secret = secret
        self.key = key
        self.domain_base = int(domain_base)
        self.name = f"poi-sweep-{key}"
        self.work_dir: Optional[str] = None
        self.shared = False

    def setup(self, worker) -> None:
        scratch = Path(worker.local_directory) / self.name
        work_dir, self.shared = choose_work_dir(Path(self.out_dir), self.secret, scratch)
        self.work_dir = str(work_dir)

    def __repr__(self) -> str:  # never print the secret (dask logs plugins by repr)
        return f"SweepWorkerSetup(out_dir={self.out_dir!r}, key={self.key!r})"


def run_on_worker(run, plugin_name: str, topic: str, verbose: bool = False, observers: Sequence = ()) -> dict:
    """The dask task: run ``run`` in a child process on this worker and return its row.

    Returns ``{"row", "worker", "artifacts"}``; ``artifacts`` (relative path -> bytes) is
    non-empty only when this worker runs in a scratch directory.
    """
    from distributed import get_worker

    worker = get_worker()
    name = "" if worker.name is None else str(worker.name)
    who = worker.address if name in ("", worker.address) else f"{name} ({worker.address})"
    plugin = worker.plugins.get(plugin_name)
    if plugin is None or plugin.work_dir is None:
        raise RunOnWorkerFailed(f"worker {who} has no set-up for this sweep ({plugin_name}): "
                                f"its plugin failed (see the worker's log)")
    work_dir = Path(plugin.work_dir)

    def event(kind: str, **fields) -> None:  # ("worker" is a key the scheduler sets on events itself)
        worker.log_event(topic, {"kind": kind, "run_id": run.run_id, "who": who, **fields})

    with DomainLease(plugin.domain_base) as domain:
        event("started", domain=domain, max_time=float(run.max_time))
        row = _run_in_child(run, work_dir, domain, verbose, lambda sim: event("running", sim=sim), who, observers)
    artifacts = {} if plugin.shared else _collect_artifacts(work_dir, run.run_id)
    return {"row": row, "worker": who, "artifacts": artifacts}


def _child_env() -> dict:
    # The child imports the same packages as this worker (installed or from a source tree).
    path = os.pathsep.join(p for p in sys.path if p)
    return dict(os.environ, PYTHONPATH=path, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")


def _run_in_child(run, work_dir: Path, domain: int, verbose: bool, on_progress, who: str,
                  observers: Sequence = ()) -> dict:
    read_fd, write_fd = os.pipe()
    try:
        proc = subprocess.Popen(
            [sys.executable, "-m", "experiment_manager.sweep.dask", "--child", str(write_fd)],
            stdin=subprocess.PIPE, pass_fds=(write_fd,), env=_child_env(), preexec_fn=die_with_parent)
    except BaseException:
        os.close(read_fd)
        os.close(write_fd)
        raise
    os.close(write_fd)
    result: Optional[dict] = None
    try:
        proc.stdin.write(pickle.dumps((run, str(work_dir), domain, verbose, tuple(observers))))
        proc.stdin.close()
        with os.fdopen(read_fd, "rb") as messages:
            for line in messages:
                kind, _, payload = line.decode("utf-8", "replace").rstrip("\n").partition(" ")
                if kind == "progress":
                    on_progress(float(payload))
                elif kind in ("row", "error"):
                    result = {"kind": kind, "value": json.loads(payload)}
    finally:
        code = proc.wait()
    if result is None:
        raise RunOnWorkerFailed(f"run {run.run_id} on worker {who}: its process exited with code {code} "
                                f"and no result (logs on that worker: {work_dir / 'logs' / run.run_id})")
    if result["kind"] == "error":
        raise RunOnWorkerFailed(f"run {run.run_id} on worker {who}: {result['value']}")
    return result["value"]


def _collect_artifacts(work_dir: Path, run_id: str) -> Dict[str, bytes]:
    out: Dict[str, bytes] = {}
    for sub in ARTIFACT_DIRS:
        folder = work_dir / sub
        for path in sorted(folder.iterdir()) if folder.is_dir() else ():
            if run_id not in (path.name, path.stem):
                continue  # another run's (r1 is not r10)
            files = [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file())
            for f in files:
                out[f.relative_to(work_dir).as_posix()] = f.read_bytes()
    return out


def _child_main(fd: int) -> int:
    """In the child: read (run, work_dir, domain, verbose, observers), run it, write progress and the row."""
    channel = os.fdopen(fd, "w", buffering=1)

    def on_progress(sim_time_s: float) -> None:
        channel.write(f"progress {float(sim_time_s)}\n")

    run, work_dir, domain, verbose, observers = pickle.loads(sys.stdin.buffer.read())
    try:
        row = execute_run(run, work_dir, domain, verbose, observers, on_progress=on_progress)
    except Exception as exc:  # reported to the task, which raises it (dask's retries apply)
        channel.write("error " + json.dumps(f"{type(exc).__name__}: {exc}") + "\n")
        return 1
    channel.write("row " + json.dumps(row) + "\n")
    channel.close()
    return 0


# -- client side ---------------------------------------------------------------------------------
@dataclass
class _WorkerTally:
    done: Dict[str, int] = field(default_factory=dict)
    running: Dict[str, str] = field(default_factory=dict)  # run_id -> worker

    def summary(self) -> str:
        return ", ".join(f"{w}: {n}" for w, n in sorted(self.done.items())) or "none"


def check_scheduler_address(address: Optional[str]) -> str:
    if not address:
        raise DaskExecutorError("--executor dask needs --scheduler tcp://HOST:PORT (the dask scheduler's address)")
    if "://" not in address or not address.split("://", 1)[1]:
        raise DaskExecutorError(f"--scheduler: invalid value {address!r}: expected PROTOCOL://HOST:PORT, "
                                f"e.g. tcp://10.0.0.5:8786")
    return address


def _connect(address: str):
    try:
        from distributed import Client
    except ImportError as exc:  # pragma: no cover - dask is in requirements.lock
        raise DaskExecutorError(f"--executor dask needs dask.distributed: {exc}") from None
    try:
        return Client(address, timeout="20s", set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise DaskExecutorError(f"--scheduler {address}: cannot reach the dask scheduler: {exc}") from None


def _write_artifacts(out_dir: Path, artifacts: Dict[str, bytes]) -> None:
    root = out_dir.resolve()
    for rel, data in sorted(artifacts.items()):
        target = (root / rel).resolve()
        if target.parts[: len(root.parts) + 1] not in [root.parts + (d,) for d in ARTIFACT_DIRS]:
            raise RunOnWorkerFailed(f"a worker sent an artifact outside {', '.join(ARTIFACT_DIRS)}: {rel!r}")
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)


class DaskExecutor:
    """The runs on a dask cluster: as many in flight as it has worker threads now (workers may
    come and go), each started and reported through the sweep's event topic."""

    def __init__(self, client, scheduler: str, out_dir: Path, plugin: SweepWorkerSetup, key: str, topic: str,
                 verbose: bool = False, observers: Sequence = ()) -> None:
        self.client = client
        self.scheduler = scheduler
        self.out_dir = out_dir
        self.plugin = plugin
        self.key = key
        self.topic = topic
        self.verbose = verbose
        self.observers = tuple(observers)  # pickled to each task (sweep.observers)
        self.events: "queue_module.Queue" = queue_module.Queue()
        self.tally = _WorkerTally()
        self._worker_of: Dict[str, str] = {}  # run_id -> the worker that returned its row

    def prepare(self, todo: Sequence) -> None:
        workers = self.client.nthreads()
        print(f"sweep: dask scheduler {self.scheduler}: {len(workers)} worker(s), "
              f"{sum(workers.values())} thread(s); each worker runs whole runs in ROS domains of its own")

    def running(self) -> ContextManager:
        return contextlib.nullcontext()

    def capacity(self) -> int:
        return max(1, sum(self.client.nthreads().values()))

    def submit(self, run, progress):
        return self.client.submit(run_on_worker, run, self.plugin.name, self.topic, self.verbose, self.observers,
                                  key=f"poi-run-{self.key}-{run.run_id}", pure=False, retries=TASK_RETRIES)

    def wait(self, pending: Dict, progress) -> List:
        _show_events(progress, self.events, self.tally)
        finished = [f for f in pending if f.done()]
        if not finished:
            time.sleep(POLL_S)
        return finished

    def collect(self, future, run) -> dict:
        result = future.result()
        if result["row"].get("run_id") != run.run_id:
            raise RunOnWorkerFailed(f"the worker returned the row of {result['row'].get('run_id')!r}")
        _write_artifacts(self.out_dir, result["artifacts"])
        self._worker_of[run.run_id] = result["worker"]
        return result["row"]

    def ended(self, run, row: Optional[dict]) -> None:
        self.tally.running.pop(run.run_id, None)
        worker = self._worker_of.pop(run.run_id, None)
        if row is not None and worker is not None:
            self.tally.done[worker] = self.tally.done.get(worker, 0) + 1

    def failure_text(self, run, exc: BaseException, out_dir: Path) -> str:
        return f"sweep: run {run.run_id} failed: {exc}"

    def settle(self, progress) -> None:
        _show_events(progress, self.events, self.tally)

    def summary_lines(self) -> List[str]:
        return [f"runs per worker this session: {self.tally.summary()}"]


def run_sweep_on_dask(spec, runs: List, scheduler: str, verbose: bool = False,
                      control: Optional[str] = None, observers: Sequence = ()) -> int:
    """Run ``runs`` on the cluster at ``scheduler``; the same exit codes and output as the local sweep."""
    out_dir = Path(spec.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    secret = load_or_create_secret(out_dir)
    key = sweep_key(out_dir, secret)
    topic = f"poi-sweep-{key}"
    client = _connect(check_scheduler_address(scheduler))
    try:
        plugin = SweepWorkerSetup(str(out_dir.resolve()), secret, key, int(os.environ.get("ROS_DOMAIN_ID", "0")))
        client.register_plugin(plugin)
        executor = DaskExecutor(client, scheduler, out_dir, plugin, key, topic, verbose=verbose, observers=observers)
        client.subscribe_topic(topic, lambda ev: executor.events.put(ev[1]))
        return run_sweep(out_dir, runs, executor, control)
    finally:
        try:
            client.unsubscribe_topic(topic)
        except Exception:  # pragma: no cover - a scheduler gone at the end
            pass
        client.close()


def _show_events(progress, events, tally: _WorkerTally) -> None:
    """The workers' run events: which worker started which run (again, after a lost worker)."""
    while True:
        try:
            ev = events.get_nowait()
        except queue_module.Empty:
            return
        if not isinstance(ev, dict):
            continue
        run_id, who = str(ev.get("run_id")), str(ev.get("who"))
        if ev.get("kind") == "started":
            again = " again (its worker was lost or it failed)" if run_id in tally.running else ""
            tally.running[run_id] = who
            progress.started(run_id, float(ev.get("max_time", 0.0)))
            progress.write(f"  {run_id}: started{again} on worker {who} (ROS domain {ev.get('domain')})")
        elif ev.get("kind") == "running":
            progress.running(run_id, float(ev.get("sim", 0.0)))


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--child":
        sys.exit(_child_main(int(sys.argv[2])))
    print("usage: python -m experiment_manager.sweep.dask --child FD (started by a dask worker)", file=sys.stderr)
    sys.exit(2)
