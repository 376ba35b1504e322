"""Robot description: robot file -> validated, immutable in-memory description.

This layer knows the file format (``docs/robot-format.md``) and nothing about sympy or code
generation. A later front end (URDF + loop-closure sidecar) produces the same
:class:`RobotDescription`. Numeric helpers here (attachment points, leg lengths, a
finite-difference mobility check) serve validation only.
"""

from __future__ import annotations

import keyword
import math
import re
import unicodedata
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from . import chains as ch
from . import expr as ex
from .errors import RobotFileError
from .yamlsource import Source, read

FORMAT_VERSION = 1
MAX_LINE_TEXT = 200
#: Size limits of a robot this version builds in bounded time and memory. Since the indicator
#: gradients come from kernels shared by all subsets (cofactors, the rows' vector-Jacobian
#: product), only the shared-minor indicators grow with the subsets. Measured on 2 shared
#: cores (load 6-8), mrpgen build with compile (with the previous, costlier gradient path):
#: 16 planar legs, 560 subsets: 12 s, 0.15 GB; 10 spatial legs, 210 subsets: 15 s, 0.2 GB;
#: 11 spatial legs, 462 subsets: 54 s, 0.3 GB, its C file 21 s to compile; 12 spatial legs,
#: 924 subsets: 110 s, 0.7 GB, but 89 s of gcc (refused).
MAX_LEGS = 16
MAX_PARAMETERS = 256
MAX_SUBSETS = {"planar": 560, "spatial": 462}
SPACES = {"planar": 2, "spatial": 3}
POSE_NAMES = {("planar", "frame"): ("x", "y", "phi"),
              ("spatial", "frame"): ("x", "y", "z", "roll", "pitch", "yaw"),
              ("planar", "point"): ("x", "y"), ("spatial", "point"): ("x", "y", "z")}
#: Leg chains whose passive joints are eliminated into one distance equation
#: g = |B - E(theta)|^2 - d(theta)^2 (docs/robot-format.md §5), by chain: (actuated position,
#: leg kind). "prismatic": the actuated P joint sets the distance, d = offset + theta, E = A.
#: "crank": an actuated base revolute turns a crank A -> E, a rigid link of length d reaches B.
#: "slider": an actuated base prismatic moves E along a line, a rigid link of length d reaches B.
DISTANCE_CHAINS = {
    "planar": {("R", "P", "R"): (2, "prismatic"), ("R", "R", "R"): (1, "crank"),
               ("P", "R", "R"): (1, "slider")},
    "spatial": {("U", "P", "S"): (2, "prismatic"), ("S", "P", "S"): (2, "prismatic"),
                ("S", "P", "U"): (2, "prismatic"), ("R", "U", "S"): (1, "crank"),
                ("R", "S", "S"): (1, "crank"), ("P", "U", "S"): (1, "slider"),
                ("P", "S", "S"): (1, "slider"), ("R", "P", "S"): (2, "prismatic"),
                ("P", "R", "S"): (1, "slider")},
}
#: Chains whose revolute confines the leg to a plane through the base point with normal
#: ``axis`` (the revolute's axis): besides the distance equation they impose the passive
#: constraint (B - A) . n = 0 (R-P-S: base revolute; P-R-S: revolute on the slider, u . n = 0).
PLANE_CHAINS = {("R", "P", "S"), ("P", "R", "S")}
#: Passive legs (no actuator): S-S, a rod of fixed length (|B - A| = length); R-P-S with an idle
#: prismatic, a plane constraint ((B - A) . n = 0).
PASSIVE_CHAINS = {("S", "S"): "distance", ("R", "P", "S"): "plane"}
#: Leg keys each kind needs (beyond the common ones) and may not have otherwise.
KIND_KEYS = {"prismatic": (), "crank": ("crank", "length"), "slider": ("direction", "length")}
PLATFORM_TYPES = ("frame", "point")
JOINT_TYPES = {"planar": {"R", "P"}, "spatial": {"R", "P", "U", "S"}}
IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,63}")  # used with fullmatch: no trailing \n
RESERVED = set(keyword.kwlist) | set(ex.FUNCTIONS) | set(ex.CONSTANTS) | {
    "auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else",
    "enum", "extern", "float", "for", "goto", "if", "inline", "int", "long", "register",
    "restrict", "return", "short", "signed", "sizeof", "static", "struct", "switch",
    "typedef", "union", "unsigned", "void", "volatile", "while", "np", "math", "numpy",
    "x", "theta", "params", "out", "status"}


@dataclass(frozen=True)
class Parameter:
    name: str
    nominal: float
    calibrate: bool
    unit: str
    doc: str


@dataclass(frozen=True)
class Leg:
    name: str
    base: str
    platform: str
    joints: tuple[str, ...]
    actuated: int  # 0-based position of the actuated joint in ``joints``
    actuator: str
    offset: ex.Expr  # actuated joint coordinate = offset + actuator reading
    stroke: tuple[float, float] | None
    kind: str = "prismatic"  # DISTANCE_CHAINS: prismatic, crank or slider; or "chain"
    crank: tuple[ex.Expr, ...] | None = None  # crank vector A -> E at joint coordinate 0
    axis: tuple[ex.Expr, ...] | None = None  # spatial crank: revolute axis (normalised)
    direction: tuple[ex.Expr, ...] | None = None  # slider: direction of the line (normalised)
    length: ex.Expr | None = None  # crank, slider: distal link length E -> B
    #: sign of dg/dtheta on the home assembly branch of the distance equation (prismatic: -1)
    branch: int = -1
    #: centre of the reading range the inverse kinematics reports angles in (crank legs)
    centre: float = 0.0


@dataclass(frozen=True)
class Constraint:
    """A passive constraint row h(x; pi) = 0 (no actuator reading): ``plane``, (B - A) . n = 0
    with n = axis / |axis|; ``distance``, |B - A|^2 - length^2 = 0. ``leg``: the leg it comes
    from (an actuated R-P-S / P-R-S leg, or a passive leg)."""
    leg: str
    kind: str
    base: str
    platform: str
    axis: tuple[ex.Expr, ...] | None = None
    length: ex.Expr | None = None


