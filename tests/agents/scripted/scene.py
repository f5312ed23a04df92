"""Hand-made scenes for the behaviour tests: a flat prior map, a kinematic rover seen through observations."""

from __future__ import annotations

import numpy as np

from agents.scripted.control.kinematic_model import KinematicModelConfig, KinematicRover
from agents.scripted.control.team_map import TeamMap
from rescue_env.mission.geometry import RoverSpec, chassis_to_reference, reference_to_chassis
from rescue_env.mission.observation import OBS_SIZE
from rescue_env.mission.rover_view import RoverView
from tests.rescue_env.mission.test_rover_view import observation

SPEC = RoverSpec()
DT = 0.1


def flat_map(around=((0.0, 0.0),), obstacles=()) -> TeamMap:
    """The team's map of flat ground around ``around`` (world x, y), with the given obstacles."""
    known = {"heights_m": np.zeros((1, 1)), "origin_m": (0.0, 0.0), "cell_m": 1.0, "obstacles": obstacles}
    return TeamMap.from_known_map(known, np.asarray(around), SPEC)


class Rover:
    """A kinematic rover (exact arcs, no lag, no slip) that a policy drives through its observations."""

    def __init__(self, chassis_pose, spec: RoverSpec = SPEC) -> None:
        self.spec = spec
        reference = chassis_to_reference(chassis_pose, spec)
        self.model = KinematicRover(spec, reference, KinematicModelConfig(dt_s=DT))

    @property
    def chassis(self) -> np.ndarray:
        """The chassis-centre pose, as the rover's observation reports it."""
        return reference_to_chassis(self.model.pose, self.spec)

    def observe(self, **components) -> np.ndarray:
        """Its observation now: own pose and measured speed, plus the given components."""
        return observation(pose=tuple(self.chassis), meas_vx=self.model.ground_speed_mps, **components)

    def view(self, **components) -> RoverView:
        return RoverView.from_observation(self.observe(**components), OBS_SIZE)

    def apply(self, action: np.ndarray) -> None:
        """Drive one control period with a policy's (throttle, steer, tow) action."""
        self.model.step_command(float(action[0]), float(action[1]))
