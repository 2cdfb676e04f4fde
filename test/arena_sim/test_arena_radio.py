"""Range-filtered radio: who hears, when, in which order, loss and buffering."""
from dataclasses import dataclass

import numpy as np
import pytest

from arena_sim import RadioError, RadioMedium, UnknownRobotError, within_range


@dataclass(frozen=True)
class Pkt:
    sender: int
    seq: int = 0
    payload: bytes = b""


def medium(positions, **kw):
    m = RadioMedium(sorted(positions), kw.pop("comm_range_m", 0.5), **kw)
    m.set_positions(0, positions)
    return m


LINE = {0: (0.0, 0.0), 1: (0.49, 0.0), 2: (0.51, 0.0), 3: (1.5, 1.5)}


def test_within_range_pure_function():
    assert within_range(LINE, 0.5) == {0: [1], 1: [0, 2], 2: [1], 3: []}
    assert within_range({5: (0, 0), 9: (0.5, 0)}, 0.5) == {5: [9], 9: [5]}   # <= range
    assert within_range({}, 0.5) == {}
    with pytest.raises(RadioError):
        within_range(LINE, 0.0)


def test_receivers_are_in_range_at_send_time_and_get_it_next_tick():
    m = medium(LINE)
    m.send(0, 0, Pkt(0, payload=b"abc"))
    assert m.deliver(0) == {}            # not the same tick
    assert m.neighbours(0) == [1]
    got = m.deliver(1)
    assert got == {1: [Pkt(0, payload=b"abc")]}   # 0.49 m hears, 0.51 m and sender don't
    assert m.take_inbox(1) == [Pkt(0, payload=b"abc")] and m.take_inbox(1) == []
    assert m.take_inbox(0) == [] and m.take_inbox(2) == []
    s = m.stats
    assert (s.sent, s.delivered, s.dropped, s.unheard) == (1, 1, 0, 0)
    assert (s.bytes_sent, s.bytes_delivered) == (3, 3)


def test_send_time_positions_decide_not_delivery_time():
    m = medium(LINE)
    m.send(0, 0, Pkt(0))
    m.set_positions(1, {0: (0.0, 0.0), 1: (1.9, 1.9), 2: (0.1, 0.0), 3: (1.5, 1.5)})
    assert m.deliver(1) == {1: [Pkt(0)]}
    m.send(1, 0, Pkt(0, 1))
    assert m.deliver(2) == {2: [Pkt(0, 1)]}


def test_order_is_by_sender_then_send_order_regardless_of_call_order():
    pos = {0: (0.0, 0.0), 1: (0.1, 0.0), 2: (0.2, 0.0)}
    m = medium(pos)
    m.send(0, 2, Pkt(2, 0))
    m.send(0, 1, Pkt(1, 0))
    m.send(0, 2, Pkt(2, 1))
    m.send(0, 1, Pkt(1, 1))
    got = m.deliver(1)
    assert got[0] == [Pkt(1, 0), Pkt(1, 1), Pkt(2, 0), Pkt(2, 1)]
    assert got[1] == [Pkt(2, 0), Pkt(2, 1)] and got[2] == [Pkt(1, 0), Pkt(1, 1)]
    assert list(got) == [0, 1, 2]


def test_unheard_packets_are_counted():
    m = medium(LINE)
    m.send(0, 3, Pkt(3))
    assert m.deliver(1) == {}
    assert m.stats.unheard == 1 and m.stats.delivered == 0


def crowd(n=30, seed=0):
    rng = np.random.default_rng(seed)
    return {i: tuple(rng.uniform(0, 0.3, 2)) for i in range(n)}   # everyone hears everyone


def run_lossy(seed, loss, order=1, ticks=20):
    pos = crowd()
    m = RadioMedium(sorted(pos), 0.5, loss_prob=loss, seed=seed)
    got = []
    for t in range(ticks):
        m.set_positions(t, pos)
        for s in sorted(pos)[::order]:
            m.send(t, s, Pkt(s, t))
        got.append(m.deliver(t + 1))
    return m, got


