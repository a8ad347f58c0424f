"""Every bad-URDF case raises URDFError naming the file and the problem."""

from __future__ import annotations

import pytest

from cosim.vehicle.dynamics import VehicleDynamics
from cosim.vehicle.errors import URDFError

LINK_OK = """<link name="base"><inertial><mass value="2"/>
<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>"""


def _write(tmp_path, body: str, name="bad.urdf"):
    p = tmp_path / name
    p.write_text(body)
    return p


@pytest.mark.parametrize(
    "body, message",
    [
        ("this is not xml <robot", "not XML"),
        ('<robot name="r"></robot>', "no <link>"),
        (
            '<robot name="r"><link name="a"><inertial><mass value="0"/>'
            '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link></robot>',
            "mass 0 kg",
        ),
        (
            '<robot name="r"><link name="a"><inertial><mass value="-1"/>'
            '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link></robot>',
            "mass -1 kg",
        ),
        (
            '<robot name="r"><link name="a"><inertial><mass value="1"/>'
            '<inertia ixx="1" ixy="2" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link></robot>',
            "not positive definite",
        ),
        (
            '<robot name="r"><link name="a"><inertial><mass value="1"/>'
            '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.5"/></inertial></link></robot>',
            "triangle",
        ),
        ('<robot name="r"><link name="a"/></robot>', "no mass"),
        (
            f'<robot name="r">{LINK_OK}<link name="arm"/><joint name="hinge" type="revolute">'
            '<parent link="base"/><child link="arm"/><axis xyz="0 0 1"/></joint></robot>',
            "'hinge' is of type 'revolute'",
        ),
        ('<!DOCTYPE r [<!ENTITY a "aaaa">]><robot name="r"/>', "DOCTYPE"),
        (
            f'<robot name="r">{LINK_OK}<joint name="j" type="fixed"><parent link="base"/>'
            '<child link="ghost"/></joint></robot>',
            "'ghost' is not defined",
        ),
        ('<robot name="r"><link name="a"><inertial><mass value="abc"/></inertial></link></robot>', "not 1 numbers"),
    ],
    ids=[
        "not-xml",
        "no-links",
        "zero-mass",
        "negative-mass",
        "not-pd",
        "triangle",
        "massless",
        "moving-joint",
        "doctype",
        "unknown-link",
        "bad-number",
    ],
)
def test_bad_urdf(tmp_path, body, message):
    path = _write(tmp_path, body)
    with pytest.raises(URDFError) as info:
        VehicleDynamics(path)
    assert str(path) in str(info.value)
    assert message in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(URDFError, match="no such file"):
        VehicleDynamics(tmp_path / "nope.urdf")


def test_minimal_good_urdf(tmp_path):
    d = VehicleDynamics(_write(tmp_path, f'<robot name="r">{LINK_OK}</robot>', "ok.urdf"))
    assert d.mass == 2.0
