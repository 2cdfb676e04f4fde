"""A sweep from its layers: defaults <- profile <- sweep file <- flags, then validated.

:func:`load_sweep` is the one way in for the command line, the dashboard, tests and benches;
it reads the YAML (:mod:`experiment_manager.spec.user_yaml`: no anchors or aliases, bounded
depth), merges the layers (sections key by key) and hands the result to
:func:`experiment_manager.spec.validate.validate`.
"""
from __future__ import annotations

import os
from typing import Any, Dict, Mapping, Optional

import yaml

from experiment_manager.spec import limits as sweep_limits
from experiment_manager.spec.errors import SweepConfigError, suggest
from experiment_manager.spec.keys import DEFAULTS, SECTIONS, unknown_key
from experiment_manager.spec.model import SweepSpec
from experiment_manager.spec.profiles import profile_path
from experiment_manager.spec.user_yaml import excerpt, load_user_yaml
from experiment_manager.spec.validate import validate


def normalise_key(key: str) -> str:
    """A flag's or key's name as the key: ``--byzantine-style`` -> ``byzantine_style``."""
    return str(key).strip().lstrip("-").replace("-", "_")


def _merge_overrides(base: Dict[str, Any], overrides: Mapping[str, Any]) -> None:
    for key, value in overrides.items():
        if value is None:
            continue  # an argparse flag that was not given (use "null" to reset record)
        name = normalise_key(key)
        if "." in name:  # "agent.exploration_mean_s" style
            section, sub = name.split(".", 1)
            if section not in SECTIONS:
                raise SweepConfigError(
                    f"{excerpt(name, quote=False)}: unknown section {excerpt(section)} (value {excerpt(value)})"
                    + suggest(section[:sweep_limits.MAX_TEXT_CHARS], SECTIONS))
            current = base.get(section)
            current = dict(current) if isinstance(current, Mapping) else {}
            current[sub] = value
            base[section] = current
        elif name in SECTIONS and isinstance(value, Mapping):
            current = base.get(name)
            current = dict(current) if isinstance(current, Mapping) else {}
            current.update({normalise_key(k): v for k, v in value.items()})
            base[name] = current
        else:
            base[name] = value


def _read_yaml_mapping(source: str, what: str) -> Dict[str, Any]:
    """The top-level mapping of a sweep file or profile, its keys checked against DEFAULTS."""
    if not os.path.isfile(source):
        raise SweepConfigError(f"{what} not found: {source}")
    try:
        with open(source, "r", encoding="utf-8") as fh:
            data = load_user_yaml(fh)
    except yaml.YAMLError as exc:
        raise SweepConfigError(f"{source}: not valid YAML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SweepConfigError(f"{source}: cannot read the {what}: {exc.__class__.__name__}") from None
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise SweepConfigError(f"{source}: expected a mapping of sweep keys at the top level")
    out = {str(k): v for k, v in data.items()}
    for key in out:
        if key not in DEFAULTS:
            raise unknown_key(key, out[key], f" in {source}")
    return out


def _layer(base: Dict[str, Any], data: Mapping[str, Any]) -> None:
    """Put ``data``'s keys over ``base``; section mappings merge key by key."""
    for key, value in data.items():
        if key in SECTIONS and isinstance(value, Mapping) and isinstance(base.get(key), Mapping):
            base[key] = {**base[key], **value}
        else:
            base[key] = value


def load_sweep(yaml_path: Optional[str] = None,
               overrides: Optional[Mapping[str, Any]] = None, allow_profile_path: bool = False) -> SweepSpec:
    """Defaults <- profile (if any) <- YAML file (if any) <- overrides (flags; ``None`` = not given).

    Override keys may be spelled as flags (``--byzantine-style``) or keys
    (``byzantine_style``); list values may be comma-separated strings; section values may be
    dicts (``{"agent": {...}}``) or dotted keys (``"agent.listen_s"``). The profile is named by
    the ``profile`` key (flag or file) and read from ``config/profiles/NAME.yaml``; it holds
    sweep keys like any sweep file and is validated the same way; only with
    ``allow_profile_path`` (the ``sweep`` command line) may it name a YAML file instead.
    """
    file_data: Dict[str, Any] = {}
    source = None
    if yaml_path is not None:
        source = os.fspath(yaml_path)
        file_data = _read_yaml_mapping(source, "sweep file")
    flags: Dict[str, Any] = {}
    if overrides:
        # Unknown flag names are reported before merging so the message names the flag.
        for key, value in overrides.items():
            name = normalise_key(key)
            if "." not in name and name not in DEFAULTS:
                raise unknown_key(name, value)
        _merge_overrides(flags, overrides)
    merged: Dict[str, Any] = {}
    profile = flags.get("profile", file_data.get("profile"))
    if isinstance(profile, str) and profile.strip():
        path = profile_path(profile.strip(), allow_path=allow_profile_path)
        profile_data = _read_yaml_mapping(path, "profile")
        if "profile" in profile_data:
            raise SweepConfigError(f"{path}: a profile cannot name another profile")
        _layer(merged, profile_data)
    _layer(merged, file_data)
    _layer(merged, flags)
    return validate(merged, source=source)
