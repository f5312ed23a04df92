"""Run one rescue mission with a team of policies, record it, and summarise it.

Shared by ``rover-rescue demo``, the mission benchmark, the example and the
tests, so all of them count the same way:

* the **alarm time** of a victim is when it takes the victim role (the
  mission sends the SOS in the step the alarm rises);
* an SOS is **real** if the formal criterion (ground truth,
  ``infos["entrapped_truth"]``) held at a control step within
  ``truth_window_s`` before it, or if the rover sent it from the scenario's
  hazard (its true centre within a hazard's radius). The second case is
  needed because the criterion is only sampled at the end of control steps:
  a rover still pitching on a ridge, or one whose alarm rose within a few
  samples, shows no criterion before its SOS, and after the SOS it stops its
  wheels, so the criterion (which needs spinning wheels) never holds. Any
  other SOS is a **false SOS**;
* the **entrapment onset** is the time of the victim's last ``entrapped``
  event (the mission's ground-truth phase, which ignores the criterion's
  flicker shorter than ``MissionRules.entrapped_clear_s``) at or before its
  SOS, else its first control step with the criterion within
  ``truth_window_s`` before the SOS, else (the alarm came first) the alarm
  time itself, flagged ``alarm_before_criterion``;
  ``detection_delay_s`` = alarm time - onset;
* ``time_to_free_s`` = the victim's ``freed`` event - onset (the whole outage
  the rover suffered), ``sos_to_free_s`` = freed - alarm time (the rescue);
* **success** = the mission terminated in phase ``done`` with no failure reason
  (which needs every victim freed);
* ``truth_s``: how long each ground-truth label held for the (first) victim,
  in seconds of control steps: ``entrapped_truth`` (the formal criterion) and
  ``stuck_truth`` (the physical label, which holds through the wait with the
  wheels stopped), with the physical label's first and last step. Against
  ``time_to_free_s`` it shows what each label sees of the outage.

The summary's top-level figures are the (first) victim's; ``victims`` has the
same figures for each victim of the layout, with its rescuer (the rover freed
with it) and whether it was freed. The top-level ``rescuer`` is the rover freed
with the victim too, else the first to answer its SOS.

Times are simulated seconds (``infos["t_s"]`` at the end of the step in which
the event happened). Nothing here reads wall-clock time, so a record and its
summary are deterministic for a seed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from rescue_env.mission.observation import OBS_INDEX

#: Events of the environment shown on a timeline (collisions and retries are left out).
TIMELINE_EVENTS = (
    "entrapped",
    "sos_sent",
    "sos_received",
    "docked",
    "latched",
    "towing",
    "freed",
    "released",
    "resumed",
    "done",
    "line_broken",
    "latch_missed",
    "claw_slipped",
    "docking_missed",
    "tow_stalled",
    "hook_switched",
    "flipped",
    "failed",
)
#: Team (policy-side) events kept in the record: the rescuer reports its claw in the capture region.
TEAM_EVENTS = ("docked",)


@dataclass
class EpisodeRecord:
    """Everything recorded about one episode, per control step (arrays over steps, then agents)."""

    agents: tuple[str, ...]
    seed: int | None
    scenario: str
    victim: str | None
    hazard_xy: tuple[float, float] | None = None
    hazard_radius_m: float = 0.0
    victims: tuple[str, ...] = ()
    #: Every hazard's centre and radius (m), the first one's as ``hazard_xy`` and ``hazard_radius_m``.
    hazards: list[tuple[tuple[float, float], float]] = field(default_factory=list)
    t_s: list[float] = field(default_factory=list)
    est_pose: list[np.ndarray] = field(default_factory=list)
    true_pose: list[np.ndarray] = field(default_factory=list)
    odom_twist: list[np.ndarray] = field(default_factory=list)
    meas_twist: list[np.ndarray] = field(default_factory=list)
    p: list[np.ndarray] = field(default_factory=list)
    alarm: list[np.ndarray] = field(default_factory=list)
    truth: list[np.ndarray] = field(default_factory=list)
    #: The physical label, ``infos["stuck_truth"]``, per step and agent.
    stuck: list[np.ndarray] = field(default_factory=list)
    tow_force_n: list[np.ndarray] = field(default_factory=list)
    phase: list[tuple[str, ...]] = field(default_factory=list)
    role: list[tuple[str, ...]] = field(default_factory=list)
    events: list[dict] = field(default_factory=list)
    tow_segments: list[tuple[float, np.ndarray, np.ndarray]] = field(default_factory=list)
    terminated: bool = False
    truncated: bool = False
    failure_reason: str | None = None

    def series(self, name: str) -> np.ndarray:
        """A recorded per-step quantity as an array (steps, agents, ...)."""
        return np.asarray(getattr(self, name))


def run_episode(
    env,
    team,
    seed: int | None,
    options: dict | None = None,
    on_step: Callable[[object, int], None] | None = None,
    record_truth: bool = True,
    max_steps: int | None = None,
) -> EpisodeRecord:
    """Reset ``env`` with ``seed``, run ``team`` to the end, and return the record.

    ``team`` needs ``reset(known_map)``, ``act(observations)`` and an ``events``
    list of ``(agent, event)`` after each act (:class:`~agents.scripted.behaviours.team.ScriptedTeam`).
    ``on_step(env, step)`` is called after every step, and once after the reset
    with step 0 (to grab video frames). The rovers' true poses are read from the
    simulator for the summary and the plots (the team never sees them);
    ``record_truth`` also records the tow lines' end points. ``max_steps`` stops
    early (the record is then neither terminated nor truncated).
    """
    base = env.unwrapped
    observations, infos = env.reset(seed=seed, options=options)
    team.reset(base.known_map())
    layout = base.layout
    rec = EpisodeRecord(tuple(base.possible_agents), seed, layout.scenario, layout.victim)
    rec.victims = tuple(layout.victims)
    for placement in layout.hazards:
        xy = (float(placement.position_m[0]), float(placement.position_m[1]))
        # A hazard's obstacle on the map is the one at its position; its radius bounds it.
        radii = [
            ob.radius_m
            for ob in base.known_map()["obstacles"]
            if math.hypot(ob.center_m[0] - xy[0], ob.center_m[1] - xy[1]) < 1e-6
        ]
        rec.hazards.append((xy, float(max(radii, default=0.0))))
    if rec.hazards:
        rec.hazard_xy, rec.hazard_radius_m = rec.hazards[0]
    _record(rec, base, observations, infos)
    if on_step is not None:
        on_step(env, 0)
    step = 0
    while env.agents and (max_steps is None or step < max_steps):
        actions = team.act(observations)
        observations, _, terminations, truncations, infos = env.step(actions)
        step += 1
        t = _record(rec, base, observations, infos)
        for agent, event in getattr(team, "events", ()):
            if event in TEAM_EVENTS:
                rec.events.append({"t": t, "agent": agent, "event": event, "source": "team"})
        for agent, info in infos.items():
            for event in info["events"]:
                rec.events.append({"t": t, "agent": agent, "event": event, "source": "env"})
        if record_truth:
            for a, b, _ in base.tow_segments():
                rec.tow_segments.append((t, np.asarray(a), np.asarray(b)))
        if on_step is not None:
            on_step(env, step)
        if infos:
            rec.failure_reason = next(iter(infos.values()))["failure_reason"]
            rec.terminated = any(terminations.values())
            rec.truncated = any(truncations.values()) and not rec.terminated
    return rec


def _record(rec: EpisodeRecord, base, observations: dict, infos: dict) -> float:
    agents = rec.agents
    t = float(next(iter(infos.values()))["t_s"]) if infos else (rec.t_s[-1] if rec.t_s else 0.0)
    rec.t_s.append(t)
    n = len(agents)
    est = np.full((n, 3), np.nan)
    odom = np.full((n, 3), np.nan)
    meas = np.full((n, 3), np.nan)
    p = np.full((n, 3), np.nan)
    alarm = np.zeros(n, dtype=bool)
    truth = np.zeros(n, dtype=bool)
    stuck = np.zeros(n, dtype=bool)
    force = np.zeros(n)
    phase, role = [], []
    idx = OBS_INDEX
    for i, agent in enumerate(agents):
        info = infos.get(agent)
        o = observations.get(agent)
        if o is not None:
            est[i] = (o[idx["x_m"]], o[idx["y_m"]], math.atan2(o[idx["sin_yaw"]], o[idx["cos_yaw"]]))
            odom[i] = (o[idx["odom_vx_mps"]], o[idx["odom_vy_mps"]], o[idx["odom_wz_radps"]])
            meas[i] = (o[idx["meas_vx_mps"]], o[idx["meas_vy_mps"]], o[idx["meas_wz_radps"]])
            p[i] = (o[idx["p_diverged"]], o[idx["p_stationary"]], o[idx["p_entrapped"]])
        if info is not None:
            alarm[i] = info["alarm"]
            truth[i] = info["entrapped_truth"]
            stuck[i] = info.get("stuck_truth", False)
            force[i] = info["tow_force_n"]
            phase.append(info["phase"])
            role.append(info["role"])
        else:
            phase.append(rec.phase[-1][i] if rec.phase else "")
            role.append(rec.role[-1][i] if rec.role else "")
    rec.est_pose.append(est)
    rec.odom_twist.append(odom)
    rec.meas_twist.append(meas)
    rec.p.append(p)
    rec.alarm.append(alarm)
    rec.truth.append(truth)
    rec.stuck.append(stuck)
    rec.tow_force_n.append(force)
    rec.phase.append(tuple(phase))
    rec.role.append(tuple(role))
    true = np.zeros((n, 3))
    for i, rover in enumerate(base.rovers):
        pos, quat = rover.read_base()[:2]
        x, y, z, w = quat
        true[i] = (pos[0], pos[1], math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
    rec.true_pose.append(true)
    return t


# -- summary ------------------------------------------------------------------------------------


def first_event(rec: EpisodeRecord, agent: str, event: str, after_s: float = -math.inf) -> float | None:
    """Time of ``agent``'s first ``event`` at or after ``after_s``, or None."""
    for e in rec.events:
        if e["agent"] == agent and e["event"] == event and e["t"] >= after_s:
            return float(e["t"])
    return None


