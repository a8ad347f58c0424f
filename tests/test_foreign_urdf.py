"""Drone URDFs as other projects publish them: meshes, zero-mass frames, rotor joints, rotor models.

The suite writes URDFs of its own with the same features (so it stands alone) and reads the
published gym-pybullet-drones files from ``../shared/foreign-urdf`` where that folder exists.
"""

from __future__ import annotations

import base64
import hashlib
import json
import os
import re
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim.vehicle.dynamics import VehicleDynamics
from cosim.vehicle.errors import URDFError
from cosim.vehicle.urdf import RPM_TO_RAD_S, load_airframe

GYM = Path(__file__).resolve().parents[2] / "shared" / "foreign-urdf" / "gym-pybullet-drones"
JS = Path(__file__).parent / "js"
needs_gym = pytest.mark.skipif(not GYM.is_dir(), reason=f"the published drone URDFs are not here ({GYM})")


def _stl(path: Path) -> bytes:
    """A binary STL of one triangle."""
    data = b"\0" * 80 + struct.pack("<I", 1) + struct.pack("<12fH", 0, 0, 1, 0, 0, 0, 0.1, 0, 0, 0, 0.1, 0, 0)
    path.write_bytes(data)
    return data


def _prop(i: int, x: float, y: float, joint: str = "fixed") -> str:
    axis = '<axis xyz="0 0 1"/>' if joint != "fixed" else ""
    return f"""
  <link name="prop{i}_link">
    <inertial><origin xyz="{x} {y} 0"/><mass value="0"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
  </link>
  <joint name="prop{i}_joint" type="{joint}"><parent link="base_link"/><child link="prop{i}_link"/>{axis}</joint>"""


def _quad(tmp: Path, mesh: str, joint: str = "fixed", extra: str = "", props: bool = True) -> Path:
    """A 0.5 kg quadrotor in gym-pybullet-drones' form (mesh visual, massless propeller frames)."""
    p = tmp / "quad.urdf"
    corners = [(0.1, -0.1), (-0.1, -0.1), (-0.1, 0.1), (0.1, 0.1)]
    arms = "".join(_prop(i, x, y, joint) for i, (x, y) in enumerate(corners))
    properties = (
        (
            '<properties arm="0.14" kf="3.16e-10" km="7.94e-12" thrust2weight="2.5" max_speed_kmh="30" '
            'prop_radius="0.02"/>'
        )
        if props
        else ""
    )
    p.write_text(f"""<?xml version="1.0"?>
<!-- this file has no <!DOCTYPE ...> declaration, only a comment that mentions one -->
<robot name="quad">
  {properties}
  <link name="base_link">
    <inertial><mass value="0.5"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.003"/></inertial>
    <visual><geometry><mesh filename="{mesh}" scale="2 2 2"/></geometry></visual>
  </link>{arms}
  {extra}
</robot>
""")
    return p


@pytest.mark.parametrize("kind", ["relative", "file", "package"])
def test_mesh_paths_resolve(tmp_path, kind, monkeypatch):
    (tmp_path / "meshes").mkdir()
    data = _stl(tmp_path / "meshes" / "body.stl")
    if kind == "package":
        pkg = tmp_path / "ws" / "quad_description" / "meshes"
        pkg.mkdir(parents=True)
        _stl(pkg / "body.stl")
        monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "ws"))
    name = {
        "relative": "meshes/body.stl",
        "file": f"file://{tmp_path}/meshes/body.stl",
        "package": "package://quad_description/meshes/body.stl",
    }[kind]
    a = load_airframe(_quad(tmp_path, name))
    (mesh,) = [v for v in a.visuals if v.shape == "mesh"]
    assert mesh.media_type == "model/stl" and mesh.mesh.read_bytes() == data and mesh.size == (2.0, 2.0, 2.0)
    assert a.warnings == []


