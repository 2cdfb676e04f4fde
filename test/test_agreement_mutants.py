"""The agreement criteria at their edges, on summaries built from result rows by hand (no
report, no plots): the cases that a mutation of stats/agreement.py got past the report tests."""
import dataclasses

import pytest

from experiment_manager.stats.agreement import (
    CellAgreement,
    OrderingCheck,
    Pooled,
    PooledAgreement,
    compare_summaries,
    intervals_overlap,
)
from experiment_manager.stats.summary import summarize


def _rows(approach="poi", rule="dc", difficulty=0.52, outcomes=((1, 1, 100.0),)):
    """Result rows of one cell; an outcome is (consensus, correct, consensus_time_s)."""
    return [{"approach": approach, "rule": rule, "difficulty": difficulty, "robots": 10,
             "consensus": consensus, "correct": correct, "consensus_time_s": t}
            for consensus, correct, t in outcomes]


def _summary(**kw):
    (s,) = summarize(_rows(**kw))
    return s


def test_touching_intervals_overlap_whichever_is_given_first():
    assert intervals_overlap((0.4, 0.9), (0.1, 0.4))
    assert intervals_overlap((0.1, 0.4), (0.4, 0.9))
    # float rounding on the shared point: 0.1 + 0.2 is 0.30000000000000004
    assert intervals_overlap((0.1 + 0.2, 0.9), (0.0, 0.3))
    assert not intervals_overlap((0.41, 0.9), (0.1, 0.4))
    assert not intervals_overlap((0.1, 0.4), (0.41, 0.9))


def test_a_median_ratio_against_a_reference_median_of_zero_is_none_and_of_one_is_ours():
    ours = _summary(outcomes=((1, 1, 5.0),))
    ref_zero = dataclasses.replace(ours, median_time_s=0.0)
    assert CellAgreement(ours, ref_zero).median_ratio is None  # not a ZeroDivisionError
    ref_one = dataclasses.replace(ours, median_time_s=1.0)
    assert CellAgreement(ours, ref_one).median_ratio == pytest.approx(5.0)
    ref_half = dataclasses.replace(ours, median_time_s=0.5)
    assert CellAgreement(ours, ref_half).median_ratio == pytest.approx(10.0)


def test_the_agreement_records_cannot_be_changed():
    s = _summary()
    records = [CellAgreement(s, s), Pooled.of([s]), OrderingCheck("x", None, ""),
               compare_summaries([s], [s])]
    records.append(records[-1].pooled[0])
    for record in records:
        field = dataclasses.fields(record)[0].name
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(record, field, None)


def test_pooled_counts_the_undecided_runs_of_every_cell():
    # cell 1: 2 correct, 1 wrong consensus, 1 undecided; cell 2: 1 correct, 2 undecided
    a = _summary(outcomes=((1, 1, 100.0), (1, 1, 200.0), (1, 0, 300.0), (0, 0, None)))
    b = _summary(difficulty=0.92, outcomes=((1, 1, 400.0), (0, 0, None), (0, 0, None)))
    p = Pooled.of([a, b])
    assert (p.runs, p.successes, p.undecided) == (7, 3, 3)
    assert p.times_s == (100.0, 200.0, 400.0)
    assert p.median_time_s == 200.0
    assert p.exit_probability == pytest.approx(3 / 7)


def test_an_empty_pool_has_exit_probability_zero():
    p = Pooled.of([])
    assert (p.runs, p.successes, p.undecided, p.times_s) == (0, 0, 0, ())
    assert p.exit_probability == 0.0
    assert p.median_time_s is None


def test_pooled_agreement_passes_on_both_tolerances_exactly():
    ours = summarize(_rows(outcomes=[(1, 1, 120.0)] * 9 + [(0, 0, None)]))
    ref = summarize(_rows(outcomes=[(1, 1, 100.0)] * 10))
    (p,) = compare_summaries(ours, ref).pooled
    assert isinstance(p, PooledAgreement)
    assert p.exit_difference == pytest.approx(-0.1) and p.exit_pass
    assert p.median_ratio == pytest.approx(1.2) and p.time_pass and p.passed
