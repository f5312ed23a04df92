"""The deployed authors' node: step for step against a plain transcription of its loop, and its behaviour."""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pytest

from detector import AUTHORS_MODEL, PAPER_MODEL, paper_like_trace
from detector.authors_node import MOVING, NODE_STATUSES, SLIPPING, AuthorsNodeDetector


def _gauss(x, mean, var):
    return math.exp(-((x - mean) ** 2) / (2 * var)) / math.sqrt(2 * math.pi * var)


def node_as_written(trace, model=AUTHORS_MODEL, decay=0.95, window=16, stride=10, floor=1e-4):
    """The node's loop for one rover, scalar by scalar: at every ``stride``-th sample it reads the latest
    wheel and reference odometry, reduces them to (planar speed, yaw rate), smooths each stream with
    the decaying window, updates and clamps the two posteriors and latches the argmax status.
    Returns per tick (p_diverged, p_stopped, status name, filtered status name)."""
    p_d, p_m = [0.01, 0.99], [0.01, 0.99]  # (diverged, consistent), (moving, stopped)
    wheel, ref = deque(maxlen=window), deque(maxlen=window)
    last = "stopped"
    r = np.array(model.weight, dtype=float)
    out = []

    def smoothed(queue):
        n = len(queue)
        total, norm = 0, 0
        for age in range(n):
            total += queue[n - 1 - age] * decay**age
            norm += decay**age
        return total / norm

    def clamp_normalise(a, b):
        z = a + b
        return [min(max(a / z, floor), 1.0 - floor), min(max(b / z, floor), 1.0 - floor)]

    for k in range(0, len(trace["t"]), stride):
        va, wa, vm, wm = (trace[key][k] for key in ("v_assumed", "w_assumed", "v_measured", "w_measured"))
        wheel.append(np.array([np.linalg.norm(va[:2]), wa[2]]))
        ref.append(np.array([np.linalg.norm(vm[:2]), wm[2]]))
        x, y = smoothed(wheel), smoothed(ref)
        e = x - y
        feature = float(np.sqrt(e @ r @ e))
        p_d = clamp_normalise(
            _gauss(feature, model.diverged.mean, model.diverged.var) * p_d[0],
            _gauss(feature, 0, model.consistent.var) * 2 * p_d[1],
        )
        speed = float(y[0])
        p_m = clamp_normalise(
            _gauss(speed, model.moving.mean, model.moving.var) * p_m[0],
            _gauss(speed, 0, model.stopped.var) * 2 * p_m[1],
        )
        health = [p_d[0] * p_m[1], p_d[0] * p_m[0], p_d[1] * p_m[1], p_d[1] * p_m[0]]
        status = ("entrapped", "slipping", "stopped", "moving")[int(np.argmax(health))]
        if status != "stopped" or last != "entrapped":
            last = status
        out.append((p_d[0], p_m[1], status, last))
    return out


@pytest.mark.parametrize("model", [AUTHORS_MODEL, PAPER_MODEL])
def test_the_node_matches_its_loop_as_written_step_for_step(model):
    trace = paper_like_trace(np.random.default_rng(3))
    expected = node_as_written(trace, model=model)
    node = AuthorsNodeDetector(model=model, update_interval_s=0.01)
    got = []
    for k in range(len(trace["t"])):
        estimate = node.update(
            *(trace[key][k][None] for key in ("v_assumed", "w_assumed", "v_measured", "w_measured"))
        )
        if k % 10 == 0:
            latched = "entrapped" if estimate.latched[0] else None
            got.append(
                (estimate.p_diverged[0], estimate.p_stopped[0], NODE_STATUSES[estimate.status[0]], latched)
            )
    assert len(got) == len(expected) == 150
    for tick, ((pd, ps, status, latched), (pd_ref, ps_ref, status_ref, filtered)) in enumerate(
        zip(got, expected, strict=True)
    ):
        assert pd == pytest.approx(pd_ref, rel=1e-12, abs=1e-15), tick
        assert ps == pytest.approx(ps_ref, rel=1e-12, abs=1e-15), tick
        assert status == status_ref, tick
        assert (latched == "entrapped") == (filtered == "entrapped"), tick


