"""Run one experiment over real DDS, composed in one process or one process per node.

Composed: every node of the run (arena, robots, controller, supervisor) on one
EventsExecutor in this process, in its own rclpy context and ROS domain.
Process: one OS process per node started with ``--ros-args --params-file``, the supervisor
here. Both start the nodes from the same :class:`RunPlan`.

Given a ``log_dir``, node output goes to files there (``experiment_manager.run.logs``), and to
the terminal too only with ``echo``; ``on_progress(sim_seconds)`` reports how far the run is.
"""
from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable, Dict, List, Optional, Tuple

import yaml

from experiment_manager.run.logs import COMPOSED_LOG, RCL_LOG_SUBDIR, LogSink, captured_output, tail
from experiment_manager.run.outcome import RunOutcome
from experiment_manager.run.plan import BLOCKCHAIN_APPROACHES, RunPlan
from experiment_manager.spec.limits import default_wall_s

STARTUP_TIMEOUT_S = 120.0
PROGRESS_PERIOD_S = 0.5  # wall seconds between two on_progress reports


class _PlainDumper(yaml.SafeDumper):
    """rcl's params-file parser refuses YAML aliases, which safe_dump emits for shared lists."""

    def ignore_aliases(self, data) -> bool:
        return True


class RunFailed(RuntimeError):
    """A run could not complete (a node died, or the run exceeded its wall-clock limit)."""


class RunTimedOut(RunFailed):
    """The run exceeded its wall-clock limit: its nodes were stopped (not retried: it would again)."""


class RunCancelled(RuntimeError):
    """The run was stopped on request while it ran (``should_stop`` said so); its nodes are stopped."""


def _overrides(params: dict):
    from rclpy.parameter import Parameter

    return [Parameter(name, value=value) for name, value in sorted(params.items())]


def _wall_limit(plan: RunPlan, wall_limit_s: Optional[float] = None) -> float:
    """The run's own limit, else the default from its simulated time and pace: a run far slower
    than that is broken, not slow."""
    if wall_limit_s is not None:
        return float(wall_limit_s)

    max_time = float(plan.arena.get("max_time", 0.0)) or 3600.0
    return default_wall_s(max_time, float(plan.arena.get("pace", 0.0) or 0.0))


class _Watch:
    """Ends a run that is past its wall-clock limit or asked to stop, from the supervising loop.

    In the main thread a SIGALRM also interrupts a node callback that never returns (composed
    runs execute the nodes' callbacks in this very loop)."""

    def __init__(self, plan: RunPlan, wall_limit_s: Optional[float],
                 should_stop: Optional[Callable[[], bool]]) -> None:
        self.run_id = plan.run_id
        self.limit_s = _wall_limit(plan, wall_limit_s)
        self.deadline = time.monotonic() + self.limit_s
        self._should_stop = should_stop
        self._old_handler = None

    def _timed_out(self) -> RunTimedOut:
        return RunTimedOut(f"run {self.run_id} timed out: it exceeded its wall-clock limit of "
                           f"{self.limit_s:.0f} s (max_wall_s); its nodes were stopped")

    def __enter__(self) -> "_Watch":
        import threading

        if threading.current_thread() is threading.main_thread():
            def expire(_signum, _frame):
                raise self._timed_out()

            self._old_handler = signal.signal(signal.SIGALRM, expire)
            left = max(0.01, self.deadline - time.monotonic())
            signal.setitimer(signal.ITIMER_REAL, left + 1.0)  # the loop's own check comes first
        return self

    def __exit__(self, *exc) -> None:
        if self._old_handler is not None:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, self._old_handler)

    def check(self) -> None:
        if time.monotonic() > self.deadline:
            raise self._timed_out()
        if self._should_stop is not None and self._should_stop():
            raise RunCancelled(f"run {self.run_id} was cancelled while it ran; its nodes were stopped")


class _ProgressReporter:
    """Calls ``on_progress`` with the run's simulated seconds, at most every PROGRESS_PERIOD_S."""

    def __init__(self, plan: RunPlan, on_progress: Optional[Callable[[float], None]]) -> None:
        self._on_progress = on_progress
        self._ticks_per_s = float(plan.arena.get("ticks_per_second", 10)) or 10.0
        self._next = 0.0
        self._last_tick = -1

    def __call__(self, supervisor) -> None:
        poses = supervisor.last_poses
        if self._on_progress is None or poses is None or poses.tick == self._last_tick:
            return
        now = time.monotonic()
        if now < self._next:
            return
        self._next = now + PROGRESS_PERIOD_S
        self._last_tick = int(poses.tick)
        self._on_progress(self._last_tick / self._ticks_per_s)


