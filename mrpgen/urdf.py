"""URDF + loop-closure sidecar -> the same :class:`RobotDescription` the YAML loader gives.

The URDF is the spanning tree of the mechanism with its loops cut (docs/robot-format.md §14). It
is parsed by Pinocchio's URDF reader (``pinocchio.buildModelFromXML``), never by hand. The
sidecar is a YAML file read like a robot file (``yamlsource``): the loop closures in the
convention of Gepetto's example-parallel-robots (``closed_loop`` frame pairs, ``type`` 3d/6d,
``name_mot``), plus what MRP calibration needs (parameters bound to URDF joint origins, readings,
strokes, home). Each leg's chain (joint types, axes, concurrent revolutes grouped into U and S
joints, the cut's point joint) is mapped to a distance leg kind of ``description``, and its
geometry (base point, platform point, offset, crank, direction, length) is computed exactly:
sympy over the parameters where the sidecar binds them, the URDF's numbers elsewhere. The
checks at the home pose are the YAML loader's own.
"""

from __future__ import annotations

import functools
import hashlib
import os
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

import numpy as np
import sympy as sp

from . import chains as ch
from . import description as desc
from . import expr as ex
from .errors import RobotFileError
from .yamlsource import Source, read, read_text

MAX_URDF_BYTES = 1_000_000
MAX_URDF_JOINTS = 200
#: <joint> elements (fixed ones too) at most, counted in the text before Pinocchio parses it:
#: its reader walks the tree recursively and overflows the C stack (a segfault) on a chain of
#: some 3500 joints
MAX_URDF_JOINT_ELEMENTS = 1000
JOINT_TAG = re.compile(r"<joint[\s/>]")
#: URDF numbers this close to 0 (or entries of a rotation this close to 0 or +-1) are exact
#: (CAD exports write 2.7e-17 for 0); a bound expression must match the URDF to this tolerance.
SNAP = 1e-12
MATCH = 1e-9

SIDECAR_KEYS = {"mrpgen": True, "name": True, "title": False, "space": True, "dof": True,
                "platform_type": False, "urdf": False, "base_frame": False,
                "platform_frame": True, "closed_loop": True, "type": True, "name_mot": True,
                "parameters": True, "geometry": False, "actuators": True, "home": True,
                "chains": False}
ACTUATOR_KEYS = {"name": False, "leg": False, "offset": False, "stroke": False}
GEOMETRY_KEYS = {"xyz": False, "rpy": False}
BASE_FRAME_KEYS = {"frame": True, "rpy": False}
CLOSURE_TYPES = ("3d", "6d")


def is_urdf_document(src: Source) -> bool:
    return isinstance(src.data, dict) and "urdf" in src.data


def load(urdf_path: str | Path | None, sidecar: str | Path | Source) -> desc.RobotDescription:
    """``mrpgen build robot.urdf --closures sidecar.yaml`` (urdf_path given, the sidecar has no
    ``urdf`` key) or a robot YAML naming its URDF (``urdf_path`` None)."""
    src = sidecar if isinstance(sidecar, Source) else read(sidecar)
    return _Sidecar(src, None if urdf_path is None else str(urdf_path)).build()


# ----------------------------------------------------------------------------- the URDF

def read_urdf(path: str):
    """Bounded, checked text, then Pinocchio's parser; its complaints become one line."""
    import pinocchio as pin

    raw, text = read_text(path, MAX_URDF_BYTES, "a URDF")
    if "\0" in text:
        raise RobotFileError(path, "", "not a text file (NUL byte): expected a URDF")
    if "<!DOCTYPE" in text or "<!ENTITY" in text:
        raise RobotFileError(path, "", "document type declarations and entities are not "
                             "allowed in a URDF read by mrpgen")
    if not text.lstrip().startswith("<"):
        raise RobotFileError(path, "", "not XML: expected a URDF (<robot ...>)")
    elements = len(JOINT_TAG.findall(text))
    if elements > MAX_URDF_JOINT_ELEMENTS:
        raise RobotFileError(path, "", f"{elements} <joint> elements: mrpgen reads at most "
                             f"{MAX_URDF_JOINT_ELEMENTS} (fixed joints included)")
    with tempfile.TemporaryFile() as log:  # urdfdom reports on fd 2; keep it for the message
        saved = os.dup(2)
        try:
            os.dup2(log.fileno(), 2)
            try:
                model = pin.buildModelFromXML(text, mimic=True)  # mimic joints refused
                problem = None
            except (ValueError, RuntimeError) as exc:
                model, problem = None, str(exc).splitlines()[0] if str(exc) else "invalid"
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        log.seek(0)
        detail = log.read(4000).decode("utf-8", "replace")
    if model is None:
        why = next((ln.strip() for ln in detail.splitlines() if "Error" in ln), "")
        why = " ".join("".join(ch if ch.isprintable() else " " for ch in why)
                       .removeprefix("Error:").split())[:200]
        raise RobotFileError(path, "", f"not a valid URDF ({problem.rstrip('.')}"
                             f"{': ' + why if why else ''})")
    if model.njoints - 1 > MAX_URDF_JOINTS:
        raise RobotFileError(path, "", f"{model.njoints - 1} movable joints: mrpgen reads at "
                             f"most {MAX_URDF_JOINTS}")
    return model, raw


def _snap(v: float) -> sp.Expr:
    if abs(v) < SNAP:
        return sp.Integer(0)
    for target in (1, -1):
        if abs(v - target) < SNAP:
            return sp.Integer(target)
    return ex.to_sympy(ex.Num(float(v)), {})


