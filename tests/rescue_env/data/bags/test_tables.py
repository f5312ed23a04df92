"""CSV logs in: headers with units, the column map, sources of each kind, and named errors."""

from __future__ import annotations

import numpy as np
import pytest

from rescue_env.data.bags.inputs import load_input
from rescue_env.data.bags.tables import parse_column_map
from tests.rescue_env.data.bags.bag_factory import SPEED_MPS, STUCK_S, write_rover_csv

MAP = [
    "t=time",
    "position_x=x",
    "position_y=y",
    "yaw=heading",
    "wheel_speed_fl=fl",
    "wheel_speed_fr=fr",
    "wheel_speed_rl=rl",
    "wheel_speed_rr=rr",
    "entrapped_truth=stuck",
]


def _check_drive(inp):
    moving = (inp.elapsed_s > 1.0) & (inp.elapsed_s < STUCK_S - 0.5)
    stuck = inp.elapsed_s > STUCK_S + 0.5
    np.testing.assert_allclose(inp.v_assumed[:, 0], SPEED_MPS, rtol=1e-9)
    np.testing.assert_allclose(inp.v_measured[moving, 0], SPEED_MPS, rtol=1e-6)
    np.testing.assert_allclose(inp.v_measured[moving, 1:], 0.0, atol=1e-6)
    np.testing.assert_allclose(inp.v_measured[stuck], 0.0, atol=1e-6)
    assert inp.label is not None and inp.label[stuck].all() and not inp.label[moving].any()


def test_units_in_the_header_are_converted(tmp_path):
    path = write_rover_csv(tmp_path / "trial.csv", units=True)
    inp = load_input(path, assumed="joints", measured="pose", columns=MAP)
    _check_drive(inp)
    assert inp.report["format"] == "csv" and inp.report["zero_filled_columns"] == [
        "steer_angle_fl",
        "steer_angle_fr",
        "position_z",
    ]


def test_units_given_with_the_column_map_are_converted(tmp_path):
    path = write_rover_csv(tmp_path / "trial.csv", units=False)
    units = {"t": "ms", "position_x": "mm", "position_y": "mm", "yaw": "deg"}
    columns = [f"{item}:{units[item.split('=')[0]]}" if item.split("=")[0] in units else item for item in MAP]
    columns = [c + ":rpm" if c.startswith("wheel_speed") else c for c in columns]
    _check_drive(load_input(path, assumed="joints", measured="pose", columns=columns))


def test_the_projects_csv_needs_no_options(tmp_path, synthetic_log):
    path = synthetic_log.to_csv(tmp_path / "log.csv")
    inp = load_input(path)
    np.testing.assert_array_equal(inp.v_assumed, synthetic_log.v_assumed)
    np.testing.assert_array_equal(inp.w_measured, synthetic_log.w_measured)
    np.testing.assert_array_equal(inp.label, synthetic_log.entrapped_truth.astype(np.int8))


def test_a_planar_twist_fills_the_missing_components_with_zeros(tmp_path):
    rows = ["t,va,wa,vm"] + [f"{k / 50},0.3,0.0,{0.3 if k < 100 else 0.0}" for k in range(300)]
    path = tmp_path / "planar.csv"
    path.write_text("\n".join(rows) + "\n")
    inp = load_input(path, columns=["v_assumed_x=va", "w_assumed_z=wa", "v_measured_x=vm"], rate_hz=50.0)
    assert "w_measured_z" in inp.report["zero_filled_columns"] and (inp.w_measured == 0).all()
    assert inp.label is None and inp.interval_s == 0.02


@pytest.mark.parametrize(
    "columns, fragment",
    [
        (["speed=x"], "unknown column name 'speed'"),
        (["t=clock"], "no column 'clock' (for --column t=...); columns: time, x"),
        (["t"], "expected NAME=COLUMN[:UNIT]"),
    ],
)
def test_bad_column_maps_are_named(tmp_path, columns, fragment):
    path = write_rover_csv(tmp_path / "trial.csv", units=False)
    with pytest.raises(ValueError) as error:
        load_input(path, assumed="joints", measured="pose", columns=columns)
    assert fragment in str(error.value)


def test_a_unit_of_the_wrong_dimension_is_named(tmp_path):
    path = write_rover_csv(tmp_path / "trial.csv", units=False)
    with pytest.raises(ValueError, match=r"column 'heading' is in mm \(length\), but yaw takes angle units"):
        load_input(path, assumed="joints", measured="pose", columns=[*MAP[:3], "yaw=heading:mm", *MAP[4:]])


def test_missing_sources_and_non_finite_cells_are_named(tmp_path):
    path = write_rover_csv(tmp_path / "trial.csv", units=True)
    with pytest.raises(ValueError, match=r"no column of v_assumed_\* or w_assumed_\*"):
        load_input(path, measured="pose", columns=MAP)
    text = path.read_text().splitlines()
    text[5] = text[5].replace(text[5].split(",")[1], "nan", 1)
    path.write_text("\n".join(text) + "\n")
    with pytest.raises(
        ValueError, match=r"column 'x' \(position_x\) is nan in data row 5: values must be finite"
    ):
        load_input(path, assumed="joints", measured="pose", columns=MAP)


def test_parse_column_map_keeps_colons_that_are_not_units():
    assert parse_column_map(["t=stamp:ms", "yaw=a:b"]) == {"t": ("stamp", "ms"), "yaw": ("a:b", None)}
