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

    Later settings of a field win. All settings apply at once, each configuration rebuilt (and
    checked) once with every field set in it, so settings that depend on each other may come in any
    order (``rules.designated_rescuer=rover_2`` with ``num_rovers=3``). Raises ``ValueError``
    naming the settings for a malformed item, an unknown field (with the known ones) or values the
    configuration rejects.
    """
    tree = _Node()
    for item in settings:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key or "" in key.split("."):
            raise ValueError(f"--set {item!r}: expected FIELD=VALUE")
        tree.add(key.split("."), parse_value(text), f"{key}={text}")
    original = MissionConfig(**base)
    config = tree.build(original, "MissionConfig")
    changed = {
        f.name: getattr(config, f.name)
        for f in dataclasses.fields(config)
        if f.init and getattr(config, f.name) != getattr(original, f.name)
    }
    return {**base, **changed}


class _Node:
    """The settings under one configuration: leaf values and nested nodes by field name."""

    def __init__(self) -> None:
        self.values: dict[str, tuple[Any, str]] = {}
        self.children: dict[str, _Node] = {}

    def add(self, path: list[str], value: Any, item: str) -> None:
        name, rest = path[0], path[1:]
        if not rest:
            if name in self.children:
                raise ValueError(f"--set {item}: {name} is set whole and field by field")
            self.values[name] = (value, item)
            return
        if name in self.values:
            raise ValueError(f"--set {item}: {name} is set whole and field by field")
        self.children.setdefault(name, _Node()).add(rest, value, item)

    def items(self) -> list[str]:
        return [item for _, item in self.values.values()] + [
            i for c in self.children.values() for i in c.items()
        ]

    def build(self, config: Any, owner: str) -> Any:
        """``config`` with this node's settings, rebuilt once (its nested configurations first)."""
        known = [f.name for f in dataclasses.fields(config) if f.init]
        changes: dict[str, Any] = {}
        for name in [*self.values, *self.children]:
            if name not in known:
                items = (
                    self.values[name][1] if name in self.values else ", ".join(self.children[name].items())
                )
                raise ValueError(f"--set {items}: {owner} has no field {name!r} (known: {', '.join(known)})")
        for name, (value, _) in self.values.items():
            current = getattr(config, name)
            # 3 means 3.0 for a float field; the checks reject what is neither.
            if isinstance(current, float) and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            changes[name] = value
        for name, child in self.children.items():
            inner = getattr(config, name)
            if inner is None and name in _RESOLVED and owner == "MissionConfig":
                inner = getattr(config, _RESOLVED[name])
            if not dataclasses.is_dataclass(inner) or isinstance(inner, type):
                items = ", ".join(child.items())
                raise ValueError(f"--set {items}: {owner}.{name} is not a configuration with fields")
            changes[name] = child.build(inner, type(inner).__name__)
        try:
            return dataclasses.replace(config, **changes)
        except (TypeError, ValueError) as error:
            raise ValueError(f"--set {', '.join(self.items())}: {error}") from None
