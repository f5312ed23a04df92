"""The physical ground truth of "stuck", from the simulator's contacts and positions.

The formal criterion (:func:`detector.criteria.entrapment_truth`) says a rover
is entrapped while its wheels turn and its body does not. It is a statement
about sensors, and it says nothing once the rover stops its wheels to wait for
a rescuer, nor when the wheels turn too slowly for its tolerances. This module
labels what the physics says instead:

    **stuck** = the rover is *held* by a trap **and** its body makes *no progress*.

* **held** (:class:`Hold`), from the contacts of the last physics step:

  - ``HIGH_CENTRED``: the chassis (belly and deck) carries at least
    ``StuckTruthConfig.min_belly_load_fraction`` of the rover's weight
    (:meth:`~rescue_env.sim.rover.Rover.belly_load_fraction`); the wheels are
    left with too little load for the traction that would move it, whether
    they spin or are stopped;
  - ``SAND_HOLLOW``: a wheel presses on the floor of a
    :class:`~rescue_env.sim.hazards.SandTrap` (a contact with positive normal
    force); from that floor no sand lip can be climbed under the rover's own
    power (see the trap's docstring), so the rover is held there whatever it
    asks its wheels;

* **no progress**: the chassis centre moved less than
  ``StuckTruthConfig.min_progress_m`` horizontally over the last
  ``progress_window_s``: between the sample now and the latest sample at
  least that long ago (the first sample of the episode while the episode is
  younger). The window ignores the jiggle of spinning wheels in sand, a few
  millimetres back and forth, and a tow that drags the rover clears it within
  a fraction of a second.

It is False for a rover stopped on open ground (nothing holds it), True for a
high-centred rover or one in the sand hollow, driving or waiting with its
wheels stopped, and it turns False as soon as a tow drags the body, then stays
False once the body is off the ridge or out of the hollow. It reads only
physics state (contacts, positions), never the mission's phases, and reading
it does not change the physics: the same seed gives the same trajectory with
or without it.

:class:`StuckTruth` keeps the progress window of ``n`` rovers sampled together
(any rate: the recorder calls it at the sensor rate, the mission environment at
the control rate) and :func:`holds` reads a rover's hold.
"""

from __future__ import annotations

import enum
from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from detector.validation import checked, finite_float, open_unit_float, positive_float, validate_fields
from rescue_env.sim.hazards import SandTrap

if TYPE_CHECKING:  # for annotations only: the configuration loads without PyBullet
    from rescue_env.sim.rover import Rover

__all__ = ["Hold", "StuckTruth", "StuckTruthConfig", "holds", "trap_floor_ids"]

#: Two sample times closer than this (s) count as the same when the window is cut.
_TIME_TOLERANCE_S = 1e-9


class Hold(enum.IntEnum):
    """What holds a rover (see the module docstring)."""

    NONE = 0
    HIGH_CENTRED = 1
    SAND_HOLLOW = 2


@dataclass(frozen=True)
class StuckTruthConfig:
    """Thresholds of the physical stuck label.

    Attributes:
        min_belly_load_fraction: share of the rover's weight the chassis must
            carry for the rover to count as high-centred (1 = all of it).
            Half: most of the weight, so the wheels carry less than the rest.
        progress_window_s: the window (s) over which progress is measured; the
            label starts at most this long after the body stops.
        min_progress_m: horizontal displacement (m) of the chassis centre over
            the window below which the body makes no progress: 0.004 m in
            0.2 s is a mean 0.02 m/s, a third of the slowest drive the
            scenarios command (0.06 m/s), and more than twice the net
            displacement of a rover jiggling in the sand trap with its wheels
            spinning (at most 1.6 mm over 0.2 s).
    """

    min_belly_load_fraction: float = checked(0.5, open_unit_float)
    progress_window_s: float = checked(0.2, positive_float)
    min_progress_m: float = checked(0.004, positive_float)

    def __post_init__(self) -> None:
        validate_fields(self)

    def to_dict(self) -> dict[str, float]:
        """The thresholds by field name (what a log's metadata stores)."""
        return asdict(self)


def trap_floor_ids(hazards: Sequence[Any], body_ids: Sequence[int]) -> frozenset[int]:
    """The bodies whose contact with a wheel holds a rover in a sand hollow.

    ``hazards`` and their ``body_ids`` as :class:`~rescue_env.sim.world.World`
    keeps them (``world.hazards``, ``world.hazard_body_ids``): a sand trap
    registers its floor as the hazard's body.
    """
    if len(hazards) != len(body_ids):
        raise ValueError(f"trap_floor_ids: {len(hazards)} hazards but {len(body_ids)} body ids")
    return frozenset(
        int(body) for hazard, body in zip(hazards, body_ids, strict=True) if isinstance(hazard, SandTrap)
    )


