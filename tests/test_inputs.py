"""Misleading inputs (issue 16): each class gets a one-line error that says what is wrong.

Files tsctl reads (missing, a folder, unreadable, binary, truncated, corrupt); URDFs whose
moving links carry no usable inertia; runs too large or too long; names that would
write outside the results folder; SIGTERM; exit codes as ``docs/cli.md`` gives them.
"""

from __future__ import annotations

from pathlib import Path

import pytest

import tsctl
from tsctl.exceptions import URDFError

LINK = """  <link name="{name}">{inertial}</link>
"""
INERTIAL = """<inertial><origin xyz="0 0 -0.2"/><mass value="{mass}"/>
      <inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial>"""
JOINT = """  <joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>
    <origin xyz="0 0 -0.4"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
"""


def two_link(path: Path, fore: str) -> Path:
    """A 2-link pendulum whose second link has the ``<inertial>`` text ``fore``."""
    upper = INERTIAL.format(mass=1.0, ixx=0.01, iyy=0.01, izz=0.005)
    text = ('<?xml version="1.0"?>\n<robot name="two">\n' + LINK.format(name="base", inertial="")
            + LINK.format(name="upper", inertial=upper) + LINK.format(name="fore", inertial=fore)
            + JOINT.format(name="shoulder", parent="base", child="upper")
            + JOINT.format(name="elbow", parent="upper", child="fore") + "</robot>\n")
    path.write_text(text)
    return path


@pytest.mark.parametrize("case, fore, needle", [
    ("no inertial", "", "joint 'elbow' moves no inertia"),
    ("zero mass", INERTIAL.format(mass=0.0, ixx=0, iyy=0, izz=0),
     "joint 'elbow' moves no inertia"),
    ("degenerate", INERTIAL.format(mass=0.5, ixx=1.0, iyy=0.1, izz=0.1),
     "link 'fore' has a degenerate inertia tensor"),
])
def test_links_without_usable_inertia_fail_at_load(tmp_path: Path, case: str, fore: str,
                                                   needle: str) -> None:
    """A link of no, zero or degenerate inertia: a load-time error naming the link."""
    path = two_link(tmp_path / "two.urdf", fore)
    with pytest.raises(URDFError, match=needle) as caught:
        tsctl.load_robot(path)
    assert "'fore'" in str(caught.value) and "\n" not in str(caught.value)


def test_a_massless_link_locked_away_loads(tmp_path: Path) -> None:
    """Locking the joint of the massless link leaves a regular model."""
    path = two_link(tmp_path / "two.urdf", "")
    robot = tsctl.load_robot(path, joints=["shoulder"])
    assert robot.dof == 1