@dataclass(frozen=True)
class RobotDescription:
    path: str
    name: str
    title: str
    space: str
    dof: int
    parameters: tuple[Parameter, ...]
    base_points: Mapping[str, tuple[ex.Expr, ...]]
    platform_points: Mapping[str, tuple[ex.Expr, ...]]
    legs: tuple[Leg, ...]
    home_pose: tuple[float, ...]
    source_hash: str
    platform_type: str = "frame"  # "frame" (position and orientation) or "point"
    home_theta: tuple[float, ...] = ()  # actuator readings at the home pose
    #: passive constraint rows (lower-mobility machines): dof = pose dimension - len(...)
    constraints: tuple[Constraint, ...] = ()
    #: one-line warnings of the loader (nearly singular delta-subsets at home), printed by
    #: ``mrpgen build`` and ``mrpgen verify``; not part of the model (not hashed)
    warnings: tuple[str, ...] = field(default=(), compare=False)
    #: general serial-chain legs (chains.py), actuated and passive: then the configuration is
    #: z = (platform pose, every chain's joint coordinates) and ``home_pose`` is z at home
    chains: tuple[ch.Chain, ...] = ()

    @property
    def m(self) -> int:
        return len(self.legs)

    @property
    def delta(self) -> int:
        return self.dof

    @property
    def rho(self) -> int:
        return self.m - self.dof

    @property
    def npassive(self) -> int:
        return len(self.constraints) + self.nchain_rows

    @property
    def dim(self) -> int:
        return SPACES[self.space]

    @property
    def pose_names(self) -> tuple[str, ...]:
        """The coordinates of the configuration: the platform's, then each chain's joints."""
        return POSE_NAMES[self.space, self.platform_type] + tuple(
            f"{c.leg}_{j.name}" for c in self.chains for j in c.joints)

    @property
    def nplatform(self) -> int:
        """The platform's coordinates: the first entries of the configuration."""
        return len(POSE_NAMES[self.space, self.platform_type])

    @property
    def nchain_rows(self) -> int:
        """Closure rows Phi of the chain legs (the passive rows of a chain robot)."""
        return sum(c.rows(self.space) for c in self.chains)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    @property
    def actuator_names(self) -> tuple[str, ...]:
        return tuple(leg.actuator for leg in self.legs)

    def nominal(self) -> dict[str, float]:
        return {p.name: p.nominal for p in self.parameters}

    def nominal_vector(self) -> np.ndarray:
        return np.array([p.nominal for p in self.parameters])

    def values(self, params: Mapping[str, float] | np.ndarray | None = None) -> dict[str, float]:
        """Parameter values by name: nominal, a mapping overriding some, or a full vector."""
        if params is None:
            return self.nominal()
        if isinstance(params, Mapping):
            out = self.nominal()
            out.update({k: float(v) for k, v in params.items()})
            return out
        return dict(zip(self.parameter_names, map(float, params)))

    def base_point(self, name: str, params=None) -> np.ndarray:
        env = self.values(params)
        return np.array([ex.evaluate(e, env) for e in self.base_points[name]])

    def platform_point(self, name: str, params=None) -> np.ndarray:
        env = self.values(params)
        return np.array([ex.evaluate(e, env) for e in self.platform_points[name]])

    def offset(self, leg: Leg, params=None) -> float:
        return ex.evaluate(leg.offset, self.values(params))


def rotation(space: str, pose: np.ndarray) -> np.ndarray:
    """Platform orientation: planar R(phi); spatial R = Rz(yaw) Ry(pitch) Rx(roll)."""
    if space == "planar":
        c, s = math.cos(pose[2]), math.sin(pose[2])
        return np.array([[c, -s], [s, c]])
    r, p, y = pose[3:6]
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def platform_rotation(robot: RobotDescription, pose) -> np.ndarray:
    """Orientation of the platform frame (the identity for a point platform)."""
    if robot.platform_type == "point":
        return np.eye(robot.dim)
    return rotation(robot.space, np.asarray(pose, dtype=float))


def leg_ends(robot: RobotDescription, pose, params=None) -> np.ndarray:
    """B_k(pose): every leg's platform point in the base frame (rows)."""
    pose = np.asarray(pose, dtype=float)
    d = robot.dim
    rot = platform_rotation(robot, pose)
    return np.array([pose[:d] + rot @ robot.platform_point(leg.platform, params)
                     for leg in robot.legs])


def leg_vectors(robot: RobotDescription, pose, params=None) -> np.ndarray:
    """B_k(pose) - A_k for every leg (rows), numerically."""
    return leg_ends(robot, pose, params) - np.array(
        [robot.base_point(leg.base, params) for leg in robot.legs])


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def anchor(robot: RobotDescription, leg: Leg, theta: float,
           params=None) -> tuple[np.ndarray, float]:
    """The moving end E of the leg's distance equation and the distance d, at reading theta."""
    env = robot.values(params)
    a = robot.base_point(leg.base, params)
    q = ex.evaluate(leg.offset, env) + theta  # actuated joint coordinate
    if leg.kind == "prismatic":
        return a, q
    length = ex.evaluate(leg.length, env)
    if leg.kind == "slider":
        u = _unit(np.array([ex.evaluate(c, env) for c in leg.direction]))
        return a + q * u, length
    c = np.array([ex.evaluate(v, env) for v in leg.crank])
    if robot.space == "planar":
        cq, sq = math.cos(q), math.sin(q)
        return a + np.array([cq * c[0] - sq * c[1], sq * c[0] + cq * c[1]]), length
    n = _unit(np.array([ex.evaluate(v, env) for v in leg.axis]))
    turned = c * math.cos(q) + np.cross(n, c) * math.sin(q) + n * (n @ c) * (1 - math.cos(q))
    return a + turned, length


def distance_residuals(robot: RobotDescription, pose, theta, params=None) -> np.ndarray:
    """|B_k - E_k|^2 - d_k^2 for every leg (not yet oriented by the branch sign)."""
    ends = leg_ends(robot, pose, params)
    out = []
    for k, leg in enumerate(robot.legs):
        e, dist = anchor(robot, leg, float(theta[k]), params)
        out.append(float((ends[k] - e) @ (ends[k] - e)) - dist * dist)
    return np.array(out)


def closure_rows(robot: RobotDescription, pose, theta, params=None) -> np.ndarray:
    """The closure rows dg_k/dx at (pose, theta) by central differences, each row divided by
    twice its leg's distance (a prismatic leg's row is then its unit direction and moment)."""
    pose = np.asarray(pose, dtype=float)
    h = 1e-6
    ends = leg_ends(robot, pose, params)
    scale = np.array([max(np.linalg.norm(ends[k] - anchor(robot, leg, float(theta[k]), params)[0]),
                          1e-300) for k, leg in enumerate(robot.legs)])
    cols = []
    for j in range(len(pose)):
        e = np.zeros_like(pose)
        e[j] = h
        gp = distance_residuals(robot, pose + e, theta, params)
        gm = distance_residuals(robot, pose - e, theta, params)
        cols.append((gp - gm) / (2 * h) / (2 * scale))
    return np.array(cols).T


def constraint_residuals(robot: RobotDescription, pose, params=None) -> np.ndarray:
    """h_j(pose) of every passive constraint: (B - A) . n (unit n), or |B - A| - length."""
    pose = np.asarray(pose, dtype=float)
    env = robot.values(params)
    rot = platform_rotation(robot, pose)
    out = []
    for c in robot.constraints:
        v = (pose[:robot.dim] + rot @ robot.platform_point(c.platform, params)
             - robot.base_point(c.base, params))
        if c.kind == "plane":
            out.append(float(v @ _unit(np.array([ex.evaluate(e, env) for e in c.axis]))))
        else:
            out.append(float(np.linalg.norm(v)) - ex.evaluate(c.length, env))
    return np.array(out)


def constraint_rows(robot: RobotDescription, pose, params=None) -> np.ndarray:
    """dh/dx of the passive constraints at pose (central differences), (c, n_pose)."""
    pose = np.asarray(pose, dtype=float)
    h = 1e-6
    cols = []
    for j in range(len(pose)):
        e = np.zeros_like(pose)
        e[j] = h
        cols.append((constraint_residuals(robot, pose + e, params)
                     - constraint_residuals(robot, pose - e, params)) / (2 * h))
    return np.array(cols).T.reshape(robot.npassive, len(pose))


