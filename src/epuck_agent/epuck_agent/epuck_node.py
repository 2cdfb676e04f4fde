"""One e-puck as a ROS 2 node: a thin adapter around :class:`epuck_agent.behaviour.Agent`.

It answers each ``SensorTick`` from the arena with exactly one ``RobotCommand`` (wheels,
radio, lease), and publishes its decision state on ``/epuck_<id>/state`` whenever it
changes. Its clock follows simulated time: the tick message carries the same time as
``/clock``, so the robot needs no second subscription per tick.
"""
from __future__ import annotations

import dataclasses
import re
import sys
from typing import Callable, Optional

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.time import Time

from epuck_agent.behaviour import Agent
from epuck_agent.clocks import steady_clock
from epuck_agent.config import CHAIN_APPROACHES, AgentConfig
from poi_interfaces.msg import RadioPacket, RobotCommand, RobotState, SensorTick

HELLO_TICK = 2**64 - 1
LOCKSTEP_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=8,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
STATE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=100,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
# Parameters that are not AgentConfig fields.
NODE_PARAMETERS = {"approach": "classical"}


class EpuckNode(Node):
    def __init__(self, robot_id: int = 0, backend_factory=None, **kwargs) -> None:
        super().__init__(f"epuck_{robot_id}", **kwargs)
        self.robot_id = robot_id
        self.declare_parameter("robot_id", robot_id)
        self.agent_config = self._agent_config_from_parameters(robot_id)
        self.approach = self.declare_parameter("approach", NODE_PARAMETERS["approach"]).value
        if backend_factory is None and self.approach in CHAIN_APPROACHES:
            from epuck_agent.chain_adapter import make_chain_backend

            backend_factory = make_chain_backend
        backend = backend_factory(self, self.agent_config) if backend_factory is not None else None
        self.backend = backend
        self.agent = Agent(self.agent_config, decision_backend=backend)
        self._tps = self.agent_config.ticks_per_second
        self._last_state: Optional[tuple] = None
        self.done = False
        self._said_hello = False
        self._last_tick = -1
        #: newest tick the arena sent me, answered or not (a restarted robot's clock before it is up)
        self.latest_tick_seen: Optional[int] = None

        self.cmd_pub = self.create_publisher(RobotCommand, "/arena/commands", LOCKSTEP_QOS)
        self.state_pub = self.create_publisher(RobotState, f"/epuck_{robot_id}/state", STATE_QOS)
        self.create_subscription(SensorTick, f"/epuck_{robot_id}/sense", self._on_tick, LOCKSTEP_QOS)
        self.get_clock()._set_ros_time_is_active(True)  # simulated time, fed from the tick message
        self._set_clock(0)
        self._publish_state(tick=0, final=False)
        # "I am up": the arena starts tick 0 once every robot has said it (a chain robot
        # only once its chain exists, e.g. after enrollment).
        self._hello_timer = self.create_timer(0.02, self._say_hello, clock=steady_clock())

    def _say_hello(self) -> None:
        if self.backend is not None and not getattr(self.backend, "ready", True):
            return
        self._hello_timer.cancel()
        self._said_hello = True
        self.cmd_pub.publish(self._command_msg(HELLO_TICK, None))

    def _agent_config_from_parameters(self, robot_id: int) -> AgentConfig:
        values = {}
        for field in dataclasses.fields(AgentConfig):
            if field.name == "robot_id":
                continue
            default = field.default
            if default is dataclasses.MISSING:
                default = {"rule": "dmmd", "seed": 1, "initial_opinion": robot_id % 2}[field.name]
            if isinstance(default, tuple):
                default = list(default)
            values[field.name] = self.declare_parameter(field.name, default).value
        values["robot_id"] = robot_id
        return AgentConfig.from_mapping(values)

    def _set_clock(self, tick: int) -> None:
        self.get_clock().set_ros_time_override(
            Time(seconds=tick // self._tps, nanoseconds=(tick % self._tps) * (1_000_000_000 // self._tps),
                 clock_type=self.get_clock().clock_type))

    # -- the tick ----------------------------------------------------------------------
    def _on_tick(self, msg: SensorTick) -> None:
        tick = int(msg.tick)
        if self.latest_tick_seen is None or tick > self.latest_tick_seen:
            self.latest_tick_seen = tick
        if self.done or not self._said_hello:
            return  # a restarted robot gets the ticks of its earlier life again: not mine yet
        if tick <= self._last_tick and not msg.final:
            return  # a tick answered already (the arena sends it again to a restarted robot)
        self._last_tick = tick
        self._set_clock(tick)
        if msg.final:
            self.done = True
            if self.backend is not None and hasattr(self.backend, "publish_final"):
                self.backend.publish_final(tick)
            self._publish_state(tick, final=True)
            self.cmd_pub.publish(self._command_msg(tick, None))
            return
        command = self.agent.step(_Observation(msg))
        self._publish_state(tick, final=False)
        self.cmd_pub.publish(self._command_msg(tick, command))

    def _command_msg(self, tick: int, command) -> RobotCommand:
        state = self.agent.state
        msg = RobotCommand(tick=tick, robot_id=self.robot_id, opinion=int(state.opinion),
                           byzantine=bool(state.byzantine), estimate=self._shown_estimate(),
                           estimate_settled=bool(getattr(self.agent.backend, "estimate_settled", False)))
        if command is not None:
            msg.left = float(command.left)
            msg.right = float(command.right)
            msg.outbox = self._radio_packets(command.outbox, tick)
            msg.sleep_until_tick = int(command.sleep_until_tick)
            msg.wake_on_radio = bool(command.wake_on_radio)
            msg.wake_on_proximity = float(command.wake_on_proximity)
            msg.wake_proximity_mask = sum(1 << i for i in command.wake_proximity_sensors)
            msg.wake_when_clear = bool(command.wake_when_clear)
            if command.radio_from_tick or command.radio_kinds:
                msg.radio_from_tick = int(command.radio_from_tick)
                msg.radio_kinds = list(command.radio_kinds)
            if command.resume_before_tick:
                msg.resume_before_tick = int(command.resume_before_tick)
                msg.resume_left = float(command.resume_left)
                msg.resume_right = float(command.resume_right)
            if command.repeat:
                msg.repeat = self._radio_packets(command.repeat, tick)
                msg.repeat_from_tick = int(command.repeat_from_tick)
                msg.repeat_period_ticks = int(command.repeat_period_ticks)
                msg.repeat_until_tick = int(command.repeat_until_tick)
        return msg

    def _radio_packets(self, packets, tick: int) -> list:
        return [RadioPacket(sender=self.robot_id, kind=p.kind, payload=p.payload, stamp_tick=tick) for p in packets]

    def _shown_estimate(self) -> float:
        """The estimate task: my estimate, NaN before my first dissemination; 0 in the decision task."""
        estimate = self.agent.estimate
        if estimate is None:
            return float("nan") if self.agent_config.task == "estimate" else 0.0
        return float(estimate)

    def _publish_state(self, tick: int, final: bool) -> None:
        s = self.agent.state
        estimate = self._shown_estimate()
        last = self.agent.last_decision
        heard = -1 if last is None else min(int(last.heard), 2**31 - 1)
        key = (int(s.opinion), round(float(s.quality), 6), int(s.phase), bool(s.byzantine), repr(estimate), heard)
        if key == self._last_state and not final:
            return
        self._last_state = key
        self.state_pub.publish(RobotState(
            id=self.robot_id, tick=tick, opinion=key[0], quality=float(s.quality), phase=key[2],
            byzantine=key[3], final=final, estimate=estimate, heard=heard))


