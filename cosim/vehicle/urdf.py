"""Reading and checking an airframe URDF before Pinocchio sees it.

Pinocchio's URDF parser accepts files that cannot be a vehicle (massless links, inertias that
break the triangle inequality, moving joints) and reports malformed ones from deep inside C++.
This module parses the XML itself, checks what an airframe must satisfy, and raises one
:class:`~cosim.vehicle.errors.URDFError` naming the file and every problem it found. It reads the
URDFs other projects publish as they are: mesh visuals (STL, Collada, OBJ, glTF) through relative,
``file://`` and ``package://`` paths, zero-mass links as frames, rotor joints (``continuous``,
``revolute``) locked at zero. It also collects what Pinocchio drops: visuals (for the Foxglove
scene) and the rotors, from ``<cosim_rotor>`` (ours, explicit; it wins), gym-pybullet-drones'
``<properties>`` or RotorS/Gazebo motor-model plugins; :attr:`Airframe.notes` says what was
imported, locked or ignored, :attr:`Airframe.warnings` what could not be read.
"""

from __future__ import annotations

import base64
import math
import os
import re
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
    shape: str  # "box" | "cylinder" | "sphere" | "mesh"
    size: tuple[float, ...]  # box (x, y, z); cylinder (radius, length); sphere (radius,); mesh: scale (x, y, z)
    pose: Pose
    rgba: tuple[float, ...]  # (4,) red, green, blue, alpha in [0, 1]
    mesh: Path | None = None  # the resolved mesh file
    media_type: str = ""  # the mesh's media type (model/stl, model/vnd.collada+xml, model/obj, ...)


#: mesh file suffix -> media type (what Foxglove's ModelPrimitive takes)
MESH_TYPES = {
    ".stl": "model/stl",
    ".dae": "model/vnd.collada+xml",
    ".obj": "model/obj",
    ".glb": "model/gltf-binary",
    ".gltf": "model/gltf+json",
}
#: where ``package://NAME/...`` is looked up, after the search path given to :func:`load_airframe`
#: (the ROS convention: folders that hold packages, or are one)
PACKAGE_PATH_ENV = ("ROS_PACKAGE_PATH", "AMENT_PREFIX_PATH")
#: a rotor link's name (a leaf link whose moving joint is locked at zero)
ROTOR_NAME = re.compile(r"prop|rotor|motor", re.IGNORECASE)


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
    #: what was imported, locked or ignored (one line each)
    notes: list[str] = field(default_factory=list)
    #: what could not be read and was replaced (a missing mesh)
    warnings: list[str] = field(default_factory=list)
    #: the URDF as Pinocchio gets it (rotor joints fixed); None: the file itself
    pinocchio_xml: str | None = None
    #: folders searched first for ``package://`` meshes (then :data:`PACKAGE_PATH_ENV`)
    package_path: tuple[Path, ...] = ()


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


def _inertial(path: Path, link: str, inertial: ET.Element) -> float:
    """The mass of a checked ``<inertial>`` [kg]; 0 for a frame (PyBullet's zero mass and zero inertia)."""
    mass_el = inertial.find("mass")
    if mass_el is None:
        raise URDFError(path, f"link {link!r}: <inertial> has no <mass>")
    (mass,) = _floats(path, mass_el, "value", 1)
    inertia_el = inertial.find("inertia")
    names = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    vals = {n: 0.0 for n in names}
    if inertia_el is not None:
        for n in names:
            (vals[n],) = _floats(path, inertia_el, n, 1)
    if mass == 0.0 and not any(vals.values()):
        return 0.0  # a frame: nothing to merge
    if mass <= 0.0:
        raise URDFError(path, f"link {link!r}: mass {mass:g} kg, must be > 0 (or 0 with zero inertia: a frame)")
    if inertia_el is None:
        raise URDFError(path, f"link {link!r}: <inertial> has no <inertia>")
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
    return float(mass)