def holds(rover: Rover, floor_ids: Iterable[int], config: StuckTruthConfig) -> Hold:
    """What holds ``rover`` at the last physics step (:class:`Hold`)."""
    if rover.belly_load_fraction() >= config.min_belly_load_fraction:
        return Hold.HIGH_CENTRED
    for body in floor_ids:
        if rover.wheel_force_on_n(body) > 0.0:
            return Hold.SAND_HOLLOW
    return Hold.NONE


class StuckTruth:
    """The stuck label of ``n_rovers`` rovers sampled together, with their progress windows.

    Call :meth:`start` with the episode's first sample, then :meth:`update`
    at every later one (increasing times). Plain Python and numpy state, so a
    deep copy saves it with an episode.
    """

    def __init__(self, n_rovers: int, config: StuckTruthConfig | None = None) -> None:
        if isinstance(n_rovers, bool) or not isinstance(n_rovers, (int, np.integer)) or n_rovers < 1:
            raise ValueError(f"StuckTruth: n_rovers must be a positive integer, got {n_rovers!r}")
        self.n_rovers = int(n_rovers)
        self.config = config if config is not None else StuckTruthConfig()
        if not isinstance(self.config, StuckTruthConfig):
            raise ValueError(f"StuckTruth: config must be a StuckTruthConfig, got {self.config!r}")
        self._samples: deque[tuple[float, np.ndarray]] = deque()

    def start(self, t_s: float, position_m: np.ndarray | Sequence, held: np.ndarray | Sequence) -> np.ndarray:
        """Forget the past and take the episode's first sample; returns its label."""
        self._samples.clear()
        return self.update(t_s, position_m, held)

    def update(
        self, t_s: float, position_m: np.ndarray | Sequence, held: np.ndarray | Sequence
    ) -> np.ndarray:
        """Take one sample and return each rover's label, ``(n_rovers,)`` bool.

        Args:
            t_s: the sample's time (s), later than the previous sample's.
            position_m: ``(n_rovers, 2 or 3)`` world positions of the chassis
                centres (m); only x and y count.
            held: ``(n_rovers,)`` whether a trap holds each rover (a
                :class:`Hold` other than ``NONE``, or a bool).
        """
        t = finite_float("StuckTruth t_s", t_s)
        xy = np.array(position_m, dtype=float)
        if xy.ndim != 2 or xy.shape[0] != self.n_rovers or xy.shape[1] not in (2, 3):
            raise ValueError(
                f"StuckTruth: position_m must have shape ({self.n_rovers}, 2 or 3), got {xy.shape}"
            )
        xy = xy[:, :2]
        if not np.isfinite(xy).all():
            raise ValueError(f"StuckTruth: position_m must be finite, got {xy.tolist()}")
        flags = np.asarray(held)
        if flags.shape != (self.n_rovers,):
            raise ValueError(f"StuckTruth: held must have shape ({self.n_rovers},), got {flags.shape}")
        samples = self._samples
        if samples and not t > samples[-1][0]:
            raise ValueError(f"StuckTruth: t_s must increase, got {t!r} after {samples[-1][0]!r}")
        samples.append((t, xy))
        # Keep the latest sample at least a window old as the reference, and what came after it.
        cut = t - self.config.progress_window_s + _TIME_TOLERANCE_S
        while len(samples) >= 2 and samples[1][0] <= cut:
            samples.popleft()
        moved = np.hypot(*(xy - samples[0][1]).T)
        return (flags != 0) & (moved < self.config.min_progress_m)

    @staticmethod
    def label_log(
        t_s: np.ndarray, position_m: np.ndarray, held: np.ndarray, config: StuckTruthConfig | None = None
    ) -> np.ndarray:
        """One rover's labels over a whole record: ``update`` at every sample, ``(T,)`` bool."""
        t = np.asarray(t_s, dtype=float)
        if t.ndim != 1 or t.size == 0:
            raise ValueError(f"StuckTruth.label_log: t_s must be a non-empty 1-D array, got shape {t.shape}")
        truth = StuckTruth(1, config)
        pos = np.asarray(position_m, dtype=float)
        flags = np.asarray(held)
        out = np.empty(t.size, dtype=bool)
        for k in range(t.size):
            out[k] = truth.update(float(t[k]), pos[k : k + 1], flags[k : k + 1])[0]
        return out
