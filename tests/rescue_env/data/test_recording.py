"""Scenarios recorded from physics: entrapment by the formal criterion, logs, determinism, the CLI.

The scenario logs come from ``scenario_logs.recorded`` (default physics, each
recorded once per process and shared with test_fitting.py).
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from agents.app.cli import main
from detector.criteria import CriterionThresholds, entrapment_truth
from detector.evaluate import events
from rescue_env.data.logs import load_log
from rescue_env.data.recording import (
    RecordingConfig,
    ScenarioSimulation,
    criterion_for,
    log_summary,
    record,
    record_paper_trace,
)
from rescue_env.data.scenarios import make_scenario
from rescue_env.sim.kinematics import ackermann_wheel_speeds
from rescue_env.sim.physics_config import PhysicsConfig
from rescue_env.sim.rover_config import RoverConfig
from rescue_env.sim.sensors import EncoderConfig, TrackerConfig, VisualOdometryConfig
from tests.rescue_env.data.scenario_logs import DURATION_S, SEEDS, recorded

ROVER = RoverConfig()
NOMINAL_WHEEL_RADPS = float(ackermann_wheel_speeds(ROVER.nominal_speed_mps, 0.0, ROVER.geometry)[0])
TAIL_S = 2.0  # the judged stretch at the end of a hazard recording


def tail(log, seconds: float = TAIL_S) -> np.ndarray:
    return log.t > log.t[-1] - seconds + 1e-9


def speed(array: np.ndarray) -> np.ndarray:
    return np.linalg.norm(array, axis=1)


# --------------------------------------------------------------------------- the four scenarios


@pytest.mark.parametrize("seed", SEEDS["high_centered"])
def test_high_centered_is_entrapped_with_the_wheels_spinning_and_the_body_still(seed):
    log = recorded("high_centered", seed)
    end = tail(log)
    # The formal criterion on ground truth holds almost throughout the last seconds...
    assert log.entrapped_truth[end].mean() > 0.9
    # ... one entrapment, from the landing on the ridge to the end of the recording.
    (onset, stop), *rest = events(log.entrapped_truth, log.t, merge_gap_s=1.0)
    assert not rest and log.t[stop - 1] > log.t[-1] - 0.5
    assert 6.0 < log.t[onset] < 10.0
    # The encoders see the wheels turning at the command (Ackermann speeds of 0.25 m/s)...
    assert log.wheel_speed[end].mean() == pytest.approx(NOMINAL_WHEEL_RADPS, rel=0.1)
    assert speed(log.v_assumed[end]).mean() == pytest.approx(ROVER.nominal_speed_mps, rel=0.1)
    # ... while the body creeps below 1 cm/s and goes nowhere.
    assert speed(log.v_true[end]).mean() < 0.01
    assert np.linalg.norm(log.position[end][-1] - log.position[end][0]) < 0.02


@pytest.mark.parametrize("seed", SEEDS["high_centered"])
def test_high_centered_starts_with_flat_driving_at_the_nominal_speed(seed):
    log = recorded("high_centered", seed)
    early = log.t < 6.0
    assert not log.entrapped_truth[early].any()
    cruising = (log.t > 2.0) & (log.t < 5.5)
    assert speed(log.v_true[cruising]).mean() == pytest.approx(ROVER.nominal_speed_mps, rel=0.1)
    assert speed(log.v_measured[cruising]).mean() == pytest.approx(ROVER.nominal_speed_mps, rel=0.1)


@pytest.mark.parametrize("seed", SEEDS["jiggling"])
def test_jiggling_is_entrapped_with_the_wheels_spinning_and_no_progress(seed):
    log = recorded("jiggling", seed)
    end = tail(log)
    assert log.entrapped_truth[end].mean() > 0.6  # it shuffles across eps0 now and then
    assert log.wheel_speed[end].mean() == pytest.approx(NOMINAL_WHEEL_RADPS, rel=0.1)
    assert speed(log.v_true[end]).mean() < 0.04
    assert np.linalg.norm(log.position[end][-1] - log.position[end][0]) < 0.05


def test_jiggling_shows_more_measured_motion_than_high_centered():
    noise = TrackerConfig().velocity_noise_std_mps()  # per axis, on a still rover

    def motion(log) -> tuple[float, float]:
        """RMS body speed over the tail: measured beyond the tracker's noise floor, and true."""
        end = tail(log)
        measured = float(np.mean(speed(log.v_measured[end]) ** 2)) - 3 * noise**2
        return float(np.sqrt(max(measured, 0.0))), float(np.sqrt(np.mean(speed(log.v_true[end]) ** 2)))

    stuck = [motion(recorded("high_centered", s)) for s in SEEDS["high_centered"]]
    shuffling = [motion(recorded("jiggling", s)) for s in SEEDS["jiggling"]]
    # The trapped rover's body shuffles on its wheels, the high-centred one sits on its belly.
    for k in (0, 1):
        assert np.median([m[k] for m in shuffling]) > 1.5 * np.median([m[k] for m in stuck])
        assert min(m[k] for m in shuffling) > max(m[k] for m in stuck)


