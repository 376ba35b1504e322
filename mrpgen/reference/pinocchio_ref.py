"""Independent numeric reference of a robot's kinematics, computed through Pinocchio.

The generated code (sympy path) is checked against this module, so this module shares nothing with
it: it reads only the robot description (:mod:`mrpgen.description`: the parsed expressions of the
file, evaluated with :mod:`mrpgen.expr`; none of the description's numeric helpers ``anchor``,
``leg_ends``, ``distance_residuals``) and computes every kinematic quantity from a
``pinocchio.Model`` built here.

Model layout (one ``pinocchio.Model``, all joints with ``nq == nv`` so that ``v = dq/dt``):

* Platform: a chain of 1-DOF joints from the universe. Planar: PX, PY, RZ (q = x, y, phi).
  Spatial: PX, PY, PZ, RZ(yaw), RY(pitch), RX(roll), so the platform rotation is
  R = Rz(yaw) Ry(pitch) Rx(roll). Pinocchio orders q along the chain, so the spatial platform q is
  (x, y, z, yaw, pitch, roll): the pose (x, y, z, roll, pitch, yaw) with the Euler angles reversed.
  :attr:`PinocchioReference.pose_to_q` holds that permutation (identity for planar robots).
  A point platform (``platform_type: point``) is PX, PY (planar) or PX, PY, PZ (spatial): no
  orientation, B = p + b.
  A frame sits at every platform attachment point (placement b in the platform frame).
* Base points: frames on the universe (placement A).
* Every leg: its own serial chain from its base point, with the actuated joint placed so that its
  coordinate IS the actuator reading theta_k (the offset is in the joint placement).

  - prismatic (R-P-R; U-P-S, S-P-S, S-P-U): planar RZ, PX (along the rotated x axis), RZ;
    spatial RX, RY (the universal joint), PZ, SphericalZYX. Every spatial chain is modelled as
    U-P-S, which has the same leg-length relation and no idle spin about the leg axis. The
    prismatic joint is placed at ``offset`` along its axis: leg length = offset + theta.
  - crank (R-R-R; R-U-S, R-S-S): a revolute at A about the leg axis (planar: z), placed rotated by
    ``offset`` about that axis; the elbow joint at the crank vector c (in the crank frame), so the
    elbow is E(theta) = A + Rot(axis, offset + theta) c. Planar: elbow RZ, then the end RZ at
    distance ``length`` along the elbow frame's x axis. Spatial: the elbow is a universal joint
    (RX, RY), the end a SphericalZYX at distance ``length`` along the U's z axis (R-S-S is
    modelled as R-U-S: same distance relation, no idle spin of the link).
  - slider (P-R-R; P-U-S, P-S-S): a prismatic at A + offset * u along u = ``direction`` / |u|, so
    E(theta) = A + (offset + theta) u; then elbow and end joints as for the crank.

  For spatial crank and slider legs the elbow U and the end S are placed with rotations that make
  the home configuration (home pose, ``home_theta``) the zero of their coordinates, far from their
  gimbal locks (any placement gives the same distance relation). Frames ``<leg>_elbow`` (at E,
  crank and slider legs) and ``<leg>_end`` (at the last joint) are added.
* Loop closure: one ``pinocchio.FrameAnchorConstraintModel`` per leg, anchoring the leg-end frame
  to the platform frame at the leg's attachment point (position and orientation; the last leg
  joint absorbs the orientation). Its residual is log6(c1Mc2) in the leg-end frame; for planar
  robots the rows (vx, vy, wz) are kept, the other three vanish identically.

Scalar closure (the quantity compared with the generated code), for leg k with branch sign
beta_k = ``Leg.branch`` (prismatic legs: -1):

    g_k(x, theta) = -beta_k (|B_k(x) - E_k(theta_k)|^2 - d_k^2),

with B_k the platform frame and E_k the elbow joint's origin of the leg chain at actuated
coordinate theta_k, both from Pinocchio's forward kinematics, and d_k the distance from the elbow
to the end joint in the Pinocchio model. Prismatic legs: E_k = A_k, d_k = offset_k + theta_k, so
g_k = |B_k - A_k|^2 - (offset_k + theta_k)^2 as before. dg_k/dtheta_k < 0 on the home branch.

Lower mobility (R-P-S and P-R-S legs, passive legs): an R-P-S leg is a RevoluteUnaligned about
its ``axis`` at A, a PrismaticUnaligned along the home leg direction (perpendicular to the axis)
placed at ``offset``, and a SphericalZYX; a P-R-S leg is the slider's PrismaticUnaligned, a
RevoluteUnaligned about its ``axis`` at E and a SphericalZYX at ``length`` along the home link
direction (its revolute and spherical coordinates are zero at home); a passive S-S rod is RX,
RY at A and a SphericalZYX at the rod length along the U's z axis; a passive R-P-S is the R-P-S
chain with an idle prismatic.
Each is anchored to the platform like the legs. The passive constraint rows are read off these
chains: plane, h = (B - P_R) . w_R with P_R the revolute's origin and w_R its axis, the angular
column of its Pinocchio joint Jacobian; rod, h = |B - P_U|^2 - l^2 with l the S joint's
placement distance. They follow the m leg rows in closure_residual, closure_jacobian_pose and
indicator_rows (the generated code's layout); every indicator is det[rows of S; passive rows].
The full-chain constraint Jacobian (constraint_jacobian, scheme_rates) never uses them: there the
plane comes from the revolute joints alone.

Inverse kinematics of crank and slider legs (two solutions): along the actuated coordinate the
elbow moves on a circle (crank) or a line (slider). From Pinocchio: crank E(t) = M + cos t U +
sin t V with M + U = E(0), M - U = E(pi) and V = dE/dt(0) (the elbow's joint Jacobian column of
the actuated joint); slider E(t) = E(0) + t u with u = dE/dt. The distance equation is then a
trigonometric (crank) or quadratic (slider) equation in theta with two roots; the reported root is
the one where the sign of d(|B - E|^2 - d^2)/dtheta (from Pinocchio's elbow Jacobian at that root)
equals ``Leg.branch``. Crank readings are reported in (centre - pi, centre + pi] with
``Leg.centre``. A leg that cannot reach its platform point gives nan.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from mrpgen import description as d
from mrpgen import expr as ex
from mrpgen.errors import MrpgenError, NumericalFailure

#: Platform chain: (pose coordinate name, Pinocchio joint) from the universe outwards, by
#: (space, platform type).
PLATFORM_CHAIN = {
    ("planar", "frame"): (("x", "PX"), ("y", "PY"), ("phi", "RZ")),
    ("spatial", "frame"): (("x", "PX"), ("y", "PY"), ("z", "PZ"),
                           ("yaw", "RZ"), ("pitch", "RY"), ("roll", "RX")),
    ("planar", "point"): (("x", "PX"), ("y", "PY")),
    ("spatial", "point"): (("x", "PX"), ("y", "PY"), ("z", "PZ")),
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


def _se3(translation: Sequence[float], rotation: np.ndarray | None = None) -> pin.SE3:
    rot = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    return pin.SE3(rot, np.asarray(translation, dtype=float))


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _unit(v: np.ndarray) -> np.ndarray:
    return np.asarray(v, dtype=float) / np.linalg.norm(v)


def _pointing(u: np.ndarray) -> tuple[float, float]:
    """(a, b) with Rx(a) Ry(b) e_z = u / |u|; Rx(a) Ry(b) e_z = (sin b, -sin a cos b,
    cos a cos b)."""
    u = _unit(u)
    return math.atan2(-u[1], u[2]), math.asin(max(-1.0, min(1.0, float(u[0]))))


def _zyx(rot: np.ndarray) -> list[float]:
    """SphericalZYX coordinates (z, y, x angles) of a rotation matrix."""
    rpy = pin.rpy.matrixToRpy(rot)
    return [rpy[2], rpy[1], rpy[0]]


class PinocchioReference:
    """Closure, Jacobians, IK/FK, full-chain constraints and scheme rates of one robot.

    ``params``: None (nominal), a mapping overriding some parameters, or a full vector in
    ``robot.parameter_names`` order. Poses follow the description's pose convention; actuator
    vectors have one entry per leg in description order.
    """

    def __new__(cls, robot: d.RobotDescription, params=None):
        """Robots with general chain legs get the chain reference (chain_ref.py)."""
        if robot.chains:
            from .chain_ref import ChainReference
            return ChainReference(robot, params)
        return super().__new__(cls)

    def __init__(self, robot: d.RobotDescription, params=None):
        self.robot = robot
        values = robot.values(params)
        self.params = np.array([values[n] for n in robot.parameter_names])
        self.space = robot.space
        self.dof = robot.dof
        self.m = robot.m
        self.npassive = robot.npassive
        self.n_pose = len(robot.pose_names)
        self.kinds = [leg.kind for leg in robot.legs]
        self._prismatic = np.array([kind == "prismatic" for kind in self.kinds])
        #: branch sign beta_k of every leg (prismatic: -1); g_k = -beta_k (|B - E|^2 - d^2)
        self.branch = np.array([leg.branch for leg in robot.legs], dtype=float)
        chain = PLATFORM_CHAIN[self.space, robot.platform_type]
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

        #: velocity (= configuration) index of every leg's actuated joint, i.e. of theta_k
        self.actuator_index: list[int] = []
        self._leg_q: list[slice] = []
        self._leg_end: list[int] = []
        self._leg_joints: list[list[int]] = []  # joint ids of every leg, base outwards
        self._elbow: list[int | None] = []  # joint id at E (crank, slider legs)
        home = np.asarray(robot.home_pose, dtype=float)
        self._extra: list = []  # chains of the passive legs (_passive_chains)
        self._passive: list = []
        for leg, off in zip(robot.legs, self.offsets, strict=True):
            a = self._p3(robot.base_point(leg.base, values))
            specs = self._leg_specs(leg, a, off, values, home)
            jid = 0
            ids = []
            for tag, joint, placement in specs:
                jid = model.addJoint(jid, joint, placement, f"{leg.name}_{tag}")
                ids.append(jid)
            model.addFrame(pin.Frame(f"{leg.name}_end", jid, pin.SE3.Identity(),
                                     pin.FrameType.OP_FRAME))
            tags = [tag for tag, _, _ in specs]
            actuated = ids[tags.index("P" if leg.kind == "prismatic" else "A")]
            self.actuator_index.append(model.joints[actuated].idx_v)
            self._elbow.append(None if leg.kind == "prismatic" else ids[tags.index("E")])
            if leg.kind != "prismatic":
                model.addFrame(pin.Frame(f"{leg.name}_elbow", self._elbow[-1],
                                         pin.SE3.Identity(), pin.FrameType.OP_FRAME))
            first = model.joints[ids[0]].idx_q
            last = model.joints[ids[-1]].idx_q + model.joints[ids[-1]].nq
            self._leg_q.append(slice(first, last))
            self._leg_end.append(jid)
            self._leg_joints.append(ids)
        #: kept name of :attr:`actuator_index` (the actuated joint was always prismatic before)
        self.prismatic_index = self.actuator_index
        assert model.nq == model.nv
        self.model = model
        self.data = model.createData()
        self._fid_base = [model.getFrameId(leg.base) for leg in robot.legs]
        self._fid_platform = [model.getFrameId(leg.platform) for leg in robot.legs]
        #: distal link length d_k of crank and slider legs, read from the Pinocchio model (the
        #: elbow -> end joint placement); nan for prismatic legs
        self.link_length = np.array([
            float(np.linalg.norm(model.jointPlacements[self._leg_end[k]].translation))
            if self._elbow[k] is not None else math.nan for k in range(self.m)])
        if self.space == "spatial" and any(e is not None for e in self._elbow):
            self._align_spatial_legs()
        self._passive_chains(values, home)
        self.constraints = []
        ends = self._leg_end + [c[3] for c in self._extra]
        platforms = [leg.platform for leg in robot.legs] + [c[4] for c in self._extra]
        for jend, pname in zip(ends, platforms, strict=True):
            b = self._p3(robot.platform_point(pname, values))
            self.constraints.append(pin.FrameAnchorConstraintModel(
                self.model, jend, pin.SE3.Identity(), self._platform_joint, _se3(b)))
        self._constraint_data = [c.createData() for c in self.constraints]

    def _passive_chains(self, values, home) -> None:
        """Chains of the passive legs, and per passive constraint (kind, joint id of its
        revolute (plane) or first joint (rod), platform frame id, rod length)."""
        robot, model = self.robot, self.model
        self._extra = []  # (name, joint ids, kind, end joint, platform point) of passive legs
        self._passive = []
        rot = d.platform_rotation(robot, home)
        for c in robot.constraints:
            leg = next((lg for lg in robot.legs if lg.name == c.leg), None)
            if leg is not None:  # an actuated leg: its revolute (R-P-S: at A; P-R-S: at E)
                ids = self._leg_joints[robot.legs.index(leg)]
                rev = ids[0] if leg.joints[0] == "R" else ids[1]
                self._passive.append(("plane", rev, model.getFrameId(c.platform), math.nan))
                continue
            a = robot.base_point(c.base, values)
            b = home[:3] + rot @ robot.platform_point(c.platform, values)
            if c.kind == "plane":
                n = _unit([ex.evaluate(e, values) for e in c.axis])
                u = _unit(b - a)
                specs = [("R", pin.JointModelRevoluteUnaligned(n), _se3(a)),
                         ("P", pin.JointModelPrismaticUnaligned(u), pin.SE3.Identity()),
                         ("S", JOINT_MODELS["S"](), _se3(np.linalg.norm(b - a) * u))]
            else:
                length = ex.evaluate(c.length, values)
                ra, rb = _pointing(b - a)
                specs = [("U1", JOINT_MODELS["RX"](), _se3(a, _rx(ra) @ _ry(rb))),
                         ("U2", JOINT_MODELS["RY"](), pin.SE3.Identity()),
                         ("S", JOINT_MODELS["S"](), _se3([0, 0, length]))]
            jid, ids = 0, []
            for tag, joint, placement in specs:
                jid = model.addJoint(jid, joint, placement, f"{c.leg}_{tag}")
                ids.append(jid)
            self._extra.append((c.leg, ids, c.kind, jid, c.platform))
            length = float(np.linalg.norm(model.jointPlacements[jid].translation))
            self._passive.append((c.kind, ids[0], model.getFrameId(c.platform), length))
        self.data = model.createData()

    def _leg_specs(self, leg: d.Leg, a: np.ndarray, off: float, values, home) -> list:
        """(tag, joint model, placement in the parent joint frame) of one leg, base outwards.
        Tags: 'P' the actuated prismatic of a distance leg, 'A' the actuated joint of a crank or
        slider leg, 'E' the elbow joint (at E), the others passive."""
        J = JOINT_MODELS
        if leg.joints == ("P", "R", "S"):  # slider, revolute about axis at E, link, spherical
            u = _unit([ex.evaluate(e, values) for e in leg.direction])
            n = _unit([ex.evaluate(e, values) for e in leg.axis])
            q0 = self.robot.home_theta[self.robot.legs.index(leg)] + off
            b = home[:3] + d.rotation("spatial", home) @ self.robot.platform_point(
                leg.platform, values)
            w = _unit(b - (a + q0 * u))  # the link at home, perpendicular to n
            length = ex.evaluate(leg.length, values)
            return [("A", pin.JointModelPrismaticUnaligned(u), _se3(a + off * u)),
                    ("E", pin.JointModelRevoluteUnaligned(n), pin.SE3.Identity()),
                    ("S", J["S"](), _se3(length * w))]
        if leg.joints == ("R", "P", "S"):  # base revolute about axis: the leg stays in a plane
            n = _unit([ex.evaluate(e, values) for e in leg.axis])
            b = home[:3] + d.rotation("spatial", home) @ self.robot.platform_point(
                leg.platform, values)
            u = _unit(b - a)
            return [("R1", pin.JointModelRevoluteUnaligned(n), _se3(a)),
                    ("P", pin.JointModelPrismaticUnaligned(u), _se3(off * u)),
                    ("S", J["S"](), pin.SE3.Identity())]
        if leg.kind == "prismatic":
            if self.space == "planar":
                return [("R1", J["RZ"](), _se3(a)), ("P", J["PX"](), _se3([off, 0, 0])),
                        ("R2", J["RZ"](), pin.SE3.Identity())]
            return [("U1", J["RX"](), _se3(a)), ("U2", J["RY"](), pin.SE3.Identity()),
                    ("P", J["PZ"](), _se3([0, 0, off])), ("S", J["S"](), pin.SE3.Identity())]
        length = ex.evaluate(leg.length, values)
        if leg.kind == "crank":
            c = self._p3(np.array([ex.evaluate(e, values) for e in leg.crank]))
            axis = (np.array([0.0, 0.0, 1.0]) if self.space == "planar"
                    else _unit([ex.evaluate(e, values) for e in leg.axis]))
            first = ("A", pin.JointModelRevoluteUnaligned(axis),
                     _se3(a, pin.AngleAxis(off, axis).matrix()))
            elbow = _se3(c)
        else:
            u = _unit(self._p3(np.array([ex.evaluate(e, values) for e in leg.direction])))
            first = ("A", pin.JointModelPrismaticUnaligned(u), _se3(a + off * u))
            elbow = pin.SE3.Identity()
        if self.space == "planar":
            return [first, ("E", J["RZ"](), elbow), ("R3", J["RZ"](), _se3([length, 0, 0]))]
        return [first, ("E", J["RX"](), elbow), ("U2", J["RY"](), pin.SE3.Identity()),
                ("S", J["S"](), _se3([0, 0, length]))]

    def _align_spatial_legs(self) -> None:
        """Re-place the elbow U and end S of spatial crank/slider legs so that their coordinates
        are zero at the home configuration (far from the gimbal locks of RX-RY and ZYX)."""
        robot = self.robot
        home = np.asarray(robot.home_pose, dtype=float)
        theta = (np.asarray(robot.home_theta, dtype=float) if robot.home_theta
                 else np.zeros(self.m))
        q = self.leg_joint_configuration(home, theta)
        for k in range(self.m):
            if self._elbow[k] is None or robot.legs[k].joints == ("P", "R", "S"):
                continue  # (P-R-S: its revolute and spherical are zero at home by placement)
            e, u2, s = self._leg_joints[k][1:4]
            qk = q[self._leg_q[k]]  # (actuated, U a, U b, S z, y, x)
            pe = self.model.jointPlacements[e]
            self.model.jointPlacements[e] = pin.SE3(pe.rotation @ _rx(qk[1]) @ _ry(qk[2]),
                                                    pe.translation)
            ps = self.model.jointPlacements[s]
            zyx = pin.rpy.rpyToMatrix(qk[5], qk[4], qk[3])
            self.model.jointPlacements[s] = pin.SE3(zyx, ps.translation)
        self.data = self.model.createData()

    # ------------------------------------------------------------------ helpers
    def _p3(self, point: np.ndarray) -> np.ndarray:
        """A description point as a 3-vector (planar points lie in z = 0)."""
        return np.append(point, 0.0) if self.space == "planar" else np.asarray(point, float)

    def q_of_pose(self, pose: Sequence[float], theta: Sequence[float] | None = None
                  ) -> np.ndarray:
        """Full configuration with the platform at ``pose``, the actuated joints at ``theta``
        (default zero) and every passive leg joint at zero."""
        q = np.zeros(self.model.nq)
        q[:self.n_pose] = np.asarray(pose, dtype=float)[self.pose_to_q]
        if theta is not None:
            q[self.actuator_index] = np.asarray(theta, dtype=float)
        return q

    def _ends(self, pose: Sequence[float], theta: Sequence[float] | None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(B_k - E_k rows, d_k^2, beta_k) from Pinocchio's frame placements at (pose, theta);
        prismatic legs: E_k = A_k and d_k = offset_k + theta_k. Also leaves ``self.data`` at
        that configuration with frame placements updated."""
        th = np.zeros(self.m) if theta is None else np.asarray(theta, dtype=float)
        pin.framesForwardKinematics(self.model, self.data, self.q_of_pose(pose, th))
        omf, omi = self.data.oMf, self.data.oMi
        v = np.empty((self.m, 3))
        dist2 = np.empty(self.m)
        for k in range(self.m):
            b = omf[self._fid_platform[k]].translation
            if self._elbow[k] is None:
                v[k] = b - omf[self._fid_base[k]].translation
                dist2[k] = (self.offsets[k] + th[k]) ** 2
            else:
                v[k] = b - omi[self._elbow[k]].translation
                dist2[k] = self.link_length[k] ** 2
        return v, dist2, self.branch

    def _leg_vectors(self, pose: Sequence[float]) -> np.ndarray:
        """B_k - A_k (rows, 3D) from Pinocchio's frame placements."""
        pin.framesForwardKinematics(self.model, self.data, self.q_of_pose(pose))
        omf = self.data.oMf
        return np.array([omf[fb].translation - omf[fa].translation
                         for fb, fa in zip(self._fid_platform, self._fid_base, strict=True)])

    def _theta_or_ik(self, pose, theta) -> np.ndarray:
        return self.ik(pose) if theta is None else np.asarray(theta, dtype=float)

    def subsets(self) -> list[tuple[int, ...]]:
        """All delta-subsets of legs (sorted, ascending): the index sets of the indicators."""
        return list(itertools.combinations(range(self.m), self.dof))

    # ------------------------------------------------------------------ scalar closure
    def closure_residual(self, pose: Sequence[float], theta: Sequence[float]) -> np.ndarray:
        """g_k = -beta_k (|B_k(x) - E_k(theta_k)|^2 - d_k^2) for every leg, shape (m,).

        Prismatic legs: g_k = |B_k - A_k|^2 - (offset_k + theta_k)^2 (beta_k = -1). B_k, E_k and
        d_k come from the Pinocchio model (module docstring).
        """
        v, dist2, beta = self._ends(pose, theta)
        g = -beta * (np.einsum("ij,ij->i", v, v) - dist2)
        return np.concatenate([g, self.passive_residual(pose)])

    def _passive_vectors(self, pose) -> tuple[list, list]:
        """Per passive constraint: (B - P, w) with P the origin of its first joint and w the
        revolute's world axis (plane) or 2 (B - P) (rod), from Pinocchio's kinematics."""
        q = self.q_of_pose(pose)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.framesForwardKinematics(self.model, self.data, q)
        vecs, ws = [], []
        for kind, jid, fid, _ in self._passive:
            v = self.data.oMf[fid].translation - self.data.oMi[jid].translation
            if kind == "plane":
                jac = pin.getJointJacobian(self.model, self.data, jid,
                                           pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
                w = jac[3:, self.model.joints[jid].idx_v]
            else:
                w = 2.0 * v
            vecs.append(v)
            ws.append(np.array(w))
        return vecs, ws

    def passive_residual(self, pose: Sequence[float]) -> np.ndarray:
        """h_j of every passive constraint (plane: (B - P_R) . w_R; rod: |B - P_U|^2 - l^2)."""
        vecs, ws = self._passive_vectors(pose)
        return np.array([float(v @ w) if kind == "plane" else float(v @ v) - length ** 2
                         for (kind, _, _, length), v, w in zip(self._passive, vecs, ws,
                                                                strict=True)])

    def _passive_jacobian(self, pose) -> np.ndarray:
        """dh/dx (c, n_pose): w . dB/dx from the platform frames' Jacobians."""
        _, ws = self._passive_vectors(pose)
        out = np.empty((self.npassive, self.n_pose))
        for j, ((_, _, fid, _), w) in enumerate(zip(self._passive, ws, strict=True)):
            jac = pin.getFrameJacobian(self.model, self.data, fid,
                                       pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            out[j, self.pose_to_q] = w @ jac[:3, :self.n_pose]
        return out

    def closure_jacobian_pose(self, pose: Sequence[float], theta: Sequence[float] | None = None
                              ) -> np.ndarray:
        """r_k = dg_k/dx = -2 beta_k (B_k - E_k)^T dB_k/dx, shape (m, n_pose).

        dB_k/dq is the linear part of Pinocchio's frame Jacobian (LOCAL_WORLD_ALIGNED) on the
        platform chain; its columns are reordered from chain order to pose order. E_k is taken at
        ``theta`` (default: the closed readings ``ik(pose)``; prismatic legs do not depend on it).
        """
        th = None if all(e is None for e in self._elbow) else self._theta_or_ik(pose, theta)
        v, _, beta = self._ends(pose, th)
        pin.computeJointJacobians(self.model, self.data, self.q_of_pose(pose, th))
        out = np.empty((self.m, self.n_pose))
        for k, fb in enumerate(self._fid_platform):
            jac = pin.getFrameJacobian(self.model, self.data, fb,
                                       pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            out[k, self.pose_to_q] = -2.0 * beta[k] * v[k] @ jac[:3, :self.n_pose]
        return np.vstack([out, self._passive_jacobian(pose)]) if self.npassive else out

    def _elbow_rates(self, pose: Sequence[float], theta: Sequence[float]) -> np.ndarray:
        """dE_k/dtheta_k (rows, 3D) from Pinocchio's joint Jacobian of the elbow (linear part,
        LOCAL_WORLD_ALIGNED, column of the actuated joint); zero rows for prismatic legs."""
        pin.computeJointJacobians(self.model, self.data, self.q_of_pose(pose, theta))
        out = np.zeros((self.m, 3))
        for k, e in enumerate(self._elbow):
            if e is not None:
                jac = pin.getJointJacobian(self.model, self.data, e,
                                           pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
                out[k] = jac[:3, self.actuator_index[k]]
        return out

    def closure_jacobian_theta(self, pose: Sequence[float], theta: Sequence[float]) -> np.ndarray:
        """dg/dtheta, diagonal, shape (m, m): prismatic legs -2 (offset_k + theta_k); crank and
        slider legs 2 beta_k (B_k - E_k) . dE_k/dtheta_k (Pinocchio's elbow Jacobian)."""
        th = np.asarray(theta, dtype=float)
        diag = -2.0 * (self.offsets + th)
        if any(e is not None for e in self._elbow):
            v, _, beta = self._ends(pose, th)
            rates = self._elbow_rates(pose, th)
            for k, e in enumerate(self._elbow):
                if e is not None:
                    diag[k] = 2.0 * beta[k] * float(v[k] @ rates[k])
        return np.diag(diag)

    def ik(self, pose: Sequence[float]) -> np.ndarray:
        """Actuator readings at ``pose``, shape (m,): prismatic legs |B_k - A_k| - offset_k;
        crank and slider legs the root of |B_k - E_k(theta)| = d_k on the leg's branch (module
        docstring), crank readings in (centre - pi, centre + pi]; nan where a leg cannot reach."""
        out = np.linalg.norm(self._leg_vectors(pose), axis=1) - self.offsets
        moving = [k for k, e in enumerate(self._elbow) if e is not None]
        if not moving:
            return out
        # the elbow's path along the actuated coordinate, sampled from Pinocchio
        zero = np.zeros(self.m)
        v0, _, _ = self._ends(pose, zero)  # B - E(0)
        rate0 = self._elbow_rates(pose, zero)  # dE/dtheta at 0
        vpi, _, _ = self._ends(pose, np.full(self.m, math.pi))  # B - E(pi) (cranks only)
        roots = np.full((2, self.m), math.nan)
        for k in moving:
            d2 = self.link_length[k] ** 2
            if self.kinds[k] == "crank":
                # E(t) = M + cos t U + sin t V; D = B - M; |D - cos t U - sin t V|^2 = d^2 with
                # U . V = 0, |U| = |V| = r, D . (U, V) -> D.U cos t + D.V sin t = s
                big_u = 0.5 * (vpi[k] - v0[k])  # (E(0) - E(pi)) / 2
                dd = 0.5 * (v0[k] + vpi[k])  # B - (E(0) + E(pi)) / 2
                big_v = rate0[k]
                r2 = float(big_u @ big_u)
                s = 0.5 * (float(dd @ dd) + r2 - d2)
                cu, cv = float(dd @ big_u), float(dd @ big_v)
                rho = math.hypot(cu, cv)
                if rho == 0.0 or abs(s) > rho:
                    continue
                psi, alpha = math.atan2(cv, cu), math.acos(s / rho)
                roots[:, k] = psi + alpha, psi - alpha
            else:
                # E(t) = E(0) + t u: |D - t u|^2 = d^2, D = B - E(0), |u| = 1
                u = rate0[k]
                du = float(v0[k] @ u)
                disc = du * du - float(v0[k] @ v0[k]) + d2
                if disc < 0.0:
                    continue
                roots[:, k] = du + math.sqrt(disc), du - math.sqrt(disc)
        # branch: sign of d(|B - E|^2 - d^2)/dtheta = -2 (B - E) . dE/dtheta at each root
        slopes = []
        for r in roots:
            th = np.where(np.isnan(r), 0.0, r)
            v, _, _ = self._ends(pose, th)
            rates = self._elbow_rates(pose, th)
            slopes.append(-2.0 * np.einsum("ij,ij->i", v, rates))
        for k in moving:
            pick = 0 if np.sign(slopes[0][k]) == self.branch[k] else 1
            t = roots[pick, k]
            if self.kinds[k] == "crank" and math.isfinite(t):
                c = self.robot.legs[k].centre
                t = c + math.remainder(t - c, 2.0 * math.pi)
                if t <= c - math.pi:
                    t += 2.0 * math.pi
            out[k] = t
        return out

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
        sel = sel + list(range(self.m, self.m + self.npassive))  # and the passive constraints
        for _ in range(max_iter):
            g = self.closure_residual(x, full)[sel]
            jac = self.closure_jacobian_pose(x, full)[sel]
            sv = np.linalg.svd(jac, compute_uv=False)
            if sv[-1] <= 1e-12 * sv[0]:
                return x, "singular"
            dx = np.linalg.solve(jac, -g)
            x = x + dx
            if np.linalg.norm(dx) <= tol * (1.0 + np.linalg.norm(x)):
                return x, "ok"
        return x, "no_convergence"

    def indicator_rows(self, pose: Sequence[float], theta: Sequence[float] | None = None
                       ) -> np.ndarray:
        """The rows the indicators are determinants of. Planar and point platforms: the pose
        gradients r_k (closure_jacobian_pose). A spatial frame: the gradients with respect to
        the platform twist (v, omega) (origin velocity and angular velocity in the base
        frame): with u_k = -2 beta_k (B_k - E_k), dg_k = u_k . (v + omega x (B_k - O)), so the
        row is [u_k, (B_k - O) x u_k]; B_k, E_k and the platform origin O are Pinocchio's frame
        placements. No factor of the Euler-rate map: no zero at pitch = +-pi/2."""
        if self.robot.space != "spatial" or self.robot.platform_type == "point":
            return self.closure_jacobian_pose(pose, theta)
        th = None if all(e is None for e in self._elbow) else self._theta_or_ik(pose, theta)
        v, _, beta = self._ends(pose, th)
        origin = self.data.oMi[self._platform_joint].translation
        out = np.empty((self.m, 6))
        for k, fb in enumerate(self._fid_platform):
            u = -2.0 * beta[k] * v[k]
            out[k, :3] = u
            out[k, 3:] = np.cross(self.data.oMf[fb].translation - origin, u)
        if not self.npassive:
            return out
        _, ws = self._passive_vectors(pose)
        extra = np.array([np.concatenate([w, np.cross(self.data.oMf[fid].translation - origin, w)])
                          for (_, _, fid, _), w in zip(self._passive, ws, strict=True)])
        return np.vstack([out, extra])

    def indicator(self, pose: Sequence[float], subset: Sequence[int],
                  theta: Sequence[float] | None = None) -> float:
        """F_S(x) = det of the indicator rows k in S ascending (S a delta-subset of legs), with
        the elbows at ``theta`` (default: the closed readings ``ik(pose)``)."""
        sel = sorted(subset)
        if len(sel) != self.dof:
            raise ValueError(f"an indicator needs {self.dof} legs, got {sel}")
        rows = sel + list(range(self.m, self.m + self.npassive))
        return float(np.linalg.det(self.indicator_rows(pose, theta)[rows]))

    # ------------------------------------------------------------------ full chains
    def leg_joint_configuration(self, pose: Sequence[float],
                                theta: Sequence[float] | None = None) -> np.ndarray:
        """Full configuration q (platform + every leg joint) closing all legs at ``pose``.

        Analytic: prismatic legs: the first joint(s) point the leg at its platform point, the
        prismatic coordinate is the reading theta_k, and the last joint takes up the platform
        orientation. Crank and slider legs: the actuated coordinate is theta_k (default
        ``ik(pose)``), the elbow joint(s) point the link at the platform point (directions taken
        in the elbow frame from Pinocchio's placements), the last joint takes up the orientation.
        """
        th = self._theta_or_ik(pose, theta) if any(e is not None for e in self._elbow) else None
        q = self.q_of_pose(pose, th)
        pin.framesForwardKinematics(self.model, self.data, q)
        omf, omi = self.data.oMf, self.data.oMi
        rot_p = omi[self._platform_joint].rotation
        phi_p = math.atan2(rot_p[1, 0], rot_p[0, 0])
        moving = []
        for k in range(self.m):
            if self._elbow[k] is not None:
                moving.append(k)
                continue
            u = omf[self._fid_platform[k]].translation - omf[self._fid_base[k]].translation
            length = float(np.linalg.norm(u))
            t = length - self.offsets[k]
            if self.robot.legs[k].joints == ("R", "P", "S"):
                q[self._leg_q[k]] = self._plane_chain_q(self._leg_joints[k], u, t, rot_p)
            elif self.space == "planar":
                a1 = math.atan2(u[1], u[0])
                a3 = math.remainder(phi_p - a1, 2.0 * math.pi)
                q[self._leg_q[k]] = [a1, t, a3]
            else:
                a, b = _pointing(u)
                q[self._leg_q[k]] = [a, b, t, *_zyx((_rx(a) @ _ry(b)).T @ rot_p)]
        self._passive_chain_q(q, rot_p)
        if not moving:
            return q
        # elbow joints: point the link (along the elbow frame's x (planar) or z (spatial) axis at
        # zero elbow coordinates) at B, in the frame of the elbow's parent placement
        for k in moving:
            e = self._elbow[k]
            frame = omi[e]  # elbow frame with its own coordinates still zero
            local = frame.rotation.T @ (omf[self._fid_platform[k]].translation
                                        - frame.translation)
            sl = self._leg_q[k]
            if self.robot.legs[k].joints == ("P", "R", "S"):  # turn the link onto B about n
                n = np.asarray(self.model.joints[e].extract().axis, dtype=float)
                link = self.model.jointPlacements[self._leg_end[k]].translation
                q[sl.start + 1] = math.atan2(float(n @ np.cross(link, local)),
                                             float(link @ local))
            elif self.space == "planar":
                q[sl.start + 1] = math.atan2(local[1], local[0])
            else:
                q[sl.start + 1:sl.start + 3] = _pointing(local)
        pin.forwardKinematics(self.model, self.data, q)
        for k in moving:
            sl = self._leg_q[k]
            # the end joint's frame with its own coordinates zero: parent frame * placement
            end = self._leg_end[k]
            parent = self.model.parents[end]
            base = (self.data.oMi[parent] * self.model.jointPlacements[end]).rotation
            rel = base.T @ rot_p
            if self.space == "planar":
                q[sl.stop - 1] = math.atan2(rel[1, 0], rel[0, 0])
            else:
                q[sl.stop - 3:sl.stop] = _zyx(rel)
        return q

    def _plane_chain_q(self, ids, v, t, rot_p) -> list[float]:
        """(revolute, prismatic, spherical z y x) of an R-P-S chain reaching B - A = v with
        prismatic coordinate t: the revolute turns the prismatic axis onto v about its axis."""
        joints = self.model.joints
        n = np.asarray(joints[ids[0]].extract().axis, dtype=float)
        u = np.asarray(joints[ids[1]].extract().axis, dtype=float)
        angle = math.atan2(float(n @ np.cross(u, v)), float(u @ v))
        return [angle, t, *_zyx(pin.AngleAxis(angle, n).matrix().T @ rot_p)]

    def _passive_chain_q(self, q, rot_p) -> None:
        """Joint coordinates of the passive legs' chains closing at the platform (q in place)."""
        omf = self.data.oMf
        for _, ids, kind, jend, pname in self._extra:
            place = self.model.jointPlacements[ids[0]]
            v = omf[self.model.getFrameId(pname)].translation - place.translation
            first = self.model.joints[ids[0]].idx_q
            if kind == "plane":
                length = float(np.linalg.norm(self.model.jointPlacements[jend].translation))
                q[first:first + 5] = self._plane_chain_q(ids, v, float(np.linalg.norm(v))
                                                         - length, rot_p)
                continue
            a, b = _pointing(place.rotation.T @ v)
            q[first:first + 5] = [a, b, *_zyx((place.rotation @ _rx(a) @ _ry(b)).T @ rot_p)]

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

        Solves [Phi_q; e_l^T; e_j^T] v = [0; 0; 1] on the full chain (the actuated-joint rates of
        the locked legs 0, the driver's 1) and returns the actuated rates; entry i of a passive
        actuator i is its back-driven rate, zero at its motion reversal point.
        """
        lock = list(locked)
        if len(lock) != self.dof - 1 or driver in lock or len(set(lock)) != len(lock):
            raise ValueError(f"a scheme locks {self.dof - 1} legs and drives another; got "
                             f"locked={lock}, driver={driver}")
        jac = self.constraint_jacobian(self.leg_joint_configuration(pose))
        sel = np.zeros((self.dof, self.model.nv))
        for r, k in enumerate([*lock, driver]):
            sel[r, self.actuator_index[k]] = 1.0
        system = np.vstack([jac, sel])
        rhs = np.zeros(system.shape[0])
        rhs[-1] = 1.0
        if np.linalg.cond(system) > 1e12:
            raise NumericalFailure("singular", f"scheme locked={lock}, driver={driver} is "
                                   "singular at this pose")
        return np.linalg.solve(system, rhs)[self.actuator_index]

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
        passive = list(range(self.m, self.m + self.npassive))
        radius = max(np.linalg.norm(self.robot.platform_point(n, self.params))
                     for n in self.robot.platform_points)
        rows[:, self.robot.dim:] /= max(radius, 1e-9)
        rows /= np.linalg.norm(rows, axis=1, keepdims=True)
        return min(float(np.linalg.svd(rows[list(s) + passive], compute_uv=False)[-1])
                   for s in self.subsets())

    def leg_quality(self, pose: Sequence[float]) -> float:
        """Distance of the crank and slider legs from their own (serial) singularity: min over
        those legs of |(B - E) . dE/dtheta| / (|B - E| |dE/dtheta|), the sine of the angle
        between the link and the normal of the elbow's path (0 when the link is tangent to
        it: the reading no longer fixes the leg, and the two IK roots meet); 1 without such
        legs."""
        if all(e is None for e in self._elbow):
            return 1.0
        theta = self.ik(pose)
        if not np.all(np.isfinite(theta)):
            return 0.0
        v, _, _ = self._ends(pose, theta)
        rates = self._elbow_rates(pose, theta)
        return min(abs(float(v[k] @ rates[k])) / (np.linalg.norm(v[k]) * np.linalg.norm(rates[k]))
                   for k, e in enumerate(self._elbow) if e is not None)

    def project_passive(self, pose: Sequence[float]) -> np.ndarray | None:
        """The nearest pose (minimum-norm Gauss-Newton) that satisfies the passive constraints
        (the pose itself without any); None when it does not converge."""
        x = np.array(pose, dtype=float)
        if not self.npassive:
            return x
        for _ in range(30):
            h = self.passive_residual(x)
            if np.abs(h).max() <= 1e-15:
                return x
            x = x - np.linalg.lstsq(self._passive_jacobian(x), h, rcond=None)[0]
        return x if np.abs(self.passive_residual(x)).max() <= 1e-13 else None

    def random_configurations(self, n: int, rng: np.random.Generator, margin: float = 0.01,
                              min_quality: float = 1e-3) -> np.ndarray:
        """``n`` random valid poses near home, shape (n, n_pose).

        Uniform around the home pose (planar +-0.08 m, +-0.4 rad; spatial +-0.05 m, +-0.15 rad);
        a sample is kept when every reading lies at least ``margin`` inside its stroke (and every
        prismatic leg is longer than ``margin``; every crank and slider leg reaches), and
        :meth:`subset_quality` and :meth:`leg_quality` are >= ``min_quality`` (every
        delta-subset of legs, hence every indicator and every fk, is well away from singular, and
        so is every leg's inverse kinematics).
        """
        lin, ang = SAMPLE_SPAN[self.space]
        span = np.array([lin] * self.robot.dim + [ang] * (self.n_pose - self.robot.dim))
        home = np.array(self.robot.home_pose, dtype=float)
        out: list[np.ndarray] = []
        for _ in range(1000 * max(n, 1)):
            if len(out) == n:
                break
            x = self.project_passive(home + rng.uniform(-1.0, 1.0, size=self.n_pose) * span)
            if x is None:
                continue
            theta = self.ik(x)
            if not np.all(np.isfinite(theta)) or np.any((self.offsets + theta < margin)
                                                        & self._prismatic):
                continue
            if any(leg.stroke and not leg.stroke[0] + margin <= t <= leg.stroke[1] - margin
                   for leg, t in zip(self.robot.legs, theta, strict=True)):
                continue
            if self.subset_quality(x) >= min_quality and self.leg_quality(x) >= min_quality:
                out.append(x)
        if len(out) < n:
            raise MrpgenError(f"random_configurations: only {len(out)} of {n} valid poses found")
        return np.array(out)
