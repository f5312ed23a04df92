"""The rover's sensors, batched over rovers: wheel encoders, a velocity reference, ground truth.

Every sensor takes arrays with a leading rover axis of length ``n_rovers`` and
returns one reading for all rovers per call, because the environment samples
them at every sensor tick and per-rover Python calls would dominate its cost.

Frames and units (ROS REP-103, as in :mod:`rescue_env.sim.kinematics`): the body
frame has x forward, y left, z up, with its origin at the chassis centre. All
linear velocities are of that origin, in m/s, and all angular velocities are in
rad/s. "Body frame" velocities are world velocities expressed in the body axes.
Quaternions are ``(x, y, z, w)`` as PyBullet returns them. Wheel order is FL FR
RL RR; steering angles are FL FR, positive to the left. Positions given to the
sensors must be those of the body origin: a caller whose simulator reports the
centre of mass elsewhere converts first.

Rates. Each sensor has its own ``rate_hz`` and its own sample clock: sample
``k`` is due at ``t = k / rate_hz``. ``measure(t_s, ...)`` may be called at any
rate (typically every tick of the fastest sensor); a sensor samples when its
next sample is due and otherwise returns its previous reading unchanged (the
same objects), with the freshness flag down. Readings are read-only arrays and
are never modified later, so a caller may keep them.

Windows. ``measure_window(t_s, ...)`` takes ``T`` consecutive ticks at once
(times ``(T,)``, inputs with a leading time axis ``(T, N, ...)``) and returns
the same reading type with a leading time axis: entry ``k`` is what
``measure`` would have returned at tick ``k``, and the sensor ends in the same
state. A caller that steps physics several times per control step records the
raw state at each tick and converts it in one call; when every tick is a
sample (the sensor runs at the tick rate, no outages) the work is one
vectorised pass over the window, otherwise the window is processed tick by
tick. The two agree to rounding (the tests hold them equal).

Randomness. Every rover has its own ``numpy.random.Generator``: a sensor given
one generator spawns ``n_rovers`` children from it (``Generator.spawn``), or it
can be given one generator per rover. Rover ``i``'s noise therefore depends
only on its own stream, so a batch of two rovers equals two single-rover
sensors fed the same children, and per-rover mixing of sensor types (see
:func:`make_velocity_reference`) does not change any rover's readings.

The velocity reference. :class:`Tracker` (an HTC Vive-like pose tracker, the
paper's reference) and :class:`VisualOdometry` (the alternative the paper
proposes for real missions) both implement :class:`MeasuredVelocitySensor`:
the same ``measure(t_s, position, quaternion) -> VelocityMeasurement`` and
``reset(...)``. :func:`make_velocity_reference` takes one configuration per
rover and returns a single such sensor: a plain :class:`Tracker` or
:class:`VisualOdometry` when all rovers share a configuration, otherwise a
:class:`PerRoverVelocitySensor` that runs one batched sensor per distinct
configuration on its rows and scatters the results into full ``(N, ...)``
arrays.

Modules: :mod:`.readings` (the reading tuples and the velocity reference's
interface), :mod:`.config` (the configurations), :mod:`.clock` (sample clock
and outage process), :mod:`.base` (what the clocked sensors share),
:mod:`.encoders`, :mod:`.tracker`, :mod:`.visual_odometry`, :mod:`.truth`,
:mod:`.reference` (per-rover mixing), and the helpers :mod:`.checks`,
:mod:`.inputs` and :mod:`.arrays`.
"""

from rescue_env.sim.sensors.config import EncoderConfig, TrackerConfig, VisualOdometryConfig
from rescue_env.sim.sensors.encoders import Encoders
from rescue_env.sim.sensors.readings import (
    EncoderReading,
    MeasuredVelocitySensor,
    TruthReading,
    VelocityMeasurement,
)
from rescue_env.sim.sensors.reference import PerRoverVelocitySensor, make_velocity_reference
from rescue_env.sim.sensors.tracker import Tracker
from rescue_env.sim.sensors.truth import GroundTruth
from rescue_env.sim.sensors.visual_odometry import VisualOdometry

__all__ = [
    "EncoderConfig",
    "EncoderReading",
    "Encoders",
    "GroundTruth",
    "MeasuredVelocitySensor",
    "PerRoverVelocitySensor",
    "Tracker",
    "TrackerConfig",
    "TruthReading",
    "VelocityMeasurement",
    "VisualOdometry",
    "VisualOdometryConfig",
    "make_velocity_reference",
]
