"""Issue 9, finding 7: every key comes from the sweep directory's secret, never from the seed.

The run seed is in results.csv; whoever holds the results must not be able to sign as a
robot or as the controller.
"""
import os
import stat

import pytest
import yaml

from experiment_manager.run.plan import plan_run
from experiment_manager.run.secret import SECRET_FILE, SecretFileError, load_or_create_secret
from experiment_manager.spec.grid import expand_grid
from experiment_manager.spec.load import load_sweep
from import_graph import src_graph
from poi_chain import keys as swarm_keys
from poi_chain.testing import key_from_seed
from swarm_controller.keystore import derive_key_from_seed, load_key


def poi_run(**overrides):
    settings = {"repetitions": 1, "record": False, "seed": 7, "approach": "poi", "robots": 3,
                "max_time": 40}
    settings.update(overrides)
    return expand_grid(load_sweep(None, settings))[0]


@pytest.mark.security(
    finding="7",
    attack="deriving robot or controller keys from the seed in results.csv",
    engine="all",
    outcome="no key matches: keys come from a per-sweep 0600 secret",
)
def test_secret_file_is_private_and_stable(tmp_path):
    secret = load_or_create_secret(tmp_path)
    path = tmp_path / SECRET_FILE
    assert len(secret) == 32 and stat.S_IMODE(os.stat(path).st_mode) == 0o600
    assert load_or_create_secret(tmp_path) == secret  # a resumed sweep: same secret
    assert load_or_create_secret(tmp_path / "other") != secret
    os.chmod(path, 0o644)
    with pytest.raises(SecretFileError, match="chmod 600"):
        load_or_create_secret(tmp_path)


@pytest.mark.security(
    finding="7",
    attack="deriving robot or controller keys from the seed in results.csv",
    engine="all",
    outcome="no key matches: keys come from a per-sweep 0600 secret",
)
def test_keys_do_not_follow_from_the_seed(tmp_path):
    run = poi_run()
    secret = load_or_create_secret(tmp_path)
    plan = plan_run(run, secret=secret)
    seed = run.seed
    # what someone holding results.csv (the seed) would derive, with the old schemes
    guessed_robots = {"0x" + swarm_keys.address_of(key_from_seed(seed, "robot", i)).hex() for i in range(3)}
    guessed_ctrl = "0x" + swarm_keys.address_of(derive_key_from_seed(f"controller/{seed}")).hex()
    addresses = plan.robots[0]["robot_addresses"]
    assert len(set(addresses)) == 3 and not guessed_robots & set(addresses)
    assert plan.robots[0]["controller_address"] != guessed_ctrl
    # the same secret gives the same keys (determinism), another secret other keys
    assert plan_run(run, secret=secret).key_material == plan.key_material
    other = plan_run(run, secret=b"\x02" * 32)
    assert other.robots[0]["robot_addresses"] != addresses


@pytest.mark.security(
    finding="7",
    attack="reading private keys from node parameters or run metadata",
    engine="all",
    outcome="none there: private keys only in 0600 key files",
)
def test_no_private_key_in_parameters_or_metadata(tmp_path):
    plan = plan_run(poi_run(), secret=load_or_create_secret(tmp_path))
    public = yaml.safe_dump(plan.node_parameters()) + repr(plan) + repr(plan.robots) + repr(plan.controller)
    for key_hex in plan.key_material.values():
        assert key_hex[2:] not in public
    assert "key_seed" not in plan.controller


@pytest.mark.security(
    finding="7",
    attack="reading private keys from node parameters or run metadata",
    engine="all",
    outcome="none there: private keys only in 0600 key files",
)
def test_runner_writes_private_key_files_matching_the_plan(tmp_path):
    from experiment_manager.run.runner import _controller_params, _robot_key_params

    plan = plan_run(poi_run(), secret=load_or_create_secret(tmp_path))
    ctrl = load_key(_controller_params(plan, tmp_path / "run")["key_file"])
    assert "0x" + swarm_keys.address_of(ctrl).hex() == plan.robots[0]["controller_address"]
    for robot in plan.robots:
        path = _robot_key_params(plan, tmp_path / "run", robot["robot_id"])["robot_key_file"]
        assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
        key = load_key(path)
        assert "0x" + swarm_keys.address_of(key).hex() == robot["robot_addresses"][robot["robot_id"]]
    assert plan.controller["allow_list"] == plan.robots[0]["robot_addresses"]


@pytest.mark.security(finding="7", attack="production code taking key material from the test kit", engine="all",
                      outcome="no import of `poi_chain.testing` outside tests")
def test_production_code_takes_no_key_material_from_the_testing_module():
    # every import under src/, relative ones and those deferred into functions included
    graph = src_graph()
    assert "poi_chain.testing" in graph, "the test kit is the module this test keeps out of production"
    assert sorted(module for module, imported in graph.items() if "poi_chain.testing" in imported) == []


def test_derivation_is_keyed_by_purpose_seed_and_id():
    s = b"\x09" * 32
    assert swarm_keys.robot_key(s, 1, 0) == swarm_keys.robot_key(s, 1, 0)
    assert len({swarm_keys.robot_key(s, 1, 0), swarm_keys.robot_key(s, 1, 1),
                swarm_keys.robot_key(s, 2, 0), swarm_keys.controller_key(s, 1)}) == 4
    with pytest.raises(ValueError):
        swarm_keys.robot_key(b"short", 1, 0)
