"""Run one experiment over real DDS, composed in one process or one process per node.

Composed: every node of the run (arena, robots, controller, supervisor) on one
EventsExecutor in this process, in its own rclpy context and ROS domain.
Process: one OS process per node started with ``--ros-args --params-file``, the supervisor
here. Both start the nodes from the same :class:`RunPlan`.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable, List, Optional

import yaml

from experiment_manager.outcome import RunOutcome
from experiment_manager.run_plan import BLOCKCHAIN_APPROACHES, RunPlan

STARTUP_TIMEOUT_S = 120.0


class _PlainDumper(yaml.SafeDumper):
    """rcl's params-file parser refuses YAML aliases, which safe_dump emits for shared lists."""

    def ignore_aliases(self, data) -> bool:
        return True


class RunFailed(RuntimeError):
    """A run could not complete (a node died, or the run exceeded its wall-clock limit)."""


def _overrides(params: dict):
    from rclpy.parameter import Parameter

    return [Parameter(name, value=value) for name, value in sorted(params.items())]


def _wall_limit(plan: RunPlan) -> float:
    # A run that is far slower than real time is broken, not slow.
    max_time = float(plan.arena.get("max_time", 0.0)) or 3600.0
    return STARTUP_TIMEOUT_S + max_time * 2.0


def run_composed(plan: RunPlan, domain_id: int, state_dir: Path, extra_nodes: Optional[Callable] = None) -> RunOutcome:
    import rclpy
    from rclpy.experimental import EventsExecutor

    from arena_sim.arena_node import ArenaNode
    from epuck_agent.epuck_node import EpuckNode
    from experiment_manager.supervisor import SupervisorNode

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
                _controller_params(plan, state_dir))))
        nodes.append(ArenaNode(context=context, parameter_overrides=_overrides(plan.arena)))
        backend_factory = _backend_factory(plan)
        for robot in plan.robots:
            params = {k: v for k, v in robot.items() if k != "robot_id"}
            nodes.append(EpuckNode(robot_id=robot["robot_id"], backend_factory=backend_factory,
                                   context=context, parameter_overrides=_overrides(params)))
        for node in nodes:
            executor.add_node(node)
        deadline = time.monotonic() + _wall_limit(plan)
        while not supervisor.done:
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline:
                raise RunFailed(f"run {plan.run_id} exceeded its wall-clock limit of {_wall_limit(plan):.0f} s")
        return supervisor.outcome()
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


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
    return params


def run_isolated(plan: RunPlan, domain_id: int, state_dir: Path, log_dir: Optional[Path] = None,
                 extra_nodes: Optional[Callable] = None) -> RunOutcome:
    """One OS process per node; the supervisor runs here."""
    import rclpy
    from rclpy.experimental import EventsExecutor

    from experiment_manager.supervisor import SupervisorNode

    state_dir.mkdir(parents=True, exist_ok=True)
    params = plan.node_parameters()
    if plan.controller is not None:
        params["swarm_controller"] = _controller_params(plan, state_dir)
    params_file = state_dir / "params.yaml"
    params_file.write_text(yaml.dump({name: {"ros__parameters": p} for name, p in params.items()}, Dumper=_PlainDumper))
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    if log_dir is not None:
        env["ROS_LOG_DIR"] = str(log_dir)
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
    stderr_files = []
    try:
        for name, cmd in commands:
            ros_args = ["--ros-args", "-r", f"__node:={name}", "--params-file", str(params_file)]
            if name.startswith("epuck_"):
                ros_args += ["-p", f"robot_id:={name.split('_')[1]}"]
            err = tempfile.TemporaryFile()
            stderr_files.append((name, err))
            procs.append(subprocess.Popen(cmd + ros_args, env=env, stdout=subprocess.DEVNULL, stderr=err,
                                          start_new_session=True, preexec_fn=_die_with_parent))
        deadline = time.monotonic() + _wall_limit(plan)
        while not supervisor.done:
            executor.spin_once(timeout_sec=0.05)
            for (name, _), proc in zip(stderr_files, procs):
                if proc.poll() is not None:
                    raise RunFailed(f"node {name} of run {plan.run_id} exited with code {proc.returncode}: "
                                    f"{_tail(stderr_files, name)}")
            if time.monotonic() > deadline:
                raise RunFailed(f"run {plan.run_id} exceeded its wall-clock limit of {_wall_limit(plan):.0f} s")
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
        for _, err in stderr_files:
            err.close()
        executor.shutdown()
        for node in extras:
            node.destroy_node()  # the recorder collects what is still queued here
        supervisor.destroy_node()
        rclpy.try_shutdown(context=context)


def _die_with_parent() -> None:
    """In the child: be killed when the runner dies, so a killed sweep leaves no node behind."""
    import ctypes

    PR_SET_PDEATHSIG = 1
    ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)


def _tail(stderr_files, name: str, lines: int = 15) -> str:
    for n, err in stderr_files:
        if n == name:
            err.seek(0)
            return "\n".join(err.read().decode(errors="replace").splitlines()[-lines:])
    return ""