@pytest.mark.parametrize("name", ["flat", "rocky"])
@pytest.mark.parametrize("index", [0, 1])
def test_flat_and_rocky_driving_is_never_entrapped(name, index):
    log = recorded(name, SEEDS[name][index])
    assert not log.entrapped_truth.any()
    driving = log.throttle > 0
    assert speed(log.v_true[driving & (log.t > 1.0)]).mean() > 0.8 * ROVER.nominal_speed_mps


@pytest.mark.parametrize("name", ["flat", "rocky"])
def test_the_driving_logs_include_stops_and_turns_both_ways(name):
    logs = [recorded(name, s) for s in SEEDS[name]]
    assert all((log.throttle == 0).sum() > 50 for log in logs)  # stop and restart transients
    steer = np.concatenate([log.steer for log in logs])
    assert steer.min() < -0.2 and steer.max() > 0.2


def test_rocky_driving_stays_on_the_heightfield_and_bumps_the_body():
    for seed in SEEDS["rocky"]:
        log = recorded("rocky", seed)
        ground = make_scenario("rocky", seed).terrain
        half = np.array(ground.size_m) / 2
        assert (np.abs(log.position[:, :2] - ground.center_m) < half - 1.0).all()
    rough = recorded("rocky", SEEDS["rocky"][0])
    smooth = recorded("flat", SEEDS["flat"][0])  # the same commands on flat ground
    np.testing.assert_array_equal(rough.steer, smooth.steer)
    rocking = lambda log: float(np.std(log.w_true[log.throttle > 0][:, :2]))  # noqa: E731
    # The lugged wheels alone rock the body about 0.05 rad/s on flat ground, and one rocky seed
    # rocks 1.8-3.3x that (seeds 0-3), so the claim is made on the seeds together.
    rough_rocking = np.mean([rocking(recorded("rocky", s)) for s in SEEDS["rocky"]])
    smooth_rocking = np.mean([rocking(recorded("flat", s)) for s in SEEDS["flat"]])
    assert rough_rocking > 1.5 * smooth_rocking
    assert np.ptp(rough.position[:, 2]) > 10 * np.ptp(smooth.position[:, 2])


# --------------------------------------------------------------------------- the log itself


def test_the_log_samples_at_the_sensor_rate_with_the_applied_commands():
    log = recorded("flat", SEEDS["flat"][0])
    n = round(DURATION_S["flat"] * 100)
    assert log.n_samples == n
    np.testing.assert_array_equal(log.t, np.arange(1, n + 1) / 100.0)
    profile = make_scenario("flat", SEEDS["flat"][0], DURATION_S["flat"]).profile
    # Commands change at the 10 Hz control ticks; sample k belongs to the period that started before it.
    for k in (0, 9, 10, 555, n - 1):
        control_t = np.floor((log.t[k] - 1e-9) * 10) / 10
        assert (log.throttle[k], log.steer[k]) == pytest.approx(profile.command_at(control_t))


def test_the_label_is_the_formal_criterion_with_the_tolerances_in_the_metadata():
    log = recorded("high_centered", SEEDS["high_centered"][0])
    meta = log.metadata
    assert (meta.scenario, meta.seed, meta.rover, meta.velocity_reference) == (
        "high_centered",
        SEEDS["high_centered"][0],
        "rover_0",
        "tracker",
    )
    assert (meta.physics_rate_hz, meta.sensor_rate_hz, meta.control_rate_hz) == (200.0, 100.0, 10.0)
    thresholds = CriterionThresholds(**meta.criterion)
    assert thresholds == criterion_for(ROVER)
    expected = entrapment_truth(log.v_assumed, log.w_assumed, log.v_true, log.w_true, thresholds)
    np.testing.assert_array_equal(log.entrapped_truth, expected.astype(bool))
    assert (
        meta.extra["scenario"]
        == make_scenario("high_centered", meta.seed, DURATION_S["high_centered"]).to_dict()
    )
    json.dumps(meta.to_dict(), allow_nan=False)


