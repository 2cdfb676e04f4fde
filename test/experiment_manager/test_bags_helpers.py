"""Quick self-checks of the shared bag helpers (test/bags_helpers.py)."""
from bags_helpers import consensus_scenario, make_msg
from experiment_manager.bags import io as bagio


def test_scenario_helper_is_consistent():
    sc = consensus_scenario(robots=6)
    assert sc.changes[-1][0] == sc.end_tick - 1
    final = {r: sc.initial(r) for r in sc.robot_ids}
    for _, r, op in sc.changes:
        final[r] = op
    assert set(final.values()) == {0}


def test_make_msg_defaults_and_arrays():
    m = make_msg(bagio.msg_type("Poses"), tick=3, ids=[1, 2])
    assert m.tick == 3 and list(m.ids) == [1, 2] and len(m.x) == 0
