"""The thesis's code's listening (heard_keep="first", dmmd_overflow="keep"), worked by hand.

Its controller saves a sender's first packet of the listening window and skips the rest
(``receivedOpinions``), takes the two senders saved last when more were heard, and its
``MajorityRule`` changes nothing when more than ``num_pack_saved`` = 2 opinions came in.
"""
import random

import pytest

from epuck_agent.config import AgentConfig, AgentConfigError
from epuck_agent.decision import DISSEMINATION, AgentState, ClassicalBackend
from epuck_agent.messages import KIND_OPINION, encode_opinion
from epuck_agent.observation import Observation, RadioPacket


def state(opinion=0, rule="dmmd"):
    return AgentState(robot_id=0, rule=rule, tick=100, opinion=opinion, quality=0.5, phase=DISSEMINATION,
                      byzantine=False, byzantine_style=0, phase_start_tick=100, phase_end_tick=200,
                      listen_start_tick=100)


def hear(backend, st, packets, tick=199):
    backend.on_step(Observation(tick, 0, 0, 1, 0, (0.0,) * 8,
                                [RadioPacket(s, KIND_OPINION, encode_opinion(o, 0.5), t) for s, o, t in packets]), st)


def test_first_packet_of_a_sender_counts_and_later_ones_are_skipped():
    b = ClassicalBackend("dmvd", heard_window=0, heard_keep="first")
    st = state()
    hear(b, st, [(1, 1, 120), (1, 0, 130), (2, 0, 125)])
    hear(b, st, [(1, 0, 110)])  # sent earlier, handed over late: it is the first of sender 1
    heard = b.heard(st, 200, random.Random(0))
    assert [(h.sender, h.opinion, h.stamp_tick) for h in heard] == [(1, 0, 110), (2, 0, 125)]


def test_the_window_takes_the_senders_first_heard_last():
    # first packets: sender 1 at 110, 2 at 150, 3 at 120; sender 1 repeats at 190 (skipped)
    packets = [(1, 1, 110), (2, 0, 150), (3, 1, 120), (1, 1, 190)]
    first = ClassicalBackend("dmvd", heard_window=2, heard_keep="first")
    hear(first, state(), packets)
    assert [h.sender for h in first.heard(state(), 200, random.Random(0))] == [2, 3]
    latest = ClassicalBackend("dmvd", heard_window=2)
    hear(latest, state(), packets)
    assert [h.sender for h in latest.heard(state(), 200, random.Random(0))] == [1, 2]


def test_dmmd_keeps_its_opinion_when_more_than_the_window_was_heard():
    three_black = [(1, 1, 150), (2, 1, 160), (3, 1, 170)]
    keep = ClassicalBackend("dmmd", heard_window=2, dmmd_overflow="keep")
    hear(keep, state(opinion=0), three_black)
    assert keep.decide(state(opinion=0), 200, random.Random(0)) is None  # 3 > 2 heard: nothing
    window = ClassicalBackend("dmmd", heard_window=2)
    hear(window, state(opinion=0), three_black)
    assert window.decide(state(opinion=0), 200, random.Random(0)) == 1  # the 2 latest black beat own white


def test_dmmd_with_exactly_the_window_still_decides():
    b = ClassicalBackend("dmmd", heard_window=2, dmmd_overflow="keep")
    hear(b, state(opinion=0), [(1, 1, 150), (2, 1, 160)])
    assert b.decide(state(opinion=0), 200, random.Random(0)) == 1  # own white + 2 black


def test_overflow_does_not_touch_the_other_rules():
    b = ClassicalBackend("dmvd", heard_window=2, dmmd_overflow="keep")
    hear(b, state(opinion=0, rule="dmvd"), [(1, 1, 150), (2, 1, 160), (3, 1, 170)])
    assert b.decide(state(opinion=0, rule="dmvd"), 200, random.Random(0)) == 1


@pytest.mark.parametrize("key, value", [("heard_keep", "last"), ("dmmd_overflow", "ignore")])
def test_a_typo_in_either_switch_names_the_key(key, value):
    with pytest.raises(AgentConfigError, match=key):
        AgentConfig(robot_id=0, rule="dmmd", seed=1, initial_opinion=0, **{key: value})
    with pytest.raises(ValueError, match=key):
        ClassicalBackend("dmmd", **{key: value})


def test_the_thesis_code_profile_sets_both_and_the_code_s_turns():
    from experiment_manager.run.plan import agent_settings, plan_run
    from experiment_manager.spec.grid import expand_grid
    from experiment_manager.spec.load import load_sweep
    plan = plan_run(expand_grid(load_sweep(None, {"profile": "thesis-code", "rule": "dmmd", "repetitions": 1}))[0])
    cfg = AgentConfig.from_mapping(agent_settings(plan.robots[0]))
    assert (cfg.heard_keep, cfg.dmmd_overflow, cfg.heard_window) == ("first", "keep", 2)
    # its turns: Floor(U(0, 1) * 45) ticks on the walk timer that runs down twice a tick
    assert cfg.turn_max_s == pytest.approx(45 / 10 / 2)
    default = plan_run(expand_grid(load_sweep(None, {"rule": "dmmd", "repetitions": 1}))[0])
    cfg = AgentConfig.from_mapping(agent_settings(default.robots[0]))
    assert (cfg.heard_keep, cfg.dmmd_overflow) == ("latest", "window")
