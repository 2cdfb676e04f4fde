"""Named parameter profiles (config/profiles/*.yaml): thesis-text and thesis-code."""
import os
import pathlib

import pytest
import yaml

from experiment_manager.run.plan import plan_run
from experiment_manager.spec.errors import SweepConfigError
from experiment_manager.spec.grid import expand_grid
from experiment_manager.spec.keys import DEFAULTS
from experiment_manager.spec.load import load_sweep

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(autouse=True)
def _in_repo(monkeypatch):
    monkeypatch.chdir(ROOT)


def test_thesis_text_is_the_default():
    plain, text = load_sweep(), load_sweep(overrides={"profile": "thesis-text"})
    for key in DEFAULTS:
        if key != "profile":
            assert getattr(plain, key) == getattr(text, key), key


def test_thesis_code_sets_what_the_export_was_made_with():
    spec = load_sweep(overrides={"profile": "thesis-code", "approach": "poi", "rule": "dc"})
    assert (spec.comm_range, spec.max_speed) == (0.22, 0.10)
    assert spec.agent["straight_mean_s"] == 20.0
    assert (spec.agent["dissemination_extra_s"], spec.agent["listen_last_s"]) == (3.0, 3.0)
    assert spec.agent["dc_duration"] == "g_majority"
    assert (spec.chain["mine_window_s"], spec.chain["gossip_while_exploring"], spec.chain["quality_steps"]) \
        == (3.0, False, 100)
    robot = plan_run(expand_grid(spec)[0]).robots[0]
    assert robot["chain_quality_steps"] == 100 and robot["dc_duration"] == "g_majority"
    assert robot["majority_share"] == pytest.approx(1 / 1.52)  # difficulty 0.52: white = 1 / 1.52


def test_file_and_flags_override_the_profile(tmp_path):
    sweep = tmp_path / "s.yaml"
    sweep.write_text("profile: thesis-code\ncomm_range: 0.3\nagent: {listen_last_s: 1.0}\n")
    spec = load_sweep(str(sweep), {"max_speed": "0.12"})
    assert (spec.comm_range, spec.max_speed) == (0.3, 0.12)
    assert spec.agent["listen_last_s"] == 1.0
    assert spec.agent["dissemination_extra_s"] == 3.0  # the rest of the profile's section stays
    assert load_sweep(str(sweep), {"profile": "thesis-text"}).agent["dissemination_extra_s"] == 0.0


def test_unknown_profile_names_the_known_ones():
    with pytest.raises(SweepConfigError, match=r"profile: invalid value 'thesis-cod'.*thesis-code"):
        load_sweep(overrides={"profile": "thesis-cod"})


def test_profile_keys_are_validated_like_any_sweep_file(tmp_path):
    bad = tmp_path / "config" / "profiles"
    bad.mkdir(parents=True)
    (bad / "typo.yaml").write_text("agent: {straight_mean: 20}\n")
    os.chdir(tmp_path)
    with pytest.raises(SweepConfigError, match=r"agent\.straight_mean: unknown key.*straight_mean_s"):
        load_sweep(overrides={"profile": "typo"})
    (bad / "typo.yaml").write_text("comm_rnage: 0.2\n")
    with pytest.raises(SweepConfigError, match=r"comm_rnage: unknown key in .*typo.yaml"):
        load_sweep(overrides={"profile": "typo"})


def test_every_profile_file_loads():
    for path in sorted((ROOT / "config" / "profiles").glob("*.yaml")):
        assert isinstance(yaml.safe_load(path.read_text()), dict)
        load_sweep(overrides={"profile": path.stem})
