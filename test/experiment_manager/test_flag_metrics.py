"""flagged_byzantine / flagged_honest / registered_voters from the robots' final views (worked by hand)."""
from types import SimpleNamespace

from experiment_manager.results.flag_metrics import flag_columns
from experiment_manager.results.store import COLUMN_DOCS
from experiment_manager.run.outcome import ChainFigures, RunOutcome


def outcome(views, voters=None):
    voters = voters or {}
    chains = {rid: ChainFigures(height=5, flagged_by_robot=tuple(v), registered_voters=voters.get(rid, 5))
              for rid, v in views.items()}
    return RunOutcome(end_tick=10, time_s=1.0, consensus=True, opinion=0, reason="consensus", final_white=3,
                      final_black=0, wall_s=1.0, chains=chains)


RUN = SimpleNamespace(contract="strobel")
PLAN = SimpleNamespace(byzantine_ids=(3, 4))
T, F = True, False


def test_median_over_the_honest_robots_views_byzantine_views_ignored():
    views = {
        0: [F, F, F, T, T],  # sees both Byzantine robots flagged
        1: [F, F, F, T, F],  # sees one
        2: [T, F, F, T, T],  # sees both, and robot 0 flagged by mistake
        3: [T, T, T, F, F],  # a Byzantine robot's own chain: not counted
        4: [T, T, T, F, F],
    }
    cols = flag_columns(RUN, PLAN, outcome(views))
    assert cols == {"flagged_byzantine": 2.0, "flagged_honest": 0.0, "registered_voters": 5.0}


def test_empty_for_classical_and_native_runs():
    empty = {"flagged_byzantine": None, "flagged_honest": None, "registered_voters": None}
    assert flag_columns(RUN, PLAN, outcome({})) == empty
    native = SimpleNamespace(contract="native")
    assert flag_columns(native, PLAN, outcome({0: [F] * 5})) == empty


def test_an_honest_swarm_counts_zero_byzantine_and_its_false_positives():
    cols = flag_columns(RUN, SimpleNamespace(byzantine_ids=()), outcome({0: [F, T], 1: [F, T]}))
    assert cols == {"flagged_byzantine": 0.0, "flagged_honest": 1.0, "registered_voters": 5.0}


def test_registered_voters_is_the_median_of_the_honest_robots_counts():
    # a Sybil's 5 identities on two honest chains, not yet on a third; the attacker's own ignored
    views = {rid: [F] * 5 for rid in range(5)}
    cols = flag_columns(RUN, PLAN, outcome(views, voters={0: 10, 1: 10, 2: 5, 3: 99, 4: 99}))
    assert cols["registered_voters"] == 10.0


def test_both_columns_are_documented_result_columns():
    assert "median" in COLUMN_DOCS["flagged_byzantine"] and "false positives" in COLUMN_DOCS["flagged_honest"]
    assert "Sybil" in COLUMN_DOCS["registered_voters"]


def test_registered_voters_is_empty_for_statuses_without_the_field():
    views = {rid: [F] * 5 for rid in range(3)}
    cols = flag_columns(RUN, SimpleNamespace(byzantine_ids=()), outcome(views, voters={0: None, 1: None, 2: None}))
    assert cols["registered_voters"] is None and cols["flagged_honest"] == 0.0