def mobility_rank(robot: RobotDescription, pose, theta, params=None) -> tuple[int, np.ndarray]:
    """Rank of the closure rows dg/dx at (pose, theta) (central differences, each row scaled by
    its leg's distance) and their singular values."""
    sv = np.linalg.svd(closure_rows(robot, pose, theta, params), compute_uv=False)
    return int(np.sum(sv > 1e-7 * max(sv[0], 1e-300))), sv


#: A delta-subset of legs whose normalised smallest singular value at the home pose is below
#: this is reported as nearly singular (docs/robot-format.md §10): its indicator and its forward
#: kinematics are ill conditioned there (robots/ and tests/data/: >= 0.020, decapod10).
NEAR_SINGULAR = 0.01
#: At most this many nearly singular subsets are named one per line; the rest are counted.
MAX_SUBSET_WARNINGS = 5


def characteristic_length(robot: RobotDescription, params=None) -> float:
    """Length that makes angular pose columns comparable with positions: the rms distance of
    the platform points from the platform origin (1 when they all sit at the origin)."""
    pts = np.array([robot.platform_point(leg.platform, params) for leg in robot.legs])
    r = float(np.sqrt(np.mean(np.sum(pts * pts, axis=1))))
    return r if math.isfinite(r) and r > 1e-9 else 1.0


def subset_conditioning(robot: RobotDescription, pose=None, theta=None,
                        params=None) -> list[tuple[tuple[int, ...], float]]:
    """(legs, normalised sigma_min) of every delta-subset of legs at ``pose`` (default home):
    the closure rows with angular columns divided by the characteristic length, each row scaled
    to unit length, smallest singular value of the subset's delta x delta block (1: orthogonal
    rows; 0: singular). A lower-mobility robot's blocks are [rows of S; passive constraint
    rows], pose dimension square. Distance legs only: a robot with chain legs has its indicator
    det[E_S; Phi_z] and its warnings from chain_subset_warnings."""
    from itertools import combinations

    if robot.chains:
        raise ValueError(f"subset_conditioning: {robot.name} has chain legs; their subsets' "
                         "conditioning is chain_subset_warnings(robot, phi_z) (docs/"
                         "robot-format.md §5.2)")
    pose = robot.home_pose if pose is None else pose
    theta = robot.home_theta if theta is None else theta
    rows = np.vstack([closure_rows(robot, pose, theta, params),
                      constraint_rows(robot, pose, params)])
    if robot.platform_type == "frame":
        rows[:, robot.dim:] /= characteristic_length(robot, params)
    norms = np.linalg.norm(rows, axis=1, keepdims=True)
    rows = rows / np.where(norms > 0, norms, 1.0)
    out = []
    passive = list(range(robot.m, robot.m + robot.npassive))
    for s in combinations(range(robot.m), robot.dof):
        sv = np.linalg.svd(rows[list(s) + passive], compute_uv=False)
        out.append((s, float(sv[-1]) if np.all(np.isfinite(sv)) else 0.0))
    return out


def subset_warnings(robot: RobotDescription, threshold: float = NEAR_SINGULAR) -> tuple[str, ...]:
    """One line per nearly singular delta-subset at home (worst first, at most
    MAX_SUBSET_WARNINGS, then one line counting the rest)."""
    return _subset_lines(robot, [(sig, s) for s, sig in subset_conditioning(robot)
                                 if sig < threshold], threshold)


def _subset_lines(robot: RobotDescription, bad: list, threshold: float) -> tuple[str, ...]:
    """The warnings for the (sigma, subset) pairs ``bad``, worst first, at most
    MAX_SUBSET_WARNINGS lines and one counting the rest."""
    names = robot.actuator_names
    lines = [f"legs: the {robot.dof}-subset {'+'.join(names[i] for i in s)} is nearly singular "
             f"at the home pose (normalised sigma_min {sig:.3g} < {threshold:g}): its indicator "
             "and forward kinematics are ill conditioned there" for sig, s in sorted(bad)]
    if len(lines) > MAX_SUBSET_WARNINGS:
        rest = len(lines) - MAX_SUBSET_WARNINGS
        lines = lines[:MAX_SUBSET_WARNINGS] + [
            f"legs: {rest} more nearly singular {robot.dof}-subsets at the home pose "
            f"(normalised sigma_min < {threshold:g}; `mrpgen schemes` lists the subsets)"]
    return tuple(lines)


def chain_selectors(robot: RobotDescription) -> np.ndarray:
    """The rows e_a^T picking each actuated joint's coordinate out of z (m x n_z)."""
    slices = ch.chain_slices(robot)
    by_leg = {c.leg: (c, sl) for c, sl in zip(robot.chains, slices)}
    out = np.zeros((robot.m, len(robot.pose_names)))
    for k, leg in enumerate(robot.legs):
        chain, sl = by_leg[leg.name]
        out[k, sl.start + chain.actuated] = 1.0
    return out


def chain_subset_warnings(robot: RobotDescription, phi_z: np.ndarray,
                          threshold: float = NEAR_SINGULAR) -> tuple[str, ...]:
    """Nearly singular delta-subsets at home of a chain robot: sigma_min / sigma_max of
    [E_S; Phi_z] (the matrix whose determinant is the subset's indicator), angles scaled by the
    robot's size and rows normalised."""
    from itertools import combinations

    sel = chain_selectors(robot)
    # angles in units of the robot's size, so every column is a length; then unit rows
    length = characteristic_length(robot)
    angle = [i >= robot.dim for i in range(robot.nplatform)] + [
        j.type == "R" for c in robot.chains for j in c.joints]
    cols = np.where(angle, 1.0 / length, 1.0)
    rows = phi_z * cols
    rows = rows / np.maximum(np.linalg.norm(rows, axis=1, keepdims=True), 1e-300)
    sel = sel * cols
    sel = sel / np.maximum(np.linalg.norm(sel, axis=1, keepdims=True), 1e-300)
    bad = []
    for s in combinations(range(robot.m), robot.dof):
        sv = np.linalg.svd(np.vstack([sel[list(s)], rows]), compute_uv=False)
        if sv[-1] < threshold * sv[0]:
            bad.append((float(sv[-1] / sv[0]), s))
    return _subset_lines(robot, bad, threshold)


# ----------------------------------------------------------------------------- loading

TOP_KEYS = {"mrpgen": True, "name": True, "title": False, "space": True, "dof": True,
            "parameters": True, "base": True, "platform": True, "legs": True, "home": True,
            "platform_type": False, "passive_legs": False}
PARAM_KEYS = {"nominal": True, "calibrate": False, "unit": False, "doc": False}
LEG_KEYS = {"name": True, "base": True, "platform": True, "joints": True, "actuated": True,
            "actuator": True, "offset": True, "stroke": False, "crank": False, "axis": False,
            "direction": False, "length": False}
HOME_KEYS = {"pose": True, "theta": False}
PASSIVE_KEYS = {"name": True, "base": True, "platform": True, "joints": True, "axis": False,
                "length": False}


