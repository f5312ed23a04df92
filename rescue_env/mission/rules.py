"""The mission's timing, thresholds and reward weights, and the freed test's per-tick check.

Freed test: the victim is freed once, for ``freed_hold_s`` without a break,
the formal criterion does not hold and it moves under its own wheels (see
:func:`moving_freely`). Rewards (weights in :class:`RewardConfig`), every
control step:

* explorer: ``progress_per_m`` x metres of progress along its route;
* rescuer: ``approach_per_m`` x metres its tow point got closer to the
  victim's tow point, ``dock_bonus`` at the latch, ``extrication_bonus`` at
  the freed test, minus ``rescue_time_penalty_per_s`` x seconds until the
  release;
* victim: ``extrication_bonus`` at the freed test;
* everyone: ``success_bonus`` at ``done``; ``-collision_penalty`` for a step
  with a collision, ``-flip_penalty`` for a flip; the rescuer
  ``-line_broken_penalty`` when its line breaks.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from detector.validation import (
    checked,
    float_in,
    non_negative_float,
    optional,
    positive_float,
    positive_int,
    validate_fields,
)

__all__ = ["MissionRules", "RewardConfig", "moving_freely"]


def _agent_name(name: str, value: object) -> str:
    if not isinstance(value, str) or not value.startswith("rover_") or not value[6:].isdigit():
        raise ValueError(f"{name} must be None or an agent name like 'rover_0', got {value!r}")
    return value


@dataclass(frozen=True)
class MissionRules:
    """Timing and thresholds of the mission logic (SI units in the names).

    Attributes:
        sos_repeat_s: a victim re-sends its SOS this often until a rescuer answers.
        position_broadcast_hz: rate of every rover's position report.
        tow_tension_threshold_n: line tension above which a docked pair is towing.
        freed_speed_mps: true speed (and drive command) above which a rover moves.
        freed_odometry_tolerance_mps: wheel odometry and true motion agree within this.
        freed_hold_s: how long the victim must move freely to count as freed.
        release_grace_s: after the freed test, the claw opens on its own after this long.
        resume_progress_m: route progress both rovers need after the release for ``done``.
        waypoint_reached_m: a route waypoint counts as reached within this distance.
        hazard_clearance_m: the freed victim's new route keeps this far from the hazard.
        dock_gap_m: distance from the victim's tow point to the rescuer's in the docking goal.
        entrapped_clear_s: how long the criterion must stay clear before an
            undetected ``entrapped`` rover counts as exploring again.
        front_hook_min_ahead_m: with ``victim_side="auto"``, hook the victim's
            front only when the rescuer is this far ahead of it.
        max_claw_slips: a rescue fails once the rescuer's claw slipped off the
            victim's hook this many times (a claw that cannot hold the pull
            the victim needs would otherwise re-latch until the time limit).
        dock_attempt_near_m, dock_attempt_far_m, dock_attempt_max_s: a docking attempt begins
            when the claw comes this near the victim's hook (3-D) and counts as missed when it
            goes back beyond ``dock_attempt_far_m`` or lasts ``dock_attempt_max_s`` without a
            latch (see :mod:`rescue_env.mission.recovery`)...
        dock_attempt_stall_s, dock_attempt_progress_m: ...or when the claw came no
            ``dock_attempt_progress_m`` closer for ``dock_attempt_stall_s``.
        dock_attempts_per_hook: after this many missed dockings on one hook the rescue moves
            to the victim's other hook.
        max_dock_attempts: a rescue fails (``docking_failed``) after this many missed dockings.
        tow_stall_s, tow_stall_tension_fraction, tow_stall_motion_m: a latched tow stalls when
            the line pulls at this fraction of the winch's force limit or more while neither the
            victim moves nor the line pays out ``tow_stall_motion_m`` for ``tow_stall_s``; the
            next docking goes to the other hook.
        max_tow_stalls: a rescue fails (``tow_stalled``) after this many stalled tows.
        designated_rescuer: the rover (agent name) that answers every SOS but its own while it
            is free; ``None`` (default) = the nearest free rover that hears the SOS. An SOS of
            the designated rover itself, or one sent while it is busy, goes to the nearest.
        hand_back_min_distance_m: a rescuer still approaching whose alarm rises farther than
            this from its victim (its own pose estimate to the victim's report) is stuck on its
            way: it hands the rescue back and sends its own SOS. Closer, it is docking, where
            the victim's body may stall its wheels for a moment, and keeps the rescue.
        hand_back_collision_s: nor does a rescuer that collided (with a rover or an obstacle)
            within this long before its alarm: it is blocked, not stuck, and backs off.
    """

    sos_repeat_s: float = checked(2.0, positive_float)
    position_broadcast_hz: float = checked(2.0, positive_float)
    tow_tension_threshold_n: float = checked(5.0, non_negative_float)
    freed_speed_mps: float = checked(0.04, positive_float)
    freed_odometry_tolerance_mps: float = checked(0.06, positive_float)
    freed_hold_s: float = checked(1.0, positive_float)
    release_grace_s: float = checked(5.0, non_negative_float)
    resume_progress_m: float = checked(1.0, positive_float)
    waypoint_reached_m: float = checked(0.6, positive_float)
    hazard_clearance_m: float = checked(1.4, positive_float)
    dock_gap_m: float = checked(0.12, non_negative_float)
    entrapped_clear_s: float = checked(1.0, positive_float)
    front_hook_min_ahead_m: float = checked(1.0, non_negative_float)
    max_claw_slips: int = checked(3, positive_int)
    dock_attempt_near_m: float = checked(0.45, positive_float)
    dock_attempt_far_m: float = checked(1.0, positive_float)
    dock_attempt_max_s: float = checked(30.0, positive_float)
    dock_attempt_stall_s: float = checked(4.0, positive_float)
    dock_attempt_progress_m: float = checked(0.02, positive_float)
    dock_attempts_per_hook: int = checked(2, positive_int)
    max_dock_attempts: int = checked(8, positive_int)
    tow_stall_s: float = checked(4.0, positive_float)
    tow_stall_tension_fraction: float = checked(0.15, float_in(0.0, 1.0), positive_float)
    tow_stall_motion_m: float = checked(0.05, positive_float)
    max_tow_stalls: int = checked(3, positive_int)
    designated_rescuer: str | None = checked(None, optional(_agent_name))
    hand_back_min_distance_m: float = checked(2.0, non_negative_float)
    hand_back_collision_s: float = checked(3.0, non_negative_float)

    def __post_init__(self) -> None:
        validate_fields(self)
        if not self.dock_attempt_far_m > self.dock_attempt_near_m:
            raise ValueError(
                f"MissionRules.dock_attempt_far_m must be above dock_attempt_near_m "
                f"({self.dock_attempt_near_m!r}), got {self.dock_attempt_far_m!r}"
            )


@dataclass(frozen=True)
class RewardConfig:
    """Reward weights, all >= 0; see the module docstring for when each applies."""

    progress_per_m: float = checked(1.0, non_negative_float)
    approach_per_m: float = checked(1.0, non_negative_float)
    dock_bonus: float = checked(5.0, non_negative_float)
    extrication_bonus: float = checked(10.0, non_negative_float)
    success_bonus: float = checked(20.0, non_negative_float)
    collision_penalty: float = checked(0.2, non_negative_float)
    flip_penalty: float = checked(20.0, non_negative_float)
    line_broken_penalty: float = checked(5.0, non_negative_float)
    rescue_time_penalty_per_s: float = checked(0.05, non_negative_float)

    def __post_init__(self) -> None:
        validate_fields(self)


def moving_freely(
    v_assumed: np.ndarray,
    v_true: np.ndarray,
    criterion_true: np.ndarray,
    rules: MissionRules,
    commanded_speed_mps: np.ndarray | Sequence[float],
) -> np.ndarray:
    """Per rover: moving under its own wheels now.

    ``v_assumed`` (wheel odometry) and ``v_true`` are (N, 3) body-frame linear
    velocities (m/s); ``criterion_true`` is (N,) bool (the formal criterion
    holds); ``commanded_speed_mps`` (N,) is the rover's own drive command.
    A rover moves freely when its true speed exceeds ``freed_speed_mps``, its
    odometry agrees with its true motion within ``freed_odometry_tolerance_mps``
    (a rover dragged with locked or spinning wheels does not count), the
    criterion does not hold, and its own motors drive it the way it moves: a
    rover dragged by the line turns its wheels too, so agreement of odometry
    and motion alone would count a towed rover as free.
    """
    # A few rovers: Python floats, with both speeds of every rover from one np.hypot call.
    true = np.asarray(v_true, dtype=float)[:, :2].tolist()
    odometry = np.asarray(v_assumed, dtype=float)[:, :2].tolist()
    commanded = np.asarray(commanded_speed_mps, dtype=float).tolist()
    held = np.asarray(criterion_true, dtype=bool).tolist()
    n = len(true)
    xs = [t[0] for t in true] + [o[0] - t[0] for o, t in zip(odometry, true, strict=True)]
    ys = [t[1] for t in true] + [o[1] - t[1] for o, t in zip(odometry, true, strict=True)]
    norms = np.hypot(xs, ys).tolist()
    speed, tolerance = rules.freed_speed_mps, rules.freed_odometry_tolerance_mps
    return np.array(
        [
            norms[i] > speed
            and abs(commanded[i]) > speed
            and _same_sign(commanded[i], true[i][0])
            and norms[n + i] < tolerance
            and not held[i]
            for i in range(n)
        ],
        dtype=bool,
    )


def _same_sign(a: float, b: float) -> bool:
    """``np.sign(a) == np.sign(b)``: both positive, both negative or both zero, and neither NaN."""
    return a == a and b == b and (a > 0.0) - (a < 0.0) == (b > 0.0) - (b < 0.0)
