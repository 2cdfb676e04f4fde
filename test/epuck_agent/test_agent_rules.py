"""The three classical decision rules (epuck_agent.rules)."""
import random

import pytest

from epuck_agent.rules import dc, dmmd, dmvd


class TestDMMD:
    def test_majority_of_heard_plus_own(self):
        assert dmmd(0, [1, 1]) == 1
        assert dmmd(1, [0, 0]) == 0
        assert dmmd(0, [1, 1, 0]) == 0  # 2 white (incl. own) vs 2 black -> tie keeps own
        assert dmmd(0, [1, 1, 1, 0]) == 1

    def test_tie_keeps_own(self):
        assert dmmd(0, [1]) == 0
        assert dmmd(1, [0]) == 1
        assert dmmd(1, [0, 0, 1]) == 1

    def test_nothing_heard_keeps_own(self):
        assert dmmd(0, []) == 0
        assert dmmd(1, []) == 1

    def test_own_counts(self):
        # 2 black heard, 1 white heard, own white: 2 v 2 tie -> own
        assert dmmd(0, [1, 0, 1]) == 0
        # same heard, own black: 3 v 1
        assert dmmd(1, [1, 0, 1]) == 1

    def test_rejects_bad_opinions(self):
        with pytest.raises(ValueError):
            dmmd(2, [0])
        with pytest.raises(ValueError):
            dmmd(0, [0, 3])


class TestDMVD:
    def test_adopts_a_heard_opinion_uniformly(self):
        rng = random.Random("dmvd")
        heard = [1, 0, 0, 0]
        picks = [dmvd(1, heard, rng) for _ in range(20000)]
        share_black = sum(picks) / len(picks)
        assert 0.23 < share_black < 0.27  # one of four heard is black

    def test_unanimous_neighbours_win_over_own(self):
        rng = random.Random(1)
        assert all(dmvd(0, [1, 1], rng) == 1 for _ in range(100))

    def test_nothing_heard_keeps_own_and_draws_nothing(self):
        rng = random.Random(5)
        before = rng.getstate()
        assert dmvd(1, [], rng) == 1
        assert rng.getstate() == before

    def test_deterministic_for_a_seed(self):
        a = [dmvd(0, [0, 1, 1], random.Random(9)) for _ in range(5)]
        b = [dmvd(0, [0, 1, 1], random.Random(9)) for _ in range(5)]
        assert a == b


class TestDC:
    def test_adopts_if_strictly_better(self):
        rng = random.Random(0)
        assert dc(0, 0.4, [(1, 0.6)], rng) == 1

    def test_keeps_if_worse_or_equal(self):
        rng = random.Random(0)
        assert dc(0, 0.6, [(1, 0.4)], rng) == 0
        assert dc(0, 0.6, [(1, 0.6)], rng) == 0  # equal quality: keep own

    def test_compares_with_one_random_neighbour_only(self):
        rng = random.Random("dc")
        heard = [(1, 0.9), (1, 0.1)]  # only the first beats own 0.5
        picks = [dc(0, 0.5, heard, rng) for _ in range(20000)]
        share = sum(picks) / len(picks)
        assert 0.47 < share < 0.53

    def test_nothing_heard_keeps_own(self):
        rng = random.Random(3)
        before = rng.getstate()
        assert dc(1, 0.0, [], rng) == 1
        assert rng.getstate() == before

    def test_rejects_bad_opinions(self):
        with pytest.raises(ValueError):
            dc(0, 0.5, [(5, 0.9)], random.Random(0))