def _rgba(path: Path, visual: ET.Element, materials: dict[str, tuple[float, ...]]) -> tuple[float, ...]:
    """The visual's colour (4,): its own, its named material's, else grey."""
    mat = visual.find("material")
    if mat is not None:
        color = mat.find("color")
        if color is not None:
            return tuple(_floats(path, color, "rgba", 4).tolist())
        name = mat.get("name", "")
        if name in materials:
            return materials[name]
    return (0.6, 0.6, 0.6, 1.0)


def resolve_mesh(path: Path, filename: str, package_path: list[Path] | None = None) -> Path | None:
    """The file a mesh ``filename`` names: relative to the URDF's folder, ``file://`` absolute (or
    relative), ``package://NAME/rest`` under the search path (each folder holds NAME, or is NAME),
    then under :data:`PACKAGE_PATH_ENV`. None where no such file exists."""
    if filename.startswith("file://"):
        p = Path(filename[len("file://") :])
        cands = [p if p.is_absolute() else path.parent / p]
    elif filename.startswith("package://"):
        pkg, _, rest = filename[len("package://") :].partition("/")
        roots = list(package_path or [])
        for env in PACKAGE_PATH_ENV:
            roots += [Path(x) for x in os.environ.get(env, "").split(os.pathsep) if x]
        cands = []
        for r in roots:
            cands += [r / pkg / rest, r / rest] if r.name == pkg else [r / pkg / rest, r / "share" / pkg / rest]
    elif "://" in filename:
        return None  # http:// and other schemes are not fetched
    else:
        p = Path(filename)
        cands = [p if p.is_absolute() else path.parent / p]
    return next((c for c in cands if c.is_file()), None)


def _visual(path: Path, name: str, vis: ET.Element, pose: Pose, materials, package_path, warnings: list[str]) -> Visual:
    geom = vis.find("geometry")
    shape_el = geom[0] if geom is not None and len(geom) else None
    if shape_el is None:
        raise URDFError(path, f"link {name!r}: <visual> without a geometry")
    rgba = _rgba(path, vis, materials)
    if shape_el.tag == "box":
        return Visual(name, "box", tuple(_floats(path, shape_el, "size", 3).tolist()), pose, rgba)
    if shape_el.tag == "cylinder":
        return Visual(
            name,
            "cylinder",
            (float(_floats(path, shape_el, "radius", 1)[0]), float(_floats(path, shape_el, "length", 1)[0])),
            pose,
            rgba,
        )
    if shape_el.tag == "sphere":
        return Visual(name, "sphere", (float(_floats(path, shape_el, "radius", 1)[0]),), pose, rgba)
    if shape_el.tag == "mesh":
        fname = shape_el.get("filename", "")
        scale = tuple(_floats(path, shape_el, "scale", 3, "1 1 1").tolist())
        mesh = resolve_mesh(path, fname, package_path)
        media = MESH_TYPES.get(Path(fname).suffix.lower(), "")
        why = (
            "not found"
            if mesh is None
            else f"its type {Path(fname).suffix!r} is not one of {', '.join(MESH_TYPES)}"
            if not media
            else ""
        )
        if mesh is not None and media:
            try:
                with open(mesh, "rb"):
                    pass
            except OSError as exc:
                why = f"unreadable ({exc.strerror})"
        if why:
            warnings.append(f"link {name!r}: mesh {fname!r} {why}; a 5 cm sphere stands in for it in the scene")
            return Visual(name, "sphere", (0.025,), pose, rgba)
        return Visual(name, "mesh", scale, pose, rgba, mesh, media)
    raise URDFError(
        path, f"link {name!r}: visual geometry <{shape_el.tag}> is not supported (box, cylinder, sphere, mesh)"
    )


def _leaves(children: dict[str, list]) -> set[str]:
    return {n for n, c in children.items() if not c}


