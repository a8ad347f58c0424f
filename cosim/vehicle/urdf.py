"""Reading and checking an airframe URDF before Pinocchio sees it.

Pinocchio's URDF parser accepts files that cannot be a vehicle (massless links, inertias that
break the triangle inequality, moving joints) and reports malformed ones from deep inside C++.
This module parses the XML itself, checks what an airframe must satisfy, and raises one
:class:`~cosim.vehicle.errors.URDFError` naming the file and the problem. It also collects what
Pinocchio drops: visuals (for the Foxglove scene) and ``<cosim_rotor>`` rotor parameters.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import URDFError

#: Relative slack on the triangle inequality of principal moments (thin rods and discs sit on it).
TRIANGLE_RTOL = 1e-9


def rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw to a rotation matrix, ``R = Rz(y) Ry(p) Rx(r)``. (3,) -> (3, 3)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


@dataclass(frozen=True)
class Pose:
    """Rigid transform: ``p_parent = R @ p_child + xyz``."""

    xyz: np.ndarray  # (3,)
    R: np.ndarray  # (3, 3)

    @staticmethod
    def identity() -> "Pose":
        return Pose(np.zeros(3), np.eye(3))

    def compose(self, other: "Pose") -> "Pose":
        return Pose(self.xyz + self.R @ other.xyz, self.R @ other.R)


@dataclass(frozen=True)
class Visual:
    """One visual shape, posed in the root link frame."""

    link: str
    shape: str  # "box" | "cylinder" | "sphere"
    size: tuple[float, ...]  # box (x, y, z); cylinder (radius, length); sphere (radius,)
    pose: Pose
    rgba: tuple[float, float, float, float]


@dataclass(frozen=True)
class RotorSpec:
    """A rotor declared by ``<cosim_rotor link=... />``; thrust along the link frame's +z."""

    link: str
    position: np.ndarray  # (3,) in the root link frame [m]
    axis: np.ndarray  # (3,) unit thrust direction in the root link frame
    direction: int  # +1 spins about +z (reaction torque about -z), -1 the other way
    thrust_max: float  # [N]
    thrust_coefficient: float  # thrust = k_f omega^2 [N s^2 / rad^2]
    torque_coefficient: float  # reaction torque / thrust [m]


@dataclass(frozen=True)
class Airframe:
    """What the URDF says about one vehicle, checked."""

    path: Path
    name: str
    root: str
    mass: float  # total [kg]
    link_poses: dict[str, Pose]  # every link, in the root link frame
    visuals: list[Visual] = field(default_factory=list)
    rotors: list[RotorSpec] = field(default_factory=list)


def _floats(path: Path, elem: ET.Element, attr: str, n: int, default: str | None = None) -> np.ndarray:
    text = elem.get(attr, default)
    if text is None:
        raise URDFError(path, f"<{elem.tag}> is missing attribute {attr!r}")
    try:
        values = np.array([float(v) for v in text.split()], dtype=float)
    except ValueError:
        raise URDFError(path, f"<{elem.tag} {attr}={text!r}>: not {n} numbers") from None
    if values.shape != (n,) or not np.all(np.isfinite(values)):
        raise URDFError(path, f"<{elem.tag} {attr}={text!r}>: expected {n} finite numbers")
    return values


def _origin(path: Path, parent: ET.Element) -> Pose:
    o = parent.find("origin")
    if o is None:
        return Pose.identity()
    return Pose(_floats(path, o, "xyz", 3, "0 0 0"), rpy_matrix(_floats(path, o, "rpy", 3, "0 0 0")))


def _check_inertial(path: Path, link: str, inertial: ET.Element) -> None:
    mass_el = inertial.find("mass")
    if mass_el is None:
        raise URDFError(path, f"link {link!r}: <inertial> has no <mass>")
    (mass,) = _floats(path, mass_el, "value", 1)
    if mass <= 0.0:
        raise URDFError(path, f"link {link!r}: mass {mass:g} kg, must be > 0")
    inertia_el = inertial.find("inertia")
    if inertia_el is None:
        raise URDFError(path, f"link {link!r}: <inertial> has no <inertia>")
    names = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    vals = {}
    for n in names:
        (vals[n],) = _floats(path, inertia_el, n, 1)
    inertia = np.array(
        [
            [vals["ixx"], vals["ixy"], vals["ixz"]],
            [vals["ixy"], vals["iyy"], vals["iyz"]],
            [vals["ixz"], vals["iyz"], vals["izz"]],
        ]
    )
    moments = np.linalg.eigvalsh(inertia)
    if moments[0] <= 0.0:
        raise URDFError(
            path, f"link {link!r}: inertia is not positive definite (principal moments {np.round(moments, 9).tolist()})"
        )
    a, b, c = moments
    if a + b < c * (1.0 - TRIANGLE_RTOL):
        raise URDFError(
            path,
            f"link {link!r}: principal moments {np.round(moments, 9).tolist()} break the triangle "
            "inequality (each moment must be <= the sum of the other two)",
        )


def _rgba(path: Path, visual: ET.Element, materials: dict[str, tuple[float, ...]]) -> tuple[float, float, float, float]:
    mat = visual.find("material")
    if mat is not None:
        color = mat.find("color")
        if color is not None:
            return tuple(_floats(path, color, "rgba", 4).tolist())  # type: ignore[return-value]
        if mat.get("name") in materials:
            return materials[mat.get("name")]  # type: ignore[return-value,index]
    return (0.6, 0.6, 0.6, 1.0)


