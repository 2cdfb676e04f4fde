"""Which opinions count as heard (ClassicalBackend), the backend protocol, state_changed."""
import random

import pytest

from agent_packets import diss_state, feed, pkt
from epuck_agent.behaviour import Agent
from epuck_agent.command import OutPacket
from epuck_agent.config import AgentConfig
from epuck_agent.decision import DISSEMINATION, EXPLORATION, PENDING, AgentState, ClassicalBackend, DecisionBackend
from epuck_agent.messages import KIND_OPINION, KIND_TX
from epuck_agent.observation import Observation


def test_protocol_conformance():
    assert isinstance(ClassicalBackend("dc"), DecisionBackend)


def test_dedup_keeps_latest_per_sender():
    b = ClassicalBackend("dmmd", heard_window=0)
    st = diss_state()
    feed(b, st, [pkt(1, 1, 120), pkt(1, 1, 121), pkt(1, 1, 122), pkt(1, 0, 130), pkt(2, 1, 125)])
    feed(b, st, [pkt(1, 1, 110)])  # an older packet delivered late does not replace the newer one
    heard = b.heard(st, 200, random.Random(0))
    assert [(h.sender, h.opinion, h.stamp_tick) for h in heard] == [(1, 0, 130), (2, 1, 125)]
    # one chatty black neighbour + own white vs ... -> dmmd over 1 white (sender 1) + 1 black + own white
    assert b.decide(st, 200, random.Random(0)) == 0


def test_window_uses_send_stamp_not_delivery():
    b = ClassicalBackend("dmmd", heard_window=0)
    explore = AgentState(0, "dmmd", 90, 0, 0.5, EXPLORATION, False, 0, 0, 100, None)
    # delivered while exploring: stamped before the dissemination -> dropped; stamped at its start -> kept
    feed(b, explore, [pkt(1, 1, 99), pkt(2, 1, 100)], tick=100)
    st = diss_state(start=100, end=200)
    b.on_dissemination_start(st, 100)
    feed(b, st, [pkt(3, 1, 95), pkt(4, 1, 199)], tick=200)  # late delivery of an old packet; a fresh one
    assert [h.sender for h in b.heard(st, 200, random.Random(0))] == [2, 4]


def test_listen_last_seconds():
    b = ClassicalBackend("dmvd", heard_window=0)
    st = diss_state(start=100, end=200, listen=170)
    feed(b, st, [pkt(1, 1, 150), pkt(2, 1, 169), pkt(3, 0, 170), pkt(4, 0, 199)])
    assert [h.sender for h in b.heard(st, 200, random.Random(0))] == [3, 4]


def test_heard_window_takes_most_recent_senders():
    b = ClassicalBackend("dmmd", heard_window=2)
    st = diss_state()
    feed(b, st, [pkt(1, 0, 110), pkt(2, 1, 180), pkt(3, 1, 150), pkt(4, 0, 120)])
    assert [h.sender for h in b.heard(st, 200, random.Random(0))] == [2, 3]
    assert b.decide(st, 200, random.Random(0)) == 1  # 2 black heard beat own white


def test_heard_window_ties_are_not_broken_by_id():
    picked = set()
    for seed in range(40):
        b = ClassicalBackend("dmmd", heard_window=2)
        st = diss_state()
        feed(b, st, [pkt(s, 0, 190) for s in range(1, 9)])
        picked.update(h.sender for h in b.heard(st, 200, random.Random(seed)))
    assert picked == set(range(1, 9))


def test_ignores_own_other_kinds_and_counts_malformed():
    b = ClassicalBackend("dmvd", heard_window=0)
    st = diss_state()
    feed(b, st, [pkt(0, 1, 150), pkt(5, 1, 150, kind=KIND_TX, payload=b"x"),
                 pkt(6, 1, 150, payload=b"\x05" * 9), pkt(7, 1, 150, payload=b"")])
    assert b.heard(st, 200, random.Random(0)) == []
    assert b.malformed == 2
    assert b.decide(st, 200, random.Random(0)) is None  # nothing heard: keep


def test_decide_clears_buffer():
    b = ClassicalBackend("dmvd", heard_window=0)
    st = diss_state()
    feed(b, st, [pkt(1, 1, 150)])
    assert b.decide(st, 200, random.Random(0)) == 1
    assert b.decide(st, 200, random.Random(0)) is None