@contextlib.contextmanager
def _ros_log_dir(log_dir: Optional[Path]):
    """rcl writes its own log file where ROS_LOG_DIR points when a context starts logging."""
    if log_dir is None:
        yield
        return
    before = os.environ.get("ROS_LOG_DIR")
    os.environ["ROS_LOG_DIR"] = str(log_dir)
    try:
        yield
    finally:
        if before is None:
            os.environ.pop("ROS_LOG_DIR", None)
        else:
            os.environ["ROS_LOG_DIR"] = before


def run_composed(plan: RunPlan, domain_id: int, state_dir: Path, extra_nodes: Optional[Callable] = None,
                 log_dir: Optional[Path] = None, echo: bool = True,
                 on_progress: Optional[Callable[[float], None]] = None, wall_limit_s: Optional[float] = None,
                 should_stop: Optional[Callable[[], bool]] = None) -> RunOutcome:
    """Every node in this process; with ``log_dir`` their output goes to ``log_dir/nodes.log``.

    ``wall_limit_s`` (default: from max_time and pace): past it the run is stopped and
    :class:`RunTimedOut` raised; ``should_stop()`` true: stopped and :class:`RunCancelled` raised."""
    watch = _Watch(plan, wall_limit_s, should_stop)
    if log_dir is None:
        return _run_composed(plan, domain_id, state_dir, extra_nodes, on_progress, watch)
    with _ros_log_dir(Path(log_dir) / RCL_LOG_SUBDIR), captured_output(Path(log_dir) / COMPOSED_LOG, echo=echo):
        return _run_composed(plan, domain_id, state_dir, extra_nodes, on_progress, watch)


def _run_composed(plan: RunPlan, domain_id: int, state_dir: Path, extra_nodes: Optional[Callable],
                  on_progress: Optional[Callable[[float], None]], watch: "_Watch") -> RunOutcome:
    import rclpy
    from rclpy.experimental import EventsExecutor

    from arena_sim.arena_node import ArenaNode
    from epuck_agent.epuck_node import EpuckNode
    from experiment_manager.run.supervisor import SupervisorNode  # an rclpy node, like the imports above

    # written for observers of the running run (chain-rpc --live --run); the nodes take the same values
    node_params, _ = write_node_parameters(plan, state_dir)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    executor = EventsExecutor(context=context)
    nodes = []
    try:
        robot_ids = [r["robot_id"] for r in plan.robots]
        with_chain = plan.robots[0]["approach"] in BLOCKCHAIN_APPROACHES
        supervisor = SupervisorNode(robot_ids, with_chain, context=context)
        nodes.append(supervisor)
        if extra_nodes is not None:
            nodes.extend(extra_nodes(context))
        if plan.controller is not None:
            from swarm_controller.controller_node import SwarmControllerNode

            nodes.append(SwarmControllerNode(context=context, parameter_overrides=_overrides(
                node_params["swarm_controller"])))
        nodes.append(ArenaNode(context=context, parameter_overrides=_overrides(plan.arena)))
        backend_factory = _backend_factory(plan)
        for robot in plan.robots:
            params = {k: v for k, v in node_params[f"epuck_{robot['robot_id']}"].items() if k != "robot_id"}
            # no parameter services: nobody asks a composed robot for its parameters, and 6
            # services a robot are most of 100 robots' DDS entities (created and destroyed)
            nodes.append(EpuckNode(robot_id=robot["robot_id"], backend_factory=backend_factory,
                                   context=context, parameter_overrides=_overrides(params),
                                   start_parameter_services=False))
        for node in nodes:
            executor.add_node(node)
        report = _ProgressReporter(plan, on_progress)
        with watch:
            while not supervisor.done:
                spin_for(executor, SPIN_WINDOW_S)
                report(supervisor)
                watch.check()
        return supervisor.outcome()
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


#: Every node's parameters in a run's state directory (see :func:`write_node_parameters`).
PARAMS_FILE = "params.yaml"

#: How long the executor runs callbacks between the run loop's own checks (progress, wall
#: limit, cancel, node processes).
SPIN_WINDOW_S = 0.05


def spin_for(executor, seconds: float) -> None:
    """Run every callback that becomes ready for ``seconds``, then return.

    The events executor's ``spin_once`` runs one callback and pays a GIL hand-over and a
    restart of its queue for it; one call a window runs the same callbacks in the same order
    for ~13 % less CPU a message round trip. The future never completes: it only bounds the
    window."""
    from rclpy.task import Future

    executor.spin_until_future_complete(Future(), timeout_sec=seconds)


