"""Independent numeric reference of a robot's kinematics, computed through Pinocchio.

The generated code (sympy path) is checked against this module, so this module shares nothing with
it: it reads only the robot description (:mod:`mrpgen.description`) and computes every kinematic
quantity from a ``pinocchio.Model`` built here.

Model layout (one ``pinocchio.Model``, all joints with ``nq == nv`` so that ``v = dq/dt``):

* Platform: a chain of 1-DOF joints from the universe. Planar: PX, PY, RZ (q = x, y, phi).
  Spatial: PX, PY, PZ, RZ(yaw), RY(pitch), RX(roll), so the platform rotation is
  R = Rz(yaw) Ry(pitch) Rx(roll). Pinocchio orders q along the chain, so the spatial platform q is
  (x, y, z, yaw, pitch, roll): the pose (x, y, z, roll, pitch, yaw) with the Euler angles reversed.
  :attr:`PinocchioReference.pose_to_q` holds that permutation (identity for planar robots).
  A frame sits at every platform attachment point (placement b in the platform frame).
* Base points: frames on the universe (placement A).
* Every leg: its own serial chain from its base point. Planar R-P-R: RZ, PX (prismatic along the
  rotated x axis), RZ. Spatial: RX, RY (the universal joint), PZ, SphericalZYX; every spatial
  distance chain (U-P-S, S-P-S, S-P-U) is modelled as U-P-S, which has the same leg-length
  relation and no idle spin about the leg axis. The prismatic joint is placed at ``offset`` along
  its axis, so its coordinate IS the actuator reading theta_k and the leg length is offset + theta.
  A frame ``<leg>_end`` sits at the last joint.
* Loop closure: one ``pinocchio.FrameAnchorConstraintModel`` per leg, anchoring the leg-end frame
  to the platform frame at the leg's attachment point (position and orientation; the last leg
  joint absorbs the orientation). Its residual is log6(c1Mc2) in the leg-end frame; for planar
  robots the rows (vx, vy, wz) are kept, the other three vanish identically.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from mrpgen import description as d
from mrpgen.errors import MrpgenError, NumericalFailure

#: Platform chain: (pose coordinate name, Pinocchio joint) from the universe outwards.
PLATFORM_CHAIN = {
    "planar": (("x", "PX"), ("y", "PY"), ("phi", "RZ")),
    "spatial": (("x", "PX"), ("y", "PY"), ("z", "PZ"),
                ("yaw", "RZ"), ("pitch", "RY"), ("roll", "RX")),
}
JOINT_MODELS = {"PX": pin.JointModelPX, "PY": pin.JointModelPY, "PZ": pin.JointModelPZ,
                "RX": pin.JointModelRX, "RY": pin.JointModelRY, "RZ": pin.JointModelRZ,
                "S": pin.JointModelSphericalZYX}
#: Rows of a 6D constraint (linear; angular) that are meaningful for a planar robot.
CONSTRAINT_ROWS = {"planar": [0, 1, 5], "spatial": [0, 1, 2, 3, 4, 5]}
#: Sampling half-widths of random poses around home: (position [m], angle [rad]).
SAMPLE_SPAN = {"planar": (0.08, 0.4), "spatial": (0.05, 0.15)}
#: Methods :meth:`PinocchioReference.param_fd` may differentiate.
FD_METHODS = ("closure_residual", "closure_jacobian_pose", "closure_jacobian_theta", "indicator",
              "ik")


def _se3(translation: Sequence[float]) -> pin.SE3:
    return pin.SE3(np.eye(3), np.asarray(translation, dtype=float))


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


class PinocchioReference:
    """Closure, Jacobians, IK/FK, full-chain constraints and scheme rates of one robot.

    ``params``: None (nominal), a mapping overriding some parameters, or a full vector in
    ``robot.parameter_names`` order. Poses follow the description's pose convention; actuator
    vectors have one entry per leg in description order.
    """

    def __init__(self, robot: d.RobotDescription, params=None):
        self.robot = robot
        values = robot.values(params)
        self.params = np.array([values[n] for n in robot.parameter_names])
        self.space = robot.space
        self.dof = robot.dof
        self.m = robot.m
        self.n_pose = len(robot.pose_names)
        chain = PLATFORM_CHAIN[self.space]
        #: q_platform = pose[pose_to_q]
        self.pose_to_q = np.array([robot.pose_names.index(name) for name, _ in chain])
        self.offsets = np.array([robot.offset(leg, values) for leg in robot.legs])
        self._rows = CONSTRAINT_ROWS[self.space]

        model = pin.Model()
        model.name = robot.name
        parent = 0
        for name, kind in chain:
            parent = model.addJoint(parent, JOINT_MODELS[kind](), pin.SE3.Identity(),
                                    f"platform_{name}")
        self._platform_joint = parent
        for name in robot.base_points:
            model.addFrame(pin.Frame(name, 0, _se3(self._p3(robot.base_point(name, values))),
                                     pin.FrameType.OP_FRAME))
        for name in robot.platform_points:
            b = self._p3(robot.platform_point(name, values))
            model.addFrame(pin.Frame(name, parent, _se3(b), pin.FrameType.OP_FRAME))

        #: velocity (= configuration) index of every leg's prismatic joint, i.e. of theta_k
        self.prismatic_index: list[int] = []
        self._leg_q: list[slice] = []
        self._leg_end: list[int] = []
        for leg, off in zip(robot.legs, self.offsets, strict=True):
            a = self._p3(robot.base_point(leg.base, values))
            if self.space == "planar":
                specs = [("R1", "RZ", _se3(a)), ("P", "PX", _se3([off, 0, 0])),
                         ("R2", "RZ", pin.SE3.Identity())]
            else:
                specs = [("U1", "RX", _se3(a)), ("U2", "RY", pin.SE3.Identity()),
                         ("P", "PZ", _se3([0, 0, off])), ("S", "S", pin.SE3.Identity())]
            jid = 0
            ids = []
            for tag, kind, placement in specs:
                jid = model.addJoint(jid, JOINT_MODELS[kind](), placement, f"{leg.name}_{tag}")
                ids.append(jid)
            model.addFrame(pin.Frame(f"{leg.name}_end", jid, pin.SE3.Identity(),
                                     pin.FrameType.OP_FRAME))
            prismatic = ids[[tag for tag, _, _ in specs].index("P")]
            self.prismatic_index.append(model.joints[prismatic].idx_v)
            first = model.joints[ids[0]].idx_q
            last = model.joints[ids[-1]].idx_q + model.joints[ids[-1]].nq
            self._leg_q.append(slice(first, last))
            self._leg_end.append(jid)
        assert model.nq == model.nv
        self.model = model
        self.data = model.createData()
        self._fid_base = [model.getFrameId(leg.base) for leg in robot.legs]
        self._fid_platform = [model.getFrameId(leg.platform) for leg in robot.legs]
        self.constraints = []
        for leg, jend in zip(robot.legs, self._leg_end, strict=True):
            b = self._p3(robot.platform_point(leg.platform, values))
            self.constraints.append(pin.FrameAnchorConstraintModel(
                model, jend, pin.SE3.Identity(), self._platform_joint, _se3(b)))
        self._constraint_data = [c.createData() for c in self.constraints]

    # ------------------------------------------------------------------ helpers
    def _p3(self, point: np.ndarray) -> np.ndarray:
        """A description point as a 3-vector (planar points lie in z = 0)."""
        return np.append(point, 0.0) if self.space == "planar" else np.asarray(point, float)

    def q_of_pose(self, pose: Sequence[float]) -> np.ndarray:
        """Full configuration with the platform at ``pose`` and every leg joint at zero."""
        q = np.zeros(self.model.nq)
        q[:self.n_pose] = np.asarray(pose, dtype=float)[self.pose_to_q]
        return q

    def _leg_vectors(self, pose: Sequence[float]) -> np.ndarray:
        """B_k - A_k (rows, 3D) from Pinocchio's frame placements."""
        pin.framesForwardKinematics(self.model, self.data, self.q_of_pose(pose))
        omf = self.data.oMf
        return np.array([omf[fb].translation - omf[fa].translation
                         for fb, fa in zip(self._fid_platform, self._fid_base, strict=True)])

    def subsets(self) -> list[tuple[int, ...]]:
        """All delta-subsets of legs (sorted, ascending): the index sets of the indicators."""
        return list(itertools.combinations(range(self.m), self.dof))

    # ------------------------------------------------------------------ scalar closure
    def closure_residual(self, pose: Sequence[float], theta: Sequence[float]) -> np.ndarray:
        """g_k = |B_k(x) - A_k|^2 - (offset_k + theta_k)^2 for every leg, shape (m,)."""
        v = self._leg_vectors(pose)
        length = self.offsets + np.asarray(theta, dtype=float)
        return np.einsum("ij,ij->i", v, v) - length**2

    def closure_jacobian_pose(self, pose: Sequence[float]) -> np.ndarray:
        """r_k = dg_k/dx = 2 (B_k - A_k)^T dB_k/dx, shape (m, n_pose).

        dB_k/dq is the linear part of Pinocchio's frame Jacobian (LOCAL_WORLD_ALIGNED) on the
        platform chain; its columns are reordered from chain order to pose order.
        """
        q = self.q_of_pose(pose)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        omf = self.data.oMf
        out = np.empty((self.m, self.n_pose))
        for k, (fb, fa) in enumerate(zip(self._fid_platform, self._fid_base, strict=True)):
            jac = pin.getFrameJacobian(self.model, self.data, fb,
                                       pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            row = 2.0 * (omf[fb].translation - omf[fa].translation) @ jac[:3, :self.n_pose]
            out[k, self.pose_to_q] = row
        return out

    def closure_jacobian_theta(self, pose: Sequence[float], theta: Sequence[float]) -> np.ndarray:
        """dg/dtheta = diag(-2 (offset_k + theta_k)), shape (m, m)."""
        return np.diag(-2.0 * (self.offsets + np.asarray(theta, dtype=float)))

    def ik(self, pose: Sequence[float]) -> np.ndarray:
        """Actuator readings theta_k = |B_k - A_k| - offset_k, shape (m,)."""
        return np.linalg.norm(self._leg_vectors(pose), axis=1) - self.offsets

    def fk(self, theta: Sequence[float], actuators: Sequence[int], guess: Sequence[float],
           tol: float = 1e-13, max_iter: int = 50) -> tuple[np.ndarray, str]:
        """Pose from the readings of the delta legs ``actuators``, by Newton from ``guess``.

        ``theta`` is either all m readings or the delta readings of ``actuators`` in that order.
        Returns (pose, status) with status 'ok', 'no_convergence' or 'singular' (the subset's
        Jacobian lost rank at an iterate; the pose returned is that iterate).
        """
        sel = list(actuators)
        if len(sel) != self.dof or len(set(sel)) != self.dof:
            raise ValueError(f"fk needs {self.dof} distinct legs, got {sel}")
        th = np.asarray(theta, dtype=float)
        full = np.zeros(self.m)
        if th.shape == (self.m,):
            full = th
        elif th.shape == (self.dof,):
            full[sel] = th
        else:
            raise ValueError(f"theta must have {self.m} or {self.dof} entries")
        x = np.array(guess, dtype=float)
        for _ in range(max_iter):
            g = self.closure_residual(x, full)[sel]
            jac = self.closure_jacobian_pose(x)[sel]
            sv = np.linalg.svd(jac, compute_uv=False)
            if sv[-1] <= 1e-12 * sv[0]:
                return x, "singular"
            dx = np.linalg.solve(jac, -g)
            x = x + dx
            if np.linalg.norm(dx) <= tol * (1.0 + np.linalg.norm(x)):
                return x, "ok"
        return x, "no_convergence"

    def indicator(self, pose: Sequence[float], subset: Sequence[int]) -> float:
        """F_S(x) = det of the rows r_k, k in S ascending (S a delta-subset of legs)."""
        sel = sorted(subset)
        if len(sel) != self.dof:
            raise ValueError(f"an indicator needs {self.dof} legs, got {sel}")
        return float(np.linalg.det(self.closure_jacobian_pose(pose)[sel]))

    # ------------------------------------------------------------------ full chains
    def leg_joint_configuration(self, pose: Sequence[float]) -> np.ndarray:
        """Full configuration q (platform + every leg joint) closing all legs at ``pose``.

        Analytic: the first joint(s) point the leg at its platform point, the prismatic
        coordinate is the reading theta_k, and the last joint takes up the platform orientation.
        """
        q = self.q_of_pose(pose)
        pin.framesForwardKinematics(self.model, self.data, q)
        omf = self.data.oMf
        rot_p = self.data.oMi[self._platform_joint].rotation
        for k in range(self.m):
            u = omf[self._fid_platform[k]].translation - omf[self._fid_base[k]].translation
            length = float(np.linalg.norm(u))
            theta = length - self.offsets[k]
            if self.space == "planar":
                a1 = math.atan2(u[1], u[0])
                a3 = math.remainder(float(pose[2]) - a1, 2.0 * math.pi)
                q[self._leg_q[k]] = [a1, theta, a3]
            else:
                # Rx(a) Ry(b) e_z = (sin b, -sin a cos b, cos a cos b) = u / |u|
                a = math.atan2(-u[1], u[2])
                b = math.asin(max(-1.0, min(1.0, u[0] / length)))
                rpy = pin.rpy.matrixToRpy((_rx(a) @ _ry(b)).T @ rot_p)
                q[self._leg_q[k]] = [a, b, theta, rpy[2], rpy[1], rpy[0]]
        return q

    def constraint_residual(self, q: Sequence[float]) -> np.ndarray:
        """Stacked FrameAnchorConstraint residuals log6(c1Mc2) of all legs (meaningful rows)."""
        q = np.asarray(q, dtype=float)
        pin.forwardKinematics(self.model, self.data, q)
        out = []
        for cm, cd in zip(self.constraints, self._constraint_data, strict=True):
            cm.calc(self.model, self.data, cd)
            out.append(np.asarray(cd.constraint_position_error)[self._rows])
        return np.concatenate(out)

    def constraint_jacobian(self, q: Sequence[float]) -> np.ndarray:
        """Stacked constraint Jacobians (relative twist of the anchored frames), (rows, nv).

        This is the velocity-level constraint map; it equals d(constraint_residual)/dq on the
        constraint manifold (residual zero), which is where it is used.
        """
        q = np.asarray(q, dtype=float)
        pin.computeJointJacobians(self.model, self.data, q)
        out = []
        for cm, cd in zip(self.constraints, self._constraint_data, strict=True):
            cm.calc(self.model, self.data, cd)
            out.append(np.asarray(cm.jacobian(self.model, self.data, cd))[self._rows])
        return np.vstack(out)

    def scheme_rates(self, pose: Sequence[float], locked: Sequence[int], driver: int
                     ) -> np.ndarray:
        """Actuator velocities along the 1-DOF motion of scheme (locked, driver), shape (m,).

        Solves [Phi_q; e_l^T; e_j^T] v = [0; 0; 1] on the full chain (the prismatic rates of the
        locked legs 0, the driver's 1) and returns the prismatic rates; entry i of a passive
        actuator i is its back-driven rate, zero at its motion reversal point.
        """
        lock = list(locked)
        if len(lock) != self.dof - 1 or driver in lock or len(set(lock)) != len(lock):
            raise ValueError(f"a scheme locks {self.dof - 1} legs and drives another; got "
                             f"locked={lock}, driver={driver}")
        jac = self.constraint_jacobian(self.leg_joint_configuration(pose))
        sel = np.zeros((self.dof, self.model.nv))
        for r, k in enumerate([*lock, driver]):
            sel[r, self.prismatic_index[k]] = 1.0
        system = np.vstack([jac, sel])
        rhs = np.zeros(system.shape[0])
        rhs[-1] = 1.0
        if np.linalg.cond(system) > 1e12:
            raise NumericalFailure("singular", f"scheme locked={lock}, driver={driver} is "
                                   "singular at this pose")
        return np.linalg.solve(system, rhs)[self.prismatic_index]

    # ------------------------------------------------------------------ parameters
    def param_fd(self, fun_name: str, *args, h: float = 1e-6) -> np.ndarray:
        """d(method output)/d(params) by central differences on rebuilt models, (..., n_params).

        Each parameter is perturbed by +-h, a new :class:`PinocchioReference` is built for each
        perturbation, and ``fun_name`` (one of :data:`FD_METHODS`) is evaluated on ``args``.
        """
        if fun_name not in FD_METHODS:
            raise ValueError(f"param_fd supports {', '.join(FD_METHODS)}, not {fun_name!r}")
        cols = []
        for i in range(len(self.params)):
            vals = []
            for sign in (1.0, -1.0):
                p = self.params.copy()
                p[i] += sign * h
                ref = PinocchioReference(self.robot, p)
                vals.append(np.asarray(getattr(ref, fun_name)(*args), dtype=float))
            cols.append((vals[0] - vals[1]) / (2.0 * h))
        return np.stack(cols, axis=-1)

    def random_parameters(self, rng: np.random.Generator, scale: float = 1e-3) -> np.ndarray:
        """Nominal parameters plus independent uniform perturbations in [-scale, scale]."""
        nominal = self.robot.nominal_vector()
        return nominal + rng.uniform(-scale, scale, size=nominal.shape)

    # ------------------------------------------------------------------ sampling
    def subset_quality(self, pose: Sequence[float]) -> float:
        """Distance from singularity: min over delta-subsets S of sigma_min(normalised J_S).

        Rows are the pose gradients r_k with the angular columns divided by the largest platform
        point radius (all entries then lengths) and each row scaled to unit norm; sigma_min is
        0 at a singularity of F_S and at most 1.
        """
        rows = self.closure_jacobian_pose(pose)
        radius = max(np.linalg.norm(self.robot.platform_point(n, self.params))
                     for n in self.robot.platform_points)
        rows[:, self.robot.dim:] /= max(radius, 1e-9)
        rows /= np.linalg.norm(rows, axis=1, keepdims=True)
        return min(float(np.linalg.svd(rows[list(s)], compute_uv=False)[-1])
                   for s in self.subsets())

    def random_configurations(self, n: int, rng: np.random.Generator, margin: float = 0.01,
                              min_quality: float = 1e-3) -> np.ndarray:
        """``n`` random valid poses near home, shape (n, n_pose).

        Uniform around the home pose (planar +-0.08 m, +-0.4 rad; spatial +-0.05 m, +-0.15 rad);
        a sample is kept when every reading lies at least ``margin`` inside its stroke (and every
        leg is longer than ``margin``) and :meth:`subset_quality` >= ``min_quality`` (every
        delta-subset of legs, hence every indicator and every fk, is well away from singular).
        """
        lin, ang = SAMPLE_SPAN[self.space]
        span = np.array([lin] * self.robot.dim + [ang] * (self.n_pose - self.robot.dim))
        home = np.array(self.robot.home_pose, dtype=float)
        out: list[np.ndarray] = []
        for _ in range(1000 * max(n, 1)):
            if len(out) == n:
                break
            x = home + rng.uniform(-1.0, 1.0, size=self.n_pose) * span
            theta = self.ik(x)
            if np.any(self.offsets + theta < margin):
                continue
            if any(leg.stroke and not leg.stroke[0] + margin <= t <= leg.stroke[1] - margin
                   for leg, t in zip(self.robot.legs, theta, strict=True)):
                continue
            if self.subset_quality(x) >= min_quality:
                out.append(x)
        if len(out) < n:
            raise MrpgenError(f"random_configurations: only {len(out)} of {n} valid poses found")
        return np.array(out)
