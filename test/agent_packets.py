"""Shared helpers of the epuck_agent decision tests: a dissemination state, an opinion packet, one step."""
from epuck_agent.decision import DISSEMINATION, AgentState
from epuck_agent.messages import KIND_OPINION, encode_opinion
from epuck_agent.observation import Observation, RadioPacket


def diss_state(start=100, end=200, listen=None, opinion=0, quality=0.5, rule="dmmd"):
    return AgentState(robot_id=0, rule=rule, tick=start, opinion=opinion, quality=quality,
                      phase=DISSEMINATION, byzantine=False, byzantine_style=0, phase_start_tick=start,
                      phase_end_tick=end, listen_start_tick=start if listen is None else listen)


def pkt(sender, opinion, stamp, quality=0.5, kind=KIND_OPINION, payload=None):
    return RadioPacket(sender, kind, encode_opinion(opinion, quality) if payload is None else payload, stamp)


def feed(backend, state, packets, tick=150):
    backend.on_step(Observation(tick, 0, 0, 1, 0, (0.0,) * 8, list(packets)), state)
