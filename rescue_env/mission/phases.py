"""The mission's vocabulary: roles, phases, events and radio message kinds, as string enums.

Members compare and hash equal to their values (``Phase.EXPLORE == "explore"``)
and ``str()`` / f-strings give the bare value, so code that compares with
strings keeps working. The tuples below are the plain-string names in the
order the observation's one-hot blocks use (components ``role_explorer``,
``phase_explore``, ...).

Roles: ``explorer`` follows its route, ``victim`` sent an SOS, ``rescuer``
answered one. Phases, per rover:

==============  ==============================================================
``explore``     exploring its route; nothing wrong that anyone knows of
``entrapped``   the formal criterion holds on ground truth but the rover's own
                alarm has not risen yet (only the victim can be in it)
``sos_sent``    the victim's alarm rose and its SOS is out; no rescuer yet
``approaching`` a rescuer received the SOS and is on its way (both rovers)
``docked``      the claw latched on the victim's tow point; the line is slack
``towing``      the line has carried more than the tension threshold
``freed``       the victim passed the freed test; the line is still attached
``resumed``     the line is released; both are back on their routes
``done``        both made enough route progress after the release: success
``failed``      unrecoverable failure (a flip, the last line broke, the claw
                kept slipping off, docking kept missing, the tow kept stalling)
==============  ==============================================================
"""

from __future__ import annotations

from rescue_env.sim.scenario_kinds import StrEnum

__all__ = [
    "EVENTS",
    "PHASES",
    "PHASE_INDEX",
    "RESCUE_PHASES",
    "ROLES",
    "ROLE_INDEX",
    "Event",
    "MessageKind",
    "Phase",
    "Role",
]


class Phase(StrEnum):
    EXPLORE = "explore"
    ENTRAPPED = "entrapped"
    SOS_SENT = "sos_sent"
    APPROACHING = "approaching"
    DOCKED = "docked"
    TOWING = "towing"
    FREED = "freed"
    RESUMED = "resumed"
    DONE = "done"
    FAILED = "failed"


class Role(StrEnum):
    EXPLORER = "explorer"
    VICTIM = "victim"
    RESCUER = "rescuer"


class Event(StrEnum):
    """What happened to a rover during one control step (see :class:`rescue_env.mission.mission.Mission`).

    ``latched``, ``latch_missed``, ``released``, ``line_broken`` and
    ``claw_slipped`` come from the rescuer's tow line; the mission adds the rest
    (``docking_missed``, ``tow_stalled`` and ``hook_switched`` are its recovery rules,
    :mod:`rescue_env.mission.recovery`).
    """

    ENTRAPPED = "entrapped"
    SOS_SENT = "sos_sent"
    SOS_RECEIVED = "sos_received"
    LATCHED = "latched"
    LATCH_MISSED = "latch_missed"
    TOWING = "towing"
    FREED = "freed"
    RELEASED = "released"
    RESUMED = "resumed"
    LINE_BROKEN = "line_broken"
    COLLISION = "collision"
    FLIPPED = "flipped"
    DONE = "done"
    FAILED = "failed"
    CLAW_SLIPPED = "claw_slipped"
    DOCKING_MISSED = "docking_missed"
    TOW_STALLED = "tow_stalled"
    HOOK_SWITCHED = "hook_switched"


class MessageKind(StrEnum):
    """What a radio message from the mission carries (its payload holds the sender's pose estimate)."""

    POSITION = "position"
    SOS = "sos"


PHASES: tuple[str, ...] = tuple(p.value for p in Phase)
ROLES: tuple[str, ...] = tuple(r.value for r in Role)
EVENTS: tuple[str, ...] = tuple(e.value for e in Event)
PHASE_INDEX: dict[str, int] = {name: i for i, name in enumerate(PHASES)}
ROLE_INDEX: dict[str, int] = {name: i for i, name in enumerate(ROLES)}
#: Phases in which a rover takes part in a rescue.
RESCUE_PHASES: tuple[str, ...] = (
    Phase.SOS_SENT.value,
    Phase.APPROACHING.value,
    Phase.DOCKED.value,
    Phase.TOWING.value,
    Phase.FREED.value,
)