def load_airframe(path: str | Path, package_path: list[Path] | None = None) -> Airframe:
    """Parse and check an airframe URDF. Raises one :class:`URDFError` naming the file and every
    problem found; ``package_path``: folders where ``package://`` meshes are looked up first.

    In steps, each collecting its problems before the next that needs its result: the document, the
    links and their masses, the joints (rotor joints locked), the tree and its poses, then the
    visuals and the rotors."""
    path = Path(path)
    root_el = _document(path)
    f = _Findings(path)
    materials = _materials(root_el, f)
    link_els = _links(root_el, f)
    total_mass, inertial_origin = _masses(link_els, f)
    gazebo = _gazebo_motors(root_el)
    children, child_of, locked = _joints(root_el, link_els, {m["link"] for m in gazebo}, f)
    roots = [n for n in link_els if n not in child_of]
    if len(roots) != 1:
        f.problems.append(f"expected one root link, found {len(roots)}: {roots} (links must form one tree)")
    f.raise_if_any()
    root = roots[0]
    link_poses = _poses(root, children, len(link_els), path)
    visuals = _visuals(link_els, link_poses, materials, package_path, f)
    rotors = _rotors(root_el, gazebo, link_els, link_poses, inertial_origin, total_mass, f)
    f.raise_if_any()
    xml = ET.tostring(root_el, encoding="unicode") if locked else None
    return Airframe(
        path,
        root_el.get("name", path.stem),
        root,
        total_mass,
        link_poses,
        visuals,
        rotors,
        f.notes,
        f.warnings,
        xml,
        tuple(package_path or ()),
    )


@dataclass
class _Findings:
    """What reading one URDF found: problems (raised together), notes (what was imported, locked,
    ignored), warnings (what could not be read)."""

    path: Path
    problems: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    def attempt(self, fn, *args):
        """``fn(*args)``, or None with its problem recorded (once)."""
        try:
            return fn(*args)
        except URDFError as exc:
            if exc.problem not in self.problems:
                self.problems.append(exc.problem)
            return None

    def raise_if_any(self) -> None:
        if self.problems:
            raise URDFError(self.path, _listed(self.problems))


def _document(path: Path) -> ET.Element:
    """The ``<robot>`` element of a plain XML file (no DOCTYPE or ENTITY)."""
    if not path.is_file():
        raise URDFError(path, "no such file")
    text = path.read_text(encoding="utf-8", errors="replace")
    # Entity expansion is the one way plain XML can make a parser do unbounded work (a comment that
    # mentions a DOCTYPE declares nothing)
    if re.search(r"<!(DOCTYPE|ENTITY)", re.sub(r"<!--.*?-->", "", text, flags=re.DOTALL)):
        raise URDFError(path, "DOCTYPE/ENTITY declarations are not allowed in a vehicle URDF")
    try:
        root_el = ET.fromstring(text)
    except ET.ParseError as exc:
        raise URDFError(path, f"not XML: {exc}") from None
    if root_el.tag != "robot":
        raise URDFError(path, f"root element is <{root_el.tag}>, expected <robot>")
    return root_el


def _materials(root_el: ET.Element, f: _Findings) -> dict[str, tuple[float, ...]]:
    """The document's named ``<material>`` colours."""
    materials: dict[str, tuple[float, ...]] = {}
    for mat in root_el.findall("material"):
        color = mat.find("color")
        name = mat.get("name")
        if name and color is not None:
            rgba = f.attempt(_floats, f.path, color, "rgba", 4)
            if rgba is not None:
                materials[name] = tuple(rgba.tolist())
    return materials


def _links(root_el: ET.Element, f: _Findings) -> dict[str, ET.Element]:
    """The ``<link>`` elements by name (each named once)."""
    links = root_el.findall("link")
    if not links:
        raise URDFError(f.path, "no <link> elements: an airframe needs at least one link")
    link_els: dict[str, ET.Element] = {}
    for el in links:
        name = el.get("name")
        if not name:
            f.problems.append("a <link> has no name")
        elif name in link_els:
            f.problems.append(f"link {name!r} is defined twice")
        else:
            link_els[name] = el
    return link_els


