"""The model as serialised casadi Functions (optional extras of a generated package).

Each lowered function (the same straight-line statements, after the same joint CSE, that the C
and Python printers print) is converted to casadi SX statement by statement: every statement
becomes one SX node built from the nodes of the statements before it, so no expression tree is
ever expanded. On top of them, with casadi's algorithmic differentiation:

* ``closure``: (x, theta, params) -> g, dg/dx, dg/dtheta, dg/dparams (row-major matrices);
* ``ik``: (x, params) -> theta;
* ``indicators``: (x, params) -> F (one per delta-subset), dF/dx, dF/dparams;
* ``mrp``: (c, x, theta, params) -> r, dr/dx, dtheta0/dparams, dtheta0/dtheta, for branch
  c = index into ``MRP_BRANCHES`` of the manifest ((scheme, passive k) pairs): the MRP system
  r = [g_l(x, theta_l); F_{l+i}(x)] (zero at the MRP), its Jacobian, and the sensitivities of
  all readings at the MRP by implicit differentiation (dx/dparams = -(dr/dx)^-1 dr/dparams,
  dtheta = d ik / dx dx + d ik / dparams; the locked rows are zero), evaluated at a pose x
  that solves r = 0 (``casadi.Function.conditional`` on c).

The generated code never imports casadi. The files are written with ``Function.save`` (casadi's
text serialisation: deterministic for one casadi version, but not across versions; the golden
test therefore excludes them, and they are not kept in the repository).
"""

from __future__ import annotations

import json
import os
import tempfile

import sympy as sp

from .spec import Lowered

FILES = ("casadi_closure.casadi", "casadi_ik.casadi", "casadi_indicators.casadi",
         "casadi_mrp.casadi", "casadi_manifest.json")


#: sympy function -> casadi function of one argument (the robot-file whitelist's functions and
#: what sympy derives from them: Abs from sqrt(k**2), sign from its derivative)
UNARY = {sp.sin: "sin", sp.cos: "cos", sp.tan: "tan", sp.asin: "asin", sp.acos: "acos",
         sp.atan: "atan", sp.exp: "exp", sp.log: "log", sp.Abs: "fabs", sp.sign: "sign"}


#: the MRP function is one casadi conditional over the (scheme, passive) branches; beyond this
#: many it is not written (its file grows with the branches: 1260 for a 10-leg Stewart platform)
MAX_MRP_BRANCHES = 64
#: the indicators' dense symbolic Jacobians grow with the subsets (5.6 MB at 28, 25 MB at 210):
#: beyond this many subsets the written indicators Function returns F only (casadi's AD gives
#: the derivatives at load: casadi.jacobian on a call of it)
MAX_INDICATOR_JACOBIAN_SUBSETS = 8


def _converter(ca, env: dict):
    """sympy expression -> SX over ``env`` (symbol -> SX), memoised per node."""
    memo: dict = {}

    def conv(e):
        if e in env:
            return env[e]
        hit = memo.get(e)
        if hit is not None:
            return hit
        if e.is_Integer or e.is_Rational or e.is_Float:
            out = ca.SX(float(e))
        elif e.is_Add:
            out = conv(e.args[0])
            for a in e.args[1:]:
                out = out + conv(a)
        elif e.is_Mul:
            out = conv(e.args[0])
            for a in e.args[1:]:
                out = out * conv(a)
        elif e.is_Pow:
            b, x = e.args
            if x == sp.Rational(1, 2):
                out = ca.sqrt(conv(b))
            elif x == -sp.Rational(1, 2):
                out = 1.0 / ca.sqrt(conv(b))
            elif x.is_Integer and 1 <= int(x) <= 4:
                bb = conv(b)
                out = bb
                for _ in range(int(x) - 1):
                    out = out * bb
            elif x.is_Integer and -4 <= int(x) <= -1:
                bb = conv(b)
                out = bb
                for _ in range(-int(x) - 1):
                    out = out * bb
                out = 1.0 / out
            else:
                out = conv(b) ** conv(x)
        elif type(e) in UNARY:  # the expression whitelist's functions, and what sympy makes
            out = getattr(ca, UNARY[type(e)])(conv(e.args[0]))
        elif e is sp.pi:
            out = ca.SX(float(e))
        elif isinstance(e, sp.atan2):
            out = ca.atan2(conv(e.args[0]), conv(e.args[1]))
        elif e.is_Symbol:
            raise ValueError(f"casadi export: free symbol {e}")
        else:
            raise ValueError(f"casadi export: no conversion for {type(e).__name__}")
        memo[e] = out
        return out

    return conv


