"""How rovers leave rescues: a rescuer stuck on its way, a rover of a resumed rescue stuck again.

:class:`RescueHandovers` holds these transitions of the
:class:`~rescue_env.mission.mission.Mission` (its base class, over the mission's
own state), which calls them from its stages:

* a rescuer still approaching whose alarm rises away from its victim, and
  that has not collided just before, is stuck on its way
  (:meth:`~RescueHandovers._stuck_on_the_way`): it hands the rescue back
  (:meth:`~RescueHandovers._hand_back`) and becomes a victim itself;
* a rover of a resumed rescue (freed and released, not yet ``done``) that
  raises an SOS of its own drops it (:meth:`~RescueHandovers._end_resumed_rescues_of`);
  it answers another SOS only once that rescue is done (:meth:`~RescueHandovers._is_free`).
"""

from __future__ import annotations

import math
from typing import Generic, Protocol, TypeVar

import numpy as np

from rescue_env.mission.phases import Phase, Role
from rescue_env.mission.rules import MissionRules
from rescue_env.mission.step_io import MissionInputs


class RescueRecord(Protocol):
    """What a handover reads and changes of a :class:`~rescue_env.mission.mission.Rescue`."""

    victim: int
    rescuer: int | None
    last_sos_t_s: float


R = TypeVar("R", bound=RescueRecord)
#: Phases of a rover free to answer an SOS (with the explorer role).
_FREE = (Phase.EXPLORE, Phase.RESUMED)


class RescueHandovers(Generic[R]):
    """The handovers of :class:`~rescue_env.mission.mission.Mission` (see the module docstring)."""

    rules: MissionRules
    phase: list[Phase]
    role: list[Role]
    heard: list[dict[int, tuple[float, np.ndarray]]]
    rescues: dict[int, R]
    rescued: set[int]
    _rescue_of: dict[int, R]
    _approach_dist: dict[int, float]
    _collided_t_s: list[float]

    def _is_free(self, i: int) -> bool:
        """Whether rover ``i`` may answer an SOS: an explorer exploring, in no rescue on the books.

        A rover of a resumed rescue first finishes it: its way back starts beside the other rover
        and the hazard, and a new rescue would cut it short among them.
        """
        return (
            self.role[i] == Role.EXPLORER
            and self.phase[i] in _FREE
            and i not in self._rescue_of
            and i not in self.rescues
        )

    def _stuck_on_the_way(self, r: int, inp: MissionInputs) -> bool:
        """Whether rescuer ``r`` is still approaching, away from its victim (see ``_broadcast``)."""
        rescue = self._rescue_of.get(r)
        if rescue is None or self.phase[r] != Phase.APPROACHING:
            return False
        if inp.t_s - self._collided_t_s[r] <= self.rules.hand_back_collision_s:
            return False  # blocked by another body: its stall back-off gets it going again
        heard = self.heard[r].get(rescue.victim)
        if heard is None:
            return True
        gap = float(np.hypot(*(inp.est_pose[r, :2] - heard[1][:2])))
        return gap > self.rules.hand_back_min_distance_m

    def _hand_back(self, r: int) -> None:
        """Rescuer ``r``, stuck on its way, leaves its rescue: the victim's SOS goes out again."""
        rescue = self._rescue_of.pop(r)
        rescue.rescuer = None
        rescue.last_sos_t_s = -math.inf
        self.phase[rescue.victim] = Phase.SOS_SENT
        self.phase[r] = Phase.EXPLORE
        self.role[r] = Role.EXPLORER
        self._approach_dist.pop(r, None)

    def _end_resumed_rescues_of(self, i: int) -> None:
        """Drop the resumed rescues rover ``i`` is part of, as it raises an SOS of its own.

        Until both rovers of a resumed rescue made ``resume_progress_m``, the rescue stays on the
        books. If its rescuer gets stuck meanwhile, its new rescue takes the pair over: the old one
        would otherwise go on judging the old victim (now a free rover, possibly the new rescuer)
        and "free" and resume the stuck rover with the new rescue's bookkeeping unset. If its
        victim gets stuck again, the new rescue replaces the old one in :attr:`rescues`, and the
        old rescuer is unlinked: it would otherwise keep its tow and docking observations and its
        rig on a finished rescue, and never count as done.
        """
        old = self._rescue_of.pop(i, None)
        if old is not None and self.rescues.get(old.victim) is old:
            del self.rescues[old.victim]
            if self.phase[old.victim] == Phase.RESUMED:
                # Its victim was freed and released: that rescue is done although its way back was
                # cut short, else a mission whose only victim is that rover could never finish.
                self.rescued.add(old.victim)
        old = self.rescues.get(i)
        if old is not None and old.rescuer is not None and self._rescue_of.get(old.rescuer) is old:
            del self._rescue_of[old.rescuer]