def _masses(link_els: dict[str, ET.Element], f: _Findings) -> tuple[float, dict[str, Pose]]:
    """The total mass and each link's inertial origin; zero-mass links are frames (noted)."""
    total_mass = 0.0
    frames = []
    inertial_origin: dict[str, Pose] = {}
    for name, el in link_els.items():
        inertial = el.find("inertial")
        if inertial is not None:
            m = f.attempt(_inertial, f.path, name, inertial)
            if m == 0.0:
                frames.append(name)
            total_mass += m or 0.0
            o = f.attempt(_origin, f.path, inertial)
            if o is not None:
                inertial_origin[name] = o
    if frames:
        f.notes.append(f"zero-mass links taken as frames: {', '.join(frames)}")
    if total_mass <= 0.0 and not f.problems:
        f.problems.append("no link has a mass: the airframe has no mass")
    return total_mass, inertial_origin


def _joints(
    root_el: ET.Element, link_els: dict[str, ET.Element], motor_links: set[str], f: _Findings
) -> tuple[dict[str, list[tuple[str, Pose]]], dict[str, str], list[str]]:
    """The tree (each link's children with their joint origins, each child's parent) and the rotor
    joints locked at zero: a continuous or revolute joint of a leaf link named prop/rotor/motor or given
    a rotor model (``<cosim_rotor>``, a motor-model plugin); any other moving joint is a problem."""
    rotor_links = {el.get("link") for el in root_el.findall("cosim_rotor")} | motor_links
    children: dict[str, list[tuple[str, Pose]]] = {n: [] for n in link_els}
    child_of: dict[str, str] = {}
    moving: list[tuple[ET.Element, str, str, str]] = []  # joint, name, type, child
    for joint in root_el.findall("joint"):
        jname = joint.get("name", "?")
        jtype = joint.get("type")
        parent_el, child_el = joint.find("parent"), joint.find("child")
        if parent_el is None or child_el is None:
            f.problems.append(f"joint {jname!r} needs <parent link=...> and <child link=...>")
            continue
        parent, child = parent_el.get("link", ""), child_el.get("link", "")
        bad = [
            f"joint {jname!r}: {role} link {lk!r} is not defined"
            for role, lk in (("parent", parent), ("child", child))
            if lk not in link_els
        ]
        if bad:
            f.problems.extend(bad)
            continue
        if child in child_of:
            f.problems.append(f"link {child!r} is the child of two joints")
            continue
        if jtype != "fixed":
            moving.append((joint, jname, str(jtype), child))
        child_of[child] = parent
        origin = f.attempt(_origin, f.path, joint)
        children[parent].append((child, origin or Pose.identity()))
    locked = []
    leaves = _leaves(children)
    for joint, jname, jtype, child in moving:
        rotor = child in leaves and (child in rotor_links or ROTOR_NAME.search(child) or ROTOR_NAME.search(jname))
        if jtype in ("continuous", "revolute") and rotor:
            locked.append(jname)
            joint.set("type", "fixed")  # for Pinocchio: its mass merges into the body
            for tag in ("axis", "limit", "dynamics", "mimic", "safety_controller", "calibration"):
                for sub in joint.findall(tag):
                    joint.remove(sub)
        else:
            f.problems.append(
                f"joint {jname!r} is of type {jtype!r} and moves link {child!r}: an airframe is one "
                "rigid body; only the continuous or revolute joints of rotor links (leaf links named "
                "prop/rotor/motor or given a rotor model) are locked at zero"
            )
    if locked:
        f.notes.append(f"rotor joints locked at zero (their links' masses merged into the body): {', '.join(locked)}")
    return children, child_of, locked


def _poses(root: str, children: dict[str, list[tuple[str, Pose]]], n_links: int, path: Path) -> dict[str, Pose]:
    """Each link's pose in the root link's frame."""
    link_poses: dict[str, Pose] = {root: Pose.identity()}
    stack = [root]
    while stack:
        parent = stack.pop()
        for child, origin in children[parent]:
            link_poses[child] = link_poses[parent].compose(origin)
            stack.append(child)
    if len(link_poses) != n_links:
        raise URDFError(path, "the joints contain a cycle")
    return link_poses


