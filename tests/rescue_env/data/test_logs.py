"""The log schema, its files and the recorder."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import zipfile

import numpy as np
import pytest

import rescue_env.data.logs as logs_module
from rescue_env.data.logs import LOG_FIELDS, LogMetadata, LogRecorder, RoverLog, load_log
from rescue_env.sim.kinematics import AckermannGeometry
from rescue_env.sim.sensors import EncoderConfig, Encoders, GroundTruth, Tracker, TrackerConfig

CRITERION = {"eps0_mps": 0.04, "eps_ag_mps": 0.1, "eps_mg_mps": 0.1, "angular_scale_m": 1.0}


def metadata(**overrides) -> LogMetadata:
    base = dict(
        scenario="high_centered",
        seed=3,
        physics_rate_hz=200.0,
        sensor_rate_hz=100.0,
        control_rate_hz=10.0,
        criterion=CRITERION,
        extra={"hazard": {"kind": "ridge", "x_m": 2.5}, "notes": ["a", 1, None]},
    )
    base.update(overrides)
    return LogMetadata(**base)


def random_arrays(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    arrays = {}
    for f in LOG_FIELDS:
        shape = (n, *f.shape)
        if f.dtype is np.bool_:
            arrays[f.name] = rng.random(shape) < 0.3
        else:
            arrays[f.name] = rng.normal(size=shape) * 10.0 ** rng.integers(-12, 12, size=shape)
    arrays["t"] = np.arange(n) * 0.01 + 0.01
    # Values that text formats often get wrong: negative zero, subnormals, huge and tiny magnitudes.
    arrays["v_true"][0] = [-0.0, 5e-324, 1.7976931348623157e308]
    arrays["w_true"][0] = [1e-310, -2.2250738585072014e-308, 0.1 + 0.2]
    return arrays


def random_log(n: int = 50, seed: int = 0) -> RoverLog:
    return RoverLog(**random_arrays(n, seed), metadata=metadata())


# --------------------------------------------------------------------------- schema


def test_the_schema_has_the_required_keys_with_their_shapes():
    shapes = {f.name: f.shape for f in LOG_FIELDS}
    for key in ("v_assumed", "w_assumed", "v_measured", "w_measured", "v_true", "w_true", "position"):
        assert shapes[key] == (3,)
    assert shapes["wheel_speed"] == (4,) and shapes["steer_angle"] == (2,)
    for key in ("t", "throttle", "steer", "measured_valid", "entrapped_truth", "yaw"):
        assert shapes[key] == ()


def test_the_module_docstring_documents_every_field_with_its_unit():
    doc = logs_module.__doc__
    for f in LOG_FIELDS:
        line = next((row for row in doc.splitlines() if row.startswith(f"``{f.name}``")), None)
        assert line is not None, f.name
        assert f" {f.unit} " in line, (f.name, f.unit)


def test_a_log_reads_like_a_mapping_of_its_arrays():
    log = random_log()
    assert list(log.keys()) == [f.name for f in LOG_FIELDS]
    assert log["v_assumed"] is log.v_assumed and log["v_assumed"].shape == (50, 3)
    assert "metadata" not in log and "v_true" in log
    with pytest.raises(KeyError):
        log["nonsense"]
    assert dict(log.items())["yaw"] is log.yaw
    assert log.n_samples == 50


def test_the_detector_evaluation_reads_a_log_directly():
    from detector.evaluate import Episode

    log = random_log()
    episode = Episode.from_trace(log, name="sim")
    np.testing.assert_array_equal(episode.v_measured, log["v_measured"])
    np.testing.assert_array_equal(episode.label, log["entrapped_truth"].astype(np.int8))


def test_log_arrays_are_read_only_copies():
    arrays = random_arrays(10)
    log = RoverLog(**arrays, metadata=metadata())
    arrays["v_assumed"][:] = 99.0
    assert not np.any(log.v_assumed == 99.0)
    with pytest.raises(ValueError):
        log.v_assumed[0, 0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        log.t = np.zeros(10)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("v_assumed", np.zeros((10, 2)), "v_assumed must have shape"),
        ("wheel_speed", np.zeros((9, 4)), "wheel_speed must have shape"),
        ("throttle", np.zeros((10, 1)), "throttle must have shape"),
        ("w_true", np.full((10, 3), np.nan), "w_true must be finite.*sample 0"),
        ("yaw", np.r_[np.zeros(7), np.inf, 0, 0], "yaw must be finite.*sample 7"),
        ("measured_valid", np.full(10, 2), "measured_valid must be boolean"),
        ("entrapped_truth", np.full(10, 0.5), "entrapped_truth must be boolean"),
        ("steer", np.array(["a"] * 10), "steer must be real numbers"),
        ("t", np.r_[np.arange(5), 4, np.arange(6, 10)] * 0.01, "strictly increasing.*sample 5"),
        ("t", np.array(0.5), "t must have shape"),
    ],
)
def test_bad_arrays_are_rejected_naming_the_field(field, value, message):
    arrays = random_arrays(10)
    arrays[field] = value
    with pytest.raises(ValueError, match=message):
        RoverLog(**arrays, metadata=metadata())


def test_integer_flags_are_accepted_as_booleans():
    arrays = random_arrays(10)
    arrays["entrapped_truth"] = np.array([0, 1] * 5, dtype=np.int8)  # as detector.criteria returns them
    log = RoverLog(**arrays, metadata=metadata())
    assert log.entrapped_truth.dtype == np.bool_
    assert log.entrapped_truth.tolist() == [False, True] * 5


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"scenario": ""}, "scenario"),
        ({"seed": 1.5}, "seed"),
        ({"seed": True}, "seed"),
        ({"sensor_rate_hz": 0.0}, "sensor_rate_hz"),
        ({"physics_rate_hz": math.nan}, "physics_rate_hz"),
        ({"criterion": {}}, "criterion"),
        ({"criterion": {"eps0_mps": -0.1}}, "eps0_mps"),
        ({"extra": {"array": np.zeros(3)}}, "extra"),
        ({"extra": {"bad": math.nan}}, "extra"),
        ({"rover": 3}, "rover"),
    ],
)
def test_bad_metadata_is_rejected_naming_the_field(overrides, message):
    with pytest.raises(ValueError, match=message):
        metadata(**overrides)


def test_metadata_is_frozen_all_the_way_down():
    m = metadata()
    with pytest.raises(TypeError):
        m.criterion["eps0_mps"] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.seed = 4


def test_metadata_accepts_the_detectors_criterion_thresholds():
    from detector.criteria import CriterionThresholds

    m = metadata(criterion=dataclasses.asdict(CriterionThresholds()))
    assert m.criterion["eps_ag_mps"] == CriterionThresholds().eps_ag_mps


# --------------------------------------------------------------------------- files


@pytest.mark.parametrize("compress", [False, True])
def test_npz_round_trip_is_bit_exact(tmp_path, compress):
    log = random_log(200, seed=4)
    path = log.save_npz(tmp_path / "run.npz", compress=compress)
    loaded = load_log(path)
    assert loaded == log
    for key in log:
        assert loaded[key].dtype == log[key].dtype
        assert loaded[key].tobytes() == log[key].tobytes(), key
    assert loaded.metadata == log.metadata
    assert math.copysign(1.0, loaded["v_true"][0, 0]) == -1.0  # negative zero survived


def test_equal_logs_make_byte_identical_files(tmp_path):
    a = random_log(30, seed=1).save_npz(tmp_path / "a.npz")
    b = random_log(30, seed=1).save_npz(tmp_path / "b.npz")
    c = random_log(30, seed=2).save_npz(tmp_path / "c.npz")

    def digest(p):
        return hashlib.sha256(p.read_bytes()).hexdigest()

    assert digest(a) == digest(b) != digest(c)
    # No wall-clock time inside: files written at different times are identical too.
    with zipfile.ZipFile(a) as archive:
        assert {member.date_time for member in archive.infolist()} == {(1980, 1, 1, 0, 0, 0)}


def test_the_file_is_a_plain_npz_with_json_metadata(tmp_path):
    path = random_log(5).save_npz(tmp_path / "plain")  # no suffix added
    assert path.name == "plain" and path.exists()
    with np.load(path, allow_pickle=False) as data:
        meta = json.loads(str(data["metadata"]))
        assert meta["scenario"] == "high_centered" and meta["criterion"] == CRITERION
        assert meta["schema_version"] == logs_module.SCHEMA_VERSION
        assert data["v_true"].shape == (5, 3)


def test_loading_something_else_is_rejected(tmp_path):
    arrays = {k: v for k, v in random_arrays(5).items() if k != "yaw"}
    np.savez(tmp_path / "missing.npz", **arrays, metadata=np.array(json.dumps(metadata().to_dict())))
    with pytest.raises(ValueError, match="missing keys \\['yaw'\\]"):
        load_log(tmp_path / "missing.npz")
    wrong = metadata().to_dict() | {"schema_version": 99}
    np.savez(tmp_path / "version.npz", **random_arrays(5), metadata=np.array(json.dumps(wrong)))
    with pytest.raises(ValueError, match="schema_version"):
        load_log(tmp_path / "version.npz")
    np.savez(
        tmp_path / "extra.npz",
        **random_arrays(5),
        metadata=np.array(json.dumps(metadata().to_dict())),
        junk=np.zeros(1),
    )
    with pytest.raises(ValueError, match="unknown keys \\['junk'\\]"):
        load_log(tmp_path / "extra.npz")


# --------------------------------------------------------------------------- schema versions


def version_1_file(path, n: int = 5):
    """A file as schema version 1 wrote it: no stuck_truth, no stuck_criterion."""
    arrays = {k: v for k, v in random_arrays(n).items() if k != "stuck_truth"}
    meta = metadata().to_dict()
    meta["schema_version"] = 1
    del meta["stuck_criterion"]
    np.savez(path, **arrays, metadata=np.array(json.dumps(meta)))
    return arrays


def test_version_2_round_trips_both_labels(tmp_path):
    stuck = {"min_belly_load_fraction": 0.5, "progress_window_s": 0.5, "min_progress_m": 0.01}
    log = RoverLog(**random_arrays(30, seed=4), metadata=metadata(stuck_criterion=stuck))
    back = load_log(log.save_npz(tmp_path / "v2.npz"))
    assert back == log and back.stuck_truth is not None
    np.testing.assert_array_equal(back.stuck_truth, log.stuck_truth)
    assert dict(back.metadata.stuck_criterion) == stuck
    with np.load(tmp_path / "v2.npz") as data:
        assert json.loads(str(data["metadata"]))["schema_version"] == 2
    header = log.to_csv(tmp_path / "v2.csv").read_text().splitlines()[0].split(",")
    assert header.index("stuck_truth [bool]") == header.index("entrapped_truth [bool]") + 1


def test_a_version_1_file_still_loads_without_the_physical_label(tmp_path):
    arrays = version_1_file(tmp_path / "v1.npz")
    log = load_log(tmp_path / "v1.npz")
    assert log.stuck_truth is None and "stuck_truth" not in log
    assert list(log) == [f.name for f in LOG_FIELDS if f.name != "stuck_truth"]
    with pytest.raises(KeyError):
        log["stuck_truth"]
    np.testing.assert_array_equal(log.entrapped_truth, arrays["entrapped_truth"])
    assert dict(log.metadata.stuck_criterion) == {}
    # Saved again it is a version-2 file without the column, and reads back equal.
    assert load_log(log.save_npz(tmp_path / "again.npz")) == log
    assert "stuck_truth" not in log.to_csv(tmp_path / "v1.csv").read_text().splitlines()[0]


def test_unknown_versions_and_mixed_ones_are_refused(tmp_path):
    for version in (0, 3, "2", None):
        meta = metadata().to_dict() | {"schema_version": version}
        np.savez(tmp_path / "v.npz", **random_arrays(5), metadata=np.array(json.dumps(meta)))
        with pytest.raises(ValueError, match=f"schema_version {version!r}; this code reads versions 1, 2"):
            load_log(tmp_path / "v.npz")
    # A version-1 file cannot carry what version 2 added.
    meta = metadata().to_dict() | {"schema_version": 1}
    del meta["stuck_criterion"]
    np.savez(tmp_path / "mixed.npz", **random_arrays(5), metadata=np.array(json.dumps(meta)))
    with pytest.raises(ValueError, match="unknown keys \\['stuck_truth'\\]"):
        load_log(tmp_path / "mixed.npz")
    with pytest.raises(ValueError, match="stuck_criterion"):
        LogMetadata.from_dict(metadata().to_dict() | {"schema_version": 1})


def test_the_recorder_takes_the_physical_label_at_every_sample_or_none():
    rng = np.random.default_rng(3)
    recorder = LogRecorder(n_rovers=1)
    without = {k: v for k, v in sample(rng, 1).items() if k != "stuck_truth"}
    recorder.append(0.01, **without)
    assert recorder.to_log(metadata()).stuck_truth is None
    with pytest.raises(ValueError, match="stuck_truth must be given at every append or at none"):
        recorder.append(0.02, **without, stuck_truth=np.array([True]))
    recorder.clear()
    recorder.append(0.01, **without, stuck_truth=np.array([True]))
    np.testing.assert_array_equal(recorder.to_log(metadata()).stuck_truth, [True])


def test_csv_has_a_header_with_units_and_reads_back_exactly(tmp_path):
    log = random_log(40, seed=6)
    path = log.to_csv(tmp_path / "run.csv")
    header = path.read_text().splitlines()[0].split(",")
    assert header[:4] == ["t [s]", "v_assumed_x [m/s]", "v_assumed_y [m/s]", "v_assumed_z [m/s]"]
    assert "wheel_speed_rr [rad/s]" in header and "steer_angle_fl [rad]" in header
    assert "measured_valid [bool]" in header and "entrapped_truth [bool]" in header and "yaw [rad]" in header
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    assert data.shape == (40, len(header))
    column = 0
    for f in LOG_FIELDS:
        width = int(np.prod(f.shape, dtype=int))
        np.testing.assert_array_equal(
            data[:, column : column + width], log[f.name].reshape(40, -1).astype(float)
        )
        column += width
    assert column == len(header)


# --------------------------------------------------------------------------- recorder


def sample(rng: np.random.Generator, n_rovers: int) -> dict[str, np.ndarray]:
    out = {}
    for f in LOG_FIELDS[1:]:
        shape = (n_rovers, *f.shape)
        out[f.name] = rng.random(shape) < 0.5 if f.dtype is np.bool_ else rng.normal(size=shape)
    return out


def test_recorder_accumulates_beyond_its_capacity_and_splits_rovers():
    rng = np.random.default_rng(0)
    recorder = LogRecorder(n_rovers=2, capacity=4)
    samples = [sample(rng, 2) for _ in range(37)]
    for k, s in enumerate(samples):
        recorder.append(0.01 * (k + 1), **s)
    assert len(recorder) == 37
    logs = recorder.to_logs([metadata(rover="rover_0"), metadata(rover="rover_1")])
    for i, log in enumerate(logs):
        assert log.metadata.rover == f"rover_{i}"
        np.testing.assert_array_equal(log.t, 0.01 * np.arange(1, 38))
        for f in LOG_FIELDS[1:]:
            np.testing.assert_array_equal(log[f.name], np.stack([s[f.name][i] for s in samples]))


def test_recorder_logs_are_snapshots():
    rng = np.random.default_rng(1)
    recorder = LogRecorder(n_rovers=1, capacity=2)
    recorder.append(0.01, **sample(rng, 1))
    first = recorder.to_log(metadata())
    recorder.append(0.02, **sample(rng, 1))
    recorder.append(0.03, **sample(rng, 1))
    assert first.n_samples == 1 and recorder.to_log(metadata()).n_samples == 3
    recorder.clear()
    assert len(recorder) == 0


def test_recorder_rejects_bad_samples():
    rng = np.random.default_rng(2)
    recorder = LogRecorder(n_rovers=2)
    good = sample(rng, 2)
    with pytest.raises(ValueError, match="v_true must have shape \\(2, 3\\)"):
        recorder.append(0.01, **(good | {"v_true": np.zeros(3)}))
    with pytest.raises(ValueError, match="entrapped_truth must be boolean"):
        recorder.append(0.01, **(good | {"entrapped_truth": np.array([-1, 0], dtype=np.int8)}))
    recorder.append(0.01, **good)
    with pytest.raises(ValueError, match="t_s must increase"):
        recorder.append(0.01, **good)
    with pytest.raises(ValueError, match="t_s must be finite"):
        recorder.append(math.nan, **good)
    recorder.append(0.02, **(good | {"yaw": np.array([0.0, math.nan])}))
    with pytest.raises(ValueError, match="yaw must be finite.*sample 1"):
        recorder.to_log(metadata(), rover=1)
    with pytest.raises(ValueError, match="rover"):
        recorder.to_log(metadata(), rover=2)
    with pytest.raises(ValueError, match="no samples"):
        LogRecorder().to_log(metadata())
    with pytest.raises(ValueError, match="n_rovers"):
        LogRecorder(n_rovers=0)


def record_synthetic(seed: int) -> RoverLog:
    """Drive a rover on an arc through the real sensors and record it."""
    geometry = AckermannGeometry(0.5, 0.45, 0.13)
    rng = np.random.default_rng(seed)
    encoders = Encoders(EncoderConfig(), geometry, 1, rng)
    tracker = Tracker(TrackerConfig(dropout_probability=0.05), 1, rng)
    truth = GroundTruth(1)
    recorder = LogRecorder(1)
    speed, yaw_rate = 0.25, 0.1
    wheel = np.full((1, 4), speed / geometry.wheel_radius_m)
    for k in range(1, 301):
        t = 0.01 * k
        yaw = yaw_rate * t
        position = np.array([[math.sin(yaw) / 0.4, (1 - math.cos(yaw)) / 0.4, 0.2]])
        quaternion = np.array([[0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)]])
        velocity = np.array([[speed * math.cos(yaw), speed * math.sin(yaw), 0.0]])
        spin = np.array([[0.0, 0.0, yaw_rate]])
        recorder.append_readings(
            t,
            encoders.measure(t, wheel * t, np.full((1, 2), 0.05)),
            tracker.measure(t, position, quaternion),
            truth.measure(position, quaternion, velocity, spin),
            throttle=np.array([0.8]),
            steer=np.array([0.2]),
            entrapped_truth=np.array([False]),
        )
    return recorder.to_log(metadata(seed=seed, extra={}))


def test_recording_real_sensor_readings_is_deterministic_and_round_trips(tmp_path):
    a, b, c = record_synthetic(5), record_synthetic(5), record_synthetic(6)
    assert a == b and a != c
    assert not a.measured_valid.all()  # the dropouts made it into the log
    np.testing.assert_allclose(a.v_true[:, 0], 0.25, atol=1e-12)
    np.testing.assert_allclose(a.yaw, 0.1 * a.t, atol=1e-12)
    assert load_log(a.save_npz(tmp_path / "a.npz")) == a
    with zipfile.ZipFile(tmp_path / "a.npz") as archive:
        assert sorted(archive.namelist()) == sorted(f"{k}.npy" for k in [*a.keys(), "metadata"])
