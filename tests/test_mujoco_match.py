"""Plant joints matched to the estimate's: by map, by name, by one common prefix."""

import pytest

pytest.importorskip("mujoco")

from tsctl.exceptions import JointError, PlantModelError  # noqa: E402
from tsctl.simulation.mujoco_engine.match import match_joints  # noqa: E402

HINGE, SLIDE, BALL = 3, 2, 1
REV = ("revolute",) * 3


def plant(*names, kind=HINGE):
    return {n: kind for n in names}


def test_by_name_with_others_welded_at_qpos0():
    """Same names match; the plant's other joints are welded at qpos0."""
    m = match_joints("p.xml", ("j1", "j2", "j3"), REV, {},
                     {**plant("j1", "j2", "j3"), "f": SLIDE}, {"f": 0.01})
    assert m.controlled == ("j1", "j2", "j3")
    assert m.welded == {"f": 0.01}
    assert m.prefix == ("", "")


@pytest.mark.parametrize("estimate, plant_names, prefix", [
    (("j1", "j2", "j3"), ("robot0_j1", "robot0_j2", "robot0_j3"), ("robot0_", "plant")),
    (("fr3_j1", "fr3_j2", "fr3_j3"), ("j1", "j2", "j3"), ("fr3_", "estimate")),
])
def test_one_common_prefix(estimate, plant_names, prefix):
    """A prefix on either side's names matches when it is the same for every joint."""
    m = match_joints("p.xml", estimate, REV, {}, plant(*plant_names), {})
    assert m.controlled == plant_names
    assert m.prefix == prefix


def test_locked_joints_follow_the_prefix_and_keep_their_value():
    """An estimate's locked joint found under the prefix is welded at the estimate's value."""
    m = match_joints("p.xml", ("j1", "j2"), REV[:2], {"f": 0.03},
                     {**plant("robot0_j1", "robot0_j2"), "robot0_f": SLIDE},
                     {"robot0_f": 0.0})
    assert m.welded == {"robot0_f": 0.03}


def test_explicit_map_wins_and_reaches_locked_joints():
    """plant_joints maps names no rule would, controlled and locked alike."""
    m = match_joints("p.xml", ("a", "b"), REV[:2], {"g": 0.02},
                     {**plant("left", "right"), "grip": SLIDE}, {"grip": 0.0},
                     {"a": "right", "b": "left", "g": "grip"})
    assert m.controlled == ("right", "left")
    assert m.welded == {"grip": 0.02}


def test_ball_and_free_joints_are_welded_at_qpos0():
    m = match_joints("p.xml", ("j1",), REV[:1], {}, {"base": 0, "j1": HINGE, "wrist": BALL}, {})
    assert m.welded == {"base": None, "wrist": None}


def test_unmatched_joint_names_file_and_joint():
    """A joint no rule finds is a one-line error naming the file and the joint."""
    with pytest.raises(PlantModelError, match=r"arm.xml has no joint for the estimate's "
                       r"joint 'j3'.*plant_joints = \{j3") as info:
        match_joints("arm.xml", ("j1", "j2", "j3"), REV, {}, plant("j1", "j2", "k3"), {})
    assert info.value.joint == "j3" and "\n" not in str(info.value)


def test_prefix_must_hold_for_every_joint():
    with pytest.raises(PlantModelError, match="'j2'"):
        match_joints("arm.xml", ("j1", "j2"), REV[:2], {}, plant("r_j1", "x_j2"), {})


def test_ambiguous_prefix_is_refused():
    with pytest.raises(PlantModelError, match="several prefixes"):
        match_joints("arm.xml", ("j1",), REV[:1], {}, plant("a_j1", "b_j1"), {})


def test_kind_must_agree():
    """A revolute joint must be a hinge, a prismatic one a slide."""
    with pytest.raises(PlantModelError, match="'j2'.*slide joint; a revolute joint needs a "
                       "hinge"):
        match_joints("arm.xml", ("j1", "j2"), REV[:2], {}, {"j1": HINGE, "j2": SLIDE}, {})


def test_bad_explicit_maps():
    with pytest.raises(PlantModelError, match="arm.xml has no joint 'nope'"):
        match_joints("arm.xml", ("j1",), REV[:1], {}, plant("j1"), {}, {"j1": "nope"})
    with pytest.raises(JointError, match="'zz' is not a joint of the estimate"):
        match_joints("arm.xml", ("j1",), REV[:1], {}, plant("j1"), {}, {"zz": "j1"})


def test_two_estimate_joints_on_one_plant_joint():
    with pytest.raises(PlantModelError, match="both 'j1' and 'j2'"):
        match_joints("arm.xml", ("j1", "j2"), REV[:2], {}, plant("j1", "j2"), {},
                     {"j2": "j1"})