def _visuals(
    link_els: dict[str, ET.Element],
    link_poses: dict[str, Pose],
    materials: dict[str, tuple[float, ...]],
    package_path: list[Path] | None,
    f: _Findings,
) -> list[Visual]:
    """Every link's visuals, posed in the root link's frame (a mesh that cannot be found is a warning)."""
    visuals: list[Visual] = []
    for name, el in link_els.items():
        for vis in el.findall("visual"):
            o = f.attempt(_origin, f.path, vis)
            v = f.attempt(
                _visual,
                f.path,
                name,
                vis,
                link_poses[name].compose(o or Pose.identity()),
                materials,
                package_path,
                f.warnings,
            )
            if v is not None:
                visuals.append(v)
    return visuals


def _rotors(
    root_el: ET.Element,
    gazebo: list[dict[str, str]],
    link_els: dict[str, ET.Element],
    link_poses: dict[str, Pose],
    inertial_origin: dict[str, Pose],
    total_mass: float,
    f: _Findings,
) -> list[RotorSpec]:
    """The rotors: ``<cosim_rotor>`` elements, else imported from RotorS/Gazebo motor-model plugins or
    gym-pybullet-drones ``<properties>`` (what was imported or ignored is noted)."""
    rotors: list[RotorSpec] = []
    for el in root_el.findall("cosim_rotor"):
        r = f.attempt(_cosim_rotor, f.path, el, link_poses)
        if r is not None:
            rotors.append(r)
    imported: list[RotorSpec] = []
    if gazebo:
        imported = f.attempt(_gazebo_rotors, f.path, gazebo, link_poses) or []
        what = "RotorS/Gazebo motor-model plugins"
    else:
        props = root_el.find("properties")
        what = "gym-pybullet-drones <properties>"
        if props is not None:
            imported = (
                f.attempt(_pybullet_rotors, f.path, props, link_els, link_poses, inertial_origin, total_mass) or []
            )
            used = {"arm", "kf", "km", "thrust2weight", "max_speed_kmh"}
            ignored = sorted(set(props.attrib) - used)
            if ignored and imported:
                f.notes.append(
                    f"<properties> ignored (no counterpart here: drag, ground effect, downwash): {', '.join(ignored)}"
                )
    if imported and rotors:
        f.notes.append(f"{len(imported)} rotors from {what} ignored: <cosim_rotor> gives the rotors")
    elif imported:
        rotors = imported
        f.notes.append(f"{len(imported)} rotors imported from {what}")
    return rotors


def self_contained_description(airframe: Airframe) -> str:
    """The airframe's URDF with every mesh it can read embedded as a ``data:`` URL (base64, with the
    mesh's media type) and every mesh it cannot replaced by the 5 cm sphere the scene shows; a file
    without meshes as it is.

    This is the URDF the log carries on ``/uav{i}/robot_description``: Foxglove's URDF layer resolves a
    mesh's ``filename`` as a URL (``new URL(filename, base)``) and fetches it, and a ``data:`` URL
    needs neither the files nor a ``ROS_PACKAGE_PATH`` on the machine that opens the log. Comments
    and the XML declaration are not kept; links, joints and everything else are.
    """
    path = airframe.path
    text = path.read_text(encoding="utf-8", errors="replace")
    root_el = ET.fromstring(text)
    if root_el.find(".//mesh") is None:
        return text
    for holder in root_el.iter():
        geom = holder.find("geometry") if holder.tag in ("visual", "collision") else None
        mesh = geom.find("mesh") if geom is not None else None
        if geom is None or mesh is None:
            continue
        fname = mesh.get("filename", "")
        found = resolve_mesh(path, fname, list(airframe.package_path))
        media = MESH_TYPES.get(Path(fname).suffix.lower(), "")
        try:
            data = found.read_bytes() if found is not None and media else None
        except OSError:
            data = None
        if data is None:
            geom.remove(mesh)
            ET.SubElement(geom, "sphere", radius="0.025")
        else:
            mesh.set("filename", f"data:{media};base64,{base64.b64encode(data).decode('ascii')}")
    return ET.tostring(root_el, encoding="unicode")


def _listed(problems: list[str]) -> str:
    return problems[0] if len(problems) == 1 else f"{len(problems)} problems: " + "; ".join(problems)


def _cosim_rotor(path: Path, el: ET.Element, link_poses: dict[str, Pose]) -> RotorSpec:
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
    return RotorSpec(link, pose.xyz.copy(), pose.R[:, 2].copy(), direction, thrust_max, k_f, k_m)


