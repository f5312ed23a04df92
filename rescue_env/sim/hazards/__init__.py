"""Hazards a scenario places on a rover's route: each entraps through contacts and friction alone,
and neither can be escaped under the victim's own power, while a tow of a few tens of newtons frees it.

* :class:`HighCenteringRidge` (:mod:`.ridge`): a flat-topped rock ledge across
  the route, shorter than the wheelbase and taller than the ground clearance.
  The front wheels climb it and roll off its far edge; the belly lands flat on
  the top and every wheel hangs in the air, spinning at the commanded speed
  while the body is perfectly still.
* :class:`SandTrap` (:mod:`.sand_trap`): a hollow of loose sand behind a raised
  rim of firm rock. The rover climbs the rim and drops over a short, steep sand
  lip onto the floor; on sand its wheels cannot climb any lip back out, so they
  spin under load while their staggered lugs make the body jiggle.

Why these shapes: a rover that stops on an obstacle because its traction just
equals the friction holding it meets the same traction and less resistance
when it reverses, and gets out. A trap that holds against the victim's own
attempts needs either no loaded wheel (the ledge: the drop off its far edge
leaves the belly carrying all the weight) or traction too small for every way
out (the hollow: a lip of slope ``a`` needs a push of about
``tan(a - atan(mu))`` times a wheel's load from the other axle, which on sand
can give only ``mu`` times its own).

Each hazard is a frozen dataclass on a :class:`~.site.HazardSite` (its pose):
``build(sim, terrain)`` creates its static convex solids (hulls from generated
``.obj`` files, :mod:`.shapes`), registers them and records an ``Obstacle``
(footprint for maps) on the terrain; ``height_above_ground_m`` describes the
same surface in numpy for maps, and hazards whose surface a footprint with one
top height would misrepresent (``has_profile``) offer ``profile_at`` for height
patches. The solids reach ``SINK_M`` below the highest ground under their
footprint, so they stay embedded on uneven ground; terrain levels its
``keep_clear`` circles, so on rocky ground too a hazard meets the rover on
level ground.
"""

from rescue_env.sim.hazards.ridge import HighCenteringRidge
from rescue_env.sim.hazards.sand_trap import MAX_SAND_SLOPE_DEG, SAND_REPOSE_DEG, SandTrap
from rescue_env.sim.hazards.shapes import ROCK_RGBA, SAND_RGBA, SINK_M, prism_obj
from rescue_env.sim.hazards.site import HazardSite

#: Every hazard a scenario can place.
Hazard = HighCenteringRidge | SandTrap

__all__ = [
    "MAX_SAND_SLOPE_DEG",
    "ROCK_RGBA",
    "SAND_REPOSE_DEG",
    "SAND_RGBA",
    "SINK_M",
    "Hazard",
    "HazardSite",
    "HighCenteringRidge",
    "SandTrap",
    "prism_obj",
]