def test_between_ticks_the_estimate_holds_and_batches_are_independent():
    trace = paper_like_trace(np.random.default_rng(1))
    keys = ("v_assumed", "w_assumed", "v_measured", "w_measured")
    single = AuthorsNodeDetector()
    batch = AuthorsNodeDetector()
    previous = None
    for k in range(60):
        one = single.update(*(trace[key][k][None] for key in keys))
        # Rover 1 sees the same trace; rover 0 a still rover: their outputs must not mix.
        still = [np.zeros((1, 3))] * 4
        both = batch.update(
            *(np.concatenate([s, trace[key][k][None]]) for s, key in zip(still, keys, strict=True))
        )
        assert both.p_diverged[1] == one.p_diverged[0]
        if k % 10:
            assert previous is not None and one.p_diverged[0] == previous.p_diverged[0]
        previous = one


def test_at_its_native_rate_the_node_misses_the_papers_short_entrapment():
    """A documented property of the node as deployed: 5 s high-centred in a 100 Hz trace."""
    trace = paper_like_trace(np.random.default_rng(0))
    node = AuthorsNodeDetector(update_interval_s=0.01)
    keys = ("v_assumed", "w_assumed", "v_measured", "w_measured")
    latched = [
        bool(node.update(*(trace[key][k][None] for key in keys)).latched[0]) for k in range(len(trace["t"]))
    ]
    assert not any(latched)


def _run_long_entrapment(model):
    trace = paper_like_trace(np.random.default_rng(0), stuck_steps=6000, free_steps=600)
    node = AuthorsNodeDetector(model=model, update_interval_s=0.01)
    keys = ("v_assumed", "w_assumed", "v_measured", "w_measured")
    latched, status = [], []
    for k in range(len(trace["t"])):
        estimate = node.update(*(trace[key][k][None] for key in keys))
        latched.append(bool(estimate.latched[0]))
        status.append(int(estimate.status[0]))
    return latched, status


def test_a_long_entrapment_latches_and_one_moving_tick_clears_it():
    latched, status = _run_long_entrapment(PAPER_MODEL)
    assert any(latched[600:6600]) and not any(latched[:600])
    first = next(k for k in range(6600, len(status)) if status[k] in (SLIPPING, MOVING))
    assert latched[first - 1] and not latched[first]


def test_with_its_retuned_model_the_node_reads_driving_as_stopped_and_never_releases():
    """The re-tuned stopped density is wider than the moving one at 0.25 m/s: the latch holds."""
    latched, status = _run_long_entrapment(AUTHORS_MODEL)
    assert any(latched[600:6600])
    assert all(latched[6700:]) and MOVING not in status[6700:]


def test_missing_reference_samples_keep_the_last_one_received():
    trace = paper_like_trace(np.random.default_rng(2))
    keys = ("v_assumed", "w_assumed", "v_measured", "w_measured")
    held, plain = AuthorsNodeDetector(), AuthorsNodeDetector()
    for k in range(40):
        sample = [trace[key][k][None] for key in keys]
        if 10 < k < 30:
            out = held.update(
                sample[0], sample[1], np.full((1, 3), np.nan), np.full((1, 3), np.nan), valid=[False]
            )
            ref = plain.update(
                sample[0], sample[1], trace["v_measured"][10][None], trace["w_measured"][10][None]
            )
        else:
            out, ref = held.update(*sample), plain.update(*sample)
        assert out.p_diverged[0] == ref.p_diverged[0]


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"node_rate_hz": 30.0}, "node_rate_hz"),
        ({"decay": 1.5}, "decay"),
        ({"window": 0}, "window"),
        ({"node_rate_hz": 200.0}, "node_rate_hz"),
    ],
)
def test_bad_settings_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        AuthorsNodeDetector(update_interval_s=0.01, **kwargs)


def test_non_finite_input_names_the_stream():
    node = AuthorsNodeDetector()
    z = np.zeros((1, 3))
    with pytest.raises(ValueError, match="v_assumed"):
        node.update(np.full((1, 3), np.nan), z, z, z)


def test_reset_restarts_the_selected_rovers_only():
    trace = paper_like_trace(np.random.default_rng(4))
    keys = ("v_assumed", "w_assumed", "v_measured", "w_measured")
    node, fresh = AuthorsNodeDetector(), AuthorsNodeDetector()
    for k in range(700, 800):
        both = node.update(*(np.repeat(trace[key][k][None], 2, axis=0) for key in keys))
    node.reset(rovers=[0])
    for k in range(800, 850):
        both = node.update(*(np.repeat(trace[key][k][None], 2, axis=0) for key in keys))
        alone = fresh.update(*(trace[key][k][None] for key in keys))
    assert both.p_diverged[0] == alone.p_diverged[0] and both.p_diverged[1] != alone.p_diverged[0]
    with pytest.raises(ValueError, match="does not index"):
        node.reset(rovers=[5])