#: gym-pybullet-drones' kf and km are per (revolution per minute)^2; ours per (rad/s)^2
RPM_TO_RAD_S = 2.0 * math.pi / 60.0
G0 = 9.81


def _pybullet_rotors(
    path: Path, props: ET.Element, link_els, link_poses, inertial_origin, mass: float
) -> list[RotorSpec]:
    """gym-pybullet-drones' rotor model: ``kf``, ``km`` [N/rpm^2, N m/rpm^2], ``thrust2weight``; the
    propellers are the links ``prop{i}_link``, placed by their (massless) inertial origins. Their
    spin alternates as its dynamics' yaw torque has it (``-t0 + t1 - t2 + t3``: props 0 and 2 react
    about -z, direction +1; props 1 and 3 about +z, direction -1)."""
    try:
        kf, km, t2w = (float(props.get(k, "")) for k in ("kf", "km", "thrust2weight"))
    except (TypeError, ValueError):
        raise URDFError(path, "<properties> needs numbers kf, km and thrust2weight for its rotor model") from None
    if not (kf > 0 and km >= 0 and t2w > 0):
        raise URDFError(path, f"<properties>: need kf > 0, km >= 0, thrust2weight > 0 (got {kf}, {km}, {t2w})")
    props_links = sorted((n for n in link_els if re.fullmatch(r"prop\d+_link", n)), key=lambda n: int(n[4:-5]))
    if not props_links:
        raise URDFError(
            path, "<properties> gives a rotor model but no links prop0_link, prop1_link, ... place the rotors"
        )
    thrust_max = t2w * mass * G0 / len(props_links)
    out = []
    for k, n in enumerate(props_links):
        pose = link_poses[n].compose(inertial_origin.get(n, Pose.identity()))
        out.append(
            RotorSpec(
                n,
                pose.xyz.copy(),
                link_poses[n].R[:, 2].copy(),
                1 if k % 2 == 0 else -1,
                thrust_max,
                kf / RPM_TO_RAD_S**2,
                km / kf,
            )
        )
    return out


def _gazebo_motors(root_el: ET.Element) -> list[dict[str, str]]:
    """The RotorS motor-model plugin blocks (``<gazebo><plugin filename="...motor_model...">``)."""
    out = []
    for plugin in root_el.iter("plugin"):
        if "motor_model" not in (plugin.get("filename", "") + plugin.get("name", "")):
            continue
        out.append(
            {child.tag: (child.text or "").strip() for child in plugin}
            | {"link": (plugin.findtext("linkName") or "").strip()}
        )
    return out


def _gazebo_rotors(path: Path, motors: list[dict[str, str]], link_poses: dict[str, Pose]) -> list[RotorSpec]:
    """RotorS's motor model: thrust = motorConstant omega^2, reaction torque = momentConstant thrust,
    omega <= maxRotVelocity [rad/s], turningDirection cw/ccw."""
    out = []
    for m in motors:
        link = m["link"]
        if link not in link_poses:
            raise URDFError(path, f"motor-model plugin: linkName {link!r} is not a link")
        try:
            kf, km, wmax = float(m["motorConstant"]), float(m["momentConstant"]), float(m["maxRotVelocity"])
        except (KeyError, ValueError):
            raise URDFError(
                path,
                f"motor-model plugin of {link!r}: needs motorConstant, momentConstant and maxRotVelocity as numbers",
            ) from None
        turning = m.get("turningDirection", "ccw").lower()
        if turning not in ("cw", "ccw") or not (kf > 0 and km >= 0 and wmax > 0):
            raise URDFError(
                path,
                f"motor-model plugin of {link!r}: turningDirection cw or ccw, motorConstant > 0, "
                "momentConstant >= 0, maxRotVelocity > 0",
            )
        pose = link_poses[link]
        out.append(
            RotorSpec(link, pose.xyz.copy(), pose.R[:, 2].copy(), 1 if turning == "ccw" else -1, kf * wmax**2, kf, km)
        )
    return out
