"""Independent Pinocchio reference of a robot with general serial-chain legs.

Shares nothing with :mod:`mrpgen.chains` or :mod:`mrpgen.model`: it reads the description's
chain records (their parsed expressions, evaluated with :mod:`mrpgen.expr`) and computes every
kinematic quantity from a ``pinocchio.Model`` built here.

Model: the platform is a chain of 1-DOF joints from the universe (planar PX, PY, RZ; spatial
PX, PY, PZ, RZ(yaw), RY(pitch), RX(roll), so R = Rz Ry Rx; a point platform only the PX..PZ),
with a frame at every platform point. Every chain leg is its own kinematic tree from the
universe: joint i is placed at Trans(origin_i) Rot(rotation_i) in the previous joint frame (the
first at the base point, axes parallel to the base frame), a RevoluteUnaligned / RZ (planar) or
PrismaticUnaligned about / along its unit axis; the end frame is Trans(tip) Rot(tip_rotation) on
the last joint. Configuration z = (pose, every chain's joint coordinates); Pinocchio's q is z
with the spatial Euler angles reversed (:attr:`ChainReference.z_to_q`).

Rows (as the generated code): m leg rows g_k = q_(a_k) - offset_k - theta_k, then Phi: per
chain the end position minus the platform point, for a frame closure also the orientation error
(vee(E - E^T) / 2 with E = R_x^T R_e; planar its z entry, the sine of E's angle). dPhi/dz comes
from Pinocchio's frame Jacobians (LOCAL_WORLD_ALIGNED), with d vee(E - E^T) / 2 = M(E) R_x^T
(w_e - w_x) for the orientation rows, M(E) = (tr(E) I - E) / 2.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from mrpgen import description as d
from mrpgen import expr as ex
from mrpgen.errors import MrpgenError, NumericalFailure

#: the platform's joints from the universe outwards: (pose coordinate, joint model)
PLATFORM = {
    ("planar", "frame"): (("x", pin.JointModelPX), ("y", pin.JointModelPY),
                          ("phi", pin.JointModelRZ)),
    ("spatial", "frame"): (("x", pin.JointModelPX), ("y", pin.JointModelPY),
                           ("z", pin.JointModelPZ), ("yaw", pin.JointModelRZ),
                           ("pitch", pin.JointModelRY), ("roll", pin.JointModelRX)),
    ("planar", "point"): (("x", pin.JointModelPX), ("y", pin.JointModelPY)),
    ("spatial", "point"): (("x", pin.JointModelPX), ("y", pin.JointModelPY),
                           ("z", pin.JointModelPZ)),
}
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: sampling half-widths around home: (position [m], angle [rad])
SPAN = {"planar": (0.05, 0.2), "spatial": (0.03, 0.08)}


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def _vee_skew(e: np.ndarray) -> np.ndarray:
    return 0.5 * np.array([e[2, 1] - e[1, 2], e[0, 2] - e[2, 0], e[1, 0] - e[0, 1]])


class ChainReference:
    """Closure, Jacobian, completion, FK, indicators and MRPs of a chain robot.

    ``params``: None (nominal), a mapping or a full vector (``robot.parameter_names`` order).
    Configurations z follow ``robot.pose_names``; readings have one entry per actuated leg.
    """

    def __init__(self, robot: d.RobotDescription, params=None):
        if not robot.chains:
            raise ValueError(f"{robot.name}: no chain legs (use PinocchioReference)")
        self.robot = robot
        self.values = values = robot.values(params)
        self.params = np.array([values[n] for n in robot.parameter_names])
        self.space, self.dof, self.m = robot.space, robot.dof, robot.m
        self.planar = robot.space == "planar"
        self.n_pose = len(robot.pose_names)
        self.nplatform = robot.nplatform
        model = pin.Model()
        parent = 0
        chain = PLATFORM[robot.space, robot.platform_type]
        for name, joint in chain:
            parent = model.addJoint(parent, joint(), pin.SE3.Identity(), f"platform_{name}")
        self._platform = parent
        self._pfid = {}
        for name, coords in robot.platform_points.items():
            self._pfid[name] = model.addFrame(pin.Frame(
                f"P_{name}", parent, pin.SE3(np.eye(3), self._p3(coords)),
                pin.FrameType.OP_FRAME))
        order = [robot.pose_names.index(name) for name, _ in chain]
        self._end, self._slices, self._rows = [], [], []
        start, row = self.nplatform, self.m
        for c in robot.chains:
            jid = 0
            for k, joint in enumerate(c.joints):
                place = pin.SE3(self._rot(joint.rotation), self._p3(joint.origin))
                if k == 0:
                    place.translation = place.translation + self._p3(robot.base_points[c.base])
                jid = model.addJoint(jid, self._joint(joint), place, f"{c.leg}_{joint.name}")
            tip = pin.SE3(self._rot(c.tip_rotation), self._p3(c.tip))
            self._end.append(model.addFrame(pin.Frame(f"{c.leg}_end", jid, tip,
                                                      pin.FrameType.OP_FRAME)))
            self._slices.append(slice(start, start + len(c.joints)))
            nrows = (2 if self.planar else 3) + (
                (1 if self.planar else 3) if c.closure == "frame" else 0)
            self._rows.append(slice(row, row + nrows))
            start, row = start + len(c.joints), row + nrows
        assert model.nq == model.nv == self.n_pose
        #: q = z[z_to_q]
        self.z_to_q = np.array(order + list(range(self.nplatform, self.n_pose)))
        self.npassive = row - self.m  # the Phi rows (the plant's "passive" rows)
        self.model, self.data = model, model.createData()
        by_name = {c.leg: i for i, c in enumerate(robot.chains)}
        #: z index of every actuated leg's actuated joint
        self.actuator_index = [self._slices[by_name[leg.name]].start
                               + robot.chains[by_name[leg.name]].actuated
                               for leg in robot.legs]
        self.offsets = np.array([robot.offset(leg, values) for leg in robot.legs])

    # ------------------------------------------------------------------ building
    def _num(self, exprs) -> list[float]:
        return [float(ex.evaluate(e, self.values)) for e in exprs]

    def _p3(self, exprs) -> np.ndarray:
        v = self._num(exprs)
        return np.array(v + [0.0] if self.planar else v)

    def _rot(self, exprs) -> np.ndarray:
        a = self._num(exprs)
        if self.planar:
            return pin.AngleAxis(a[0], np.array([0.0, 0.0, 1.0])).matrix()
        return pin.rpy.rpyToMatrix(a[0], a[1], a[2])  # Rz(yaw) Ry(pitch) Rx(roll)

    def _joint(self, joint):
        if joint.type == "R":
            if self.planar:
                return pin.JointModelRZ()
            return pin.JointModelRevoluteUnaligned(_unit(self._num(joint.axis)))
        return pin.JointModelPrismaticUnaligned(_unit(self._p3(joint.axis)))

    # ------------------------------------------------------------------ kinematics
    def _fk(self, z, jacobians: bool = False) -> None:
        q = np.asarray(z, dtype=float)[self.z_to_q]
        if jacobians:
            pin.computeJointJacobians(self.model, self.data, q)
        pin.framesForwardKinematics(self.model, self.data, q)

    def _jac(self, fid: int) -> np.ndarray:
        """Frame Jacobian (6, n_z) with columns in z order."""
        jq = pin.getFrameJacobian(self.model, self.data, fid, LWA)
        out = np.empty_like(jq)
        out[:, self.z_to_q] = jq
        return out

    def phi(self, z) -> np.ndarray:
        """Phi(z) of every chain, stacked."""
        self._fk(z)
        out = []
        rot_x = self.data.oMi[self._platform].rotation
        for c, fid in zip(self.robot.chains, self._end, strict=True):
            end = self.data.oMf[fid]
            dpos = end.translation - self.data.oMf[self._pfid[c.platform]].translation
            out += list(dpos[:2] if self.planar else dpos)
            if c.closure == "frame":
                e = rot_x.T @ end.rotation
                # planar: the z entry of vee(E - E^T) / 2, sin of the angle of E
                out += [float(e[1, 0] - e[0, 1]) / 2] if self.planar else list(_vee_skew(e))
        return np.array(out)

    def phi_jacobian(self, z) -> np.ndarray:
        """dPhi/dz from Pinocchio's frame Jacobians (not differences)."""
        self._fk(z, jacobians=True)
        rot_x = self.data.oMi[self._platform].rotation
        jx = pin.getJointJacobian(self.model, self.data, self._platform, LWA)
        jx_z = np.empty_like(jx)
        jx_z[:, self.z_to_q] = jx
        out = []
        for c, fid in zip(self.robot.chains, self._end, strict=True):
            je, jb = self._jac(fid), self._jac(self._pfid[c.platform])
            dlin = je[:3] - jb[:3]
            out.append(dlin[:2] if self.planar else dlin)
            if c.closure == "frame":
                dang = je[3:] - jx_z[3:]
                if self.planar:  # d sin(angle) = cos(angle) (w_e - w_x)_z
                    e = rot_x.T @ self.data.oMf[fid].rotation
                    out.append(0.5 * (e[0, 0] + e[1, 1]) * dang[2:3])
                else:
                    e = rot_x.T @ self.data.oMf[fid].rotation
                    out.append(0.5 * (np.trace(e) * np.eye(3) - e) @ rot_x.T @ dang)
        return np.vstack(out)

    def readings(self, z) -> np.ndarray:
        """theta_k = q_(a_k) - offset_k of every actuated leg."""
        return np.asarray(z, dtype=float)[self.actuator_index] - self.offsets

    ik = readings  # the plant's name: readings of a configuration

    def selectors(self) -> np.ndarray:
        """E (m, n_z): the leg rows' Jacobian, one 1 at each actuated joint."""
        out = np.zeros((self.m, self.n_pose))
        out[range(self.m), self.actuator_index] = 1.0
        return out

    def closure_residual(self, z, theta) -> np.ndarray:
        """(g, Phi): leg rows q_a - offset - theta, then the chains' closure rows."""
        return np.concatenate([self.readings(z) - np.asarray(theta, dtype=float),
                               self.phi(z)])

    def closure_jacobian_pose(self, z, theta=None) -> np.ndarray:
        """d(g, Phi)/dz, shape (m + nPhi, n_z)."""
        return np.vstack([self.selectors(), self.phi_jacobian(z)])

    def closure_jacobian_theta(self, z, theta=None) -> np.ndarray:
        """dg/dtheta of the leg rows: -I (m, m)."""
        return -np.eye(self.m)

    indicator_rows = closure_jacobian_pose  # the rows the indicators are determinants of

    def project_passive(self, z) -> np.ndarray:
        """z's platform pose with every chain closed on it (from z's joints)."""
        return self.complete(z[:self.nplatform], z)

    # ------------------------------------------------------------------ solves
    def complete(self, pose, guess=None, tol: float = 1e-14) -> np.ndarray:
        """z with the platform at ``pose`` and every chain closed on it (Gauss-Newton per chain
        on Pinocchio's FK from ``guess``, default the home configuration)."""
        z = np.array(self.robot.home_pose if guess is None else guess, dtype=float)
        z[:self.nplatform] = np.asarray(pose, dtype=float)[:self.nplatform]
        for sl, rows in zip(self._slices, self._rows, strict=True):
            r = slice(rows.start - self.m, rows.stop - self.m)
            for _ in range(60):
                res = self.phi(z)[r]
                step = np.linalg.lstsq(self.phi_jacobian(z)[r, sl], -res, rcond=None)[0]
                z[sl] += step
                if np.abs(step).max() <= tol:
                    break
            if np.abs(self.phi(z)[r]).max() > 1e-11:
                raise NumericalFailure("no_convergence", "chain completion")
        return z

    def fk(self, theta, actuators: Sequence[int], guess, tol: float = 1e-13,
           max_iter: int = 50) -> tuple[np.ndarray, str]:
        """z from the readings of the delta legs ``actuators`` (all m readings or those delta),
        Newton on {their leg rows, Phi} from ``guess``: (z, 'ok' | 'singular' |
        'no_convergence')."""
        sel = list(actuators)
        if len(sel) != self.dof or len(set(sel)) != self.dof:
            raise ValueError(f"fk needs {self.dof} distinct legs, got {sel}")
        th = np.asarray(theta, dtype=float)
        full = th if th.shape == (self.m,) else np.zeros(self.m)
        if th.shape == (self.dof,):
            full[sel] = th
        rows = sel + list(range(self.m, self.m + self.npassive))
        z = np.array(guess, dtype=float)
        for _ in range(max_iter):
            jac = self.closure_jacobian_pose(z)[rows]
            sv = np.linalg.svd(jac, compute_uv=False)
            if sv[-1] <= 1e-12 * sv[0]:
                return z, "singular"
            step = np.linalg.solve(jac, -self.closure_residual(z, full)[rows])
            z = z + step
            if np.linalg.norm(step) <= tol * (1.0 + np.linalg.norm(z)):
                return z, "ok"
        return z, "no_convergence"

    def subsets(self) -> list[tuple[int, ...]]:
        return list(itertools.combinations(range(self.m), self.dof))

    def indicator(self, z, subset: Sequence[int]) -> float:
        """F_S(z) = det[E_S; Phi_z] (the subset's leg rows ascending, then every Phi row)."""
        rows = sorted(subset) + list(range(self.m, self.m + self.npassive))
        return float(np.linalg.det(self.closure_jacobian_pose(z)[rows]))

    def indicator_gradient_z(self, z, subset, h: float = 1e-6) -> np.ndarray:
        """dF_S/dz by central differences of :meth:`indicator`."""
        z = np.asarray(z, dtype=float)
        return np.array([(self.indicator(z + h * e, subset) - self.indicator(z - h * e, subset))
                         / (2 * h) for e in np.eye(self.n_pose)])

    def scheme_rates(self, z, locked: Sequence[int], driver: int) -> np.ndarray:
        """Reading rates along the scheme's 1-DOF motion: [Phi_z; E_l; E_d] v = (0, 0, 1)."""
        e = self.selectors()
        system = np.vstack([self.phi_jacobian(z), e[list(locked)], e[[driver]]])
        rhs = np.zeros(len(system))
        rhs[-1] = 1.0
        if np.linalg.cond(system) > 1e12:
            raise NumericalFailure("singular", f"scheme locked={list(locked)}, driver={driver}")
        return e @ np.linalg.solve(system, rhs)

    def mrp(self, locked: Sequence[int], passive: int, theta, guess, tol: float = 1e-14,
            max_iter: int = 50, h: float = 1e-7) -> tuple[np.ndarray, np.ndarray]:
        """(z, readings) at the MRP of ``passive`` with ``locked`` held at theta[locked]: Newton
        on {g_locked, Phi, F_(locked + passive)} with a central-difference dF."""
        subset = sorted([*locked, passive])
        rows = list(locked) + list(range(self.m, self.m + self.npassive))
        z = np.array(guess, dtype=float)
        for _ in range(max_iter):
            res = np.r_[self.closure_residual(z, theta)[rows], self.indicator(z, subset)]
            jac = np.vstack([self.closure_jacobian_pose(z)[rows],
                             self.indicator_gradient_z(z, subset, h)])
            step = np.linalg.solve(jac, -res)
            z = z + step
            if np.abs(step).max() <= tol * max(1.0, np.abs(z).max()):
                return z, self.readings(z)
        raise NumericalFailure("no_convergence", "reference MRP")

    # ------------------------------------------------------------------ parameters
    def with_params(self, params) -> ChainReference:
        return ChainReference(self.robot, params)

    def param_fd(self, fun, h: float = 1e-6) -> np.ndarray:
        """d fun(reference)/d(params) by central differences on rebuilt models, (..., np)."""
        cols = []
        for i in range(len(self.params)):
            e = np.zeros(len(self.params))
            e[i] = h
            cols.append((np.asarray(fun(self.with_params(self.params + e)))
                         - np.asarray(fun(self.with_params(self.params - e)))) / (2 * h))
        return np.stack(cols, axis=-1)

    def mrp_sensitivity(self, locked, passive, theta, z, h: float = 1e-6) -> np.ndarray:
        """d(readings at the MRP)/d(params), (m, n_params), central differences of the solve."""
        return self.param_fd(lambda r: r.mrp(locked, passive, theta, z)[1], h)

    def random_parameters(self, rng: np.random.Generator, scale: float = 1e-3) -> np.ndarray:
        return self.robot.nominal_vector() + rng.uniform(-scale, scale, len(self.params))

    def random_configurations(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` closed configurations: platform near home (uniform in SPAN), chains completed
        from home; kept when every delta-subset is regular (sigma_min / sigma_max > 1e-3)."""
        lin, ang = SPAN[self.space]
        d_ = self.robot.dim
        span = np.array([lin] * d_ + [ang] * (self.nplatform - d_))
        home = np.array(self.robot.home_pose, dtype=float)
        out = []
        for _ in range(100 * n):
            if len(out) == n:
                break
            try:
                z = self.complete(home[:self.nplatform] + span * rng.uniform(-1, 1, len(span)))
            except NumericalFailure:
                continue
            jac = self.closure_jacobian_pose(z)
            passive = list(range(self.m, self.m + self.npassive))
            if all(_ratio(jac[list(s) + passive]) > 1e-3 for s in self.subsets()):
                out.append(z)
        if len(out) < n:
            raise MrpgenError(f"random_configurations: only {len(out)} of {n} found")
        return np.array(out)


def _ratio(a: np.ndarray) -> float:
    sv = np.linalg.svd(a, compute_uv=False)
    return float(sv[-1] / sv[0])
