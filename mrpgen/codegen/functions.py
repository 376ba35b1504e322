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
        FunctionSpec("indicators", "All distinct indicators F_S = det[r_k, k in S].", pose_in,
                     (Output("F", tuple(model.indicators), "one per delta-subset S"),)),
    ]
    if model.indicator_gradients:  # few subsets: one straight-line gradient kernel each
        for s, (dfdx, dfdp) in enumerate(model.indicator_gradients):
            specs.append(FunctionSpec(
                f"indicator_gradient_{s}", f"Indicator of subset {s} and its full gradient.",
                pose_in, (Output("F", (model.indicators[s],), f"F_{s}"),
                          Output("dFdx", tuple(dfdx), f"dF_{s}/dx"),
                          Output("dFdp", tuple(dfdp), f"dF_{s}/dparams")), static=True))
        return specs
    # many subsets: one kernel for every subset's gradient, the rows and their derivatives,
    # which the runtime contracts with the adjugate of the subset's rows (mrp_det_gradient)
    specs.append(FunctionSpec(
        "leg_rows", "Indicator rows r_k of every leg and their derivatives.", pose_in,
        (Output("R", flat(model.indicator_rows), "r_k at the readings x implies, m x n_pose"),
         Output("dRdx", tuple(e for leg in model.row_dx for row in leg for e in row),
                "d r_kb / dx_j, m x n_pose x n_pose"),
         Output("dRdp", tuple(e for *_, e in model.row_dp),
                "non-zero d r_kb / dparams_p, in the order of ROW_DP")), static=True))
    return specs