def load_airframe(path: str | Path) -> Airframe:
    """Parse and check an airframe URDF. Raises :class:`URDFError` naming the file and the problem."""
    path = Path(path)
    if not path.is_file():
        raise URDFError(path, "no such file")
    text = path.read_text(encoding="utf-8", errors="replace")
    if "<!DOCTYPE" in text or "<!ENTITY" in text:
        # Entity expansion is the one way plain XML can make a parser do unbounded work.
        raise URDFError(path, "DOCTYPE/ENTITY declarations are not allowed in a vehicle URDF")
    try:
        root_el = ET.fromstring(text)
    except ET.ParseError as exc:
        raise URDFError(path, f"not XML: {exc}") from None
    if root_el.tag != "robot":
        raise URDFError(path, f"root element is <{root_el.tag}>, expected <robot>")

    materials: dict[str, tuple[float, ...]] = {}
    for mat in root_el.findall("material"):
        color = mat.find("color")
        if mat.get("name") and color is not None:
            materials[mat.get("name")] = tuple(_floats(path, color, "rgba", 4).tolist())  # type: ignore[index]

    links = root_el.findall("link")
    if not links:
        raise URDFError(path, "no <link> elements: an airframe needs at least one link")
    link_els: dict[str, ET.Element] = {}
    for el in links:
        name = el.get("name")
        if not name:
            raise URDFError(path, "a <link> has no name")
        if name in link_els:
            raise URDFError(path, f"link {name!r} is defined twice")
        link_els[name] = el

    total_mass = 0.0
    for name, el in link_els.items():
        inertial = el.find("inertial")
        if inertial is not None:
            _check_inertial(path, name, inertial)
            total_mass += float(inertial.find("mass").get("value"))  # type: ignore[union-attr]
    if total_mass <= 0.0:
        raise URDFError(path, "no link has an <inertial>: the airframe has no mass")

    children: dict[str, list[tuple[str, Pose]]] = {n: [] for n in link_els}
    child_of: dict[str, str] = {}
    for joint in root_el.findall("joint"):
        jname = joint.get("name", "?")
        jtype = joint.get("type")
        if jtype != "fixed":
            raise URDFError(
                path,
                f"joint {jname!r} is of type {jtype!r}: an airframe is one rigid body, every joint "
                "inside it must be 'fixed' (cosim attaches the six eta coordinates itself)",
            )
        parent_el, child_el = joint.find("parent"), joint.find("child")
        if parent_el is None or child_el is None:
            raise URDFError(path, f"joint {jname!r} needs <parent link=...> and <child link=...>")
        parent, child = parent_el.get("link"), child_el.get("link")
        for role, lk in (("parent", parent), ("child", child)):
            if lk not in link_els:
                raise URDFError(path, f"joint {jname!r}: {role} link {lk!r} is not defined")
        if child in child_of:
            raise URDFError(path, f"link {child!r} is the child of two joints")
        child_of[child] = parent  # type: ignore[index]
        children[parent].append((child, _origin(path, joint)))  # type: ignore[index,arg-type]

    roots = [n for n in link_els if n not in child_of]
    if len(roots) != 1:
        raise URDFError(path, f"expected one root link, found {len(roots)}: {roots} (links must form one tree)")
    root = roots[0]

    link_poses: dict[str, Pose] = {root: Pose.identity()}
    stack = [root]
    while stack:
        parent = stack.pop()
        for child, origin in children[parent]:
            link_poses[child] = link_poses[parent].compose(origin)
            stack.append(child)
    if len(link_poses) != len(link_els):
        raise URDFError(path, "the joints contain a cycle")

    visuals: list[Visual] = []
    for name, el in link_els.items():
        for vis in el.findall("visual"):
            geom = vis.find("geometry")
            shape_el = geom[0] if geom is not None and len(geom) else None
            if shape_el is None:
                raise URDFError(path, f"link {name!r}: <visual> without a geometry")
            pose = link_poses[name].compose(_origin(path, vis))
            if shape_el.tag == "box":
                size = tuple(_floats(path, shape_el, "size", 3).tolist())
            elif shape_el.tag == "cylinder":
                size = (float(_floats(path, shape_el, "radius", 1)[0]), float(_floats(path, shape_el, "length", 1)[0]))
            elif shape_el.tag == "sphere":
                size = (float(_floats(path, shape_el, "radius", 1)[0]),)
            else:
                raise URDFError(
                    path, f"link {name!r}: visual geometry <{shape_el.tag}> is not supported (box, cylinder, sphere)"
                )
            visuals.append(Visual(name, shape_el.tag, size, pose, _rgba(path, vis, materials)))

    rotors: list[RotorSpec] = []
    for el in root_el.findall("cosim_rotor"):
        link = el.get("link")
        if link not in link_poses:
            raise URDFError(path, f"<cosim_rotor link={link!r}>: no such link")
        try:
            direction = int(el.get("direction", "1"))
        except ValueError:
            direction = 0
        if direction not in (1, -1):
            raise URDFError(path, f"<cosim_rotor link={link!r}>: direction must be 1 or -1, got {el.get('direction')!r}")
        (thrust_max,) = _floats(path, el, "thrust_max", 1)
        (k_f,) = _floats(path, el, "thrust_coefficient", 1)
        (k_m,) = _floats(path, el, "torque_coefficient", 1)
        if thrust_max <= 0 or k_f <= 0 or k_m < 0:
            raise URDFError(
                path, f"<cosim_rotor link={link!r}>: need thrust_max > 0, thrust_coefficient > 0, torque_coefficient >= 0"
            )
        pose = link_poses[link]
        rotors.append(RotorSpec(link, pose.xyz.copy(), pose.R[:, 2].copy(), direction, thrust_max, k_f, k_m))

    return Airframe(path, root_el.get("name", path.stem), root, total_mass, link_poses, visuals, rotors)
