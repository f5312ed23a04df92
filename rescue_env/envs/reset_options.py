"""The mission environment's per-episode ``reset(options=...)`` and the layout they give.

Options (each optional; the configuration's value otherwise):

* ``scenario``: a :class:`~rescue_env.sim.scenario_kinds.Scenario` name.
* ``victim``: the first victim; the others (``MissionConfig.victim_count`` in all) come from the
  seed. It replaces the configuration's ``victim`` or ``victims``.
* ``victims``: every victim, in order (a sequence of rover names); their number replaces
  ``num_victims`` for the episode. Not together with ``victim``.
* ``start``: ``"lanes"`` (every rover at the start of its lane) or ``"behind_victim"`` (the
  nearest rover that is no victim starts 1 m behind the first victim on its lane, facing away,
  ready to back in and dock).

Bad options raise ``ValueError`` naming the option and its value.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from detector.validation import instance_of, tuple_of
from rescue_env.envs.scene import behind_victim
from rescue_env.mission.config import MissionConfig
from rescue_env.mission.layout import MissionLayout, check_victims, make_layout

#: Every option ``reset`` takes.
RESET_OPTIONS = ("scenario", "victim", "victims", "start")
#: The values of the ``start`` option.
STARTS = ("lanes", "behind_victim")
_OWNER = "reset(options)"


@dataclass(frozen=True)
class EpisodeOptions:
    """One episode's options, resolved against the configuration (see the module docstring)."""

    scenario: str
    victim: str | None
    victims: tuple[str, ...] | None
    num_victims: int | None
    start: str

    @classmethod
    def parse(cls, cfg: MissionConfig, options: dict) -> EpisodeOptions:
        """Check ``options`` and fill what they leave out from ``cfg``."""
        # PettingZoo's API tests probe reset(options={"options": 1}): that one key is accepted and ignored.
        unknown = sorted(set(options) - set(RESET_OPTIONS) - {"options"})
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; known: {list(RESET_OPTIONS)}")
        start = options.get("start", "lanes")
        if start not in STARTS:
            raise ValueError(f"reset option 'start' must be one of {STARTS}, got {start!r}")
        if "victim" in options and "victims" in options:
            raise ValueError(
                f"reset options 'victim' ({options['victim']!r}) and 'victims' ({options['victims']!r}) "
                "exclude each other"
            )
        victim, victims, num_victims = cfg.victim, cfg.victims, cfg.num_victims
        if "victims" in options:
            victims = tuple_of(instance_of(str), min_length=1)(f"{_OWNER}.victims", options["victims"])
            victim, num_victims = None, None
        elif "victim" in options:
            victim, victims, num_victims = options["victim"], None, cfg.victim_count
        check_victims(_OWNER, cfg.agents, victim, victims, num_victims, cfg.victim_hazards)
        return cls(options.get("scenario", cfg.scenario), victim, victims, num_victims, start)

    def layout(self, cfg: MissionConfig, rng: np.random.Generator) -> MissionLayout:
        """The episode's layout, drawn from ``rng``."""
        layout = make_layout(
            self.scenario,
            cfg.num_rovers,
            self.victim,
            rng,
            cfg.layout,
            victims=self.victims,
            num_victims=self.num_victims,
            victim_hazards=cfg.victim_hazards,
        )
        return behind_victim(layout) if self.start == "behind_victim" else layout