def _foxglove_read(log: Path, topics: list[str]) -> list[dict]:
    """The log's messages on ``topics`` as Foxglove's own readers decode them (tests/js/read_log.mjs)."""
    if shutil.which("node") is None or not (JS / "node_modules" / "@mcap" / "core").is_dir():
        pytest.fail(
            "node and tests/js/node_modules are needed: run the README's test command "
            "(it runs npm ci --prefix tests/js)"
        )
    r = subprocess.run(
        ["node", str(JS / "read_log.mjs"), str(log), ",".join(topics)], capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 0, r.stderr
    return [json.loads(line) for line in r.stdout.splitlines()]


def _data_urls(urdf: str) -> list[tuple[str, bytes]]:
    """(media type, bytes) of every mesh ``filename`` of a URDF that is a ``data:`` URL."""
    out = []
    for f in re.findall(r'filename="([^"]*)"', urdf):
        head, _, body = f.partition(",")
        assert head.startswith("data:") and head.endswith(";base64"), f[:60]
        out.append((head[len("data:") : -len(";base64")], base64.b64decode(body)))
    return out


def test_the_log_carries_the_meshes_as_foxglove_reads_them(tmp_path):
    """Scene (foxglove.ModelPrimitive with the bytes) and URDF layer (the mesh as a data: URL), one
    mesh found through platoon.mesh_path (a package:// path, no ROS_PACKAGE_PATH), one missing."""
    pkg = tmp_path / "ws" / "quad_description" / "meshes"
    pkg.mkdir(parents=True)
    data = _stl(pkg / "body.stl")
    urdf = _quad(
        tmp_path,
        "package://quad_description/meshes/body.stl",
        extra='<link name="cam"><visual><geometry><mesh filename="gone.obj"/></geometry></visual></link>'
        '<joint name="cam_joint" type="fixed"><parent link="base_link"/><child link="cam"/></joint>',
    )
    env = {k: v for k, v in os.environ.items() if k not in ("ROS_PACKAGE_PATH", "AMENT_PREFIX_PATH")}
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "cosim.platoon.cli",
            "run",
            "paper",
            "--quiet",
            "--set",
            f"platoon.vehicle={urdf.name}",
            "--set",
            "platoon.mesh_path=ws",
            "--set",
            "run.t_stop=0.01",
            "-o",
            "q.mcap",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=env,
    )
    assert r.returncode == 0, r.stderr
    msgs = _foxglove_read(tmp_path / "q.mcap", ["/airframes", "/uav1/robot_description", "/uav5/robot_description"])
    scene = [m for m in msgs if m["topic"] == "/airframes"]
    assert len(scene) == 1 and scene[0]["schema"] == "foxglove.SceneUpdate"
    entities = scene[0]["message"]["entities"]
    assert [e["id"] for e in entities] == [f"uav{i}/mesh" for i in range(1, 6)]
    (model,) = entities[0]["models"]
    assert model["media_type"] == "model/stl" and entities[0]["frame_locked"] and entities[0]["frame_id"] == "uav1"
    assert model["data"] == {"bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}
    assert model["scale"] == {"x": 2, "y": 2, "z": 2}
    urdfs = [m for m in msgs if m["topic"].endswith("/robot_description")]
    assert [m["schema"] for m in urdfs] == ["std_msgs/msg/String"] * 2
    for m in urdfs:
        text = m["message"]["data"]
        assert _data_urls(text) == [("model/stl", data)]  # found; the missing one became a sphere
        assert '<sphere radius="0.025"' in text and "gone.obj" not in text
        assert 'name="prop3_joint"' in text  # the rest of the file as it was


def test_a_missing_mesh_is_a_warning_with_a_shape_in_its_place(tmp_path):
    a = load_airframe(_quad(tmp_path, "meshes/nowhere.dae"))
    assert [v.shape for v in a.visuals] == ["sphere"]
    assert len(a.warnings) == 1 and "'meshes/nowhere.dae' not found" in a.warnings[0]


def test_frames_rotor_joints_and_the_properties_rotor_model(tmp_path):
    _stl(tmp_path / "b.stl")
    a = load_airframe(_quad(tmp_path, "b.stl", joint="continuous"))
    assert any("zero-mass links taken as frames: prop0_link" in n for n in a.notes)
    assert any("rotor joints locked at zero" in n and "prop3_joint" in n for n in a.notes)
    assert any("4 rotors imported from gym-pybullet-drones <properties>" in n for n in a.notes)
    assert [r.link for r in a.rotors] == [f"prop{i}_link" for i in range(4)]
    np.testing.assert_array_equal(a.rotors[2].position, [-0.1, 0.1, 0.0])  # the massless inertial origin
    assert [r.direction for r in a.rotors] == [1, -1, 1, -1]
    r = a.rotors[0]
    assert r.thrust_max == pytest.approx(2.5 * 0.5 * 9.81 / 4)
    assert r.thrust_coefficient == pytest.approx(3.16e-10 / RPM_TO_RAD_S**2)
    assert r.torque_coefficient == pytest.approx(7.94e-12 / 3.16e-10)
    dyn = VehicleDynamics(tmp_path / "quad.urdf")  # Pinocchio gets the file with the rotor joints fixed
    assert dyn.mass == pytest.approx(0.5) and dyn.model.nq == 6


def test_gazebo_motor_model_and_cosim_rotor_wins(tmp_path):
    _stl(tmp_path / "b.stl")
    motors = "".join(
        f"""
  <gazebo><plugin name="motor_{i}" filename="librotors_gazebo_motor_model.so">
    <jointName>prop{i}_joint</jointName><linkName>prop{i}_link</linkName>
    <turningDirection>{"ccw" if i % 2 == 0 else "cw"}</turningDirection>
    <motorConstant>8.54858e-06</motorConstant><momentConstant>0.016</momentConstant>
    <maxRotVelocity>838</maxRotVelocity></plugin></gazebo>"""
        for i in range(4)
    )
    a = load_airframe(_quad(tmp_path, "b.stl", joint="continuous", extra=motors, props=False))
    assert any("4 rotors imported from RotorS/Gazebo motor-model plugins" in n for n in a.notes)
    assert [r.direction for r in a.rotors] == [1, -1, 1, -1]
    assert a.rotors[0].thrust_max == pytest.approx(8.54858e-06 * 838**2) and a.rotors[0].torque_coefficient == 0.016
    ours = '<cosim_rotor link="prop0_link" thrust_max="3" thrust_coefficient="1e-6" torque_coefficient="0.01"/>'
    b = load_airframe(_quad(tmp_path, "b.stl", extra=ours))
    assert len(b.rotors) == 1 and b.rotors[0].thrust_max == 3
    assert any(
        "4 rotors from gym-pybullet-drones <properties> ignored: <cosim_rotor> gives the rotors" in n for n in b.notes
    )


def test_every_problem_of_a_file_is_listed_once(tmp_path):
    bad = _quad(
        tmp_path,
        "b.stl",
        extra="""
  <link name="arm"><inertial><mass value="-1"/>
    <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <joint name="slide" type="prismatic"><parent link="base_link"/><child link="arm"/></joint>""",
    )
    with pytest.raises(URDFError) as exc:
        load_airframe(bad)
    msg = str(exc.value)
    assert "2 problems" in msg and "link 'arm': mass -1 kg" in msg and "joint 'slide' is of type 'prismatic'" in msg
    assert msg.count("prismatic") == 1
    r = subprocess.run(
        [sys.executable, "-m", "cosim.platoon.cli", "check", "paper", "--set", f"platoon.vehicle={bad.name}"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and r.stderr.count("prismatic") == 1, r.stderr


@needs_gym
@pytest.mark.parametrize(
    "name,mass,inertia,rotors",
    [("cf2x", 0.027, (1.4e-5, 1.4e-5, 2.17e-5), 4), ("cf2p", 0.027, None, 4), ("racer", 0.83, None, 4)],
)
def test_published_gym_pybullet_drones_urdfs_load_as_they_are(name, mass, inertia, rotors):
    dyn = VehicleDynamics(GYM / f"{name}.urdf")
    assert dyn.mass == pytest.approx(mass, rel=1e-15) and len(dyn.airframe.rotors) == rotors
    if inertia is not None:
        np.testing.assert_allclose(dyn.inertia_com.diagonal(), inertia, rtol=1e-15)
    (mesh,) = [v for v in dyn.airframe.visuals if v.shape == "mesh"]  # ./cf2.dae, next to the file
    assert mesh.media_type == "model/vnd.collada+xml" and mesh.mesh == GYM / "cf2.dae"
    r = subprocess.run(
        [sys.executable, "-m", "cosim.platoon.cli", "vehicles", str(GYM / f"{name}.urdf")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0 and "allocation rank 4 of 6" in r.stdout and "hover thrust fraction" in r.stdout


def test_check_predicts_the_rk4_instability_of_a_small_vehicle_under_the_paper_drag(tmp_path):
    """A 27 g body with the Crazyflie's inertia under the paper UAV's drag as given: 0.05 N m s over
    1.4e-5 kg m^2 is a rate of 3.6e3 1/s, beyond RK4's limit at h = 1 ms; check says so (exit 2) and
    which substeps the drag needs. At the vehicle's own scale (the default) it is 0.5 1/s."""
    (tmp_path / "small.urdf").write_text("""<?xml version="1.0"?>
<robot name="small"><link name="base_link"><inertial><mass value="0.027"/>
  <inertia ixx="1.4e-5" ixy="0" ixz="0" iyy="1.4e-5" iyz="0" izz="2.17e-5"/></inertial></link></robot>""")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "cosim.platoon.cli",
            "check",
            "paper",
            "--set",
            "platoon.vehicle=small.urdf",
            "--set",
            "plant.vehicle_scale=false",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "beyond RK4's stability limit 2.785" in r.stderr and "plant.substeps >= 2" in r.stderr
    assert r.stderr.count("small.urdf): the plant's fastest rate 3.57e+03 1/s") == 1
    for fix in (["--set", "plant.vehicle_scale=false", "--set", "plant.substeps=2"], []):  # the drag at its scale
        ok = subprocess.run(
            [sys.executable, "-m", "cosim.platoon.cli", "check", "paper", "--set", "platoon.vehicle=small.urdf", *fix],
            cwd=tmp_path,
            capture_output=True,
            text=True,
        )
        assert ok.returncode == 0, ok.stderr


# --- at the vehicle's own scale ------------------------------------------------------------------------
def test_the_paper_uav_is_its_own_reference_scale():
    """The paper's values are the paper UAV's: its plant scale and the law's m_ratio are 1.0 exactly
    (so the paper run is unchanged to the last bit), another vehicle's are its diag(M) over the paper's."""
    import robots
    from controllers.gains import resolve_gains
    from controllers.params import PAPER_DIAG_M, ControllerParams
    from cosim.platoon.components import PlantComponent

    assert PlantComponent("p").plant_params.axis_scale == (1.0,) * 6
    d = VehicleDynamics(robots.path("paper_uav"))
    g = resolve_gains(ControllerParams(), d.M(np.zeros(6)), 1e-3)
    assert g.m_ratio.tolist() == [1.0] * 6 and g.Lambda.tolist() == [5.0] * 6
    quad = VehicleDynamics(robots.path("quad_x"))
    gq = resolve_gains(ControllerParams(), quad.M(np.zeros(6)), 1e-3)
    np.testing.assert_allclose(gq.m_ratio, np.diag(quad.M(np.zeros(6))) / np.array(PAPER_DIAG_M), rtol=0)
    plant = PlantComponent("q", {"vehicle": "quad_x"})
    np.testing.assert_allclose(plant.plant_params.axis_scale, gq.m_ratio, rtol=0)
    as_given = PlantComponent("q", {"vehicle": "quad_x", "vehicle_scale": False})
    assert as_given.plant_params.axis_scale == (1.0,) * 6


def test_a_27_gram_body_flies_the_paper_task_at_its_own_scale(tmp_path):
    """The Crazyflie's mass and inertia in a URDF of our own: the drag, the disturbance and the law's
    unit gains follow its diag(M); it neither diverges nor breaches a funnel (3 s here; the 30 s
    runs of the published files are the slow tests below)."""
    from cosim.platoon.running.run import run_scenario
    from cosim.platoon.scenario.model import load_scenario

    (tmp_path / "small.urdf").write_text("""<?xml version="1.0"?>
<robot name="small"><link name="base_link"><inertial><mass value="0.027"/>
  <inertia ixx="1.4e-5" ixy="0" ixz="0" iyy="1.4e-5" iyz="0" izz="2.17e-5"/></inertial></link></robot>""")
    sc = load_scenario("paper", [f"platoon.vehicle={tmp_path / 'small.urdf'}", "run.t_stop=3"])
    out = run_scenario(sc, log_path=None)
    assert out.result.status == "ok", out.result.failure
    p = out.metrics["platoon"]
    assert p["breach_events"] == 0 and p["max_funnel_ratio"] < 0.6


@needs_gym
@pytest.mark.slow
@pytest.mark.parametrize("name", ["cf2x", "cf2p", "racer"])
def test_published_drones_fly_the_paper_task_as_published(name, tmp_path):
    """cosim run paper --set platoon.vehicle=PATH, 30 s, no hand-tuned value: no breach, converged by T."""
    import json

    out = tmp_path / "m.json"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "cosim.platoon.cli",
            "run",
            "paper",
            "--quiet",
            "--set",
            f"platoon.vehicle={GYM / (name + '.urdf')}",
            "-o",
            str(tmp_path / "r.mcap"),
            "--metrics-json",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    p = json.loads(out.read_text())["platoon"]
    assert p["breach_events"] == 0 and p["converged_after_s"] < 20.0 and p["delta_norm_end"] < 5e-3


def test_a_divergence_names_the_component_and_prints_its_whole_state_before_and_after(tmp_path):
    from cosim.platoon.running.run import run_scenario
    from cosim.platoon.scenario.model import load_scenario

    (tmp_path / "small.urdf").write_text("""<?xml version="1.0"?>
<robot name="small"><link name="base_link"><inertial><mass value="0.027"/>
  <inertia ixx="1.4e-5" ixy="0" ixz="0" iyy="1.4e-5" iyz="0" izz="2.17e-5"/></inertial></link></robot>""")
    sc = load_scenario(
        "paper", [f"platoon.vehicle={tmp_path / 'small.urdf'}", "run.t_stop=0.1", "plant.vehicle_scale=false"]
    )
    out = run_scenario(sc, log_path=None, check=False)  # cosim check refuses it (the RK4 test above)
    f = out.result.failure
    assert out.result.status == "failed" and f.component.startswith("plant_")
    msg = str(f)
    import re

    m = re.search(
        r"state went non-finite in the step from t = ([\d.e-]+) s to [\d.e-]+ s; before it eta = "
        r"\[([^\]]*)\], eta_dot = \[([^\]]*)\]; after it eta = \[[^\]]*\], eta_dot = \[",
        msg,
    )
    assert m is not None, msg
    before = [float(x) for x in (m.group(2) + ", " + m.group(3)).split(", ")]
    assert len(before) == 12 and np.isfinite(before).all()  # the last finite state, whole
    assert f"at t = {float(m.group(1)):.6f} s" in msg


@needs_gym
def test_check_says_the_racer_cannot_reject_the_papers_yaw_disturbance(tmp_path):
    """cosim check on the racer through its rotors: the paper's yaw disturbance at its scale (peak
    0.0622 N m) exceeds its rotors' yaw authority at hover (0.0268 N m), with the scale that is the
    limit; the paper UAV (no rotors) and the racer without the disturbance get no such warning."""
    base = [
        sys.executable,
        "-m",
        "cosim.platoon.cli",
        "check",
        "paper",
        "--set",
        f"platoon.vehicle={GYM / 'racer.urdf'}",
        "--set",
        "plant.actuation=rotors",
    ]
    r = subprocess.run(base, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    (w,) = [line for line in r.stderr.splitlines() if "rotors give about that axis" in line]
    assert "about psi, 0.0622 N m" in w and "0.0268 N m" in w and "disturbance_scale <= 0.43" in w, w
    quiet = subprocess.run(base + ["--set", "plant.disturbance_scale=0"], capture_output=True, text=True)
    assert quiet.returncode == 0 and "rotors give about that axis" not in quiet.stderr


def test_cosim_check_prints_the_warnings_cosim_vehicles_prints(tmp_path, capsys):
    from cosim.platoon.cli import main

    urdf = _quad(tmp_path, "meshes/nowhere.dae")
    assert main(["vehicles", str(urdf)]) == 0
    (warning,) = [line.strip() for line in capsys.readouterr().out.splitlines() if "warning:" in line]
    assert main(["check", "--set", f"platoon.vehicle={json.dumps(str(urdf))}"]) == 0
    err = capsys.readouterr().err
    assert err.count("'meshes/nowhere.dae' not found") == 1, err
    assert warning.split("warning: ", 1)[1] in err