def _rpy(r, p, y) -> sp.Matrix:
    rx = sp.Matrix([[1, 0, 0], [0, sp.cos(r), -sp.sin(r)], [0, sp.sin(r), sp.cos(r)]])
    ry = sp.Matrix([[sp.cos(p), 0, sp.sin(p)], [0, 1, 0], [-sp.sin(p), 0, sp.cos(p)]])
    rz = sp.Matrix([[sp.cos(y), -sp.sin(y), 0], [sp.sin(y), sp.cos(y), 0], [0, 0, 1]])
    return rz * ry * rx


def _chop(e: sp.Expr) -> sp.Expr:
    small = {f: 0 for f in e.atoms(sp.Float) if abs(f) < SNAP}
    return e.xreplace(small) if small else e


def to_expr(e: sp.Expr) -> ex.Expr:
    """A sympy expression of the symbolic FK as our expression tree (round trip exact)."""
    e = sp.sympify(e)
    if e.is_Integer or e.is_Float:
        v = float(e)
        return ex.Neg(ex.Num(-v)) if v < 0 else ex.Num(v)
    if e.is_Rational:
        out = ex.BinOp("/", ex.Num(float(abs(e.p))), ex.Num(float(e.q)))
        return ex.Neg(out) if e.p < 0 else out
    if e.is_Symbol:
        return ex.Name(e.name)
    if e.is_Mul and e.as_coeff_Mul()[0] == -1:
        return ex.Neg(to_expr(e.as_coeff_Mul()[1]))
    if e.is_Add or e.is_Mul:
        op = "+" if e.is_Add else "*"
        return functools.reduce(lambda a, b: ex.BinOp(op, a, b), map(to_expr, e.args))
    if e.is_Pow:
        base, exp_ = e.args
        if exp_ == sp.Rational(1, 2):
            return ex.Call("sqrt", to_expr(base))
        return ex.BinOp("**", to_expr(base), to_expr(exp_))
    name = type(e).__name__.lower()
    if name in ex.FUNCTIONS and len(e.args) == 1:
        return ex.Call(name, to_expr(e.args[0]))
    raise ValueError(f"cannot express {e} in the robot-file expression language")


@dataclass
class _Joint:
    index: int  # pinocchio joint index
    name: str
    letter: str  # R or P
    origin: sp.Matrix  # position in the root frame at the URDF zero configuration
    axis: sp.Matrix  # unit axis in the root frame there
    rot: sp.Matrix  # orientation of the joint frame there


class _Tree:
    """Symbolic placements (rotation, position) of every Pinocchio frame at q = 0, the URDF
    joint origins replaced by the sidecar's expressions where it binds them."""

    def __init__(self, model, bound: dict[str, tuple[sp.Matrix | None, sp.Matrix | None]]):
        import pinocchio as pin

        self.model = model
        self.data = model.createData()
        q0 = pin.neutral(model)
        pin.forwardKinematics(model, self.data, q0)
        pin.updateFramePlacements(model, self.data)
        self.bound = bound
        self.memo: dict[int, tuple[sp.Matrix, sp.Matrix]] = {}

    def local(self, f: int) -> tuple[sp.Matrix, sp.Matrix]:
        """Placement of frame f relative to its parent frame (a URDF joint origin, or the
        identity for a link's frame)."""
        fr = self.model.frames[f]
        rel = self.data.oMf[fr.parentFrame].inverse() * self.data.oMf[f]
        rot = sp.Matrix(3, 3, [_snap(v) for v in rel.rotation.flatten()])
        pos = sp.Matrix([_snap(v) for v in rel.translation])
        if fr.type in (_frame_type("JOINT"), _frame_type("FIXED_JOINT")) and fr.name in self.bound:
            xyz, rpy = self.bound[fr.name]
            pos = xyz if xyz is not None else pos
            rot = rpy if rpy is not None else rot
        return rot, pos

    def placement(self, f: int) -> tuple[sp.Matrix, sp.Matrix]:
        """Placement of frame f in the root frame; iterative (a URDF may hang thousands of
        fixed frames one below the other, deeper than Python's recursion limit)."""
        path = []
        while f not in self.memo:
            fr = self.model.frames[f]
            if f == 0 or fr.parentFrame == f:
                self.memo[f] = (sp.eye(3), sp.zeros(3, 1))
                break
            path.append(f)
            f = fr.parentFrame
        for g in reversed(path):
            prot, ppos = self.memo[self.model.frames[g].parentFrame]
            rot, pos = self.local(g)
            self.memo[g] = (prot * rot, ppos + prot * pos)
        return self.memo[path[0] if path else f]

    def relative(self, f: int, to: int) -> tuple[sp.Matrix, sp.Matrix]:
        """Placement of frame f in frame ``to``, composed along the path from their common
        ancestor (so a leg's geometry does not pick up the parameters of the path above it)."""
        chain_f, chain_t = self._ancestors(f), self._ancestors(to)
        common = next(a for a in chain_f if a in set(chain_t))
        rf, pf = self._from(f, common)
        rt, pt = self._from(to, common)
        return rt.T * rf, rt.T * (pf - pt)

    def _ancestors(self, f: int) -> list[int]:
        out = [f]
        while out[-1] != 0 and self.model.frames[out[-1]].parentFrame != out[-1]:
            out.append(self.model.frames[out[-1]].parentFrame)
        return out

    def _from(self, f: int, top: int) -> tuple[sp.Matrix, sp.Matrix]:
        rot, pos = sp.eye(3), sp.zeros(3, 1)
        while f != top:
            r, p = self.local(f)
            rot, pos = r * rot, r * pos + p
            f = self.model.frames[f].parentFrame
        return rot, pos

    def joint(self, j: int) -> _Joint:
        model = self.model
        name = model.names[j]
        short = model.joints[j].shortname()
        f = model.getFrameId(name, _frame_type("JOINT"))
        rot, pos = self.placement(f)
        s = np.asarray(self.data.joints[j].S).reshape(6, -1)
        if short.startswith("JointModelMimic"):
            raise ValueError("a <mimic> joint: mrpgen reads revolute, continuous, prismatic "
                             "and fixed joints, each with its own coordinate")
        if s.shape[1] != 1:
            raise ValueError(f"type {short}: mrpgen reads revolute, continuous, prismatic "
                             "and fixed joints")
        if short.startswith("JointModelR"):
            letter, local = "R", s[3:, 0]
        elif short.startswith("JointModelP") and not short.startswith("JointModelPlanar"):
            letter, local = "P", s[:3, 0]
        else:
            raise ValueError(f"type {short}: mrpgen reads revolute, continuous, prismatic "
                             "and fixed joints")
        norm = float(np.linalg.norm(local))
        if not abs(norm - 1) < 1e-9:  # Pinocchio normalises an axis; it cannot a zero one
            raise ValueError("its <axis> has no direction (zero, or too small or too large "
                             "to normalise)")
        axis = rot * sp.Matrix([_snap(v / norm) for v in local])
        return _Joint(j, name, letter, pos, axis.applyfunc(_chop), rot)


