"""What the decision module promises beyond the rules' outcomes: its phase numbers are the
interface's, its records are immutable, its defaults and its errors say what they say, and
the heard-opinion bookkeeping keeps the packet ``heard_keep`` names (the survivors of
``make mutation`` on decision.py, docs/testing.md)."""
import dataclasses
import random
from pathlib import Path

import pytest

from agent_packets import diss_state, feed, pkt
from epuck_agent.decision import DISSEMINATION, EXPLORATION, PENDING, ClassicalBackend, HeardOpinion

ROBOT_STATE_MSG = Path(__file__).resolve().parents[2] / "msg" / "msg" / "RobotState.msg"


def test_phase_numbers_are_the_robot_state_message_constants():
    consts = dict(line.split()[1].split("=") for line in ROBOT_STATE_MSG.read_text().splitlines()
                  if line.startswith("uint8 PHASE_"))
    assert (EXPLORATION, DISSEMINATION) == (int(consts["PHASE_EXPLORATION"]), int(consts["PHASE_DISSEMINATION"]))


def test_records_are_immutable_and_defaults_hold():
    st = diss_state()
    with pytest.raises(dataclasses.FrozenInstanceError):
        st.opinion = 1
    with pytest.raises(dataclasses.FrozenInstanceError):
        HeardOpinion(1, 0, 0.5, 10).opinion = 1
    assert st.awaiting_decision is False
    assert repr(PENDING) == "PENDING"
    b = ClassicalBackend("dmvd")
    assert b.heard_window == 2 and b.last_heard == []


@pytest.mark.parametrize("kwargs, starts, ends", [
    (dict(rule="vote"), "unknown rule 'vote'; expected one of (", "'dmmd', 'dmvd', 'dc')"),
    (dict(rule="dc", heard_window="2"), "heard_window must be an int >= 0, got ", "'2'"),
    (dict(rule="dc", heard_window=True), "heard_window must be an int >= 0, got ", "True"),
    (dict(rule="dc", heard_window=-1), "heard_window must be an int >= 0, got ", "-1"),
    (dict(rule="dc", heard_keep="last"), "heard_keep must be one of (", "got 'last'"),
    (dict(rule="dc", dmmd_overflow="drop"), "dmmd_overflow must be one of (", "got 'drop'"),
])
def test_bad_settings_are_refused_naming_the_value(kwargs, starts, ends):
    """The message starts with the setting's name and ends with the value given."""
    with pytest.raises(ValueError) as info:
        ClassicalBackend(**kwargs)
    assert str(info.value).startswith(starts) and str(info.value).endswith(ends), str(info.value)


def _heard(backend, packets, tick=150):
    st = diss_state()
    feed(backend, st, packets, tick=tick)
    return [(h.sender, h.opinion, h.stamp_tick) for h in backend.heard(st, tick, random.Random(0))]


def test_heard_keep_first_keeps_a_senders_earliest_packet():
    packets = [pkt(1, 1, 120), pkt(1, 0, 130), pkt(1, 1, 125)]
    assert _heard(ClassicalBackend("dmvd", 0, "first"), packets) == [(1, 1, 120)]
    assert _heard(ClassicalBackend("dmvd", 0, "latest"), packets) == [(1, 0, 130)]


def test_two_packets_of_one_sender_and_tick_the_later_heard_counts_or_the_first():
    """The same stamp twice (a repeat): arrival order decides, latest or first."""
    packets = [pkt(1, 1, 120), pkt(1, 0, 120)]
    assert _heard(ClassicalBackend("dmvd", 0, "latest"), packets) == [(1, 0, 120)]
    assert _heard(ClassicalBackend("dmvd", 0, "first"), packets) == [(1, 1, 120)]
    b = ClassicalBackend("dmvd", 0, "latest")  # across steps, too
    st = diss_state()
    feed(b, st, [pkt(1, 1, 120)], tick=121)
    feed(b, st, [pkt(1, 0, 120)], tick=122)
    assert [h.opinion for h in b.heard(st, 150, random.Random(0))] == [0]


def test_a_packet_stamped_at_the_decision_tick_counts():
    assert _heard(ClassicalBackend("dmvd", 0), [pkt(1, 1, 150)], tick=150) == [(1, 1, 150)]


@pytest.mark.parametrize("overflow, expected", [("keep", None), ("window", 1)])
def test_dmmd_overflow_keep_makes_no_decision_when_more_were_heard_than_the_window(overflow, expected):
    b = ClassicalBackend("dmmd", heard_window=2, dmmd_overflow=overflow)
    st = diss_state(opinion=1)
    feed(b, st, [pkt(1, 1, 120), pkt(2, 1, 121), pkt(3, 1, 122)])
    assert b.decide(st, 150, random.Random(0)) == expected
