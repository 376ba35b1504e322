"""The generated functions of a robot, as language-independent specs built from the model."""

from __future__ import annotations

from ..model import SymbolicModel
from .spec import FunctionSpec, Output


def function_specs(model: SymbolicModel) -> list[FunctionSpec]:
    """Every derived function; hand-written solvers in the templates call these."""
    x, th, p = tuple(model.x), tuple(model.theta), tuple(model.params)
    closure_in = (("x", x), ("theta", th), ("params", p))
    pose_in = (("x", x), ("params", p))
    flat = lambda rows: tuple(e for row in rows for e in row)  # noqa: E731
    g = Output("g", tuple(model.g), "closure residual g_k, one per leg [m]")
    jx = Output("J", flat(model.jac_x), "dg/dx, m x n_pose, row-major [m]")
    # closure() and jacobian_pose() are thin wrappers of closure_and_jacobian in the templates
    specs = [
        FunctionSpec("jacobian_theta", "Actuator Jacobian dg/dtheta (m x m, row-major).",
                     closure_in, (Output("J", flat(model.jac_theta), "dg/dtheta"),)),
        FunctionSpec("jacobian_params", "Parameter Jacobian dg/dparams (m x n_params).",
                     closure_in, (Output("J", flat(model.jac_p), "dg/dparams"),)),
        FunctionSpec("closure_and_jacobian", "Closure residual and pose Jacobian together.",
                     closure_in, (g, jx)),
        FunctionSpec("ik", "Inverse kinematics: all actuator readings at pose x.", pose_in,
                     (Output("theta", tuple(model.ik), "actuator readings"),)),
    ]
    if model.chain is not None:  # chain robots: indicators det[E_S; Phi_z] in the runtime
        weights, (dx, dp) = model.chain.weights, model.chain.vjp
        specs.append(FunctionSpec(
            "rows_vjp", "sum_rb W_rb dJ_rb / dz and / dparams (J = dg/dz, W rows x n_z).",
            pose_in + (("W", flat(weights)),),
            (Output("dFdx", tuple(dx), "sum W dJ/dz"),
             Output("dFdp", tuple(dp), "sum W dJ/dparams")), static=True))
        return specs
    specs += [
        # every indicator alone: what traces, designs and FK checks call most
        FunctionSpec("indicators", "All distinct indicators F_S = det[r_k, k in S].", pose_in,
                     (Output("F", tuple(model.indicators), "one per delta-subset S"),)),
    ]
    glue = model.glue
    rows = Output("R", flat(model.indicator_rows), "r_k at the readings x implies, m x n_pose",
                  checked=False)
    if glue is None:  # few subsets: one straight-line gradient kernel each
        for s, (dfdx, dfdp) in enumerate(model.indicator_gradients):
            specs.append(FunctionSpec(
                f"indicator_gradient_{s}", f"Indicator of subset {s} and its full gradient.",
                pose_in, (Output("F", (model.indicators[s],), f"F_{s}"),
                          Output("dFdx", tuple(dfdx), f"dF_{s}/dx"),
                          Output("dFdp", tuple(dfdp), f"dF_{s}/dparams")), static=True))
        return specs
    # many subsets: any subset's gradient from three shared kernels (model.GradientGlue), glued
    # in the templates; nothing per subset is generated. One input array per matrix row (A_i,
    # W_k): the glue passes rows of R and of C where they are, and one row of zeros for the legs
    # outside the subset. All arrays but x, params and the user's outputs are the glue's own
    # (private: the C reads them where needed and writes them where computed); the glue checks
    # the gradient's finiteness itself (one sum)
    a_rows = tuple((f"A{i}", tuple(r)) for i, r in enumerate(glue.cofactor_inputs))
    w_rows = tuple((f"W{k}", tuple(r)) for k, r in enumerate(glue.weights))
    specs += [
        FunctionSpec("indicators_rows", "All indicators F_S = det[r_k, k in S], the rows, the "
                     "first-column minors and the rows' tape.", pose_in,
                     (Output("F", tuple(model.indicators), "one per delta-subset S"), rows,
                      Output("K", tuple(glue.minors), "minors of sizes 2..delta-1", checked=False),
                      Output("T", tuple(glue.tape), "forward values of the rows", checked=False)),
                     static=True, private=("R", "K", "T")),
        FunctionSpec("cofactors", "Determinant and cofactors of a delta x delta matrix (rows A_i)"
                     " from its first-column minors.",
                     a_rows + (("K", tuple(glue.minor_inputs)),),
                     (Output("det", (glue.determinant,), "det A"),
                      Output("C", flat(glue.cofactors), "dDet/dA_ij, row-major",
                             checked=False)),
                     static=True, private=tuple(a for a, _ in a_rows) + ("K", "det", "C")),
        FunctionSpec("rows_vjp", "sum_kb W_kb d r_kb / dx and / dparams (W_k: row k's weights) "
                     "from the rows R and the tape.",
                     pose_in + w_rows + (("R", flat(model.indicator_rows)),
                                         ("T", tuple(glue.tape))),
                     (Output("dFdx", tuple(glue.vjp[0]), "sum W dR/dx", checked=False),
                      Output("dFdp", tuple(glue.vjp[1]), "sum W dR/dparams", checked=False)),
                     static=True, private=tuple(w for w, _ in w_rows) + ("R", "T")),
    ]
    return specs
