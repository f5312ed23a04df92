"""The demo's figures explain themselves: every marker and band is named, events are numbered apart."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from agents.app.demo_figures import _label_spans, _numbered_events, detector_figure
from agents.scripted.episode import EpisodeRecord, summarize
from rescue_env.data.plots import _figure_legend, _mark_truth_and_events, plot_detector_trace
from rescue_env.mission.config import MissionConfig


@dataclass
class _Record:
    agents: tuple[str, ...] = ("rover_0", "rover_1")
    t_s: list[float] = field(default_factory=lambda: [0.1 * k for k in range(100)])

    def series(self, name: str) -> np.ndarray:
        assert name == "true_pose"
        poses = np.zeros((100, 2, 3))
        poses[:, 0, 0] = np.linspace(0.0, 5.0, 100)  # rover_0 drives along x
        poses[:, 1] = (2.0, 1.0, 0.0)  # rover_1 is stuck in one place
        return poses


SUMMARY = {
    "victim": "rover_1",
    "events": [
        {"t": 1.0, "agent": "rover_1", "event": "entrapped"},
        {"t": 1.2, "agent": "rover_1", "event": "sos_sent"},
        {"t": 1.3, "agent": "rover_0", "event": "sos_received"},
        {"t": 6.0, "agent": "rover_1", "event": "freed"},
        {"t": 8.0, "agent": "rover_0", "event": "done"},
        {"t": 8.0, "agent": "rover_0", "event": "collision"},  # not a numbered event
    ],
}


def test_one_rovers_events_in_one_place_share_a_number():
    events = _numbered_events(_Record(), SUMMARY, _Record().series("true_pose"))
    texts = [text for _, _, text in events]
    assert len(events) == 3
    assert texts[0] == "rover_1: entrapped 1.0\u00a0s, sos sent 1.2\u00a0s, freed 6.0\u00a0s"
    assert texts[1].startswith("rover_0: sos received") and texts[2].startswith("rover_0: done 8.0")
    assert [i for i, _, _ in events] == [1, 0, 0]


def test_label_spans_end_a_step_after_their_last_step():
    t = np.arange(10) * 0.1
    label = np.array([0, 1, 1, 0, 0, 0, 1, 1, 1, 1], dtype=bool)
    assert np.allclose(_label_spans(t, label), [(0.1, 0.3), (0.6, 1.0)])
    assert _label_spans(t, np.zeros(10, dtype=bool)) == []


def waiting_victim_record() -> EpisodeRecord:
    """rover_1 drives onto a hazard at 2 s and stops its wheels after its SOS at 2.3 s; the physical label
    holds from 2.4 s to 6.8 s, not from the mission's entrapped event (2.0 s) to its freed event (7.0 s)."""
    rec = EpisodeRecord(("rover_0", "rover_1"), 0, "high_centered", "rover_1")
    for k in range(100):
        t = round(0.1 * (k + 1), 6)
        stuck_now = 2.4 <= t < 6.8
        wheels = 0.25 if t < 2.3 or t >= 7.0 else 0.0
        body = 0.0 if stuck_now else 0.25
        rec.t_s.append(t)
        rec.odom_twist.append(np.array([[0.25, 0.0, 0.0], [wheels, 0.0, 0.0]]))
        rec.meas_twist.append(np.array([[0.25, 0.0, 0.0], [body, 0.0, 0.0]]))
        entrapped = 2.0 <= t < 2.3
        rec.p.append(np.array([[0.0, 0.0, 0.0], [0.0, 1.0 if stuck_now else 0.0, 1.0 if entrapped else 0.0]]))
        rec.alarm.append(np.array([False, 2.2 <= t < 7.0]))
        rec.truth.append(np.array([False, entrapped]))
        rec.stuck.append(np.array([False, stuck_now]))
        rec.role.append(("explorer", "victim" if 2.3 <= t < 7.0 else "explorer"))
        rec.phase.append(("explore", "explore"))
        rec.true_pose.append(np.zeros((2, 3)))
    for t, agent, event in (
        (2.0, "rover_1", "entrapped"),
        (2.3, "rover_1", "sos_sent"),
        (2.5, "rover_0", "sos_received"),
        (7.0, "rover_1", "freed"),
    ):
        rec.events.append({"t": t, "agent": agent, "event": event, "source": "env"})
    return rec


def test_the_demo_detector_figure_draws_the_physical_band_the_alarm_and_the_marks():
    rec = waiting_victim_record()
    summary = summarize(rec)
    assert summary["truth_s"]["stuck_truth"] == pytest.approx(4.4)
    assert summary["truth_s"]["entrapped_truth"] == pytest.approx(0.3)
    fig = detector_figure(rec, MissionConfig(), summary)
    axes = fig.axes[:5]
    for ax in axes:
        bands = [p for p in ax.patches if p.get_hatch() == "//"]
        assert len(bands) == 1  # the physical label, hatched on every panel
        start, width = bands[0].get_x(), bands[0].get_width()  # an axvspan: x in data units
        assert start == pytest.approx(2.4) and start + width == pytest.approx(6.8)
        marks = {
            round(float(line.get_xdata()[0]), 6)
            for line in ax.lines
            if len(set(line.get_xdata())) == 1 and len(line.get_xdata()) == 2
        }
        assert {2.3, 2.5, 7.0} <= marks  # SOS sent, SOS received, freed
    alarm = next(line for line in axes[4].lines if line.get_label().startswith("alarm (latched"))
    assert alarm.get_drawstyle() == "steps-post" and np.asarray(alarm.get_ydata()).max() == 1.0
    odometry = next(line for line in axes[1].lines if line.get_label().startswith("|v_a|"))
    assert np.asarray(odometry.get_ydata())[30:60].max() == 0.0  # the wheels stopped while it waits
    names = [text.get_text() for text in fig.legends[0].texts]
    assert any(name.startswith("stuck_truth: physically stuck") for name in names)
    assert any(name.startswith("freed (rover_1)") for name in names)


def test_the_detector_legend_names_every_band_and_marker():
    from matplotlib.figure import Figure

    fig = Figure(layout="constrained")
    axes = fig.subplots(2, 1)
    _mark_truth_and_events(
        axes,
        [(1.0, 1.2)],
        {"SOS sent (rover_1)": 1.2, "freed (rover_1)": 6.0},
        [(1.0, 6.0)],
        ("entrapped_truth: the formal criterion", "stuck: entrapped to freed"),
    )
    _figure_legend(fig, axes)
    names = [text.get_text() for text in fig.legends[0].texts]
    assert names == [
        "SOS sent (rover_1) (t = 1.2 s)",
        "freed (rover_1) (t = 6.0 s)",
        "entrapped_truth: the formal criterion",
        "stuck: entrapped to freed",
    ]


def test_the_detector_figure_takes_the_alarm_and_checks_its_shape(tmp_path):
    t = np.arange(50) * 0.1
    zeros = np.zeros(50)
    rows = {"p_diverged": zeros, "p_stationary": zeros, "p_entrapped": zeros}
    kwargs = {"q": zeros, "speed_mps": zeros, "series": {"onboard": rows}, "entrapped_truth": zeros > 0}
    path = plot_detector_trace(
        t, path=tmp_path / "d.png", alarm=t > 2.0, stuck_spans_s=[(1.0, 3.0)], markers={"SOS": 2.0}, **kwargs
    )
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="alarm"):
        plot_detector_trace(t, path=tmp_path / "e.png", alarm=np.zeros(3), **kwargs)
