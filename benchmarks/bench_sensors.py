"""Cost of one sensor tick for 2 rovers: each sensor, all of them, and batched against per-rover calls.

Prints microseconds per call (best of repeated, interleaved runs) for the batched
sensors of two rovers driving on an arc, the share of the encoders' time spent
in the Ackermann forward kinematics, the same sensors run as two single-rover
instances (the ratio is what batching saves), and the log recorder's cost per
sample, and the encoders' and tracker's cost per tick when the env hands them a
control step's 10 ticks as one window. Run: ``.venv/bin/python benchmarks/bench_sensors.py``.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from rescue_env.data.logs import LogRecorder
from rescue_env.sim.kinematics import (
    AckermannGeometry,
    ackermann_steer_angles,
    ackermann_wheel_speeds,
    forward_kinematics,
)
from rescue_env.sim.sensors import (
    EncoderConfig,
    Encoders,
    GroundTruth,
    Tracker,
    TrackerConfig,
    VisualOdometry,
    VisualOdometryConfig,
)

GEOMETRY = AckermannGeometry(wheelbase_m=0.5, track_m=0.45, wheel_radius_m=0.13)
DT = 0.01
WINDOW_TICKS = 10  # the env's control step: one measure_window call per 10 sensor ticks

Data = dict[str, np.ndarray]  # per-tick inputs, leading axes (tick, rover); see trajectory()
Maker = Callable[[], Callable[[int], object]]  # builds a fresh sensor; returns its step(tick)
SensorMaker = Callable[[Data, int], Maker]  # a Maker for these inputs and this many rovers


def trajectory(n_rovers: int, n_ticks: int) -> Data:
    """Per-tick inputs of rovers on arcs: arrays with leading axes (tick, rover)."""
    t = DT * np.arange(1, n_ticks + 1)[:, None]
    speed = np.linspace(0.2, 0.3, n_rovers)
    curvature = np.linspace(-0.5, 0.5, n_rovers)
    yaw = speed * curvature * t
    zeros = np.zeros_like(yaw)
    position = np.stack([speed * t * np.cos(yaw), speed * t * np.sin(yaw), zeros + 0.2], axis=-1)
    quaternion = np.stack([zeros, zeros, np.sin(yaw / 2), np.cos(yaw / 2)], axis=-1)
    velocity = np.stack([speed * np.cos(yaw), speed * np.sin(yaw), zeros], axis=-1)
    spin = np.stack([zeros, zeros, zeros + speed * curvature], axis=-1)
    wheels = ackermann_wheel_speeds(speed, curvature, GEOMETRY)[None] * t[..., None]
    steer = np.broadcast_to(ackermann_steer_angles(curvature, GEOMETRY), (n_ticks, n_rovers, 2))
    return dict(
        t=t[:, 0],
        p=position,
        q=quaternion,
        v=velocity,
        w=spin,
        wheels=wheels,
        steer=np.ascontiguousarray(steer),
    )


def per_call_us(makers: list[Maker], n_ticks: int, repeats: int) -> list[float]:
    """Best of ``repeats`` fresh runs of the mean time per tick, for each maker (the least disturbed run).

    The makers' runs are interleaved, so a burst of load on the machine hits all of them alike.
    """
    runs: list[list[float]] = [[] for _ in makers]
    for _ in range(repeats):
        for out, make in zip(runs, makers, strict=True):
            step = make()
            start = time.perf_counter()
            for k in range(n_ticks):
                step(k)
            out.append((time.perf_counter() - start) / n_ticks * 1e6)
    return [min(r) for r in runs]


def encoders(data: Data, n: int) -> Maker:
    def make():
        sensor = Encoders(EncoderConfig(), GEOMETRY, n, np.random.default_rng(0))
        sensor.reset(0.0, np.zeros((n, 4)), data["steer"][0])
        return lambda k: sensor.measure(data["t"][k], data["wheels"][k], data["steer"][k])

    return make


def reference_maker(kind: type[Tracker] | type[VisualOdometry], config: object) -> SensorMaker:
    """Makers of a velocity reference of this kind and configuration, reset at the first pose."""

    def maker(data: Data, n: int) -> Maker:
        def make():
            sensor = kind(config, n, np.random.default_rng(0))
            sensor.reset(0.0, data["p"][0], data["q"][0])
            return lambda k: sensor.measure(data["t"][k], data["p"][k], data["q"][k])

        return make

    return maker


tracker = reference_maker(Tracker, TrackerConfig())
visual_odometry = reference_maker(VisualOdometry, VisualOdometryConfig())


def truth(data: Data, n: int) -> Maker:
    def make():
        sensor = GroundTruth(n)
        return lambda k: sensor.measure(data["p"][k], data["q"][k], data["v"][k], data["w"][k])

    return make


def all_sensors(data: Data, n: int) -> Maker:
    makers = [encoders(data, n), tracker(data, n), truth(data, n)]

    def make():
        steps = [m() for m in makers]

        def step(k):
            for s in steps:
                s(k)

        return step

    return make


def kinematics(data: Data) -> Maker:
    """Forward kinematics of the wheel speeds alone: the share of the encoders' tick it costs."""

    def make():
        speeds = np.diff(data["wheels"], axis=0, prepend=0.0) / DT
        return lambda k: forward_kinematics(speeds[k], data["steer"][k], GEOMETRY)

    return make


