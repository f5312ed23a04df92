"""``--set FIELD=VALUE``: any :class:`~rescue_env.mission.config.MissionConfig` field from the command line.

Nested configurations are reached with dots (``channel.drop_probability=0.6``,
``layout.hazard_yaw_jitter_rad=0.6``, ``world.ridge_height_m=0.1``). A value is
read as a Python literal (``0.6``, ``3``, ``None``, ``True``, ``((0, 10),)``,
``'rear'``) and otherwise taken as a string (``tow.victim_side=rear``); the
configuration's own checks then validate it, so errors read as they do in
Python, prefixed with the setting.
"""

from __future__ import annotations

import ast
import dataclasses
from collections.abc import Sequence
from typing import Any

from rescue_env.mission.config import MissionConfig

#: Optional fields whose ``None`` means "the preset's": a dotted setting starts from the one in force.
_RESOLVED = {
    "physics": "physics_config",
    "rover": "rover_config",
    "encoder": "encoder_config",
    "tracker": "tracker_config",
}
_WORDS = {"none": None, "true": True, "false": False}


def parse_value(text: str) -> Any:
    """A setting's value: a Python literal, ``none``/``true``/``false`` in any case, else the string."""
    if text.strip().lower() in _WORDS:
        return _WORDS[text.strip().lower()]
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def mission_settings(settings: Sequence[str], **base: Any) -> dict[str, Any]:
    """``MissionConfig`` keyword arguments: ``base`` and the fields ``settings`` (``FIELD=VALUE``) change.

    Later settings win. Raises ``ValueError`` naming the setting for a malformed item, an unknown
    field (with the known ones) or a value the configuration rejects.
    """
    config = original = MissionConfig(**base)
    for item in settings:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"--set {item!r}: expected FIELD=VALUE")
        try:
            config = _apply(config, key.split("."), parse_value(text), "MissionConfig")
        except (TypeError, ValueError) as error:
            raise ValueError(f"--set {key}={text}: {error}") from None
    changed = {
        f.name: getattr(config, f.name)
        for f in dataclasses.fields(config)
        if f.init and getattr(config, f.name) != getattr(original, f.name)
    }
    return {**base, **changed}


def _apply(config: Any, path: list[str], value: Any, owner: str) -> Any:
    """``config`` with the field at ``path`` set to ``value`` (every configuration on the way rebuilt)."""
    name, rest = path[0], path[1:]
    known = [f.name for f in dataclasses.fields(config) if f.init]
    if name not in known:
        raise ValueError(f"{owner} has no field {name!r} (known: {', '.join(known)})")
    if not rest:
        current = getattr(config, name)
        # 3 means 3.0 for a float field; the checks reject what is neither.
        if isinstance(current, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        return dataclasses.replace(config, **{name: value})
    inner = getattr(config, name)
    if inner is None and name in _RESOLVED and owner == "MissionConfig":
        inner = getattr(config, _RESOLVED[name])
    if not dataclasses.is_dataclass(inner) or isinstance(inner, type):
        raise ValueError(f"{owner}.{name} is not a configuration with fields, so {'.'.join(path)} is not one")
    return dataclasses.replace(config, **{name: _apply(inner, rest, value, type(inner).__name__)})
