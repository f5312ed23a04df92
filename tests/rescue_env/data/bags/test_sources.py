"""The SOURCE syntax: kinds, topics, keys, and the errors that name what is wrong."""

from __future__ import annotations

import pytest

from rescue_env.data.bags.sources import SourceSpec
from rescue_env.sim.rover_config import RoverConfig


def test_a_source_names_its_kind_topic_and_keys():
    spec = SourceSpec.parse("twist:/vicon/twist,frame=world,orientation=/vicon/pose,clock=bag", "--measured")
    assert (spec.kind, spec.topic, spec.frame, spec.orientation, spec.clock) == (
        "twist",
        "/vicon/twist",
        "world",
        "/vicon/pose",
        "bag",
    )
    assert spec.n_columns == 6 and spec.quaternion_column is None  # its orientation is another topic
    odom = SourceSpec.parse("odom:/odom,frame=world", "--assumed")
    assert odom.n_columns == 10 and odom.quaternion_column == 6
    pose = SourceSpec.parse("pose:/mocap,cutoff_hz=3", "--measured")
    assert pose.cutoff_hz == 3.0 and pose.quaternion_column == 3


def test_joint_names_and_geometry_are_keys():
    spec = SourceSpec.parse("joints:/js,wheels=a|b|c|d,steer=none,radius_m=0.2", "--assumed")
    assert spec.wheels == ("a", "b", "c", "d") and spec.steer == ()
    base = RoverConfig().geometry
    assert spec.geometry is not None
    assert spec.geometry.wheel_radius_m == 0.2 and spec.geometry.wheelbase_m == base.wheelbase_m


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("speed:/x", "unknown kind 'speed'"),
        ("odom", "name the topic"),
        ("odom:/o,rate=3", "unknown key 'rate=3' for kind odom"),
        ("odom:/o,frame=map", "frame must be one of body|world"),
        ("twist:/t,frame=world", "needs orientation=TOPIC"),
        ("joints:/j,wheels=a|b", "wheels needs 4 joint names"),
        ("pose:/p,cutoff_hz=-1", "cutoff_hz must be a positive number"),
    ],
)
def test_bad_sources_are_errors_naming_the_option_and_the_problem(text, fragment):
    with pytest.raises(ValueError) as error:
        SourceSpec.parse(text, "--assumed")
    assert fragment in str(error.value) and "--assumed" in str(error.value)


def test_a_csv_source_takes_no_topic():
    assert SourceSpec.parse("pose,cutoff_hz=2", "--measured", topic_required=False).topic is None
    with pytest.raises(ValueError, match="takes no topic"):
        SourceSpec.parse("pose:/p", "--measured", topic_required=False)
