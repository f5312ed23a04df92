"""Detector speed: single-rover latency and batched throughput, beside a minimal numpy expression.

The "minimal expression" is the same math (features, log-likelihood ratios,
HMM prediction and Bayes update) written as the shortest plain numpy code,
without validation, preallocated buffers or read-only outputs; it is checked
against the detector before timing. Both are timed in the same run,
interleaved, and the best of several repeats is kept (the machine is shared).

Targets: single update <= 20 us; >= 10 M rover-updates/s at batch 100k and
within 1.5x of the minimal expression.

A second table says how well each detector works on synthetic episodes (the
paper-like experiment on flat and rocky noise, plus an hour of normal driving
of each, and an hour of driving through heavy slip), judged by
:func:`detector.evaluate`: detection delay of the SOS
(alarm hold 0.5 s included), misses within 5 s, false alarms per hour of
nominal driving, release delay after extrication, AUC and Brier score. A
last table shows what a noisier velocity reference does to the paper's model
and that a model fitted on such data (``detector.fit``) recovers.

    python benchmarks/bench_detector.py            # both tables
    python benchmarks/bench_detector.py --no-quality
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import timeit
from collections.abc import Callable

import numpy as np

from detector import (
    PAPER_MODEL,
    ROCKY_NOISE,
    AuthorsClampedDetector,
    AuthorsNodeDetector,
    CusumDetector,
    EntrapmentAlarm,
    EntrapmentModel,
    Episode,
    NaiveBayesEntrapmentDetector,
    Segment,
    SlipRatioDetector,
    StreamingDetector,
    TraceNoise,
    divergence_features,
    driving_trace,
    evaluate,
    fit_labelled,
    paper_like_trace,
    synthetic_trace,
)


class Minimal:
    """The detector's HMM math as plain numpy, with the detector's own constants."""

    def __init__(self, detector: NaiveBayesEntrapmentDetector, n: int) -> None:
        (self.r00, _), (_, self.r11) = detector.model.weight
        coefficients = detector.model.log_likelihood_ratio_coefficients()
        self.a, self.b, self.c = (coefficients[:, i, None] for i in range(3))
        t = detector.transition_matrices  # rows [D, M]; state 0 is the alarm state
        self.enter = t[:, 1, 0][:, None]
        self.keep = (t[:, 0, 0] - t[:, 1, 0])[:, None]
        self.p = np.repeat([[detector.prior_diverged], [detector.prior_stationary]], n, axis=1)

    def update(self, va: np.ndarray, wa: np.ndarray, vm: np.ndarray, wm: np.ndarray) -> np.ndarray:
        dv, dw = va - vm, wa - wm
        q2 = self.r00 * np.einsum("ij,ij->i", dv, dv) + self.r11 * np.einsum("ij,ij->i", dw, dw)
        f = np.sqrt(np.stack([q2, np.einsum("ij,ij->i", vm, vm)]))
        e = np.exp(np.clip((self.a * f + self.b) * f + self.c, -700.0, 700.0))
        prior = self.p * self.keep + self.enter
        self.p = e * prior / (e * prior + 1.0 - prior)
        return self.p[0] * self.p[1]


def _inputs(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """A mix of driving and stuck rovers (values do not change the cost, but keep it honest)."""
    va = np.zeros((n, 3))
    va[:, 0] = rng.choice([0.25, 0.42], n)
    vm = np.zeros((n, 3))
    vm[:, 0] = np.where(va[:, 0] > 0.3, 0.0, 0.25)
    va += rng.normal(0, 0.01, va.shape)
    vm += rng.normal(0, 0.007, vm.shape)
    return [va, rng.normal(0, 0.05, (n, 3)), vm, rng.normal(0, 0.05, (n, 3))]


def _best_of(functions: dict[str, Callable[[], object]], budget_s: float, repeats: int) -> dict[str, float]:
    """Seconds per call of each function: best of ``repeats``, interleaved."""
    calls = {}
    for name, fn in functions.items():
        fn()
        single = timeit.timeit(fn, number=1) or 1e-7
        calls[name] = max(1, int(budget_s / repeats / single))
    best = dict.fromkeys(functions, math.inf)
    for _ in range(repeats):
        for name, fn in functions.items():
            best[name] = min(best[name], timeit.timeit(fn, number=calls[name]) / calls[name])
    return best


def _check_minimal(rng: np.random.Generator) -> None:
    """The minimal expression is the same math as the detector (checked before either is timed)."""
    check = NaiveBayesEntrapmentDetector(PAPER_MODEL)
    minimal = Minimal(check, 64)
    for _ in range(50):
        x = _inputs(rng, 64)
        np.testing.assert_allclose(check.update(*x).p_entrapped, minimal.update(*x), rtol=1e-12, atol=1e-300)


def _single_rover_latency(rng: np.random.Generator, budget_s: float, repeats: int) -> None:
    """(3,) inputs: the call the environment makes for one rover."""
    single = NaiveBayesEntrapmentDetector(PAPER_MODEL)
    x1 = [a[0] for a in _inputs(rng, 1)]
    minimal1 = Minimal(single, 1)
    x1b = [a[None, :] for a in x1]
    t = _best_of(
        {"detector": lambda: single.update(*x1), "minimal": lambda: minimal1.update(*x1b)},
        budget_s,
        repeats,
    )
    print("\nsingle-rover update latency (us)")
    print(
        f"  detector {t['detector'] * 1e6:8.2f}   minimal numpy {t['minimal'] * 1e6:8.2f}   "
        f"ratio {t['detector'] / t['minimal']:.2f}   target <= 20 us: "
        f"{'PASS' if t['detector'] <= 20e-6 else 'FAIL'}"
    )


def _batched_throughput(rng: np.random.Generator, budget_s: float, repeats: int) -> None:
    print("\nbatched throughput (M rover-updates/s)")
    print(f"  {'batch':>7}  {'detector':>9}  {'minimal':>9}  {'det/min time':>12}")
    results = {}
    for n in (1, 1_000, 100_000):
        detector = NaiveBayesEntrapmentDetector(PAPER_MODEL)
        reference = Minimal(detector, n)
        x = _inputs(rng, n)
        t = _best_of(
            {"detector": lambda: detector.update(*x), "minimal": lambda: reference.update(*x)},  # noqa: B023
            budget_s,
            repeats,
        )
        results[n] = t
        print(
            f"  {n:>7}  {n / t['detector'] / 1e6:9.2f}  {n / t['minimal'] / 1e6:9.2f}  "
            f"{t['detector'] / t['minimal']:12.2f}"
        )
    big = results[100_000]
    rate = 100_000 / big["detector"]
    ratio = big["detector"] / big["minimal"]
    print(
        f"  batch 100k: {rate / 1e6:.1f} M/s (target >= 10: {'PASS' if rate >= 10e6 else 'FAIL'}), "
        f"{ratio:.2f}x the minimal expression's time (target <= 1.5: {'PASS' if ratio <= 1.5 else 'FAIL'})"
    )


def _environment_cost(rng: np.random.Generator, budget_s: float, repeats: int) -> None:
    """Two rovers, detector then alarm, per tick and per control step (10 ticks of the default
    fidelity, one window call each, as the env makes them)."""
    env_detector, alarm = NaiveBayesEntrapmentDetector(PAPER_MODEL), EntrapmentAlarm()
    x2 = _inputs(rng, 2)
    t = _best_of({"tick": lambda: alarm.update(env_detector.update(*x2))}, budget_s, repeats)
    print(f"\nenvironment tick, 2 rovers, detector + alarm: {t['tick'] * 1e6:.1f} us")
    window_detector, window_alarm = NaiveBayesEntrapmentDetector(PAPER_MODEL), EntrapmentAlarm()
    x10 = [np.stack([a] * 10) for a in x2]
    t10 = _best_of(
        {"window": lambda: window_alarm.update_window(window_detector.update_window(*x10))},
        budget_s,
        repeats,
    )
    print(
        f"environment control step, 10 ticks x 2 rovers as one window: {t10['window'] * 1e6:.1f} us "
        f"({t10['window'] / (10 * t['tick']):.2f}x the 10 single ticks)"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--budget", type=float, default=1.5, help="seconds of timing per function and size")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--no-quality", action="store_true", help="skip the detection-quality table")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)  # one stream through every section, in this order
    print(
        f"numpy {np.__version__}, {platform.python_implementation()} {platform.python_version()}, "
        f"{os.cpu_count()} CPUs, load {os.getloadavg()[0]:.2f}; best of {args.repeats}"
    )
    _check_minimal(rng)
    _single_rover_latency(rng, args.budget, args.repeats)
    _batched_throughput(rng, args.budget, args.repeats)
    _environment_cost(rng, args.budget, args.repeats)
    if not args.no_quality:
        quality()
    return 0


def _slippery(rng: np.random.Generator) -> dict[str, np.ndarray]:
    """3 minutes of driving with a 2 s heavy slip every 20 s: wheels at 0.6 m/s, body at 0.15."""
    segments = [Segment(1800, 0.25, 0.25), Segment(200, 0.6, 0.15)] * 9
    return synthetic_trace(rng, segments)


def _table(title: str, detectors: dict[str, StreamingDetector], episodes: list[Episode]) -> None:
    print(f"\n{title}")
    header = f"  {'detector':<17}{'missed':>7}{'SOS med':>9}{'p95':>7}{'max':>7}{'FA/h':>7}"
    print(header + f"{'release':>9}{'unrel.':>7}{'P<thr':>7}{'AUC':>7}{'Brier':>7}")

    def f(x: float, width: int = 7, digits: int = 2) -> str:
        return f"{x:{width}.{digits}f}" if math.isfinite(x) else f"{'-':>{width}}"

    for name, detector in detectors.items():
        r = evaluate(detector, episodes)
        d, rel, srel = r.detection_delay_s, r.release_delay_s, r.score_release_delay_s
        print(
            f"  {name:<17}{r.n_missed:>4}/{r.n_events:<2}{f(d.median, 9)}{f(d.p95)}{f(d.max)}"
            f"{f(r.false_alarms_per_hour, 7, 1)}{f(rel.median, 9)}{r.n_unreleased:>7}{f(srel.median)}"
            f"{f(r.auc, 7, 3)}{f(r.brier, 7, 4)}"
        )
    print(f"  ({r.n_events} entrapments, {r.nominal_hours:.2f} h of nominal time judged)")


def _fitted_model(rng: np.random.Generator, noise: TraceNoise) -> EntrapmentModel:
    """A model fitted on criterion-labelled training traces (separate seeds from the test episodes)."""
    q, speed, labels = [], [], []
    for _ in range(10):
        trace = paper_like_trace(rng, noise=noise)
        qq, ss = divergence_features(
            *(trace[k] for k in ("v_assumed", "w_assumed", "v_measured", "w_measured"))
        )
        q.append(qq)
        speed.append(ss)
        labels.append(trace["entrapped_truth"].astype(np.int8))
    label = np.concatenate(labels)
    return fit_labelled(np.concatenate(q), np.concatenate(speed), diverged=label, moving=1 - label).model


def quality() -> None:
    """Detection quality of every detector on the same synthetic episodes (see the module docstring)."""
    rng = np.random.default_rng(2024)
    episodes = [Episode.from_trace(paper_like_trace(rng), name=f"flat {i}") for i in range(20)]
    episodes += [
        Episode.from_trace(paper_like_trace(rng, noise=ROCKY_NOISE), name=f"rocky {i}") for i in range(20)
    ]
    # One rover-hour of each: 20 rovers x 3 minutes.
    episodes += [Episode.from_trace(driving_trace(rng, 18_000), name=f"drive {i}") for i in range(20)]
    episodes += [
        Episode.from_trace(driving_trace(rng, 18_000, noise=ROCKY_NOISE), name=f"rough {i}")
        for i in range(20)
    ]
    episodes += [Episode.from_trace(_slippery(rng), name=f"slip {i}") for i in range(20)]
    detectors: dict[str, StreamingDetector] = {
        "literal rule": NaiveBayesEntrapmentDetector(recursion="paper", probability_floor=0.0),
        "clamped rule": NaiveBayesEntrapmentDetector(recursion="paper"),
        "authors' node": AuthorsNodeDetector(),
        "authors' variant": AuthorsClampedDetector(),
        "MER slip 40%": SlipRatioDetector(),
        "CUSUM on Q": CusumDetector(),
        "HMM": NaiveBayesEntrapmentDetector(),
    }
    _table(
        "detection quality (synthetic): 40 paper-like entrapments (20 flat, 20 rocky), 1 h flat +\n"
        "1 h rocky driving, 1 h driving with a 2 s heavy slip every 20 s; the default (sim) model\n"
        "unless noted; authors' node = as deployed (10 Hz, planar features, their re-tuned model),\n"
        "authors' variant = the same model on the paper's features at 100 Hz; every row under the\n"
        "same alarm (its 0.5 s hold in the SOS delay); release = alarm down after extrication;\n"
        "P<thr = P(entrapped) back below 0.5",
        detectors,
        episodes,
    )
    # Sensitivity: a velocity reference 3x noisier than the paper's tracker (visual-odometry grade).
    noisy = TraceNoise(tracker_velocity_std_mps=0.02, tracker_angular_std_radps=0.03)
    test = [Episode.from_trace(paper_like_trace(rng, noise=noisy), name=f"noisy {i}") for i in range(20)]
    test += [
        Episode.from_trace(driving_trace(rng, 18_000, noise=noisy), name=f"noisy drive {i}")
        for i in range(20)
    ]
    _table(
        "sensitivity: velocity reference noise 0.02 m/s per axis (3x the paper's tracker),\n"
        "20 entrapments + 1 h of driving",
        {
            "HMM, sim": NaiveBayesEntrapmentDetector(),
            "HMM, fitted": NaiveBayesEntrapmentDetector(_fitted_model(rng, noisy)),
            "MER slip 40%": SlipRatioDetector(),
        },
        test,
    )


if __name__ == "__main__":
    raise SystemExit(main())