class ScriptedBackend:
    """A stand-in for the blockchain backend: chain traffic, every-tick wish, fixed decision."""

    def __init__(self, answer, every_tick=False, wake_hint=None):
        self.answer = answer
        self.every_tick = every_tick
        self.wake_hint = wake_hint
        self.calls = []

    def on_dissemination_start(self, agent_state, tick):
        self.calls.append(("start", tick, agent_state.phase, agent_state.quality))
        return [OutPacket(KIND_TX, b"vote")]

    def on_step(self, obs, agent_state):
        self.calls.append(("step", obs.tick))
        return [OutPacket(KIND_TX, b"step%d" % obs.tick)]

    def decide(self, agent_state, tick, rng):
        self.calls.append(("decide", tick))
        return self.answer

    def wants_every_tick(self, agent_state):
        return self.every_tick

    def wake_on_radio(self, agent_state):
        return True

    def next_wake_tick(self, agent_state):
        return None if self.wake_hint is None else agent_state.tick + self.wake_hint


def run_lease(agent, n):
    k, last, cmds = 0, -1, []
    while k < n:
        c = agent.step(Observation(k, agent.config.robot_id, 0, k - last, 0))
        cmds.append((k, c, agent.state, agent.state_changed))
        last, k = k, c.sleep_until_tick
    return cmds


def test_custom_backend_is_driven_through_the_protocol():
    cfg = AgentConfig(robot_id=0, rule="dmmd", seed=1, initial_opinion=0)
    be = ScriptedBackend(answer=1)
    cmds = run_lease(Agent(cfg, be), 3000)
    assert all(c.wake_on_radio for _k, c, _s, _ch in cmds)
    assert all(c.outbox[0] == OutPacket(KIND_TX, b"step%d" % k) for k, c, _s, _ch in cmds)
    starts = [x for x in be.calls if x[0] == "start"]
    decides = [x for x in be.calls if x[0] == "decide"]
    assert starts and decides and all(s[2] == DISSEMINATION for s in starts)
    # backend answer applied: opinion 1 after the first decision, so quality on all-white ground drops to 0
    assert starts[0][3] == 1.0 and all(s[3] == 0.0 for s in starts[1:])
    first_decide = decides[0][1]
    assert all(s.opinion == 1 for k, _c, s, _ch in cmds if k >= first_decide)
    # opinion broadcast still emitted by the agent during dissemination, after the chain packets
    start_tick = starts[0][1]
    c = next(c for k, c, _s, _ch in cmds if k == start_tick)
    assert [p.kind for p in c.outbox] == [KIND_TX, KIND_TX, KIND_OPINION]


def test_backend_none_keeps_and_every_tick_and_hint():
    cfg = AgentConfig(robot_id=0, rule="dc", seed=2, initial_opinion=1)
    cmds = run_lease(Agent(cfg, ScriptedBackend(answer=None, every_tick=True)), 500)
    assert [k for k, *_ in cmds] == list(range(500))
    assert all(s.opinion == 1 for _k, _c, s, _ch in cmds)
    cmds = run_lease(Agent(cfg, ScriptedBackend(answer=None, wake_hint=5)), 500)
    ks = [k for k, *_ in cmds]
    assert all(b - a <= 5 for a, b in zip(ks, ks[1:]))


def test_backend_bad_answer_rejected():
    cfg = AgentConfig(robot_id=0, rule="dc", seed=2, initial_opinion=1)
    with pytest.raises(ValueError):
        run_lease(Agent(cfg, ScriptedBackend(answer=2)), 5000)


def test_state_changed_only_on_public_changes():
    cfg = AgentConfig(robot_id=0, rule="dmmd", seed=3, initial_opinion=0)
    agent = Agent(cfg)
    cmds = run_lease(agent, 5000)
    assert cmds[0][3] is True  # first step publishes
    prev = None
    for _k, _c, s, changed in cmds:
        assert changed == (s.public != prev)
        prev = s.public
    assert sum(ch for *_x, ch in cmds) > 10
    assert sum(not ch for *_x, ch in cmds) > 10  # broadcasts/walk steps publish nothing


def test_step_rejects_wrong_robot_and_time_travel():
    agent = Agent(AgentConfig(robot_id=4, rule="dmmd", seed=0, initial_opinion=0))
    with pytest.raises(ValueError):
        agent.step(Observation(0, 5, 0, 1, 0))
    agent.step(Observation(3, 4, 0, 1, 0))
    with pytest.raises(ValueError):
        agent.step(Observation(3, 4, 0, 1, 0))
    with pytest.raises(ValueError):
        agent.step(Observation(4, 4, 0, 1, 0, proximity=(0.0,) * 7))


