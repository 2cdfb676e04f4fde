"""chain.pow_work_scale and chain.pow_timing: checked in the sweep, carried by the plan, applied by
the PoW engine; pow_timing's new default changes PoW run ids only."""
import re

import pytest

from epuck_agent.chain_backend import engine_settings
from experiment_manager.run.plan import plan_run
from experiment_manager.spec.errors import SweepConfigError
from experiment_manager.spec.grid import expand_grid
from experiment_manager.spec.load import load_sweep
from poi_chain.engines import make_engine
from poi_chain.testing import forge_header, make_swarm


def _plan(**chain):
    settings = {"robots": 4, "approach": "pow", "repetitions": 1}
    settings.update({f"chain.{k}": v for k, v in chain.items()})
    return plan_run(expand_grid(load_sweep(None, settings))[0])


@pytest.mark.parametrize("scale, named", [
    (7, "chain.pow_work_scale: invalid value 7: must divide chain.pow_difficulty (400000)"),
    (0, "chain.pow_work_scale: invalid value 0: must be >= 1"),
    (2.5, "chain.pow_work_scale: invalid value 2.5: expected an integer"),
    (True, "chain.pow_work_scale: invalid value True: expected an integer"),
])
def test_work_scale_is_checked_with_the_key_value_and_bound(scale, named):
    with pytest.raises(SweepConfigError, match=re.escape(named)):
        _plan(pow_work_scale=scale)


def test_null_difficulty_or_scale_means_the_default_and_is_checked_as_such(tmp_path):
    """A null chain key is the default (the fuzzer's `chain: {pow_difficulty: null}` raised a
    bare TypeError); the divisibility check then uses the defaults, 400000 and 40."""
    f = tmp_path / "sweep.yaml"
    f.write_text("approach: pow\nchain: {pow_difficulty: null}\n")
    assert load_sweep(str(f)).robots
    f.write_text("approach: pow\nchain: {pow_difficulty: null, pow_work_scale: 7}\n")
    with pytest.raises(SweepConfigError, match=re.escape("must divide chain.pow_difficulty (400000)")):
        load_sweep(str(f))
    f.write_text("approach: pow\nchain: {pow_difficulty: 1001, pow_work_scale: null}\n")
    with pytest.raises(SweepConfigError, match=re.escape("chain.pow_work_scale: invalid value 40: must divide")):
        load_sweep(str(f))


def test_plan_carries_the_scale_and_unscaled_budgets_to_the_engine():
    plan = _plan(hash_budget_by_robot={2: 5000})
    robot = plan.robots[0]
    assert robot["chain_pow_work_scale"] == 40  # the default
    # budgets stay the robots' configured mining power (attack shares are set in them)
    assert [r["chain_hash_budget"] for r in plan.robots] == [400, 400, 5000, 400]
    settings = engine_settings("pow", robot)
    assert settings == {"difficulty": 400_000, "work_scale": 40, "timing": "drawn"}
    assert make_engine("pow", coinbase=b"\x01" * 20, **settings).difficulty == 10_000  # the header's
    unscaled = engine_settings("pow", _plan(pow_work_scale=1).robots[0])
    assert make_engine("pow", coinbase=b"\x01" * 20, **unscaled).difficulty == 400_000


def test_hash_shares_stay_ratios_of_budgets():
    """An attacker's share of the keccaks actually tried is its share of the configured
    budgets, also for budgets the scale does not divide (attack51: honest 40, attacker 86)."""
    never = 40 * 10**30
    chain = make_swarm("pow", 1, seed="shares").chains[0]
    tried = []
    for budget in (40, 86, 5000):
        e = make_engine("pow", coinbase=b"\x02" * 20, difficulty=never, work_scale=40)
        header = forge_header(chain, chain.head, difficulty=e.difficulty, coinbase=b"\x02" * 20)
        for _ in range(400):
            e.seal(header, budget)
        tried.append(e.hashes_tried)
    assert tried == [400, 860, 50_000]  # 400 ticks x budget / 40, exactly


def _run_ids(approach, **chain):
    settings = {"robots": 4, "approach": approach, "repetitions": 2}
    settings.update({f"chain.{k}": v for k, v in chain.items()})
    return [r.run_id for r in expand_grid(load_sweep(None, settings))]


def test_pow_timing_is_checked_and_old_timing_keeps_old_run_ids():
    with pytest.raises(SweepConfigError, match=re.escape("chain.pow_timing: invalid value 'guessed'")):
        _plan(pow_timing="guessed")
    assert _plan(pow_timing="searched").robots[0]["chain_pow_timing"] == "searched"
    drawn, searched = _run_ids("pow"), _run_ids("pow", pow_timing="searched")
    assert drawn != searched  # the draws changed: a drawn run is another run
    for approach in ("poi", "poa", "classical"):  # they never read it: their ids ignore it
        assert _run_ids(approach) == _run_ids(approach, pow_timing="searched")
    # before the key existed one config hash ended every approach's ids: searched PoW runs
    # (how PoW ran then) still end in the hash the other approaches keep, so old ids resume
    hashes = {r.rsplit("-", 1)[1] for a in ("poi", "classical") for r in _run_ids(a)}
    assert {r.rsplit("-", 1)[1] for r in searched} == hashes != {r.rsplit("-", 1)[1] for r in drawn}


def test_engine_refuses_an_unknown_timing():
    with pytest.raises(ValueError, match="timing must be one of searched, drawn, got 'guessed'"):
        make_engine("pow", coinbase=b"\x01" * 20, timing="guessed")


@pytest.mark.parametrize("budget", [0, 1, 39, 40, 41, 400, 500, 1237])
def test_drawn_look_ahead_is_the_step_by_step_spending(budget):
    """calls_to_solution / skip_spends (closed forms) say what spend() call by call does."""
    for seed in range(30):
        stepped = make_engine("pow", coinbase=b"\x03" * 20, work_scale=40, difficulty=40_000,
                              timing="drawn", draw_seed=bytes([seed]))
        ahead = make_engine("pow", coinbase=b"\x03" * 20, work_scale=40, difficulty=40_000,
                            timing="drawn", draw_seed=bytes([seed]))
        for e in (stepped, ahead):
            e.draw_work()
            e.spend(seed * 7)  # some carry
        n = ahead.calls_to_solution(budget, 200)
        calls = 0
        while calls < 200 and not stepped.spend(budget):
            calls += 1
        assert n == (calls + 1 if calls < 200 else 201)
        if 1 < n <= 200:
            ahead.skip_spends(n - 1, budget)
            assert ahead.spend(budget) and ahead._work_carry == stepped._work_carry
