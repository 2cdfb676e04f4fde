"""The stop rule: "honest" (Strobel's sub-swarm consensus, the default) or "all" (the thesis's
code); the arena's StopCondition, its replay in analyze, and both over real DDS."""
import pytest

from arena_sim.errors import ArenaConfigError
from arena_sim.stop import BLACK, WHITE, StopCondition
from experiment_manager.bags.analyze import replay_stop_condition

# robot 2 is a Byzantine robot that stays black for ever; the honest robots 0 and 1 agree on white
OPINIONS = {0: WHITE, 1: WHITE, 2: BLACK}
BYZANTINE = {0: False, 1: False, 2: True}


def test_honest_rule_ends_when_the_non_byzantine_robots_agree():
    v = StopCondition(rule="honest").check(5, OPINIONS, BYZANTINE, alive=[0, 1, 2])
    assert v is not None and v.consensus and v.opinion == WHITE and v.reason == "consensus"
    assert (v.white, v.black) == (2, 0)  # the Byzantine robot is not counted


def test_all_rule_waits_for_the_byzantine_robots_too():
    stop = StopCondition(rule="all", max_ticks=10)
    assert stop.check(5, OPINIONS, BYZANTINE, alive=[0, 1, 2]) is None
    late = stop.check(10, OPINIONS, BYZANTINE, alive=[0, 1, 2])
    assert late.reason == "max_time" and not late.consensus and (late.white, late.black) == (2, 1)
    agreed = stop.check(7, {0: BLACK, 1: BLACK, 2: BLACK}, BYZANTINE, alive=[0, 1, 2])
    assert agreed.consensus and agreed.opinion == BLACK and (agreed.white, agreed.black) == (0, 3)


def test_unknown_stop_rule_is_a_typed_error_naming_it():
    with pytest.raises(ArenaConfigError, match=r"stop_rule='most'"):
        StopCondition(rule="most")


def test_analyze_replays_the_configured_rule():
    states = {0: [(0, WHITE, False, False)], 1: [(0, BLACK, False, False), (30, WHITE, False, False)],
              2: [(0, BLACK, True, False)]}
    honest = replay_stop_condition(states, max_ticks=100)
    assert honest.consensus and honest.tick == 31
    every = replay_stop_condition(states, max_ticks=100, stop_rule="all")
    assert every.reason == "max_time" and every.tick == 100


@pytest.mark.parametrize("stop_rule, domain", [("honest", 83), ("all", 84)])
def test_stop_rule_over_dds(tmp_path, stop_rule, domain):
    pytest.importorskip("rclpy")
    from experiment_manager.results.store import row_from_run
    from experiment_manager.run.outcome import outcome_columns
    from experiment_manager.run.plan import plan_run
    from experiment_manager.run.runner import run_composed
    from experiment_manager.spec.grid import expand_grid
    from experiment_manager.spec.load import load_sweep

    run = expand_grid(load_sweep(None, {
        "robots": 5, "byzantine": 1, "byzantine_style": 2, "rule": "dc", "repetitions": 1,
        "seed": 3, "max_time": 300, "record": False, "arena.stop_rule": stop_rule}))[0]
    plan = plan_run(run)
    assert plan.arena["stop_rule"] == stop_rule
    row = row_from_run(run, **outcome_columns(run_composed(plan, domain, tmp_path / "run")))
    counted = row["final_white"] + row["final_black"]
    # the verdict counts the 4 honest robots, or all 5 with the always-black Byzantine one
    assert counted == (4 if stop_rule == "honest" else 5)
    if stop_rule == "all" and row["consensus"]:
        assert row["consensus_opinion"] == "black"  # the Byzantine robot never turns white