class PendingBackend(ScriptedBackend):
    """Answers PENDING ``waits`` times per decision, then ``answer`` (a rule call being mined)."""

    def __init__(self, answer, waits):
        super().__init__(answer, every_tick=False)
        self.waits = waits
        self._left = waits

    def decide(self, agent_state, tick, rng):
        self.calls.append(("decide", tick, agent_state.awaiting_decision))
        if self._left > 0:
            self._left -= 1
            return PENDING
        self._left = self.waits
        return self.answer


def test_pending_decision_keeps_the_robot_disseminating_silent_until_the_answer():
    cfg = AgentConfig(robot_id=0, rule="dmvd", seed=3, initial_opinion=0, broadcast_period_ticks=1)
    be = PendingBackend(answer=1, waits=7)
    agent = Agent(cfg, be)
    k, last = 0, -1
    log = []
    while agent.decision_count == 0 and k < 5000:
        cmd = agent.step(Observation(k, 0, 0, k - last, 0))
        log.append((k, agent.state, [p.kind for p in cmd.outbox]))
        last, k = k, cmd.sleep_until_tick
    decides = [c for c in be.calls if c[0] == "decide"]
    assert len(decides) == 8  # 7 x PENDING, then the answer
    ticks = [c[1] for c in decides]
    assert ticks == list(range(ticks[0], ticks[0] + 8))  # asked again at every next tick
    assert [c[2] for c in decides] == [False] + [True] * 7
    waiting = [(t, st, kinds) for t, st, kinds in log if st.awaiting_decision]
    assert len(waiting) == 7
    assert all(st.phase == DISSEMINATION and KIND_OPINION not in kinds for _t, st, kinds in waiting)
    assert agent.opinion == 1 and agent.phase == EXPLORATION
    assert agent.last_decision.tick == ticks[-1]
    assert agent.last_decision.heard == -1  # a backend that does not count its senders


def test_a_backend_without_beacons_silences_the_radio_opinions():
    class Silent(ScriptedBackend):
        uses_opinion_beacons = False

    cfg = AgentConfig(robot_id=0, rule="dmvd", seed=3, initial_opinion=0, broadcast_period_ticks=1)
    loud, quiet = Agent(cfg, ScriptedBackend(answer=None)), Agent(cfg, Silent(answer=None))
    kinds = {id(loud): [], id(quiet): []}
    for agent in (loud, quiet):
        for k in range(3000):
            cmd = agent.step(Observation(k, 0, 0, 1, 0))
            kinds[id(agent)] += [p.kind for p in cmd.outbox]
    assert KIND_OPINION in kinds[id(loud)]
    assert KIND_OPINION not in kinds[id(quiet)] and KIND_TX in kinds[id(quiet)]


def test_senders_heard_counts_every_sender_in_the_window_before_it_is_trimmed():
    # the thesis code's receivedOpinions.size(): the calibration compares it with ARGoS
    b = ClassicalBackend("dmmd", heard_window=2)
    assert b.senders_heard == 0
    st = diss_state(start=100, end=200, listen=170)
    feed(b, st, [pkt(1, 0, 150), pkt(2, 1, 180), pkt(3, 1, 175), pkt(4, 0, 190), pkt(4, 0, 195)])
    b.decide(st, 200, random.Random(0))
    assert len(b.last_heard) == 2 and b.senders_heard == 3  # sender 1 sent before the window
    b.decide(st, 201, random.Random(0))
    assert b.senders_heard == 0  # the next decision heard nobody


def test_the_decision_record_carries_the_senders_heard():
    cfg = AgentConfig(robot_id=0, rule="dmvd", seed=5, initial_opinion=0, broadcast_period_ticks=1, heard_window=2)
    agent = Agent(cfg)
    k = 0
    while agent.decision_count == 0 and k < 5000:
        radio = [pkt(s, 1, k) for s in (1, 2, 3)] if agent.phase == DISSEMINATION else []
        agent.step(Observation(k, 0, 0, 1, 0, (0.0,) * 8, radio))
        k += 1
    assert agent.last_decision is not None and agent.last_decision.heard == 3
