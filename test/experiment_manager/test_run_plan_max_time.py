"""A run must not depend on its time limit: only the arena's stop time may change with it.

Before the fix the PoI controller issued certificates valid for ``max_time + 3600`` s and the
expiry is in every block, so the same seed gave other blocks (and another consensus time)
when only ``--max-time`` changed.
"""
import pytest

from experiment_manager.run.plan import plan_run
from experiment_manager.spec.grid import expand_grid
from experiment_manager.spec.load import load_sweep


@pytest.mark.parametrize("approach", ["classical", "pow", "poi", "poa"])
def test_only_the_arena_stop_time_follows_max_time(approach, tmp_path):
    plans = []
    for max_time in (3000, 4000):
        spec = load_sweep(overrides={"approach": approach, "rule": "dc", "robots": 4, "repetitions": 1,
                                     "max_time": max_time, "out": str(tmp_path)})
        (run,) = expand_grid(spec)
        plans.append(plan_run(run).node_parameters())
    short, long_ = plans
    assert short.keys() == long_.keys()
    for node in short:
        a, b = dict(short[node]), dict(long_[node])
        if node == "arena":
            assert (a.pop("max_time"), b.pop("max_time")) == (3000.0, 4000.0)
        assert a == b, node
