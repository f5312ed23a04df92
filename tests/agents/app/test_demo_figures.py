"""The demo's figures explain themselves: every marker and band is named, events are numbered apart."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from agents.app.demo_figures import _numbered_events, _spans_between
from rescue_env.data.plots import _figure_legend, _mark_truth_and_events, plot_detector_trace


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


def test_the_stuck_span_runs_from_entrapped_to_freed():
    assert _spans_between(SUMMARY, "rover_1", "entrapped", "freed", 10.0) == [(1.0, 6.0)]
    assert _spans_between(SUMMARY, "rover_0", "entrapped", "freed", 10.0) == []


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