def test_the_criterion_scales_rotation_by_half_the_rover_length():
    assert criterion_for(ROVER).angular_scale_m == ROVER.body_length_m / 2
    assert criterion_for(dataclasses.replace(ROVER, body_length_m=1.0)).angular_scale_m == 0.5


def test_logs_round_trip_through_npz_bit_for_bit(tmp_path):
    log = recorded("jiggling", SEEDS["jiggling"][0])
    path = log.save_npz(tmp_path / "a.npz")
    assert load_log(path) == log
    again = log.save_npz(tmp_path / "b.npz")
    assert path.read_bytes() == again.read_bytes()


def test_the_paper_trace_is_flat_driving_then_high_centered():
    log = record_paper_trace(0)
    assert log.metadata.scenario == "high_centered"
    first = int(np.argmax(log.entrapped_truth))
    assert log.entrapped_truth.any() and log.t[first] > 6.0
    assert log.entrapped_truth[tail(log, 4.0)].mean() > 0.9
    summary = log_summary(log)
    assert summary["tail_true_speed_mps"] < 0.01 < 0.2 < summary["tail_assumed_speed_mps"]


# --------------------------------------------------------------------------- determinism

FAST = RecordingConfig.fast()


def test_the_same_seed_gives_a_bit_identical_log():
    a = record("high_centered", 2, 9.0, config=FAST)
    b = record("high_centered", 2, 9.0, config=FAST)
    assert a == b
    c = record("high_centered", 3, 9.0, config=FAST)
    assert not np.array_equal(a.v_measured, c.v_measured)


def test_two_simulations_interleaved_in_one_process_match_their_solo_runs():
    solo = [record("high_centered", 2, 6.0, config=FAST), record("jiggling", 1, 6.0, config=FAST)]
    with ScenarioSimulation(config=FAST) as first, ScenarioSimulation(config=FAST) as second:
        first.reset(make_scenario("high_centered", 2, 6.0, rover=FAST.rover))
        second.reset(make_scenario("jiggling", 1, 6.0, rover=FAST.rover))
        for _ in range(60):
            first.step()
            second.step()
        assert first.log() == solo[0]
        assert second.log() == solo[1]


def test_a_reused_simulation_replays_a_seed_whatever_ran_before():
    fresh = record("rocky", 4, 3.0, config=FAST)
    with ScenarioSimulation(config=FAST) as world:
        record("flat", 1, 2.0, simulation=world)
        record("rocky", 5, 2.0, simulation=world)  # another ground: rebuilt
        assert record("rocky", 4, 3.0, simulation=world) == fresh
        # Same ground and start again: the settled snapshot is restored, twice.
        assert record("rocky", 4, 3.0, simulation=world) == fresh
        assert record("rocky", 4, 3.0, simulation=world) == fresh


def test_several_rovers_drive_side_by_side_with_their_own_logs():
    with ScenarioSimulation(2, FAST) as world:
        instance = make_scenario("rocky", 0, 2.0, rover=FAST.rover)
        world.reset(instance)
        world.run(2.0)
        logs = world.logs()
    assert [log.metadata.rover for log in logs] == ["rover_0", "rover_1"]
    lanes = [log.position[0, :2] for log in logs]
    assert np.linalg.norm(lanes[1] - lanes[0]) == pytest.approx(2.5, abs=0.1)
    assert not np.array_equal(logs[0].v_measured, logs[1].v_measured)  # each rover its own noise
    assert all(log.n_samples == 200 for log in logs)


def test_visual_odometry_can_be_the_velocity_reference():
    config = RecordingConfig.fast(reference=VisualOdometryConfig(failure_probability=0.2))
    log = record("flat", 0, 3.0, config=config)
    assert log.metadata.velocity_reference == "visual_odometry"
    assert not log.measured_valid.all() and log.measured_valid.any()


# --------------------------------------------------------------------------- the command line