class _Observation:
    """The agent reads attributes; this view converts the message lazily and cheaply."""

    __slots__ = ("tick", "robot_id", "ground", "ground_white_ticks", "ground_black_ticks", "proximity", "radio",
                 "resumed")

    def __init__(self, msg: SensorTick) -> None:
        self.tick = int(msg.tick)
        self.robot_id = int(msg.robot_id)
        self.ground = int(msg.ground.colour)
        self.ground_white_ticks = int(msg.ground.white_ticks)
        self.ground_black_ticks = int(msg.ground.black_ticks)
        self.proximity = tuple(float(v) for v in msg.proximity.readings)
        self.radio = [_Packet(p) for p in msg.radio]
        self.resumed = bool(msg.resumed)


class _Packet:
    __slots__ = ("sender", "kind", "payload", "stamp_tick")

    def __init__(self, p: RadioPacket) -> None:
        self.sender = int(p.sender)
        self.kind = int(p.kind)
        self.payload = bytes(p.payload)
        self.stamp_tick = int(p.stamp_tick)


def robot_id_from_args(argv) -> int:
    """The robot id is part of the node name, so it is read before the node exists."""
    for arg in argv:
        m = re.fullmatch(r"robot_id:=(\d+)", arg)
        if m:
            return int(m.group(1))
    return 0


def main(args=None) -> int:
    argv = sys.argv if args is None else args
    return spin_in_process("epuck", lambda nodes: nodes.append(EpuckNode(robot_id=robot_id_from_args(argv))), argv)


def spin_in_process(label: str, build: Callable[[list], None], argv, spin: Optional[Callable] = None) -> int:
    """A node process's life: rclpy up, ``build(nodes)`` appends its nodes (as each is made, so
    those made before a failure are destroyed), one EventsExecutor runs them until SIGINT or
    SIGTERM; 1 after an error in a start or a callback (said on stderr), else 0.

    ``spin(executor)`` runs callbacks for a while (default: ``spin_once`` for at most 0.2 s);
    a loop of it rather than ``spin()``: the experimental executor's spin() can miss a
    shutdown, and then the process ignores SIGINT/SIGTERM."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor

    rclpy.init(args=argv)
    executor = None
    nodes: list = []
    code = 0
    try:
        build(nodes)
        executor = EventsExecutor()  # ~6x cheaper per message than SingleThreadedExecutor
        for node in nodes:
            executor.add_node(node)
        while rclpy.ok():
            if spin is None:
                executor.spin_once(timeout_sec=0.2)
            else:
                spin(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:  # a bad parameter or a failed start: say so and exit, never hang
        print(f"{label}: error: {exc}", file=sys.stderr)
        code = 1
    finally:
        if executor is not None:
            executor.shutdown()  # the experimental executor can hang at exit without it
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return code

if __name__ == "__main__":
    sys.exit(main())