def test_loss_rate_is_statistically_right_and_deterministic():
    m, got = run_lossy(seed=3, loss=0.3)
    s = m.stats
    attempts = 20 * 30 * 29
    assert s.delivered + s.dropped == attempts
    sigma = (attempts * 0.3 * 0.7) ** 0.5
    assert abs(s.dropped - 0.3 * attempts) < 4 * sigma
    assert run_lossy(seed=3, loss=0.3)[1] == got
    assert run_lossy(seed=4, loss=0.3)[1] != got
    # the draw order is by receiver, sender, send order: call order across senders is moot
    assert run_lossy(seed=3, loss=0.3, order=-1)[1] == got


def test_no_loss_and_total_loss():
    m, got = run_lossy(seed=1, loss=0.0, ticks=2)
    assert m.stats.dropped == 0 and all(len(v) == 29 for v in got[0].values())
    m, got = run_lossy(seed=1, loss=1.0, ticks=2)
    assert m.stats.delivered == 0 and got == [{}, {}]


def test_inbox_buffers_across_ticks_and_is_bounded():
    pos = {0: (0.0, 0.0), 1: (0.1, 0.0)}
    m = RadioMedium([0, 1], 0.5, max_inbox=5)
    for t in range(4):
        m.set_positions(t, pos)
        m.send(t, 0, Pkt(0, 2 * t))
        m.send(t, 0, Pkt(0, 2 * t + 1))
        m.deliver(t + 1)
    assert m.inbox_size(1) == 5 and m.robots_with_mail() == [1]
    assert [p.seq for p in m.take_inbox(1)] == [3, 4, 5, 6, 7]   # oldest dropped
    assert m.stats.inbox_dropped == 3 and m.stats.delivered == 8
    assert m.robots_with_mail() == []


def test_unbuffered_mode_only_returns():
    m = RadioMedium([0, 1], 0.5, buffered=False)
    m.set_positions(0, {0: (0, 0), 1: (0.1, 0)})
    m.send(0, 0, Pkt(0))
    assert m.deliver(1) == {1: [Pkt(0)]}
    with pytest.raises(RadioError):
        m.take_inbox(1)


def test_protocol_errors():
    m = medium(LINE)
    with pytest.raises(RadioError, match="sender"):
        m.send(0, 1, Pkt(0))                 # claims another identity
    with pytest.raises(RadioError, match="sender"):
        m.send(0, 1, object())
    with pytest.raises(RadioError, match="positions"):
        m.send(3, 1, Pkt(1))                 # no positions for that tick
    with pytest.raises(UnknownRobotError):
        m.send(0, 42, Pkt(42))
    m.deliver(5)
    with pytest.raises(RadioError):
        m.deliver(4)
    with pytest.raises(RadioError):
        m.set_positions(1, {0: (0, 0)})      # must cover every robot
    with pytest.raises(RadioError):
        RadioMedium([0, 1], 0.5, loss_prob=2.0)
    with pytest.raises(RadioError):
        RadioMedium([1, 0], 0.5)


@pytest.mark.parametrize("n_senders", [1, 2, 5, 6, 12, 20])
def test_delivery_matches_within_range_for_any_number_of_senders(n_senders):
    rng = np.random.default_rng(n_senders)
    pos = {i: tuple(rng.uniform(0, 2, 2)) for i in range(20)}
    pos[19] = (pos[0][0] + 0.5, pos[0][1])           # on the range boundary (rounding)
    senders = sorted(rng.choice(20, n_senders, replace=False).tolist())
    m = medium(pos)
    for s in senders:
        m.send(0, s, Pkt(s, 0))
        m.send(0, s, Pkt(s, 1))
    got = m.deliver(1)
    reach = within_range(pos, 0.5)
    expected = {r: [Pkt(s, q) for s in senders if s in reach[r] for q in (0, 1)]
                for r in sorted(pos)}
    assert got == {r: v for r, v in expected.items() if v}
    assert m.stats.unheard == 2 * sum(1 for s in senders if not reach[s])