def write_node_parameters(plan: RunPlan, state_dir: Path) -> Tuple[Dict[str, dict], Path]:
    """Every node's parameters (key files written, by path only), also as a ROS params file
    ``state_dir/params.yaml``: what the node processes of an isolated run read, and, for a
    composed run, where ``chain-rpc --live --run`` learns a robot's genesis while it runs."""
    state_dir.mkdir(parents=True, exist_ok=True)
    params = plan.node_parameters()
    for robot in plan.robots:
        params[f"epuck_{robot['robot_id']}"].update(_robot_key_params(plan, state_dir, robot["robot_id"]))
    if plan.controller is not None:
        params["swarm_controller"] = _controller_params(plan, state_dir)
    params_file = state_dir / PARAMS_FILE
    tmp = params_file.with_suffix(".yaml.tmp")  # complete or absent for a reader polling for it
    tmp.write_text(yaml.dump({name: {"ros__parameters": p} for name, p in params.items()}, Dumper=_PlainDumper))
    tmp.replace(params_file)
    return params, params_file


def _backend_factory(plan: RunPlan):
    if plan.robots[0]["approach"] not in BLOCKCHAIN_APPROACHES:
        return None
    import functools

    from epuck_agent.chain_adapter import make_chain_backend
    from poi_chain.execcache import ExecutionCache

    # One cache per run: robots skip re-executing a block a neighbour already executed on
    # the same parent state, but still check its seal, header rules and state root.
    return functools.partial(make_chain_backend, exec_cache=ExecutionCache())


def _controller_params(plan: RunPlan, state_dir: Path) -> dict:
    params = dict(plan.controller)
    params["state_dir"] = str(state_dir / "controller")
    params["key_file"] = str(state_dir / "controller" / "controller.key")
    if "swarm_controller" in plan.key_material:
        _write_key_file(Path(params["key_file"]), plan.key_material["swarm_controller"])
    return params


def _robot_key_params(plan: RunPlan, state_dir: Path, robot_id: int) -> dict:
    """A robot's key goes to a 0600 file it reads; the parameter is only the path."""
    name = f"epuck_{robot_id}"
    if name not in plan.key_material:
        return {}
    path = state_dir / "keys" / f"{name}.key"
    _write_key_file(path, plan.key_material[name])
    return {"robot_key_file": str(path)}


def _write_key_file(path: Path, key_hex: str) -> None:
    from eth_keys import keys

    from swarm_controller.keystore import load_key, write_new_key
    from swarm_controller.storage import ensure_private_dir

    key = keys.PrivateKey(bytes.fromhex(key_hex.removeprefix("0x")))
    ensure_private_dir(path.parent)
    if path.exists():  # a run started again in the same directory: the same key or nothing
        if load_key(path) != key:
            raise RunFailed(f"{path} holds another key than this run's secret derives")
        return
    write_new_key(path, key)


def run_isolated(plan: RunPlan, domain_id: int, state_dir: Path, log_dir: Optional[Path] = None,
                 extra_nodes: Optional[Callable] = None, echo: bool = True,
                 on_progress: Optional[Callable[[float], None]] = None, restarts: int = 0,
                 on_processes: Optional[Callable[[Dict[str, int]], None]] = None,
                 wall_limit_s: Optional[float] = None, should_stop: Optional[Callable[[], bool]] = None) -> RunOutcome:
    """One OS process per node, each writing ``log_dir/<node>.log``; the supervisor runs here.

    Without ``log_dir`` the nodes' output is kept in a temporary directory (for the error
    message of a node that died) and not shown.

    ``restarts``: how many times in all a robot or controller process that exits during the
    run is started again instead of failing the run (0: a node that exits fails it). A robot
    comes back with ``rejoin:=true``: the arena admits it again, a PoI robot enrolls again and
    its chain catches up from its neighbours before it seals; the controller comes back with
    its key and ledger from its state directory. ``on_processes`` gets the node name -> pid
    map whenever it changes (operators and fault tests kill nodes by pid). ``wall_limit_s`` and
    ``should_stop`` as for :func:`run_composed`: every node process is stopped either way.
    """
    watch = _Watch(plan, wall_limit_s, should_stop)
    if log_dir is None:
        with tempfile.TemporaryDirectory(prefix="poi-run-logs-") as tmp:
            return _run_isolated(plan, domain_id, state_dir, Path(tmp), extra_nodes, None, on_progress,
                                 restarts, on_processes, watch)
    with _ros_log_dir(Path(log_dir) / RCL_LOG_SUBDIR), \
            captured_output(Path(log_dir) / "supervisor.log", echo=echo) as own:
        return _run_isolated(plan, domain_id, state_dir, Path(log_dir), extra_nodes, own.echo_fd, on_progress,
                             restarts, on_processes, watch)