def recorder(data: Data, n_ticks: int) -> Maker:
    """The log recorder appending one sample of precomputed readings of two rovers."""

    def make():
        enc, ref, tru = encoders(data, 2)(), tracker(data, 2)(), truth(data, 2)()
        readings = [(enc(k), ref(k), tru(k)) for k in range(n_ticks)]
        log = LogRecorder(2, capacity=n_ticks)
        commands = np.zeros(2)
        flags = np.zeros(2, dtype=bool)
        log.clear()
        return lambda k: log.append_readings(
            data["t"][k], *readings[k], throttle=commands, steer=commands, entrapped_truth=flags
        )

    return make


def windowed(kind: str, data: Data) -> Maker:
    """The env's way: one measure_window call per control step of WINDOW_TICKS ticks."""

    def make():
        if kind == "encoders":
            sensor = Encoders(EncoderConfig(), GEOMETRY, 2, np.random.default_rng(0))
            sensor.reset(0.0, np.zeros((2, 4)), data["steer"][0])
            inputs = (data["wheels"], data["steer"])
        else:
            sensor = Tracker(TrackerConfig(), 2, np.random.default_rng(0))
            sensor.reset(0.0, data["p"][0], data["q"][0])
            inputs = (data["p"], data["q"])

        def step(k):
            # One call per window: tick k completes a window when k + 1 is a multiple of it.
            if (k + 1) % WINDOW_TICKS == 0:
                lo = k + 1 - WINDOW_TICKS
                sensor.measure_window(data["t"][lo : k + 1], *(a[lo : k + 1] for a in inputs))

        return step

    return make


SENSORS: tuple[tuple[str, SensorMaker], ...] = (
    ("Encoders (incl. forward kinematics)", encoders),
    ("Tracker", tracker),
    ("VisualOdometry (20 Hz, called at 100 Hz)", visual_odometry),
    ("GroundTruth", truth),
    ("Encoders + Tracker + GroundTruth", all_sensors),
)


def batched_against_singles(data: Data, n_ticks: int, repeats: int) -> list[tuple[str, float, float]]:
    """(name, us per tick batched over two rovers, us per tick of two single-rover sensors) per sensor."""
    singles = [{k: (v if k == "t" else v[:, i : i + 1]) for k, v in data.items()} for i in range(2)]
    rows = []
    for name, maker in SENSORS:
        batched, *single = per_call_us([maker(data, 2)] + [maker(s, 1) for s in singles], n_ticks, repeats)
        rows.append((name, batched, sum(single)))
    return rows


def report(
    rows: list[tuple[str, float, float]],
    fk: float,
    append: float,
    window_us: list[float],
    n_ticks: int,
    repeats: int,
) -> None:
    print(f"sensor tick for 2 rovers, {n_ticks} ticks x {repeats} runs (best), microseconds per tick")
    print(f"{'':44s} {'batched':>9s} {'2 singles':>10s} {'singles/batched':>16s}")
    for name, batched, single in rows:
        print(f"{name:44s} {batched:9.1f} {single:10.1f} {single / batched:16.2f}")
    encoder_us = rows[0][1]
    print(f"forward_kinematics alone: {fk:.1f} us ({fk / encoder_us:.0%} of the encoders' tick)")
    print(f"LogRecorder.append_readings: {append:.1f} us per sample")
    print(f"windows of {WINDOW_TICKS} ticks (measure_window, as the env calls it), microseconds per tick:")
    for name, per_tick, row in zip(("Encoders", "Tracker"), window_us, rows[:2], strict=True):
        print(f"  {name:42s} {per_tick:9.1f}   ({row[1] / per_tick:.1f}x cheaper than tick by tick)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    n_ticks, repeats = args.ticks, args.repeats
    x = trajectory(2, n_ticks)
    rows = batched_against_singles(x, n_ticks, repeats)
    fk, append = per_call_us([kinematics(x), recorder(x, n_ticks)], n_ticks, repeats)
    window_us = per_call_us([windowed("encoders", x), windowed("tracker", x)], n_ticks, repeats)
    report(rows, fk, append, window_us, n_ticks, repeats)


if __name__ == "__main__":
    main()
