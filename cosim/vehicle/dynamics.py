"""Rigid-body dynamics of one vehicle in the paper's coordinates, from its URDF, with Pinocchio.

The paper (docs/control-law.md §1, eq. 3) writes the UAV as

    M(eta) eta'' + C(eta, eta') eta' + G(eta) = tau        eta = [x, y, z, phi, theta, psi]

with ZYX Euler angles (R = Rz(psi) Ry(theta) Rx(phi)). The airframe URDF is attached to the world
by a Translation joint and a SphericalZYX joint (Pinocchio's configuration of the latter is the ZYX
Euler angles ``[psi, theta, phi]``, its velocity their rates), so Pinocchio's ``crba``,
``computeCoriolisMatrix``, ``computeGeneralizedGravity`` and ``aba`` give exactly those terms; the
chain of six single-DoF joints PX, PY, PZ, RZ(psi), RY(theta), RX(phi) with massless intermediate
bodies gives the same (``joints="chain"``, the reference the tests hold it to). Pinocchio's
configuration is ``q = [x, y, z, psi, theta, phi]``; the API takes and returns the paper's order.

``pin.JointModelComposite`` is deliberately not used, and the matrix ``C`` alone comes from the chain:
in pin 4.1 ``computeCoriolisMatrix`` is wrong for both Composite and SphericalZYX joints
(``C v + g != rnea(q, v, 0)``; upstream pinocchio issue 2053). The law needs ``C eta'`` only, which
``nonLinearEffects`` gives right for every joint.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import EulerSingularityError, URDFError
from .urdf import Airframe, load_airframe, rpy_matrix

#: eta index -> Pinocchio q index (and back: the permutation is its own inverse).
PERM = np.array([0, 1, 2, 5, 4, 3])
_PERM_2D = np.ix_(PERM, PERM)
#: flat indices into Pinocchio's upper-triangular ``data.M`` of the full, permuted ``M(eta)``
_SYM_PERM = np.array([[min(PERM[r], PERM[c]) * 6 + max(PERM[r], PERM[c]) for c in range(6)] for r in range(6)])


def _spherical() -> tuple:
    return ((pin.JointModelTranslation(), "xyz"), (pin.JointModelSphericalZYX(), "psi_theta_phi"))


def _chain() -> tuple:
    return (
        (pin.JointModelPX(), "x"),
        (pin.JointModelPY(), "y"),
        (pin.JointModelPZ(), "z"),
        (pin.JointModelRZ(), "psi"),
        (pin.JointModelRY(), "theta"),
        (pin.JointModelRX(), "phi"),
    )


def _attach(model: pin.Model, joints: str, body: pin.Inertia) -> int:
    """Add the ``joints`` chain and the airframe's body to ``model``; the body's joint id."""
    jid = 0
    for joint, name in JOINTS[joints]():
        jid = model.addJoint(jid, joint, pin.SE3.Identity(), name)
    model.appendBodyToJoint(jid, body, pin.SE3.Identity())
    return jid


#: The joints between the world and the airframe, both with ``q = [x, y, z, psi, theta, phi]`` and
#: ``v = q'``: Translation + SphericalZYX (whose configuration is the ZYX Euler angles and whose
#: velocity is their rates: exactly the paper's eta and eta', in two joints) or the six-joint chain
#: with five massless bodies between (the same dynamics at more cost, docs/control-law.md §1).
JOINTS = {"spherical": _spherical, "chain": _chain}


@dataclass(frozen=True)
class InertiaOverride:
    """A deliberate mismatch between the plant's and a controller's copy of a vehicle.

    ``mass_scale`` scales the whole airframe (mass and rotational inertia, same geometry);
    ``extra_inertia`` (3,) is added to the diagonal of the rotational inertia about the centre of
    mass [kg m^2].
    """

    mass_scale: float = 1.0
    extra_inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)


class VehicleDynamics:
    """``M(eta)``, ``C(eta, eta')``, ``G(eta)`` and forward dynamics of one URDF airframe.

    Owns a Pinocchio ``Model`` (fixed) and ``Data`` (scratch space, reused by every call, so one
    instance must not be shared between threads).

    Parameters
    ----------
    urdf : path of the airframe URDF (checked by :func:`cosim.vehicle.urdf.load_airframe`).
    override : optional mass/inertia mismatch, see :class:`InertiaOverride`.
    gravity : magnitude of gravity along world -z [m/s^2].
    singularity_margin : pitch within this angle [rad] of +-pi/2 is refused by
        :meth:`check_attitude`.
    package_path : folders searched first for ``package://`` meshes (the scene only).
    joints : how the airframe is attached to the world, a key of :data:`JOINTS`: ``"spherical"``
        (Translation + SphericalZYX, the default) or ``"chain"`` (six single-DoF joints, the reference
        the tests hold it to).
    """

    def __init__(
        self,
        urdf: str | Path,
        override: InertiaOverride | None = None,
        gravity: float = 9.81,
        singularity_margin: float = 0.05,
        package_path: list[Path] | None = None,
        joints: str = "spherical",
    ):
        self.airframe: Airframe = load_airframe(urdf, package_path)
        self.override = override or InertiaOverride()
        self.singularity_margin = float(singularity_margin)
        path = self.airframe.path
        try:
            xml = self.airframe.pinocchio_xml  # rotor joints locked, where the file has moving ones
            fixed = pin.buildModelFromXML(xml) if xml is not None else pin.buildModelFromUrdf(str(path))
        except Exception as exc:  # pinocchio raises plain RuntimeError / ValueError
            raise URDFError(path, f"Pinocchio could not parse it: {exc}") from None
        # With no moving joint, Pinocchio merges every link's inertial into the universe body:
        # that is the airframe's inertia about the root link origin.
        inertia = fixed.inertias[0]
        ov = self.override
        if ov.mass_scale <= 0 or not np.isfinite(ov.mass_scale):
            raise URDFError(path, f"mass_scale must be a finite number > 0, got {ov.mass_scale}")
        extra = np.asarray(ov.extra_inertia, dtype=float)
        if extra.shape != (3,) or not np.all(np.isfinite(extra)):
            raise URDFError(path, f"extra_inertia must be 3 finite numbers, got {ov.extra_inertia}")
        I_com = ov.mass_scale * inertia.inertia + np.diag(extra)
        if np.linalg.eigvalsh(I_com)[0] <= 0:
            raise URDFError(path, f"extra_inertia {extra.tolist()} makes the inertia not positive definite")
        body_inertia = pin.Inertia(ov.mass_scale * inertia.mass, inertia.lever.copy(), I_com)

        if joints not in JOINTS:
            raise ValueError(f"joints must be one of {sorted(JOINTS)}, got {joints!r}")
        self.joints = joints
        model = pin.Model()
        model.name = self.airframe.name
        jid = _attach(model, joints, body_inertia)
        self.body_joint = jid
        for link, pose in self.airframe.link_poses.items():
            model.addFrame(pin.Frame(link, jid, 0, pin.SE3(pose.R, pose.xyz), pin.FrameType.OP_FRAME))
        model.gravity = pin.Motion(np.array([0.0, 0.0, -float(gravity), 0.0, 0.0, 0.0]))
        self.model = model
        self.data = model.createData()
        # computeCoriolisMatrix is wrong for SphericalZYX in pin 4.1 (C v + g != rnea(q, v, 0), as for
        # JointModelComposite, upstream issue 2053): the matrix C alone comes from the chain
        self._chain = model
        if joints != "chain":
            self._chain = pin.Model()
            _attach(self._chain, "chain", body_inertia)
            self._chain.gravity = model.gravity
        self._chain_data = self._chain.createData()
        self.mass = float(body_inertia.mass)
        self.com = np.array(body_inertia.lever)  # (3,) in the body frame [m]
        self.inertia_com = np.array(body_inertia.inertia)  # (3, 3) about the com [kg m^2]
        self._zero = np.zeros(6)

    # --- the paper's terms, eta order -----------------------------------------------------
    def M(self, eta: np.ndarray) -> np.ndarray:
        """Inertia matrix ``M(eta)``, (6,) -> (6, 6), symmetric positive definite."""
        # the pin >= 3 binding returns the symmetrised matrix (tests check symmetry)
        return pin.crba(self.model, self.data, eta[PERM])[_PERM_2D]

    def C(self, eta: np.ndarray, eta_dot: np.ndarray) -> np.ndarray:
        """Coriolis matrix with ``M' - 2C`` skew-symmetric, (6,), (6,) -> (6, 6)."""
        return pin.computeCoriolisMatrix(self._chain, self._chain_data, eta[PERM], eta_dot[PERM])[_PERM_2D]

    def G(self, eta: np.ndarray) -> np.ndarray:
        """Generalized gravity ``G(eta)``, (6,) -> (6,)."""
        return pin.computeGeneralizedGravity(self.model, self.data, eta[PERM])[PERM]

    def terms(self, eta: np.ndarray, eta_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(M, C eta', G)`` by the three passes the law needs, eta order: (6, 6), (6,), (6,).

        ``crba``, ``nonLinearEffects`` (``C eta' + G`` by RNEA, no Coriolis matrix) and
        ``computeGeneralizedGravity`` (not ``computeAllTerms``, which also computes Jacobians, the centre of
        mass and the energies), the calls the compiled core makes.
        Equal to ``M``, ``C @ eta'``, ``G`` to about 1e-14 (not bit for bit: other arithmetic).
        """
        m, d = self.model, self.data
        q = eta[PERM]
        pin.crba(m, d, q, pin.Convention.LOCAL)
        pin.nonLinearEffects(m, d, q, eta_dot[PERM])
        g = pin.computeGeneralizedGravity(m, d, q)
        # Pinocchio fills the upper triangle of data.M: mirror and permute in one gather
        return d.M.ravel().take(_SYM_PERM), (d.nle - g)[PERM], g[PERM]

    def nonlinear_effects(self, eta: np.ndarray, eta_dot: np.ndarray) -> np.ndarray:
        """``C(eta, eta') eta' + G(eta)`` via ``rnea(q, v, 0)``, (6,), (6,) -> (6,)."""
        return pin.rnea(self.model, self.data, eta[PERM], eta_dot[PERM], self._zero)[PERM]

    def forward_dynamics(self, eta: np.ndarray, eta_dot: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``eta'' = M^{-1}(tau - C eta' - G)`` with Pinocchio ``aba``. All (6,), eta order.

        Drag and disturbances enter as part of ``tau`` (subtract them first).
        """
        return pin.aba(self.model, self.data, eta[PERM], eta_dot[PERM], tau[PERM])[PERM]

    def inverse_dynamics(self, eta: np.ndarray, eta_dot: np.ndarray, eta_ddot: np.ndarray) -> np.ndarray:
        """``tau = M eta'' + C eta' + G`` with Pinocchio ``rnea``. All (6,), eta order."""
        return pin.rnea(self.model, self.data, eta[PERM], eta_dot[PERM], eta_ddot[PERM])[PERM]

    # --- attitude, pose, wrenches -------------------------------------------------------------
    def check_attitude(self, eta: np.ndarray) -> None:
        """Raise :class:`EulerSingularityError` when pitch is within the margin of +-pi/2."""
        theta = float(eta[4])
        if abs(np.cos(theta)) < np.sin(self.singularity_margin):
            raise EulerSingularityError(
                f"pitch theta = {theta:.6f} rad is within {self.singularity_margin} rad of +-pi/2, "
                "the singularity of the ZYX Euler angles eta uses"
            )

    def body_jacobian(self, eta: np.ndarray) -> np.ndarray:
        """``J`` (6, 6) with ``[v_body; omega_body] = J eta'`` (body frame at the root link origin).

        A body wrench ``w = [F_body; tau_body]`` is the generalized force ``tau = J^T w``.
        """
        q = eta[PERM]
        pin.computeJointJacobians(self.model, self.data, q)
        J = pin.getJointJacobian(self.model, self.data, self.body_joint, pin.ReferenceFrame.LOCAL)
        return J[:, PERM]

    @staticmethod
    def rotation(eta: np.ndarray) -> np.ndarray:
        """World-from-body rotation ``Rz(psi) Ry(theta) Rx(phi)``, (6,) -> (3, 3): URDF's roll-pitch-yaw
        convention, so :func:`cosim.vehicle.urdf.rpy_matrix` of ``[phi, theta, psi]``."""
        return rpy_matrix(eta[3:6])

    @staticmethod
    def quaternion(eta: np.ndarray) -> np.ndarray:
        """Body attitude as a unit quaternion ``[x, y, z, w]`` (Foxglove's order), (6,) -> (4,)."""
        hf, ht, hp = 0.5 * eta[3], 0.5 * eta[4], 0.5 * eta[5]
        cf, sf, ct, st, cp, sp = np.cos(hf), np.sin(hf), np.cos(ht), np.sin(ht), np.cos(hp), np.sin(hp)
        return np.array(
            [
                sf * ct * cp - cf * st * sp,
                cf * st * cp + sf * ct * sp,
                cf * ct * sp - sf * st * cp,
                cf * ct * cp + sf * st * sp,
            ]
        )