def load(path: str | Path, closures: str | Path | None = None) -> RobotDescription:
    """Read and validate a robot file; every problem is a one-line :class:`RobotFileError`.

    A robot file with a top-level ``urdf`` key, or a URDF given with its loop-closure sidecar
    (``closures``), goes to the URDF front end (``mrpgen/urdf.py``, §14 of the format)."""
    if closures is not None:
        from . import urdf

        return urdf.load(path, closures)
    try:
        with open(path, "rb") as f:
            head = f.read(256).lstrip()
    except OSError:
        head = b""
    if head.startswith(b"<"):
        raise RobotFileError(str(path), "", "this is XML (a URDF?): give it with its "
                             "loop-closure sidecar, `mrpgen build robot.urdf --closures "
                             "loops.yaml`, or name it in a robot YAML (`urdf: robot.urdf`)")
    src = read(path)
    if isinstance(src.data, dict) and "urdf" in src.data:
        from . import urdf

        return urdf.load(None, src)
    return _Loader(src).build()


class _Loader:
    def __init__(self, src: Source):
        self.src = src
        #: passive constraint rows found while reading the legs, and each one's place
        self.constraints: list[Constraint] = []
        self.constraint_places: list[str] = []
        self.chains: tuple[ch.Chain, ...] = ()
        self.ptype = "frame"

    # small typed accessors ------------------------------------------------------------
    def err(self, place: str, problem: str) -> RobotFileError:
        return self.src.error(place, problem)

    def mapping(self, value, place: str, keys: dict[str, bool]) -> dict:
        if not isinstance(value, dict):
            raise self.err(place or "top level", f"expected a mapping, got {_kind(value)}")
        for key in value:
            if key not in keys:
                raise self.err(_join(place, key), f"unknown key {key!r} (allowed: "
                               f"{', '.join(sorted(keys))})")
        for key, required in keys.items():
            if required and key not in value:
                raise self.err(place or "top level", f"missing required field {key!r}")
        return value

    def ident(self, value, place: str, what: str) -> str:
        if not isinstance(value, str):
            raise self.err(place, f"{what} must be a name, got {_kind(value)}")
        if not IDENT.fullmatch(value):
            raise self.err(place, f"{what} {value!r} is not an identifier (letters, digits, "
                           "underscore; starts with a letter; at most 64 characters)")
        if value in RESERVED:
            raise self.err(place, f"{what} {value!r} is a reserved word")
        return value

    def robot_name(self, value, place: str = "name") -> str:
        """The robot name: an identifier outside the runtime's namespace. The package's files
        and C identifiers are prefixed by it (``<name>.c``, ``<name>_ik``, ``<NAME>_OK``)
        beside the runtime's (``mrp_runtime.c``, ``mrp_csv.c``, ``mrp_mrp``, ``MRP_OK``): a
        robot ``mrp_csv`` replaced the runtime's CSV reader, ``mrp`` did not compile."""
        name = self.ident(value, place, "robot name")
        if name.lower() == "mrp" or name.lower().startswith("mrp_"):
            raise self.err(place, f"robot name {name!r}: mrp and mrp_... (any case) are the "
                           "generated runtime's names (mrp_runtime.c, mrp_csv.c, mrp_*(), "
                           "MRP_*): choose another")
        return name

    def integer(self, value, place: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.err(place, f"expected an integer, got {_kind(value)}")
        if abs(value) > 1000:
            raise self.err(place, f"integer {str(value)[:20]}{'...' if abs(value) > 10**20 else ''}"
                           " is out of range")
        return value

    def text(self, value, place: str) -> str:
        if not isinstance(value, str):
            raise self.err(place, f"expected text, got {_kind(value)}")
        return value

    def line(self, value, place: str) -> str:
        """One line of printable text (titles, units, docs): no control characters, bounded."""
        text = self.text(value, place)
        if len(text) > MAX_LINE_TEXT:
            raise self.err(place, f"text longer than {MAX_LINE_TEXT} characters")
        bad = next((ch for ch in text if not ch.isprintable()
                    or unicodedata.category(ch) == "Cf"), None)
        if bad is not None:
            raise self.err(place, f"text holds the control character U+{ord(bad):04X} "
                           "(one line of printable text expected)")
        return text

    def number(self, value, place: str) -> float:
        """A plain number or a constant expression (``sqrt(3)/2``); no parameter names."""
        try:
            parsed = ex.parse(value, frozenset())
        except ex.ExprError as exc:
            if isinstance(value, str) and str(exc).startswith("undefined parameter"):
                raise self.err(place, f"{exc}: a number is expected here (constant "
                               "expressions such as sqrt(3)/2 are allowed, parameter names "
                               "are not)") from None
            raise self.err(place, str(exc)) from None
        return self.value(parsed, {}, place, value)

    def value(self, parsed: ex.Expr, env: Mapping[str, float], place: str, text) -> float:
        """Evaluate ``parsed``; a math error (1/0, sqrt(-1), overflow) names the place."""
        try:
            result = ex.evaluate(parsed, env)
        except (ArithmeticError, ValueError) as exc:
            raise self.err(place, f"cannot evaluate {text!r} at the nominal parameter values: "
                           f"{exc}") from None
        if not math.isfinite(result):
            raise self.err(place, f"{text!r} is not finite at the nominal parameter values")
        return result

    def stroke(self, stroke, place: str) -> tuple[float, float] | None:
        """``[min, max]`` of constants, min < max; None when not given."""
        if stroke is None:
            return None
        if not isinstance(stroke, list) or len(stroke) != 2:
            raise self.err(place, "expected [min, max]")
        lo = self.number(stroke[0], f"{place}[1]")
        hi = self.number(stroke[1], f"{place}[2]")
        if not lo < hi:
            raise self.err(place, f"min {lo} is not below max {hi}")
        return (lo, hi)

    def expression(self, value, place: str, names: frozenset[str]) -> ex.Expr:
        try:
            return ex.parse(value, names)
        except ex.ExprError as exc:
            raise self.err(place, str(exc)) from None

    def unique(self, names: list[str], places: list[str], what: str, taken: dict) -> None:
        for name, place in zip(names, places):
            if name in taken:
                raise self.err(place, f"duplicate name {name!r} (already used as {taken[name]})")
            taken[name] = what

    # the document ---------------------------------------------------------------------
    def build(self) -> RobotDescription:
        doc = self.mapping(self.src.data, "", TOP_KEYS)
        version = self.integer(doc["mrpgen"], "mrpgen")
        if version != FORMAT_VERSION:
            raise self.err("mrpgen", f"unsupported format version {version} (this mrpgen "
                           f"reads version {FORMAT_VERSION})")
        name = self.robot_name(doc["name"])
        title = self.line(doc.get("title", name), "title")
        space = doc["space"]
        if not isinstance(space, str) or space not in SPACES:
            raise self.err("space", f"expected 'planar' or 'spatial', got {space!r}")
        dim = SPACES[space]
        ptype = doc.get("platform_type", "frame")
        if not isinstance(ptype, str) or ptype not in PLATFORM_TYPES:
            raise self.err("platform_type", f"expected 'frame' or 'point', got {_kind(ptype)}")
        dof = self.integer(doc["dof"], "dof")
        taken: dict[str, str] = {}
        self.ptype = ptype

        params = self.parameters(doc["parameters"], taken)
        env = {p.name: p.nominal for p in params}
        base = self.points(doc["base"], "base", dim, env, taken)
        platform = self.points(doc["platform"], "platform", dim, env, taken)
        legs = self.legs(doc["legs"], space, base, platform, env, taken)
        if "passive_legs" in doc and self.chains:
            raise self.err("passive_legs", "a robot with chain legs lists its passive chains "
                           "among its legs (a chain leg without an actuated joint)")
        if "passive_legs" in doc:
            self.passive_legs(doc["passive_legs"], space, ptype, base, platform, env, taken)
        self.check_size(space, dof, legs, params)

        home = self.mapping(doc["home"], "home", HOME_KEYS)
        pose_names = POSE_NAMES[space, ptype]
        pose = home["pose"]
        if not isinstance(pose, list) or len(pose) != len(pose_names):
            got = f"{len(pose)} values" if isinstance(pose, list) else _kind(pose)
            raise self.err("home.pose", f"expected a list of {len(pose_names)} numbers "
                           f"({', '.join(pose_names)}), got {got}")
        pose_v = tuple(self.number(v, f"home.pose[{i + 1}]") for i, v in enumerate(pose))

        digest = self.src.digest[:16]
        robot = RobotDescription(self.src.path, name, title, space, dof, params, base,
                                 platform, legs, pose_v, digest, ptype,
                                 constraints=tuple(self.constraints), chains=self.chains)
        if self.chains:
            return self.check_chain_mobility(self.assemble_home(robot, home))
        robot = self.check_home(robot, home)
        return self.check_mobility(robot)

    def parameters(self, value, taken) -> tuple[Parameter, ...]:
        if not isinstance(value, dict) or not value:
            raise self.err("parameters", "expected a non-empty mapping name -> {nominal: ...}")
        out = []
        for key, spec in value.items():
            place = f"parameters.{key}"
            self.ident(key, place, "parameter name")
            if isinstance(spec, (int, float, str)) and not isinstance(spec, bool):
                spec = {"nominal": spec}
            spec = self.mapping(spec, place, PARAM_KEYS)
            nominal = self.number(spec["nominal"], f"{place}.nominal")
            calibrate = spec.get("calibrate", True)
            if not isinstance(calibrate, bool):
                raise self.err(f"{place}.calibrate", f"expected true or false, got "
                               f"{_kind(calibrate)}")
            unit = self.line(spec.get("unit", ""), f"{place}.unit")
            docs = self.line(spec.get("doc", ""), f"{place}.doc")
            self.unique([key], [place], "a parameter", taken)
            out.append(Parameter(key, nominal, calibrate, unit, docs))
        return tuple(out)

    def points(self, value, where, dim, env, taken) -> dict[str, tuple[ex.Expr, ...]]:
        if not isinstance(value, dict) or not value:
            raise self.err(where, f"expected a non-empty mapping point name -> [{dim} "
                           "coordinates]")
        out = {}
        for key, coords in value.items():
            place = f"{where}.{key}"
            self.ident(key, place, "point name")
            if not isinstance(coords, list) or len(coords) != dim:
                got = f"{len(coords)} values" if isinstance(coords, list) else _kind(coords)
                raise self.err(place, f"expected a list of {dim} coordinates, got {got}")
            self.unique([key], [place], f"a {where} point", taken)
            out[key] = tuple(self.expression(c, f"{place}[{i + 1}]", frozenset(env))
                             for i, c in enumerate(coords))
            for i, (c, parsed) in enumerate(zip(coords, out[key], strict=True)):
                self.value(parsed, env, f"{place}[{i + 1}]", c)
        return out

    def legs(self, value, space, base, platform, env, taken) -> tuple[Leg, ...]:
        if not isinstance(value, list) or not value:
            raise self.err("legs", "expected a non-empty list of legs")
        out = []
        if any(isinstance(spec, dict) and "chain" in spec for spec in value):
            return self.chain_legs(value, space, base, platform, env, taken)
        for i, spec in enumerate(value):
            place = f"legs[{i + 1}]"
            spec, name, b, p = self.leg_ends(spec, place, LEG_KEYS, base, platform, taken)
            joints = spec["joints"]
            if not isinstance(joints, list) or not joints:
                raise self.err(f"{place}.joints", "expected a list of joint types")
            for j, jt in enumerate(joints):
                if not isinstance(jt, str) or jt not in JOINT_TYPES[space]:
                    raise self.err(f"{place}.joints[{j + 1}]", f"unknown {space} joint type "
                                   f"{jt!r} (allowed: {', '.join(sorted(JOINT_TYPES[space]))})")
            act = self.integer(spec["actuated"], f"{place}.actuated")
            if not 1 <= act <= len(joints):
                raise self.err(f"{place}.actuated", f"joint position {act} outside 1.."
                               f"{len(joints)}")
            chain = tuple(joints)
            act_pos, kind = DISTANCE_CHAINS[space].get(chain, (None, None))
            if act != act_pos:
                supported = ", ".join(f"{'-'.join(c)} (joint {p} actuated)" for c, (p, _)
                                      in sorted(DISTANCE_CHAINS[space].items()))
                raise self.err(place, f"unsupported {space} chain {'-'.join(chain)} with joint "
                               f"{act} actuated (distance legs are {supported}: legs "
                               "whose passive joints reduce to one distance equation; write "
                               "any other chain of R and P joints as a chain leg, `chain:`)")
            extra = self.kind_fields(spec, place, space, kind, env)
            actuator, offset, stroke = self.leg_actuator(spec, place, env, taken)
            out.append(Leg(name, b, p, chain, act - 1, actuator, offset, stroke, kind, **extra))
            if chain in PLANE_CHAINS:
                self.constraints.append(Constraint(name, "plane", b, p, axis=extra["axis"]))
                self.constraint_places.append(f"{place}.axis")
        return tuple(out)

    def chain_legs(self, value, space, base, platform, env, taken) -> tuple[Leg, ...]:
        """General serial-chain legs (chains.py): every leg of the robot is one. Their closure
        rows are the robot's passive rows; each actuated chain is also a Leg (its actuator)."""
        out, chains = [], []
        for i, spec in enumerate(value):
            place = f"legs[{i + 1}]"
            if not isinstance(spec, dict) or "chain" not in spec:
                raise self.err(place, "every leg of a robot with chain legs is a chain leg "
                               "(give its `chain:`; distance legs cannot be mixed in)")
            spec, name, b, p = self.leg_ends(spec, place, ch.CHAIN_LEG_KEYS, base, platform,
                                             taken)
            chain = ch.read_chain(self, spec, place, name, b, p, space, self.ptype, env)
            chains.append(chain)
            if chain.actuated is None:
                continue
            actuator, offset, stroke = self.leg_actuator(spec, place, env, taken)
            joints = tuple(j.type for j in chain.joints)
            out.append(Leg(name, b, p, joints, chain.actuated, actuator, offset, stroke,
                           "chain"))
        clash = ch.clashing_coordinate(chains)
        if clash is not None:
            i, j, full, other = clash
            raise self.err(f"legs[{i + 1}].chain[{j + 1}].name", f"configuration coordinate "
                           f"{full!r} (leg and joint name) is also that of {other}: rename "
                           "the joint or the leg")
        if not out:
            raise self.err("legs", "no leg has an actuated joint (mark one per actuated leg "
                           "with `actuated: true`)")
        self.chains = tuple(chains)
        return tuple(out)

    def leg_actuator(self, spec, place, env, taken) -> tuple[str, ex.Expr, tuple | None]:
        """A leg's actuator name (unique), offset expression and stroke."""
        actuator = self.ident(spec["actuator"], f"{place}.actuator", "actuator name")
        self.unique([actuator], [f"{place}.actuator"], "an actuator", taken)
        offset = self.expression(spec["offset"], f"{place}.offset", frozenset(env))
        self.value(offset, env, f"{place}.offset", spec["offset"])
        return actuator, offset, self.stroke(spec.get("stroke"), f"{place}.stroke")

    def leg_ends(self, spec, place, keys, base, platform, taken) -> tuple[dict, str, str, str]:
        """A leg's mapping, its (unique) name and its base and platform point names."""
        spec = self.mapping(spec, place, keys)
        name = self.ident(spec["name"], f"{place}.name", "leg name")
        self.unique([name], [f"{place}.name"], "a leg", taken)
        b = self.ident(spec["base"], f"{place}.base", "base point")
        if b not in base:
            raise self.err(f"{place}.base", f"no base point named {b!r}")
        p = self.ident(spec["platform"], f"{place}.platform", "platform point")
        if p not in platform:
            raise self.err(f"{place}.platform", f"no platform point named {p!r}")
        return spec, name, b, p

    def passive_legs(self, value, space, ptype, base, platform, env, taken) -> None:
        """Legs without an actuator: their rows only constrain (docs/robot-format.md §5.1)."""
        if space != "spatial" or ptype != "frame":
            raise self.err("passive_legs", "passive legs need a spatial robot with a frame "
                           "platform")
        if not isinstance(value, list) or not value:
            raise self.err("passive_legs", "expected a non-empty list of passive legs")
        for i, spec in enumerate(value):
            place = f"passive_legs[{i + 1}]"
            spec, name, b, p = self.leg_ends(spec, place, PASSIVE_KEYS, base, platform, taken)
            joints = spec["joints"]
            chain = tuple(joints) if isinstance(joints, list) else None
            if chain not in PASSIVE_CHAINS:
                what = ("-".join(map(str, joints)) if isinstance(joints, list)
                        else _kind(joints))
                raise self.err(f"{place}.joints", f"unsupported passive leg {what} "
                               "(this version supports [S, S]: a rod of fixed length, and "
                               "[R, P, S]: a plane constraint)")
            kind = PASSIVE_CHAINS[chain]
            needed = "length" if kind == "distance" else "axis"
            other = "axis" if kind == "distance" else "length"
            if other in spec:
                raise self.err(f"{place}.{other}", f"not used by a passive {'-'.join(chain)} "
                               f"leg (it needs {needed})")
            if needed not in spec:
                raise self.err(place, f"missing required field {needed!r} (a passive "
                               f"{'-'.join(chain)} leg needs it)")
            names = frozenset(env)
            if kind == "distance":
                length = self.expression(spec["length"], f"{place}.length", names)
                if not self.value(length, env, f"{place}.length", spec["length"]) > 0:
                    raise self.err(f"{place}.length", "the rod length must be positive at "
                                   "the nominal parameters")
                self.constraints.append(Constraint(name, kind, b, p, length=length))
                self.constraint_places.append(f"{place}.length")
            else:
                axis = self.vector(spec["axis"], f"{place}.axis", 3, env)
                self.constraints.append(Constraint(name, kind, b, p, axis=axis))
                self.constraint_places.append(f"{place}.axis")

    def vector_any(self, value, place: str, dim: int, env) -> tuple[ex.Expr, ...]:
        """A list of dim expressions (the zero vector allowed), finite at the nominal values."""
        if not isinstance(value, list) or len(value) != dim:
            got = f"{len(value)} values" if isinstance(value, list) else _kind(value)
            raise self.err(place, f"expected a list of {dim} values, got {got}")
        parsed = tuple(self.expression(c, f"{place}[{i + 1}]", frozenset(env))
                       for i, c in enumerate(value))
        for i, (e, c) in enumerate(zip(parsed, value)):
            self.value(e, env, f"{place}[{i + 1}]", c)
        return parsed

    def vector(self, value, place: str, dim: int, env) -> tuple[ex.Expr, ...]:
        """A list of dim expressions, not the zero vector at the nominal parameters."""
        if not isinstance(value, list) or len(value) != dim:
            got = f"{len(value)} values" if isinstance(value, list) else _kind(value)
            raise self.err(place, f"expected a list of {dim} coordinates, got {got}")
        parsed = tuple(self.expression(c, f"{place}[{i + 1}]", frozenset(env))
                       for i, c in enumerate(value))
        nums = [self.value(e, env, f"{place}[{i + 1}]", c)
                for i, (e, c) in enumerate(zip(parsed, value))]
        if math.hypot(*nums) < 1e-12:
            raise self.err(place, "is the zero vector at the nominal parameters")
        return parsed

    def kind_fields(self, spec: dict, place: str, space: str, kind: str, env) -> dict:
        """crank / axis / direction / length: required by the leg's kind, refused otherwise."""
        plane = tuple(spec["joints"]) in PLANE_CHAINS
        needed = set(KIND_KEYS[kind]) | ({"axis"} if (kind == "crank" and space == "spatial")
                                         or plane else set())
        chain = "-".join(spec["joints"])
        for key in ("crank", "axis", "direction", "length"):
            if key in spec and key not in needed:
                why = ("a planar crank turns about the z axis" if key == "axis"
                       and kind == "crank" else f"{kind} legs do not have one")
                raise self.err(f"{place}.{key}", f"not used by a {space} {chain} leg ({why})")
            if key not in spec and key in needed:
                raise self.err(place, f"missing required field {key!r} (a {space} {chain} "
                               f"leg needs {', '.join(sorted(needed))})")
        out: dict = {}
        names = frozenset(env)
        dim = SPACES[space]
        for key in ("crank", "axis", "direction"):
            if key in needed:
                out[key] = self.vector(spec[key], f"{place}.{key}", dim, env)
        if "length" in needed:
            out["length"] = self.expression(spec["length"], f"{place}.length", names)
            if not self.value(out["length"], env, f"{place}.length", spec["length"]) > 0:
                raise self.err(f"{place}.length", "the link length must be positive at the "
                               "nominal parameters")
        if kind == "crank" and space == "spatial":
            c = np.array([ex.evaluate(e, env) for e in out["crank"]])
            n = np.array([ex.evaluate(e, env) for e in out["axis"]])
            if np.linalg.norm(np.cross(n, c)) < 1e-9 * np.linalg.norm(c):
                raise self.err(f"{place}.crank", "is parallel to the axis: the crank would "
                               "not move its end")
        if plane and kind == "slider":
            u = np.array([ex.evaluate(e, env) for e in out["direction"]])
            n = np.array([ex.evaluate(e, env) for e in out["axis"]])
            if abs(u @ n) > 1e-9 * np.linalg.norm(u) * np.linalg.norm(n):
                raise self.err(f"{place}.axis", "the revolute axis must be perpendicular to "
                               "the slider direction (the leg moves in the plane normal to it)")
        return out

    def check_size(self, space: str, dof: int, legs: tuple[Leg, ...],
                   params: tuple[Parameter, ...]) -> None:
        """Refuse robots whose build would take hours: the symbolic work grows with the number
        of delta-subsets of legs (one indicator and one gradient each) and of parameters."""
        if len(legs) > MAX_LEGS:
            raise self.err("legs", f"{len(legs)} legs: this version builds at most {MAX_LEGS}")
        if len(params) > MAX_PARAMETERS:
            raise self.err("parameters", f"{len(params)} parameters: this version builds at "
                           f"most {MAX_PARAMETERS}")
        if 0 < dof <= len(legs):
            n = math.comb(len(legs), dof)
            if n > MAX_SUBSETS[space]:
                raise self.err("legs", f"{len(legs)} legs with dof {dof} give {n} "
                               f"{dof}-subsets of legs (indicators); this version builds at "
                               f"most {MAX_SUBSETS[space]} for a {space} robot")

    # consistency at the home pose -------------------------------------------------------
    def check_home(self, robot: RobotDescription, home: dict) -> RobotDescription:
        """Every leg closes at the home pose; fixes each leg's branch sign and the home
        readings (prismatic legs: implied by the pose; crank and slider legs: given, since
        their inverse kinematics has two solutions)."""
        readings = self.home_readings(robot, home)
        with np.errstate(over="ignore", invalid="ignore"):
            ends = leg_ends(robot, robot.home_pose)
        legs, thetas = [], []
        for k, leg in enumerate(robot.legs):
            place = f"legs[{k + 1}]"
            given = (self.number(readings[leg.actuator], f"home.theta.{leg.actuator}")
                     if leg.actuator in readings else None)
            if leg.kind == "prismatic":
                theta, branch = self.home_prismatic(robot, leg, ends[k], given, place)
            else:
                theta, branch = self.home_moving(robot, leg, ends[k], given, place)
            if leg.stroke and not leg.stroke[0] <= theta <= leg.stroke[1]:
                raise self.err(f"{place}.stroke", f"leg {leg.name} does not close at the home "
                               f"pose: it needs {leg.actuator} = {theta:.6g}, outside the "
                               f"stroke [{leg.stroke[0]:g}, {leg.stroke[1]:g}]")
            centre = 0.5 * (leg.stroke[0] + leg.stroke[1]) if leg.stroke else theta
            if leg.kind == "crank" and leg.stroke and leg.stroke[1] - leg.stroke[0] > 2 * math.pi:
                # readings are angles reported in (centre - pi, centre + pi]: one turn at most
                raise self.err(f"{place}.stroke", f"the stroke of crank leg {leg.name} spans "
                               f"{leg.stroke[1] - leg.stroke[0]:.6g} rad, more than one turn "
                               "(2 pi): its readings would be ambiguous")
            legs.append(replace(leg, branch=branch, centre=centre))
            thetas.append(theta)
        with np.errstate(over="ignore", invalid="ignore"):
            res = constraint_residuals(robot, robot.home_pose)
        for c, r, place in zip(robot.constraints, res, self.constraint_places, strict=True):
            if not abs(r) <= 1e-9:
                what = ("(B - A) . n" if c.kind == "plane" else "|B - A| - length")
                raise self.err(place, f"leg {c.leg} does not close at the home pose: its "
                               f"passive constraint {what} = {r:.6g} (must be 0: the "
                               + ("leg must lie in the plane normal to its revolute axis)"
                                  if c.kind == "plane" else "rod has a fixed length)"))
        return replace(robot, legs=tuple(legs), home_theta=tuple(thetas))

    def home_readings(self, robot: RobotDescription, home: dict) -> dict:
        """``home.theta``: a mapping actuator -> reading ({} when not given)."""
        readings = home.get("theta")
        if readings is None:
            return {}
        if not isinstance(readings, dict):
            raise self.err("home.theta", "expected a mapping actuator -> reading")
        for key in readings:
            if key not in robot.actuator_names:
                raise self.err(f"home.theta.{key}", f"no actuator named {key!r}")
        return readings

    def home_prismatic(self, robot, leg, end, given, place) -> tuple[float, int]:
        length = float(np.linalg.norm(end - robot.base_point(leg.base)))
        off = robot.offset(leg)
        if not (math.isfinite(length) and length < 1e100):
            raise self.err(place, f"leg {leg.name} has a non-finite or absurd length "
                           "at the home pose (check the coordinates)")
        if length < 1e-9:
            raise self.err(place, f"leg {leg.name} has zero length at the home pose")
        theta = length - off
        if given is not None and abs(given - theta) > 1e-9 * max(1.0, length):
            raise self.err(f"home.theta.{leg.actuator}", f"leg {leg.name} does not "
                           f"close at the home pose: |B - A| = {length:.9g} but "
                           f"offset + {leg.actuator} = {off + given:.9g}")
        return theta, -1

    def home_moving(self, robot, leg, end, given, place) -> tuple[float, int]:
        if given is None:
            raise self.err("home.theta", f"missing the reading of {leg.actuator}: the pose "
                           f"fixes the reading of {leg.kind} leg {leg.name} only up to its "
                           "branch (two inverse-kinematics solutions); the home reading picks it")
        e, dist = anchor(robot, leg, given)
        reach = float(np.linalg.norm(end - e))
        if not (math.isfinite(reach) and reach < 1e100):
            raise self.err(place, f"leg {leg.name} has a non-finite or absurd length "
                           "at the home pose (check the coordinates)")
        if abs(reach - dist) > 1e-9 * max(1.0, dist):
            raise self.err(f"home.theta.{leg.actuator}", f"leg {leg.name} does not close "
                           f"at the home pose: |B - E| = {reach:.9g} but length = {dist:.9g}")
        h = 1e-6
        gp = float(np.sum((end - anchor(robot, leg, given + h)[0]) ** 2))
        gm = float(np.sum((end - anchor(robot, leg, given - h)[0]) ** 2))
        slope = (gp - gm) / (2 * h)
        if abs(slope) < 1e-6 * max(dist, 1e-12) ** 2:
            raise self.err(f"home.theta.{leg.actuator}", f"leg {leg.name} is singular at the "
                           "home pose (its link is aligned with the actuator's motion): the "
                           "reading does not fix the leg")
        return given, 1 if slope > 0 else -1

    def check_mobility(self, robot: RobotDescription) -> RobotDescription:
        """Full rank at home (errors); nearly singular delta-subsets there (warnings, returned
        on the description)."""
        npose = len(robot.pose_names)
        if robot.constraints:
            return self.check_lower_mobility(robot)
        rank, sv = mobility_rank(robot, robot.home_pose, robot.home_theta)
        if rank != robot.dof:
            raise self.err("dof", f"declared dof {robot.dof} but the closure Jacobian has rank "
                           f"{rank} at the home pose (singular values "
                           f"{', '.join(f'{s:.3g}' for s in sv)})")
        if rank != npose:
            raise self.err("dof", f"the legs control only {rank} of the {npose} platform "
                           "coordinates at the home pose")
        if robot.m <= robot.dof:
            raise self.err("legs", f"not redundantly actuated: m = {robot.m} actuators for "
                           f"dof = {robot.dof} (need m > dof)")
        return replace(robot, warnings=subset_warnings(robot))


    # chain legs: assembly and mobility at home ------------------------------------------
    def assemble_home(self, robot: RobotDescription, home: dict) -> RobotDescription:
        """Close every chain at the home platform pose (Gauss-Newton from the joints' ``home``
        values; an actuated joint starts at offset + the middle of its stroke, or is held at
        offset + home.theta when given); home_pose becomes the configuration z at home."""
        readings = self.home_readings(robot, home)
        legs = {leg.name: leg for leg in robot.legs}
        z = list(robot.home_pose)
        for chain in robot.chains:
            leg = legs.get(chain.leg)
            for j, joint in enumerate(chain.joints):
                guess = joint.home if joint.home is not None else 0.0
                if leg is not None and j == chain.actuated and joint.home is None:
                    mid = 0.5 * sum(leg.stroke) if leg.stroke else 0.0
                    guess = robot.offset(leg) + readings.get(leg.actuator, mid)
                z.append(float(guess))
        z = np.array(z)
        thetas = {}
        for k, (chain, sl) in enumerate(zip(robot.chains, ch.chain_slices(robot))):
            leg = legs.get(chain.leg)
            place = f"legs[{k + 1}]"
            fixed = {}
            if leg is not None and leg.actuator in readings:
                value = self.number(readings[leg.actuator], f"home.theta.{leg.actuator}")
                fixed[chain.actuated] = robot.offset(leg) + value
            with np.errstate(all="ignore"):
                if leg is not None and not fixed:
                    # first with the actuated joint held at its start (the passive joints
                    # turn the chain towards the platform point: the branch inside the
                    # stroke), then free
                    z[sl], _ = ch.assemble_leg(robot, chain, sl, z,
                                               {chain.actuated: z[sl][chain.actuated]})
                q, res = ch.assemble_leg(robot, chain, sl, z, fixed)
            scale = max(1.0, characteristic_length(robot))
            if not res <= 1e-10 * scale:
                raise self.err(place, f"chain leg {chain.leg} does not close at the home pose "
                               f"(residual {res:.3g} after Gauss-Newton from its joints' home "
                               "values; give `home:` values near the assembly on its joints)")
            z[sl] = q
            if leg is not None:
                theta = float(q[chain.actuated]) - robot.offset(leg)
                if leg.stroke and not leg.stroke[0] <= theta <= leg.stroke[1]:
                    raise self.err(f"{place}.stroke", f"leg {leg.name} closes at the home pose "
                                   f"with {leg.actuator} = {theta:.6g}, outside the stroke "
                                   f"[{leg.stroke[0]:g}, {leg.stroke[1]:g}]")
                thetas[leg.name] = theta
        return replace(robot, home_pose=tuple(float(v) for v in z),
                       home_theta=tuple(thetas[leg.name] for leg in robot.legs))

    def check_chain_mobility(self, robot: RobotDescription) -> RobotDescription:
        """dof = n_z - rank Phi_z at home with Phi_z of full row rank, and the actuated joints
        control every degree of freedom: rank [E_actuated; Phi_z] = n_z."""
        z = np.array(robot.home_pose)
        n = len(z)
        with np.errstate(all="ignore"):
            phi_z = ch.jacobian(robot, z)
        if not np.all(np.isfinite(phi_z)):
            raise self.err("legs", "the chain closure is not finite near the home pose")
        sv = np.linalg.svd(phi_z, compute_uv=False)
        rank = int(np.sum(sv > 1e-7 * max(sv[0], 1e-300)))
        if rank != len(phi_z):
            raise self.err("legs", f"the {len(phi_z)} closure rows of the chain legs have rank "
                           f"{rank} at the home pose: dependent constraints (an overconstrained "
                           "mechanism) are not supported")
        if robot.dof != n - rank:
            raise self.err("dof", f"declared dof {robot.dof} but the mobility at the home pose "
                           f"is {n - rank} ({n} coordinates minus rank {rank} of the chain "
                           "closure rows)")
        sel = chain_selectors(robot)
        sv = np.linalg.svd(np.vstack([sel, phi_z]), compute_uv=False)
        both = int(np.sum(sv > 1e-7 * max(sv[0], 1e-300)))
        if both != n:
            raise self.err("dof", f"the actuated joints control only {both - rank} of the "
                           f"{robot.dof} degrees of freedom at the home pose")
        if robot.m <= robot.dof:
            raise self.err("legs", f"not redundantly actuated: m = {robot.m} actuators for "
                           f"dof = {robot.dof} (need m > dof)")
        return replace(robot, warnings=chain_subset_warnings(robot, phi_z))

    def check_lower_mobility(self, robot: RobotDescription) -> RobotDescription:
        """With passive constraint rows H: dof = n_pose - rank H at home (H of full row rank),
        and the actuated rows must control the rest: rank [G; H] = n_pose."""
        npose, c = len(robot.pose_names), robot.npassive
        rows = constraint_rows(robot, robot.home_pose)
        sv = np.linalg.svd(rows, compute_uv=False)
        rank_h = int(np.sum(sv > 1e-7 * max(sv[0], 1e-300)))
        if rank_h != c:
            raise self.err("passive_legs" if any(p.startswith("passive") for p in
                                                 self.constraint_places) else "legs",
                           f"the {c} passive constraint rows have rank {rank_h} at the home "
                           f"pose (singular values {', '.join(f'{v:.3g}' for v in sv)}): "
                           "dependent constraints are not supported")
        if robot.dof != npose - rank_h:
            raise self.err("dof", f"declared dof {robot.dof} but the mobility at the home "
                           f"pose is {npose - rank_h} ({npose} pose coordinates minus rank "
                           f"{rank_h} of the passive constraint rows)")
        closure = closure_rows(robot, robot.home_pose, robot.home_theta)
        both = np.vstack([closure, rows])
        sv = np.linalg.svd(both, compute_uv=False)
        rank = int(np.sum(sv > 1e-7 * max(sv[0], 1e-300)))
        if rank != npose:
            raise self.err("dof", f"the actuated legs control only {rank - rank_h} of the "
                           f"{robot.dof} degrees of freedom the passive constraints leave at "
                           "the home pose")
        if robot.m <= robot.dof:
            raise self.err("legs", f"not redundantly actuated: m = {robot.m} actuators for "
                           f"dof = {robot.dof} (need m > dof)")
        return replace(robot, warnings=subset_warnings(robot))


def _join(place: str, key: str) -> str:
    return f"{place}.{key}" if place else key


def _kind(value) -> str:
    if value is None:
        return "nothing"
    if isinstance(value, str) and len(value) > 40:
        return f"text {value[:40]!r}..."
    return {dict: "a mapping", list: "a list", str: f"text {value!r}", bool: "a boolean",
            int: "an integer", float: "a number"}.get(type(value), type(value).__name__)