def lowered_outputs(ca, f: Lowered, inputs: dict) -> dict:
    """Outputs (name -> SX column) of one lowered function on SX ``inputs`` (array -> SX)."""
    env = {sym: inputs[arr][i] for arr, i, sym in f.reads}
    conv = _converter(ca, env)
    for sym, e in f.body:  # one statement at a time
        env[sym] = conv(e)
    out: dict = {}
    sizes = {o.name: len(o.exprs) for o in f.spec.outputs}
    for name, n in sizes.items():
        out[name] = [ca.SX(0.0)] * n
    for arr, i, e in f.writes:
        out[arr][i] = conv(sp.sympify(e))
    return {k: ca.vertcat(*v) for k, v in out.items()}


def build_functions(ca, model, lowered) -> tuple[dict, dict]:
    """casadi Functions (name -> Function) and the manifest dict."""
    robot = model.robot
    m, n, p = robot.m, len(robot.pose_names), len(robot.parameters)
    by = {f.spec.name: f for f in lowered}
    x, th, pa = ca.SX.sym("x", n), ca.SX.sym("theta", m), ca.SX.sym("params", p)
    cj = lowered_outputs(ca, by["closure_and_jacobian"], {"x": x, "theta": th, "params": pa})
    jt = lowered_outputs(ca, by["jacobian_theta"], {"x": x, "theta": th, "params": pa})["J"]
    jp = lowered_outputs(ca, by["jacobian_params"], {"x": x, "theta": th, "params": pa})["J"]
    mg = m + robot.npassive  # closure rows: the legs, then the passive constraints
    g, jx = cj["g"], ca.reshape(cj["J"], n, mg).T
    jt, jp = ca.reshape(jt, m, m).T, ca.reshape(jp, p, mg).T
    closure = ca.Function("closure", [x, th, pa], [g, jx, jt, jp],
                          ["x", "theta", "params"], ["g", "dg_dx", "dg_dtheta", "dg_dparams"])
    ikx = lowered_outputs(ca, by["ik"], {"x": x, "params": pa})["theta"]
    ik = ca.Function("ik", [x, pa], [ikx], ["x", "params"], ["theta"])
    F = lowered_outputs(ca, by["indicators"], {"x": x, "params": pa})["F"]
    indicators = ca.Function("indicators", [x, pa], [F, ca.jacobian(F, x), ca.jacobian(F, pa)],
                             ["x", "params"], ["F", "dF_dx", "dF_dparams"])
    ik_jac = ca.Function("ik_jacobian", [x, pa], [ikx, ca.jacobian(ikx, x),
                                                  ca.jacobian(ikx, pa)])
    # the MRP branches are MX graphs that call the SX Functions above (serialised once)
    X, TH, PA = ca.MX.sym("x", n), ca.MX.sym("theta", m), ca.MX.sym("params", p)
    cg, cjx, cjt, cjp = closure(X, TH, PA)
    cF, cFx, cFp = indicators(X, PA)
    _, ikx_mx, ikp_mx = ik_jac(X, PA)
    branches, funcs = [], []
    for s, sc in enumerate(model.schemes):
        for k, i in enumerate(sc.passive):
            lock = list(sc.locked) + list(range(m, mg))
            subset = model.subsets.index(tuple(sorted((*sc.locked, i))))
            r = ca.vertcat(cg[lock], cF[subset])
            A = ca.vertcat(cjx[lock, :], cFx[subset, :])
            dxdp = -ca.solve(A, ca.vertcat(cjp[lock, :], cFp[subset, :]))
            dxdt = -ca.solve(A, ca.vertcat(cjt[list(sc.locked), :], ca.MX(mg - m + 1, m)))
            funcs.append(ca.Function(f"mrp_{len(branches)}", [X, TH, PA],
                                     [r, A, ikx_mx @ dxdp + ikp_mx, ikx_mx @ dxdt],
                                     ["x", "theta", "params"],
                                     ["r", "dr_dx", "dtheta_dparams", "dtheta_dtheta"]))
            branches.append([s, k])
    mrp = ca.Function.conditional("mrp", funcs, funcs[0])
    manifest = {
        "robot": robot.name,
        "pose": list(robot.pose_names), "actuators": list(robot.actuator_names),
        "parameters": [q.name for q in robot.parameters],
        "subsets": [list(S) for S in model.subsets],
        "matrices": "row-major m x n as casadi dense matrices (rows: legs / subsets)",
        "functions": {
            "casadi_closure.casadi": "closure(x, theta, params) -> g, dg_dx, dg_dtheta, "
                                     "dg_dparams",
            "casadi_ik.casadi": "ik(x, params) -> theta",
            "casadi_indicators.casadi": "indicators(x, params) -> F, dF_dx, dF_dparams",
            "casadi_mrp.casadi": "mrp(c, x, theta, params) -> r, dr_dx, dtheta_dparams, "
                                 "dtheta_dtheta; c indexes MRP_BRANCHES",
        },
        "MRP_BRANCHES": branches,
    }
    written = indicators
    if len(model.subsets) > MAX_INDICATOR_JACOBIAN_SUBSETS:
        written = ca.Function("indicators", [x, pa], [F], ["x", "params"], ["F"])
        manifest["functions"]["casadi_indicators.casadi"] = (
            f"indicators(x, params) -> F (no dF_dx, dF_dparams: {len(model.subsets)} subsets > "
            f"{MAX_INDICATOR_JACOBIAN_SUBSETS}; use casadi.jacobian)")
    return {"closure": closure, "ik": ik, "indicators": indicators, "mrp": mrp,
            "_branches": funcs, "_written_indicators": written}, manifest