def victim_episodes(rec: EpisodeRecord, truth_window_s: float = 5.0) -> list[dict]:
    """One entry per rover taking the victim role: its SOS time, entrapment onset, and whether it was real."""
    t = np.asarray(rec.t_s)
    truth = np.asarray(rec.truth)
    true_pose = np.asarray(rec.true_pose)
    out = []
    for i, agent in enumerate(rec.agents):
        was_victim = False
        for k, roles in enumerate(rec.role):
            is_victim = roles[i] == "victim"
            if is_victim and not was_victim:
                t_sos = float(t[k])
                window = (t >= t_sos - truth_window_s - 1e-9) & (t <= t_sos + 1e-9)
                criterion = bool(truth[window, i].any())
                at_hazard = any(
                    math.hypot(true_pose[k, i, 0] - xy[0], true_pose[k, i, 1] - xy[1]) <= radius
                    for xy, radius in _hazards(rec)
                )
                onset = None
                for e in rec.events:
                    if e["agent"] == agent and e["event"] == "entrapped" and e["t"] <= t_sos + 1e-9:
                        onset = float(e["t"])
                if onset is None and criterion:
                    onset = float(t[window][np.flatnonzero(truth[window, i])[0]])
                early = onset is None and at_hazard
                if early:
                    onset = t_sos
                out.append(
                    {
                        "agent": agent,
                        "sos_t_s": t_sos,
                        "onset_t_s": onset,
                        "real": criterion or at_hazard,
                        "alarm_before_criterion": early,
                        "freed_t_s": first_event(rec, agent, "freed", t_sos),
                    }
                )
            was_victim = is_victim
    return out