def _run_isolated(plan: RunPlan, domain_id: int, state_dir: Path, log_dir: Path, extra_nodes: Optional[Callable],
                  echo_fd: Optional[int], on_progress: Optional[Callable[[float], None]], restarts: int = 0,
                  on_processes: Optional[Callable[[Dict[str, int]], None]] = None,
                  watch: Optional["_Watch"] = None) -> RunOutcome:
    import rclpy
    from rclpy.experimental import EventsExecutor

    from experiment_manager.run.supervisor import SupervisorNode  # an rclpy node, like the imports above

    _, params_file = write_node_parameters(plan, state_dir)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               ROS_LOG_DIR=str(log_dir / RCL_LOG_SUBDIR))
    commands = []
    if plan.controller is not None:
        commands.append(("swarm_controller", [sys.executable, "-m", "swarm_controller.controller_node"]))
    commands.append(("arena", [sys.executable, "-m", "arena_sim.arena_node"]))
    for robot in plan.robots:
        commands.append((f"epuck_{robot['robot_id']}", [sys.executable, "-m", "epuck_agent.epuck_node"]))
    procs: List[subprocess.Popen] = []
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    executor = EventsExecutor(context=context)
    robot_ids = [r["robot_id"] for r in plan.robots]
    supervisor = SupervisorNode(robot_ids, plan.robots[0]["approach"] in BLOCKCHAIN_APPROACHES, context=context)
    executor.add_node(supervisor)
    extras = list(extra_nodes(context)) if extra_nodes is not None else []  # e.g. the bag recorder
    for node in extras:
        executor.add_node(node)
    sinks: List[LogSink] = []

    def start(name: str, cmd: List[str], sink: LogSink, rejoin: bool) -> subprocess.Popen:
        ros_args = ["--ros-args", "-r", f"__node:={name}", "--params-file", str(params_file)]
        if name.startswith("epuck_"):
            ros_args += ["-p", f"robot_id:={name.split('_')[1]}"]
            if rejoin:
                ros_args += ["-p", "rejoin:=true"]
        return subprocess.Popen(cmd + ros_args, env=env, stdin=subprocess.DEVNULL, stdout=sink.fd,
                                stderr=sink.fd, start_new_session=True, preexec_fn=die_with_parent)

    def announce() -> None:
        if on_processes is not None:
            on_processes({name: proc.pid for (name, _), proc in zip(commands, procs)})

    try:
        for name, cmd in commands:
            sink = LogSink(log_dir / f"{name}.log", echo_fd=echo_fd)
            sinks.append(sink)
            procs.append(start(name, cmd, sink, rejoin=False))
        announce()
        watch = watch or _Watch(plan, None, None)
        report = _ProgressReporter(plan, on_progress)
        while not supervisor.done:
            spin_for(executor, SPIN_WINDOW_S)
            report(supervisor)
            for i, (sink, proc) in enumerate(zip(sinks, procs)):
                if proc.poll() is None:
                    continue
                name = commands[i][0]
                if restarts > 0 and name != "arena":  # the arena owns the world: it cannot come back
                    restarts -= 1
                    print(f"runner: node {name} of run {plan.run_id} exited with code {proc.returncode}: "
                          f"starting it again", file=sys.stderr)
                    procs[i] = start(name, commands[i][1], sink, rejoin=True)
                    announce()
                    continue
                raise RunFailed(f"node {sink.path.stem} of run {plan.run_id} exited with code "
                                f"{proc.returncode}: {tail(sink.path)}")
            watch.check()  # past the limit or cancelled: the finally below stops every node
        return supervisor.outcome()
    finally:
        for proc in procs:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
        for proc in procs:
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        for sink in sinks:
            sink.close()  # the nodes have exited: the echo threads reach the end of their pipes
        executor.shutdown()
        for node in extras:
            node.destroy_node()  # the recorder collects what is still queued here
        supervisor.destroy_node()
        rclpy.try_shutdown(context=context)


def die_with_parent() -> None:
    """In the child: be killed when the runner dies, so a killed sweep leaves no node behind."""
    import ctypes

    PR_SET_PDEATHSIG = 1
    ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)