def files(model, lowered) -> dict[str, str]:
    """File name -> text of the casadi extras; {} when casadi is not installed."""
    try:
        import casadi as ca
    except ImportError:
        return {}
    if model.chain is not None:  # no straight-line indicators to convert
        return {"casadi_manifest.json": json.dumps(
            {"skipped": "robot with chain legs: its indicators are numeric determinants "
                        "(runtime), not straight-line programs"}, indent=1) + "\n"}
    try:
        funcs, manifest = build_functions(ca, model, lowered)
    except ValueError as exc:  # an expression casadi has no counterpart for: no extras
        return {"casadi_manifest.json": json.dumps({"skipped": str(exc)}, indent=1) + "\n"}
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        keys = ["closure", "ik", "indicators"]
        if len(manifest["MRP_BRANCHES"]) <= MAX_MRP_BRANCHES:
            keys.append("mrp")
        else:
            manifest["functions"]["casadi_mrp.casadi"] = (
                f"not written: {len(manifest['MRP_BRANCHES'])} branches > {MAX_MRP_BRANCHES} "
                "(casadi_export.build_functions builds it in memory)")
        for key in keys:
            path = os.path.join(tmp, f"casadi_{key}.casadi")
            (funcs["_written_indicators"] if key == "indicators" else funcs[key]).save(path)
            with open(path, encoding="ascii") as fh:
                out[f"casadi_{key}.casadi"] = fh.read()
    out["casadi_manifest.json"] = json.dumps(manifest, indent=1) + "\n"
    return out


# ----------------------------------------------------------------------------- users


def load(folder) -> dict:
    """The casadi Functions of a generated package folder (and its manifest)."""
    import casadi as ca

    folder = os.fspath(folder)
    with open(os.path.join(folder, "casadi_manifest.json"), encoding="utf-8") as fh:
        manifest = json.load(fh)
    out = {k: ca.Function.load(os.path.join(folder, f"casadi_{k}.casadi"))
           for k in ("closure", "ik", "indicators", "mrp")
           if os.path.exists(os.path.join(folder, f"casadi_{k}.casadi"))}
    out["manifest"] = manifest
    return out


def model_functions(pkg, robot=None) -> dict:
    """Callables for the planner: ik(x, p), closure(x, theta, p), indicators(x, p) -> F,
    jacobian_pose(x, theta, p) and the Functions, from the package's casadi files, or (files
    absent, e.g. a package built without casadi) built in memory from the robot's
    straight-line program."""
    import casadi as ca

    folder = os.path.dirname(pkg.__file__)
    if os.path.exists(os.path.join(folder, "casadi_mrp.casadi")) or robot is None:
        f = load(folder)
    else:
        from ..model import derive
        from .functions import function_specs
        from .spec import lower

        model = derive(robot)
        fn, manifest = build_functions(ca, model, [lower(sp_, model.program)
                                                   for sp_ in function_specs(model)])
        f = {k: fn[k] for k in ("closure", "ik", "indicators", "mrp")}
        f["manifest"] = manifest
    m, n = pkg.M + getattr(pkg, "NPASSIVE", 0), pkg.NPOSE
    return {
        "ik": lambda x, p: f["ik"](x, p),
        "closure": lambda x, th, p: f["closure"](x, th, p)[0],
        "indicators": lambda x, p: f["indicators"](x, p)[0],
        "jacobian_pose": lambda x, th, p: ca.reshape(f["closure"](x, th, p)[1], m, n),
        "files": f,
    }


def mrp_sensitivity(funcs, pkg, s: int, k: int, x, theta, params):
    """(dtheta0/dparams (M x P), dtheta0/dtheta (M x M)) of branch (s, k) on SX/MX x."""
    branches = [tuple(b) for b in funcs["files"]["manifest"]["MRP_BRANCHES"]]
    c = branches.index((s, k))
    _, _, dtdp, dtdt = funcs["files"]["mrp"](c, x, theta, params)
    return dtdp, dtdt