def _hazards(rec: EpisodeRecord) -> list[tuple[tuple[float, float], float]]:
    """Every hazard of a record (a record filled by hand may give ``hazard_xy`` alone)."""
    if rec.hazards:
        return rec.hazards
    return [(rec.hazard_xy, rec.hazard_radius_m)] if rec.hazard_xy is not None else []


def victim_summaries(rec: EpisodeRecord, victims: list[dict]) -> list[dict]:
    """Per victim of the layout: onset, alarm, delay, time to free, its rescuer and whether it was freed.

    ``victims`` is :func:`victim_episodes` of ``rec``; a victim's figures come from its first real
    SOS. Its rescuer is the rover that was freed with it (``None`` before it is freed, or when it
    freed itself).
    """
    out = []
    for name in rec.victims or ((rec.victim,) if rec.victim is not None else ()):
        mine = next((v for v in victims if v["real"] and v["agent"] == name), None)
        row: dict = {"victim": name, "rescuer": None, "freed": False}
        row.update(dict.fromkeys(("entrapped_t_s", "alarm_t_s", "detection_delay_s", "time_to_free_s")))
        row["sos_to_free_s"] = None
        if mine is not None:
            onset, freed = mine["onset_t_s"], mine["freed_t_s"]
            row.update(entrapped_t_s=onset, alarm_t_s=mine["sos_t_s"], freed=freed is not None)
            if onset is not None:
                row["detection_delay_s"] = round(mine["sos_t_s"] - onset, 6)
            if freed is not None:
                row["sos_to_free_s"] = round(freed - mine["sos_t_s"], 6)
                if onset is not None:
                    row["time_to_free_s"] = round(freed - onset, 6)
                row["rescuer"] = next(
                    (
                        e["agent"]
                        for e in rec.events
                        if e["event"] == "freed" and e["agent"] != name and math.isclose(e["t"], freed)
                    ),
                    None,
                )
        out.append(row)
    return out


