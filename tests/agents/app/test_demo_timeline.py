"""The demo's timeline and summary text with one victim and with two."""

from __future__ import annotations

from pathlib import Path

from agents.app.demo import format_summary, format_timeline


def _summary(victims: list[dict]) -> dict:
    first = victims[0]
    events = []
    for v in victims:
        events += [
            {"t": v["entrapped_t_s"], "agent": v["victim"], "event": "entrapped"},
            {"t": v["alarm_t_s"], "agent": v["victim"], "event": "sos_sent"},
            {"t": v["alarm_t_s"] + 2.0, "agent": v["victim"], "event": "sos_sent"},
        ]
    return {
        "victim": first["victim"],
        "entrapped_t_s": first["entrapped_t_s"],
        "alarm_t_s": first["alarm_t_s"],
        "events": sorted(events, key=lambda e: e["t"]),
        "victims": victims,
        "scenario": {"kind": "high_centered", "terrain": "rocky", "seed": 0},
        "rescuer": victims[0]["rescuer"],
        "rescuer_policy": "scripted",
        "detector": {"name": "hmm", "model": "sim", "alarm_threshold": 0.9},
        "success": True,
        "failure_reason": None,
        "detection_delay_s": 0.3,
        "alarm_before_criterion": False,
        "sos_to_free_s": 40.0,
        "time_to_free_s": 40.3,
        "sim_time_s": 150.0,
        "truth_s": {"stuck_truth": 120.0, "entrapped_truth": 90.0},
        "_wall_s": 1.0,
        "outputs": {
            "video": None,
            "detector_figure": "d.png",
            "detector_alarm_figure": None,
            "trajectory_figure": "t.png",
        },
    }


def _victim(name: str, onset: float, alarm: float, rescuer: str | None, ttf: float | None) -> dict:
    return {
        "victim": name,
        "entrapped_t_s": onset,
        "alarm_t_s": alarm,
        "rescuer": rescuer,
        "freed": ttf is not None,
        "time_to_free_s": ttf,
    }


def test_each_victims_alarm_line_gives_its_own_detection_delay():
    summary = _summary(
        [_victim("rover_1", 13.8, 14.1, "rover_0", 40.3), _victim("rover_2", 16.9, 17.5, None, None)]
    )
    text = format_timeline(summary)
    assert "rover_1  alarm raised, SOS sent (t + 0.3 s after the entrapment)" in text
    assert "rover_2  alarm raised, SOS sent (t + 0.6 s after the entrapment)" in text
    assert text.count("SOS re-sent") == 2
    lines = format_summary(summary, Path("out")).splitlines()
    assert any("victim rover_1" in line and "freed" in line and "rescuer rover_0" in line for line in lines)
    assert any("victim rover_2" in line and "NOT freed" in line for line in lines)


def test_one_victim_has_no_per_victim_lines():
    summary = _summary([_victim("rover_1", 13.8, 14.1, "rover_0", 40.3)])
    assert "(t + 0.3 s after the entrapment)" in format_timeline(summary)
    assert not any(
        line.strip().startswith("victim ") for line in format_summary(summary, Path("o")).splitlines()
    )