def _shown(name: str) -> str:
    """A URDF name as it may appear in a one-line message (XML can encode any character)."""
    return name if name.isprintable() and len(name) <= 80 else repr(name[:80])


def _frame_type(name: str):
    import pinocchio as pin

    return getattr(pin.FrameType, name)


def _num(e: sp.Expr, env: dict) -> float:
    return float(sp.sympify(e).subs(env))


# ----------------------------------------------------------------------------- the sidecar

class _Sidecar(desc._Loader):
    """The YAML loader's typed accessors and home checks, on the sidecar's places."""

    def __init__(self, src: Source, urdf_path: str | None):
        super().__init__(src)
        self.urdf_path = urdf_path
        self.leg_places: dict[str, str] = {}

    def err(self, place: str, problem: str) -> RobotFileError:
        head, sep, tail = place.partition("]")
        if place.startswith("legs[") and head + "]" in self.leg_places:
            place = self.leg_places[head + "]"] + tail
        elif place == "legs":
            place = "name_mot"
        return self.src.error(place, problem)

    def urdf_err(self, place: str, problem: str) -> RobotFileError:
        return RobotFileError(self.urdf, place, problem)

    def names_list(self, value, place: str, what: str) -> list[str]:
        if not isinstance(value, list) or not value:
            raise self.err(place, f"expected a non-empty list of {what}")
        for i, v in enumerate(value):
            if not isinstance(v, str) or not v or len(v) > 200 or not v.isprintable():
                raise self.err(f"{place}[{i + 1}]", f"expected the name of a {what[:-1]}, "
                               f"got {desc._kind(v)}")
        return value

    def urdf_file(self, doc: dict) -> str:
        if self.urdf_path is not None:
            if "urdf" in doc:
                raise self.err("urdf", "the URDF is given on the command line: a sidecar "
                               "given with --closures has no 'urdf' key")
            return self.urdf_path
        value = self.line(doc["urdf"], "urdf")
        rel = PurePosixPath(value)
        if not value or rel.is_absolute() or ".." in rel.parts or "\\" in value:
            raise self.err("urdf", f"expected a relative path below the robot file's folder, "
                           f"got {value!r}")
        return str(Path(self.src.path).parent / rel)

    def build(self) -> desc.RobotDescription:
        doc = self.mapping(self.src.data, "", SIDECAR_KEYS)
        version = self.integer(doc["mrpgen"], "mrpgen")
        if version != desc.FORMAT_VERSION:
            raise self.err("mrpgen", f"unsupported format version {version} (this mrpgen "
                           f"reads version {desc.FORMAT_VERSION})")
        name = self.robot_name(doc["name"])
        title = self.line(doc.get("title", name), "title")
        space = doc["space"]
        if not isinstance(space, str) or space not in desc.SPACES:
            raise self.err("space", f"expected 'planar' or 'spatial', got {space!r}")
        ptype = doc.get("platform_type", "frame")
        if not isinstance(ptype, str) or ptype not in desc.PLATFORM_TYPES:
            raise self.err("platform_type", f"expected 'frame' or 'point', got "
                           f"{desc._kind(ptype)}")
        dof = self.integer(doc["dof"], "dof")
        self.urdf = self.urdf_file(doc)
        model, raw = read_urdf(self.urdf)
        self.model, self.raw = model, raw
        taken: dict[str, str] = {}
        params = self.parameters(doc["parameters"], taken)
        env = {p.name: p.nominal for p in params}
        self.env = env
        self.symbols = {n: sp.Symbol(n) for n in env}
        self.subs = {self.symbols[n]: v for n, v in env.items()}
        tree = _Tree(model, self.geometry(doc.get("geometry", {}), env))
        self.tree = tree

        self.base_frame(doc.get("base_frame", model.frames[1].name))
        plat_f = self.frame(doc["platform_frame"], "platform_frame")
        plat_j = model.frames[plat_f].parentJoint
        if plat_j == 0:
            raise self.err("platform_frame", f"frame {model.frames[plat_f].name!r} is fixed to "
                           "the base: the platform is reached through a leg")
        legs = self.trace_legs(doc, plat_f, plat_j)
        actuated = self.name_mot(doc["name_mot"], legs)
        specs = self.actuators(doc["actuators"], doc["name_mot"])

        chains = doc.get("chains", False)
        if not isinstance(chains, bool):
            raise self.err("chains", f"expected true or false, got {desc._kind(chains)}")
        if chains:
            return self.chain_robot(doc, name, title, space, ptype, dof, params, actuated,
                                    specs, plat_f, taken)
        base_pts, plat_pts, out = {}, {}, []
        for k, (j_act, (joints, cut, kind3, place)) in enumerate(actuated):
            leg_name, actuator, offset, stroke, aplace = self.actuator(specs[k], k, taken)
            leg = self.leg(space, ptype, joints, cut, kind3, j_act, place, plat_f,
                           ex.to_sympy(offset, self.symbols))
            a_name, b_name = f"{leg_name}_A", f"{leg_name}_B"
            base_pts[a_name] = leg.pop("A")
            plat_pts[b_name] = leg.pop("b")
            out.append(desc.Leg(leg_name, a_name, b_name, leg.pop("joints"), leg.pop("act"),
                                actuator, leg.pop("offset"), stroke, **leg))
        legs_t = tuple(out)
        self.check_size(space, dof, legs_t, params)
        home, pose_v, digest = self.home_pose(doc, space, ptype)
        robot = desc.RobotDescription(self.src.path, name, title, space, dof, params,
                                      base_pts, plat_pts, legs_t, pose_v, digest, ptype)
        robot = self.check_home(robot, home)
        return self.check_mobility(robot)

    def actuator(self, entry, k: int, taken: dict):
        """(leg name, actuator name, offset, stroke, place) of actuated joint k's sidecar
        entry; registers the leg and its A / B point names."""
        spec, aplace = entry
        leg_name = spec["leg"]
        self.leg_places[f"legs[{k + 1}]"] = aplace
        self.ident(leg_name, f"{aplace}.leg", "leg name")
        self.unique([leg_name], [f"{aplace}.leg"], "a leg", taken)
        actuator = self.ident(spec["name"], f"{aplace}.name", "actuator name")
        self.unique([actuator], [f"{aplace}.name"], "an actuator", taken)
        offset = self.expression(spec.get("offset", 0), f"{aplace}.offset", frozenset(self.env))
        self.value(offset, self.env, f"{aplace}.offset", spec.get("offset", 0))
        stroke = self.stroke(spec.get("stroke"), f"{aplace}.stroke")
        self.unique([f"{leg_name}_A", f"{leg_name}_B"], [aplace, aplace], "a point", taken)
        return leg_name, actuator, offset, stroke, aplace

    def home_pose(self, doc, space, ptype):
        """(home mapping, home pose, description digest: sidecar and URDF bytes)."""
        home = self.mapping(doc["home"], "home", desc.HOME_KEYS)
        pose_names = desc.POSE_NAMES[space, ptype]
        pose = home["pose"]
        if not isinstance(pose, list) or len(pose) != len(pose_names):
            got = f"{len(pose)} values" if isinstance(pose, list) else desc._kind(pose)
            raise self.err("home.pose", f"expected a list of {len(pose_names)} numbers "
                           f"({', '.join(pose_names)}), got {got}")
        pose_v = tuple(self.number(v, f"home.pose[{i + 1}]") for i, v in enumerate(pose))
        digest = hashlib.sha256(bytes.fromhex(self.src.digest)
                                + hashlib.sha256(self.raw).digest()).hexdigest()[:16]
        return home, pose_v, digest

    # chain legs (chains: true) ----------------------------------------------------------
    def chain_robot(self, doc, name, title, space, ptype, dof, params, actuated, specs,
                    plat_f, taken) -> desc.RobotDescription:
        """Every leg as a chain leg (docs/robot-format.md §5.2, §14.5): its URDF joints with
        their origins (sidecar-bound ones as parameter expressions), axes and the cut, nothing
        eliminated; the checks are the YAML loader's (assembly at home, mobility)."""
        base_pts, plat_pts, legs, chains, aplaces = {}, {}, [], [], []
        for k, (j_act, (joints, cut, kind3, place)) in enumerate(actuated):
            leg_name, actuator, offset, stroke, aplace = self.actuator(specs[k], k, taken)
            aplaces.append(aplace)
            a_name, b_name = f"{leg_name}_A", f"{leg_name}_B"
            chain, b = self.urdf_chain(space, ptype, leg_name, joints, cut, kind3, j_act,
                                       place, plat_f)
            dim = desc.SPACES[space]
            base_pts[a_name] = tuple(to_expr(sp.Integer(0)) for _ in range(dim))
            plat_pts[b_name] = b
            chains.append(ch.Chain(leg_name, a_name, b_name, *chain))
            legs.append(desc.Leg(leg_name, a_name, b_name,
                                 tuple(j.type for j in chains[-1].joints),
                                 chains[-1].actuated, actuator, offset, stroke, "chain"))
        clash = ch.clashing_coordinate(chains)
        if clash is not None:
            i, _, full, other = clash
            raise self.err(f"{aplaces[i]}.leg", f"configuration coordinate {full!r} (leg and "
                           f"URDF joint name) is also that of {other}: rename the leg")
        legs_t = tuple(legs)
        self.check_size(space, dof, legs_t, params)
        home, pose_v, digest = self.home_pose(doc, space, ptype)
        robot = desc.RobotDescription(self.src.path, name, title, space, dof, params,
                                      base_pts, plat_pts, legs_t, pose_v, digest, ptype,
                                      chains=tuple(chains))
        return self.check_chain_mobility(self.assemble_home(robot, home))

    def urdf_chain(self, space, ptype, leg_name, joints, cut, kind3, j_act, place, plat_f):
        """(joints, tip, tip_rotation, closure, actuated) of a Chain, and the platform point:
        each URDF joint's placement in the previous joint's frame (the first in the base
        frame), its axis in its own frame; the end at the cut's leg-side frame (3d: a point,
        6d: a frame) or, for the chain that carries the platform, at the platform frame."""
        tree, model = self.tree, self.model
        frames = [model.getFrameId(model.names[j], _frame_type("JOINT")) for j in joints]
        out, actuated = [], None
        zero = to_expr(sp.Integer(0))
        for i, (j, f) in enumerate(zip(joints, frames)):
            try:
                jt = tree.joint(j)
            except ValueError as exc:
                raise self.urdf_err(f"joint {_shown(model.names[j])}", str(exc)) from None
            if i == 0:
                rot, pos = tree.placement(f)
                rot, pos = self.base_rot.T * rot, self.base_rot.T * (pos - self.base_pos)
            else:
                rot, pos = tree.relative(f, frames[i - 1])
            axis = (jt.rot.T * jt.axis).applyfunc(lambda e: _snap(_num(e, self.subs)))
            origin, rotation = self.chain_placement(space, rot, pos, f"joint {jt.name!r}",
                                                    place)
            if space == "planar":
                if jt.letter == "R":
                    if abs(abs(float(axis[2])) - 1) > MATCH:
                        raise self.err(place, f"the revolute {jt.name!r} does not turn about "
                                       "the z axis (a planar robot's revolutes are parallel "
                                       "to z)")
                    if float(axis[2]) < 0:
                        raise self.err(place, f"the revolute {jt.name!r} turns about -z: a "
                                       "planar chain's revolutes turn counter-clockwise "
                                       "about z (flip its axis)")
                    ax: tuple = ()
                else:
                    if abs(float(axis[2])) > MATCH:
                        raise self.err(place, f"the prismatic joint {jt.name!r} does not move "
                                       "in the xy plane")
                    ax = tuple(to_expr(v) for v in axis[:2])
            else:
                ax = tuple(to_expr(v) for v in axis)
            if j == j_act:
                actuated = i
            out.append(ch.ChainJoint(self.joint_ident(jt.name, place), jt.letter, ax, origin,
                                     rotation))
        last = frames[-1]
        if cut is None:  # the chain carrying the platform: welded to it
            rot, pos = tree.relative(plat_f, last)
            closure, b = "frame", (zero,) * desc.SPACES[space]
        else:
            rot, pos = tree.relative(cut[0], last)
            r2, p2 = tree.relative(cut[1], plat_f)
            b = tuple(to_expr(_chop(sp.expand(v))) for v in p2[:desc.SPACES[space]])
            closure = "point" if kind3 == "3d" else "frame"
            rot = rot * r2.T  # the end frame such that it equals the platform frame
        if closure == "frame" and ptype == "point":
            raise self.err(place, "a point platform: close the legs with 3d closures")
        tip, tip_rot = self.chain_placement(space, rot, pos, "the leg's end", place)
        if closure == "point":
            tip_rot = (zero,) * (1 if space == "planar" else 3)
        return (tuple(out), tip, tip_rot, closure, actuated), b

    def chain_placement(self, space, rot, pos, what, place):
        """(origin, rotation) expressions of a placement: numbers for the rotation (rpy,
        planar an angle about z), expressions for the translation."""
        try:
            r = np.array([[_num(v, self.subs) for v in row] for row in rot.tolist()])
        except (TypeError, ValueError):
            raise self.err(place, f"{what}: rotation not a number") from None
        if any(not rot[i, j].is_number for i in range(3) for j in range(3)):
            raise self.err(place, f"{what}: a rotation bound to parameters is not supported "
                           "for chain legs (bind xyz only)")
        pos = pos.applyfunc(lambda e: _chop(sp.expand(e)))
        if space == "planar":
            if abs(r[2, 2] - 1) > MATCH:
                raise self.err(place, f"{what} is turned out of the xy plane (a planar robot's "
                               "joint frames turn about z only)")
            angle = float(np.arctan2(r[1, 0], r[0, 0]))
            return (tuple(to_expr(v) for v in pos[:2]),
                    (to_expr(_snap(angle)),))
        pitch = float(np.arcsin(np.clip(-r[2, 0], -1.0, 1.0)))
        roll = float(np.arctan2(r[2, 1], r[2, 2]))
        yaw = float(np.arctan2(r[1, 0], r[0, 0]))
        if abs(abs(r[2, 0]) - 1) < 1e-9:  # gimbal lock: roll absorbed in yaw
            roll, yaw = 0.0, float(np.arctan2(-r[0, 1], r[1, 1]))
        check = np.array(ch.rpy_matrix(ch.numeric_ops({}), roll, pitch, yaw), dtype=float)
        if np.abs(check - r).max() > 1e-9:
            raise self.err(place, f"{what}: rotation is not orthonormal")
        return (tuple(to_expr(v) for v in pos),
                tuple(to_expr(_snap(a)) for a in (roll, pitch, yaw)))

    def joint_ident(self, name: str, place: str) -> str:
        """A URDF joint name as a chain joint name (an identifier)."""
        if not desc.IDENT.fullmatch(name) or name in desc.RESERVED:
            raise self.err(place, f"URDF joint {_shown(name)} is not an identifier (letters, "
                           "digits, underscore): chain legs name their coordinates after the "
                           "URDF joints")
        return name

    # sidecar pieces ---------------------------------------------------------------------
    def geometry(self, value, env) -> dict:
        if not isinstance(value, dict):
            raise self.err("geometry", "expected a mapping URDF joint -> {xyz: [...], "
                           "rpy: [...]}")
        tree = _Tree(self.model, {})
        names = frozenset(env)
        out = {}
        for joint, spec in value.items():
            place = f"geometry.{joint}"
            spec = self.mapping(spec, place, GEOMETRY_KEYS)
            fid = self.urdf_joint_frame(joint, place)
            rot0, pos0 = tree.local(fid)
            bound = []
            for key in ("xyz", "rpy"):
                if key not in spec:
                    bound.append(None)
                    continue
                items = spec[key]
                if not isinstance(items, list) or len(items) != 3:
                    raise self.err(f"{place}.{key}", "expected a list of 3 numbers or "
                                   "expressions")
                parsed = [self.expression(v, f"{place}.{key}[{i + 1}]", names)
                          for i, v in enumerate(items)]
                nums = [self.value(e, env, f"{place}.{key}[{i + 1}]", v)
                        for i, (e, v) in enumerate(zip(parsed, items))]
                syms = [ex.to_sympy(e, self.symbols) for e in parsed]
                if key == "xyz":
                    for i in range(3):
                        if abs(nums[i] - float(pos0[i])) > MATCH * max(1.0, abs(nums[i])):
                            raise self.err(f"{place}.xyz[{i + 1}]", f"{items[i]!r} is "
                                           f"{nums[i]:.12g} at the nominal parameters but the "
                                           f"URDF origin has {float(pos0[i]):.12g}")
                    bound.append(sp.Matrix(syms))
                else:
                    want = np.array(rot0.tolist(), dtype=float)
                    got = np.array(_rpy(*nums).tolist(), dtype=float)
                    if np.max(np.abs(got - want)) > MATCH:
                        raise self.err(f"{place}.rpy", "at the nominal parameters this is not "
                                       "the URDF origin's rotation")
                    bound.append(_rpy(*syms))
            out[joint] = (bound[0], bound[1])
        return out

    def base_frame(self, value) -> int:
        """The base frame: a frame fixed to the root link, or ``{frame, rpy}``: that frame
        turned by constant roll, pitch, yaw (a planar robot whose plane is not the URDF's xy
        plane names the turn that brings the plane's normal onto z)."""
        place, turn = "base_frame", sp.eye(3)
        if isinstance(value, dict):
            spec = self.mapping(value, place, BASE_FRAME_KEYS)
            items = spec.get("rpy", [0, 0, 0])
            if not isinstance(items, list) or len(items) != 3:
                raise self.err(f"{place}.rpy", "expected a list of 3 numbers or expressions "
                               "(roll, pitch, yaw in rad)")
            angles = []
            for i, v in enumerate(items):
                where = f"{place}.rpy[{i + 1}]"
                parsed = self.expression(v, where, frozenset())
                self.value(parsed, {}, where, v)
                angles.append(ex.to_sympy(parsed, {}))
            turn = _rpy(*angles).applyfunc(lambda e: _chop(sp.sympify(e)))
            value, place = spec["frame"], f"{place}.frame"
        f = self.frame(value, place)
        if self.model.frames[f].parentJoint != 0:
            raise self.err(place, f"frame {self.model.frames[f].name!r} is not fixed to the "
                           "URDF's root link")
        rot, pos = self.tree.placement(f)
        self.base_rot, self.base_pos = rot * turn, pos  # the base frame in the root frame
        return f

    def in_base(self, v: sp.Matrix) -> sp.Matrix:
        """Numbers of a root-frame direction in the base frame, at the nominal parameters."""
        return self.base_rot.T * v.applyfunc(lambda e: _num(e, self.subs))

    def urdf_joint_frame(self, joint, place: str) -> int:
        if not isinstance(joint, str):
            raise self.err(place, "expected a URDF joint name")
        for ftype in ("JOINT", "FIXED_JOINT"):
            if self.model.existFrame(joint, _frame_type(ftype)):
                return self.model.getFrameId(joint, _frame_type(ftype))
        raise self.err(place, f"no joint named {joint!r} in {self.urdf}")

    def frame(self, value, place: str) -> int:
        if not isinstance(value, str) or not value.isprintable() or len(value) > 200:
            raise self.err(place, f"expected a URDF link or frame name, got "
                           f"{desc._kind(value)}")
        ids = [i for i, f in enumerate(self.model.frames) if f.name == value and i > 0]
        if not ids:
            raise self.err(place, f"no link, joint or frame named {value!r} in {self.urdf}")
        spots = {(self.model.frames[i].parentJoint,
                  tuple(np.round(self.model.frames[i].placement.homogeneous.flatten(), 12)))
                 for i in ids}
        if len(spots) > 1:
            raise self.err(place, f"{value!r} names several different frames in {self.urdf} "
                           "(a link and a joint): rename one")
        return ids[0]

    def trace_legs(self, doc, plat_f: int, plat_j: int) -> list:
        """The legs: the chain carrying the platform, and one per closure (its leg-side frame's
        chain). Every movable joint is in exactly one leg."""
        model = self.model
        carrying = list(model.supports[plat_j])[1:]
        pairs, types = doc["closed_loop"], doc["type"]
        if not isinstance(pairs, list) or not pairs:
            raise self.err("closed_loop", "expected a non-empty list of frame pairs "
                           "[[leg frame, platform frame], ...]")
        if not isinstance(types, list) or len(types) != len(pairs):
            got = f"{len(types)} entries" if isinstance(types, list) else desc._kind(types)
            raise self.err("type", f"expected a list of {len(pairs)} closure types (one per "
                           f"closed_loop pair, '3d' or '6d'), got {got}")
        legs = [(carrying, None, None, "platform_frame")]
        owner = {j: 0 for j in carrying}
        for i, (pair, kind) in enumerate(zip(pairs, types)):
            place = f"closed_loop[{i + 1}]"
            if not isinstance(pair, list) or len(pair) != 2:
                raise self.err(place, "expected a pair [frame, frame]")
            if kind not in CLOSURE_TYPES:
                raise self.err(f"type[{i + 1}]", f"expected '3d' or '6d', got "
                               f"{desc._kind(kind)}")
            fids = [self.frame(v, f"{place}[{n + 1}]") for n, v in enumerate(pair)]
            on = [model.frames[f].parentJoint == plat_j for f in fids]
            if on[0] == on[1]:
                raise self.err(place, "expected one frame on the platform link and one at the "
                               f"end of a leg ({'both' if on[0] else 'neither'} on the "
                               "platform)")
            leg_f, plat_side = (fids[1], fids[0]) if on[0] else (fids[0], fids[1])
            chain = list(model.supports[model.frames[leg_f].parentJoint])[1:]
            if not chain:
                raise self.err(place, f"frame {model.frames[leg_f].name!r} is fixed to the "
                               "base: a closure joins a leg to the platform")
            for j in chain:
                if j in owner:
                    other = "the platform's chain" if owner[j] == 0 else \
                        f"closed_loop[{owner[j]}]"
                    raise self.err(place, f"joint {model.names[j]!r} is also in {other}: "
                                   "every leg is its own chain from the base")
                owner[j] = i + 1
            legs.append((chain, (leg_f, plat_side), kind, place))
        for j in range(1, model.njoints):
            if j not in owner:
                raise self.urdf_err(f"joint {_shown(model.names[j])}", "is in no leg (not on the "
                                    "path from the base to the platform frame or to a "
                                    "closed_loop frame)")
        return legs

    def name_mot(self, value, legs) -> list:
        names = self.names_list(value, "name_mot", "joints")
        out, used = [], {}
        for i, n in enumerate(names):
            place = f"name_mot[{i + 1}]"
            if not self.model.existJointName(n):
                raise self.err(place, f"no movable joint named {n!r} in {self.urdf}")
            j = self.model.getJointId(n)
            k = next(k for k, leg in enumerate(legs) if j in leg[0])
            if k in used:
                raise self.err(place, f"joint {n!r} is in the same leg as {names[used[k]]!r}: "
                               "one actuated joint per leg")
            used[k] = i
            out.append((j, legs[k]))
        for k, leg in enumerate(legs):
            if k not in used:
                where = "the platform's chain" if leg[1] is None else leg[3]
                raise self.err("name_mot", f"no actuated joint in the leg of {where}: every "
                               "leg has one actuated joint (name_mot)")
        return out

    def actuators(self, value, order) -> list:
        if not isinstance(value, dict):
            raise self.err("actuators", "expected a mapping actuated joint -> {name, leg, "
                           "offset, stroke}")
        for key in value:
            if key not in order:
                raise self.err(f"actuators.{key}", f"{key!r} is not in name_mot")
        out = []
        for k, joint in enumerate(order):
            place = f"actuators.{joint}"
            if joint not in value:
                raise self.err("actuators", f"missing the entry of actuated joint {joint!r}")
            spec = dict(self.mapping(value[joint], place, ACTUATOR_KEYS))
            spec.setdefault("name", joint)
            spec.setdefault("leg", f"leg{k + 1}")
            out.append((spec, place))
        return out

    # one leg ----------------------------------------------------------------------------
    def leg(self, space, ptype, chain, cut, ctype, j_act, place, plat_f, offset):
        tree, model = self.tree, self.model
        joints = []
        for j in chain:
            try:
                joints.append(tree.joint(j))
            except ValueError as exc:
                raise self.urdf_err(f"joint {_shown(model.names[j])}", str(exc)) from None
        groups = self.groups(space, joints, place)
        letters = [g[0] for g in groups]
        end_f = model.getFrameId(joints[-1].name, _frame_type("JOINT"))
        if cut is not None and ctype == "3d":
            letters.append("R" if space == "planar" else "S")
            groups.append((letters[-1], [], None))
            end_f = cut[0]
        act_pos = next(i for i, g in enumerate(groups) if any(j.index == j_act for j in g[1]))
        chain_s = tuple(letters)
        want, kind = desc.DISTANCE_CHAINS[space].get(chain_s, (None, None))
        if want != act_pos + 1 or len(groups[act_pos][1]) != 1:
            supported = ", ".join(f"{'-'.join(c)} (joint {p} actuated)" for c, (p, _)
                                  in sorted(desc.DISTANCE_CHAINS[space].items()))
            hint, where = "", place
            point = "R" if space == "planar" else "S"
            if cut is not None and ctype == "6d" and (*chain_s, point) in \
                    desc.DISTANCE_CHAINS[space]:
                hint = (" (a 6d closure welds the leg to the platform; this leg needs a 3d "
                        "closure: a point joint at the cut)")
                where = "type" + place[len("closed_loop"):]
            raise self.err(where, f"the leg of {model.names[j_act]!r} is the {space} chain "
                           f"{'-'.join(chain_s)} with joint {act_pos + 1} actuated{hint}; "
                           f"distance legs are {supported}: legs whose passive joints "
                           "reduce to one distance equation; `chains: true` in the sidecar "
                           "keeps every joint instead (any chain)")
        # the leg's end point (centre of its last point joint) in the root frame and on the
        # platform; distances inside the leg are taken in the leg's own link frames
        rb, pb = self.base_rot, self.base_pos
        if cut is None:
            tip = end_f
            rel_p = tree.relative(tip, plat_f)[1]
        elif ctype == "3d":
            tip = cut[0]
            rel_p = tree.relative(cut[1], plat_f)[1]
            self.same_point(space, cut, place)
        else:
            tip = model.getFrameId(joints[-1].name, _frame_type("JOINT"))
            p1 = tree.relative(tip, cut[0])[1]  # the last joint in the leg-side frame
            r2, p2 = tree.relative(cut[1], plat_f)  # the platform-side frame on the platform
            rel_p = r2 * p1 + p2
        b = rel_p
        if space == "planar" and ptype == "frame" and \
                self.in_base(tree.placement(plat_f)[0][:, 2])[2] < 1 - MATCH:
            raise self.err("platform_frame", "the platform frame's z axis is not the base "
                           "frame's z axis (a planar robot moves in the base frame's xy plane)")
        if ptype == "point" and any(abs(_num(v, self.subs)) > MATCH for v in b):
            raise self.err(place, "a point platform: every leg ends at the platform frame's "
                           "origin")
        centre = [self.centre(g, tip) for g in groups]
        dim = desc.SPACES[space]

        def to_base(p):  # a root-frame point in the base frame
            return (rb.T * (p - pb)).applyfunc(lambda e: _chop(sp.expand(e)))

        a_pt = to_base(centre[0])
        out = {"joints": chain_s, "act": act_pos, "kind": kind}
        if kind == "prismatic":
            u = joints[[j.index for j in joints].index(j_act)].axis
            s = (centre[2] - centre[0]).applyfunc(sp.expand)
            if space == "planar":  # the two revolutes may sit in different layers
                n = self.base_rot[:, 2]
                s = (s - (s.T * n)[0] * n).applyfunc(sp.expand)
            s0 = _chop(sp.expand((s.T * u)[0]))
            lateral = s - s0 * u
            if any(abs(_num(v, self.subs)) > MATCH * max(1.0, abs(_num(s0, self.subs)))
                   for v in lateral) or not self.stays_zero(lateral):
                raise self.err(place, f"the prismatic joint {model.names[j_act]!r} does not "
                               "move along the line through the leg's two point joints (its "
                               "axis must pass through both)")
            out["offset"] = to_expr(_chop(sp.expand(s0 + offset)))
        else:
            out["offset"] = to_expr(offset)
            e0 = centre[1]
            dist = self.length(space, groups[1], tip)
            out["length"] = to_expr(dist)
            if kind == "crank":
                act = next(j for j in joints if j.index == j_act)
                axis = (rb.T * act.axis).applyfunc(_chop)
                crank = (rb.T * (e0 - centre[0])).applyfunc(lambda e: _chop(sp.expand(e)))
                if space == "planar":
                    if [_num(v, self.subs) for v in axis] != [0.0, 0.0, 1.0]:
                        raise self.err(place, f"the actuated revolute {model.names[j_act]!r} "
                                       "turns about -z: a planar crank turns counter-clockwise "
                                       "about z (flip its axis)")
                else:
                    out["axis"] = tuple(to_expr(v) for v in axis)
                out["crank"] = tuple(to_expr(v) for v in crank[:dim])
            else:
                act = next(j for j in joints if j.index == j_act)
                direction = (rb.T * act.axis).applyfunc(_chop)
                a_pt = to_base(e0)
                out["direction"] = tuple(to_expr(v) for v in direction[:dim])
        out["A"] = tuple(to_expr(v) for v in a_pt[:dim])
        out["b"] = tuple(to_expr(_chop(sp.expand(v))) for v in b[:dim])
        return out

    def groups(self, space, joints, place) -> list:
        """Joint letters: a revolute or prismatic joint alone, or (spatial) consecutive
        revolutes at one point: two make a U, three an S."""
        out: list = []
        for j in joints:
            if j.letter == "R" and space == "planar":
                if abs(abs(self.in_base(j.axis)[2]) - 1) > MATCH:
                    raise self.err(place, f"the revolute {j.name!r} does not turn about the z "
                                   "axis (a planar robot's revolutes are parallel to z)")
            if j.letter == "P" and space == "planar" and abs(self.in_base(j.axis)[2]) > MATCH:
                raise self.err(place, f"the prismatic joint {j.name!r} does not move in the xy "
                               "plane")
            if (space == "spatial" and j.letter == "R" and out and out[-1][0] in "RU"
                    and out[-1][1][-1].letter == "R" and self.coincide(out[-1][1][0].origin,
                                                                       j.origin)):
                members = [*out[-1][1], j]
                axes = np.array([[_num(v, self.subs) for v in m.axis] for m in members])
                if np.linalg.matrix_rank(axes, tol=1e-9) < len(members):
                    raise self.err(place, f"the revolutes {', '.join(m.name for m in members)}"
                                   " meet at one point with dependent axes")
                out[-1] = ("U" if len(members) == 2 else "S", members, None)
                if len(members) > 3:
                    raise self.err(place, "more than three revolutes meet at one point")
                continue
            out.append((j.letter, [j], None))
        return out

    def coincide(self, p, q) -> bool:
        return all(abs(_num(a - b, self.subs)) < MATCH for a, b in zip(p, q))

    def centre(self, group, tip) -> sp.Matrix:
        """Root-frame position of a joint group's point (a cut's point joint: the tip)."""
        if not group[1]:
            return self.tree.placement(tip)[1]
        return group[1][0].origin

    def length(self, space, group, tip) -> sp.Expr:
        """Distance from a joint group's point to the leg's tip, in the group's own frame (in a
        planar robot, in the plane: less the offset along the revolute's axis)."""
        last = group[1][-1]
        f = self.model.getFrameId(last.name, _frame_type("JOINT"))
        _, p = self.tree.relative(tip, f)
        if space == "planar":
            u = (last.rot.T * last.axis).applyfunc(lambda e: _snap(_num(e, self.subs)))
            p = p - (p.T * u)[0] * u
        p = p.applyfunc(lambda e: _chop(sp.expand(e)))
        nonzero = [v for v in p if v != 0]
        if len(nonzero) == 1 and _num(nonzero[0], self.subs) > 0:
            return nonzero[0]
        return sp.sqrt(sum(v**2 for v in p))

    def same_point(self, space, cut, place) -> None:
        """A planar 3d closure joins two points at the same height (z never changes)."""
        if space != "planar":
            return
        za = self.in_base(self.tree.placement(cut[0])[1])[2]
        zb = self.in_base(self.tree.placement(cut[1])[1])[2]
        if abs(za - zb) > MATCH:
            raise self.err(place, f"the two frames are {abs(za - zb):.6g} apart along z: in a "
                           "planar robot they can never meet")

    def stays_zero(self, vec) -> bool:
        """Zero at random parameter values too (not only at the nominal ones)."""
        rng = np.random.default_rng(0)
        for _ in range(3):
            env = {s: v * (1 + 0.1 * rng.standard_normal()) + 0.01 * rng.standard_normal()
                   for s, v in self.subs.items()}
            if any(abs(float(sp.sympify(v).subs(env))) > 1e-9 for v in vec):
                return False
        return True