def test_cli_record_writes_the_npz_and_the_csv(tmp_path, capsys):
    out, csv = tmp_path / "runs" / "flat.npz", tmp_path / "flat.csv"
    argv = [
        "record",
        "--scenario",
        "flat",
        "--seed",
        "1",
        "--duration",
        "1.5",
        "--out",
        str(out),
        "--csv",
        str(csv),
    ]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "flat" in printed and str(out) in printed and str(csv) in printed
    log = load_log(out)
    assert log == record("flat", 1, 1.5)
    lines = csv.read_text().splitlines()
    assert len(lines) == 1 + log.n_samples
    assert lines[0].startswith("t [s],v_assumed_x [m/s]")
    assert float(lines[-1].split(",")[0]) == pytest.approx(1.5)


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: RecordingConfig(sensor_rate_hz=150.0), "sensor_rate_hz"),
        (
            lambda: RecordingConfig(
                control_rate_hz=40.0, sensor_rate_hz=25.0, encoder=EncoderConfig(rate_hz=25.0)
            ),
            "control_rate_hz",
        ),
        (lambda: RecordingConfig(encoder=EncoderConfig(rate_hz=50.0)), "encoder.rate_hz"),
        (lambda: RecordingConfig(reference=VisualOdometryConfig(rate_hz=200.0)), "reference.rate_hz"),
        (lambda: RecordingConfig(settle_s=-1.0), "settle_s"),
        (lambda: RecordingConfig(settle_s=float("nan")), "settle_s"),
        (lambda: RecordingConfig(physics=PhysicsConfig(rate_hz=250.0)), "sensor_rate_hz"),
        (lambda: RecordingConfig(rover="big"), "rover"),
        (lambda: ScenarioSimulation(0), "n_rovers"),
        (lambda: ScenarioSimulation(config="fast"), "config"),
        (lambda: record("quicksand", 0), "scenario"),
        (lambda: record("flat", -2), "seed"),
        (lambda: record("flat", 0, float("inf")), "duration_s"),
    ],
)
def test_bad_configuration_is_rejected_with_a_clear_error(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_bad_use_of_a_simulation_is_rejected():
    with ScenarioSimulation(config=FAST) as world:
        with pytest.raises(RuntimeError, match="reset"):
            world.step()
        with pytest.raises(ValueError, match="nothing recorded"):
            world.log()
        with pytest.raises(ValueError, match="ScenarioInstance"):
            world.reset("flat")
        world.reset(make_scenario("flat", 0, 1.0, rover=FAST.rover))
        with pytest.raises(ValueError, match="shape"):
            world.step(np.zeros((2, 2)))
        with pytest.raises(ValueError, match="throttle"):
            world.step([[float("nan"), 0.0]])
        world.step([[2.0, -3.0]])  # out of range: clipped, as Rover.command documents
        log = world.log()
        assert (log.throttle[-1], log.steer[-1]) == (1.0, -1.0)
    with ScenarioSimulation(2, FAST) as pair, pytest.raises(ValueError, match="one rover"):
        record("flat", 0, 1.0, simulation=pair)


# --------------------------------------------------------------------------- many seeds (slow)
# ``rover-rescue detect fit`` covers more: 16 seeds of each scenario with its defaults.

MANY_SEEDS = tuple(range(100, 120))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["high_centered", "jiggling"])
def test_hazards_entrap_by_the_criterion_in_at_least_95_percent_of_seeds(name):
    failures = []
    for seed in MANY_SEEDS:
        log = record(name, seed, DURATION_S[name])
        end = tail(log)
        if not (
            log.entrapped_truth[end].mean() > 0.6
            and log.wheel_speed[end].mean() == pytest.approx(NOMINAL_WHEEL_RADPS, rel=0.1)
            and np.linalg.norm(log.position[end][-1] - log.position[end][0]) < 0.05
        ):
            failures.append(seed)
    assert len(failures) <= 0.05 * len(MANY_SEEDS), failures


@pytest.mark.slow
@pytest.mark.parametrize("name", ["flat", "rocky"])
def test_driving_is_never_entrapped_over_many_seeds(name):
    entrapped = [
        seed for seed in MANY_SEEDS[:6] if record(name, seed, DURATION_S[name]).entrapped_truth.any()
    ]
    assert not entrapped


@pytest.mark.parametrize("speed_mps, reverse", [(0.1, False), (0.2, True)])
def test_record_drives_at_the_commanded_speed_and_direction(speed_mps, reverse):
    from rescue_env.data.recording import record
    from rescue_env.data.scenarios import Drive

    log = record("flat", 3, 6.0, drive=Drive(speed_mps=speed_mps, reverse=reverse))
    # The opening straight (2 s), after a second of spin-up: body-frame forward speed.
    window = (log.t > 1.0) & (log.t < 2.0)
    forward = float(np.median(log.v_true[window, 0]))
    assert forward == pytest.approx(-speed_mps if reverse else speed_mps, rel=0.1)