def truth_durations(rec: EpisodeRecord, agent: str | None) -> dict:
    """Seconds each ground-truth label held for ``agent``, and the physical label's first and last step."""
    out: dict = {
        "entrapped_truth": None,
        "stuck_truth": None,
        "stuck_first_t_s": None,
        "stuck_last_t_s": None,
    }
    if agent is None or len(rec.t_s) < 2:
        return out
    i = rec.agents.index(agent)
    t = np.asarray(rec.t_s)
    dt = float(np.median(np.diff(t)))
    out["entrapped_truth"] = round(float(np.count_nonzero(np.asarray(rec.truth)[:, i])) * dt, 6)
    if len(rec.stuck) != len(rec.t_s):  # a record filled by hand may lack the physical label
        return out
    stuck = np.asarray(rec.stuck, dtype=bool)[:, i]
    out["stuck_truth"] = round(float(np.count_nonzero(stuck)) * dt, 6)
    if stuck.any():
        steps = np.flatnonzero(stuck)
        out["stuck_first_t_s"], out["stuck_last_t_s"] = float(t[steps[0]]), float(t[steps[-1]])
    return out


def summarize(rec: EpisodeRecord, truth_window_s: float = 5.0) -> dict:
    """The JSON-ready summary of an episode (see the module docstring for every definition)."""
    final_phases = rec.phase[-1] if rec.phase else ()
    success = bool(rec.terminated and rec.failure_reason is None and all(p == "done" for p in final_phases))
    victims = victim_episodes(rec, truth_window_s)
    real = [v for v in victims if v["real"]]
    main = next((v for v in real if v["agent"] == rec.victim), real[0] if real else None)
    delay = ttf = sos_to_free = None
    if main is not None and main["onset_t_s"] is not None:
        delay = round(main["sos_t_s"] - main["onset_t_s"], 6)
        if main["freed_t_s"] is not None:
            ttf = round(main["freed_t_s"] - main["onset_t_s"], 6)
            sos_to_free = round(main["freed_t_s"] - main["sos_t_s"], 6)
    rescuer = None
    if main is not None:
        for e in rec.events:
            if e["event"] == "sos_received" and e["t"] >= main["sos_t_s"]:
                rescuer = e["agent"]
                break
    onset_any = None
    if rec.victim is not None:
        onset_any = first_event(rec, rec.victim, "entrapped")
    per_victim = victim_summaries(rec, victims)
    # The rover freed with the victim, when there is one: the first to answer may have handed the
    # rescue back (stuck on its way).
    freed_with = next(
        (v["rescuer"] for v in per_victim if main is not None and v["victim"] == main["agent"]), None
    )
    rescuer = freed_with if freed_with is not None else rescuer
    events = [
        {"t": round(e["t"], 6), "agent": e["agent"], "event": e["event"]}
        for e in rec.events
        if e["event"] in TIMELINE_EVENTS
    ]
    return {
        "success": success,
        "failure_reason": rec.failure_reason,
        "terminated": rec.terminated,
        "truncated": rec.truncated,
        "sim_time_s": round(rec.t_s[-1], 6) if rec.t_s else 0.0,
        "victim": rec.victim,
        "rescuer": rescuer,
        "entrapped_t_s": main["onset_t_s"] if main is not None else onset_any,
        "alarm_t_s": main["sos_t_s"] if main is not None else None,
        "detection_delay_s": delay,
        "alarm_before_criterion": bool(main["alarm_before_criterion"]) if main is not None else False,
        "time_to_free_s": ttf,
        "sos_to_free_s": sos_to_free,
        "truth_s": truth_durations(rec, rec.victim),
        "towed": any(e["event"] == "latched" for e in rec.events),
        "false_sos": sum(1 for v in victims if not v["real"]),
        "victims": per_victim,
        "victims_freed": sum(v["freed"] for v in per_victim),
        "events": events,
    }
