"""The mission environment's two ground-truth labels of every rover, at the control rate.

* ``entrapped_truth``: the paper's formal criterion on ground truth
  (:class:`detector.criteria.TruthCriterion`: wheel odometry well above a true
  speed near zero), with the tolerances the recordings are labelled with. It
  feeds the mission's phases. It holds only while the wheels turn, so it is
  False while a victim waits for its rescuer with its wheels stopped.
* ``stuck_truth``: the physical label of :mod:`rescue_env.sim.stuck_truth` (a
  trap holds the body and it makes no progress), read from the contacts at the
  end of every control step. It is reported only, never fed to the mission, so
  it cannot change a trajectory.

:class:`TruthLabels` holds one episode's labels and the physical label's
progress window; it is plain state, deep-copied with an episode snapshot.
"""

from __future__ import annotations

import numpy as np

from detector.criteria import TruthCriterion
from rescue_env.sim.sensors import EncoderReading, TruthReading
from rescue_env.sim.stuck_truth import StuckTruth, StuckTruthConfig, holds, trap_floor_ids
from rescue_env.sim.world import RoverStates, World


class TruthLabels:
    """Both labels of every rover of one episode, started from the settled state.

    Args:
        criterion: the formal criterion.
        world: the episode's world (read, not kept).
        state: the settled state the episode starts from, at ``t = 0``.
        config: the physical label's thresholds.
    """

    def __init__(
        self, criterion: TruthCriterion, world: World, state: RoverStates, config: StuckTruthConfig
    ) -> None:
        self.criterion = criterion
        self.config = config
        self._floor_ids = trap_floor_ids(world.hazards, world.hazard_body_ids)
        self._stuck = StuckTruth(world.n, config)
        self.entrapped = np.zeros(world.n, dtype=bool)
        self.stuck = self._stuck.start(0.0, state.position_m, self._holds(world))

    def _holds(self, world: World) -> np.ndarray:
        return np.array([holds(rover, self._floor_ids, self.config) for rover in world.rovers])

    def update(self, world: World, t_s: float, enc: EncoderReading, tru: TruthReading) -> np.ndarray:
        """Both labels after a control step ending at ``t_s``; returns the formal criterion (N,) bool.

        ``enc`` and ``tru`` are the encoders' and ground truth's readings at the step's last tick.
        """
        self.entrapped = self.criterion.holds(
            enc.v_body_mps, enc.w_body_radps, tru.v_body_mps, tru.w_body_radps
        )
        self.stuck = self._stuck.update(t_s, tru.position_m, self._holds(world))
        return self.entrapped
