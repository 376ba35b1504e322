"""Symbolic model of a robot with general serial-chain legs (mrpgen/chains.py).

The configuration is z = (platform pose, every chain's joint coordinates); the closure rows are
    leg rows      g_k = q_{a_k} - offset_k - theta_k            (one per actuator, dg/dz = e_a)
    passive rows  Phi(z; pi) = 0                                (every chain's closure)
so every runtime algorithm (FK Newton, the MRP system {g_l = 0, Phi = 0, F = 0}, implicit
differentiation, traces, calibration) runs unchanged on z. The indicator of a delta-subset S is
    F_S = det[E_S; Phi_z]   (docs/method.md §3, general chains)
an n_z x n_z determinant that is not expanded symbolically: the generated code evaluates it
numerically (the runtime's complete-pivoting LU, which also gives the adjugate exactly where
the matrix is singular, at the MRP), and its gradient is the adjugate-weighted second
derivative dF = sum_rb adj(M)_br dJ_rb, one reverse pass over the program of Phi_z (the
``rows_vjp`` kernel). Nothing is generated per subset: the subset enters as rows chosen at run
time.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import sympy as sp

from .. import chains as ch
from .. import expr as ex
from ..description import RobotDescription
from .schemes import enumerate_schemes, subsets
from .slp import Program


@dataclass
class ChainKernels:
    """What the chain path generates besides the closure: sum_rb W_rb dJ_rb/d(z, params)."""
    weights: list[list[sp.Symbol]]  # W, (m + n_phi) x n_z
    vjp: tuple[list[sp.Expr], list[sp.Expr]]


def _symbolic_ops(by_name) -> ch.Ops:
    return ch.Ops(sp.cos, sp.sin, sp.sqrt, lambda e: ex.to_sympy(e, by_name))


def derive_chain(robot: RobotDescription, check_samples: int = 20):
    """The SymbolicModel of a chain robot (see the module docstring)."""
    from .closure import SymbolicModel, check_architecture  # the shared model and check

    t0 = time.perf_counter()
    z = [sp.Symbol(f"x_{name}", real=True) for name in robot.pose_names]
    theta = [sp.Symbol(f"th_{name}", real=True) for name in robot.actuator_names]
    params = [sp.Symbol(f"p_{name}", real=True) for name in robot.parameter_names]
    by_name = dict(zip(robot.parameter_names, params))
    ops = _symbolic_ops(by_name)
    prog = Program()
    d = robot.dim

    # the platform frame, its trigonometry once
    if robot.platform_type == "point":
        rot = sp.eye(d)
        prot = 0 if d == 2 else [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    elif robot.space == "planar":
        c, s = prog.assign(sp.cos(z[2]), "cos_phi"), prog.assign(sp.sin(z[2]), "sin_phi")
        rot = sp.Matrix([[c, -s], [s, c]])
        prot = z[2]
    else:  # R = Rz(yaw) Ry(pitch) Rx(roll), the chains' own formula, on trig statements
        trig = ch.Ops(lambda a: prog.assign(sp.cos(a), f"cos_{a}"),
                      lambda a: prog.assign(sp.sin(a), f"sin_{a}"), sp.sqrt, ops.value)
        rot = sp.Matrix(ch.rpy_matrix(trig, *z[3:6]))
        rot = rot.applyfunc(lambda e: prog.assign(e, None) if not e.is_Atom else e)
        prot = rot.tolist()

    legs = {leg.name: (k, leg) for k, leg in enumerate(robot.legs)}
    lead, phi = [None] * robot.m, []
    for chain, sl in zip(robot.chains, ch.chain_slices(robot)):
        q = z[sl]
        base = [ex.to_sympy(e, by_name) for e in robot.base_points[chain.base]]
        b = [ex.to_sympy(e, by_name) for e in robot.platform_points[chain.platform]]
        point = [prog.assign(z[i] + sum(rot[i, j] * b[j] for j in range(d)),
                             f"b_{chain.leg}_{i}") for i in range(d)]
        res = ch.closure_residual(robot.space, chain, base, point, prot, q, ops)
        phi += [prog.assign(r, f"phi_{chain.leg}_{i}") for i, r in enumerate(res)]
        if chain.leg in legs:
            k, leg = legs[chain.leg]
            lead[k] = q[chain.actuated] - ex.to_sympy(leg.offset, by_name) - theta[k]
    g = list(lead) + phi
    cache: dict = {}
    jac_x, jac_p, jac_theta = [], [], []
    for r, e in enumerate(g):
        row = prog.gradient(e, z, cache, name=f"jx{r}_")
        jac_x.append([prog.assign(v, f"r{r}_{j}") for j, v in enumerate(row)])
        jac_p.append(prog.gradient(e, params, cache, name=f"jp{r}_"))
        if r < robot.m:
            jac_theta.append([sp.Integer(-1) if i == r else sp.Integer(0)
                              for i in range(robot.m)])
    ik = [lead[k] + theta[k] for k in range(robot.m)]  # q_a - offset
    t1 = time.perf_counter()

    n = len(z)
    weights = [[sp.Symbol(f"rw{r}_{b}", real=True) for b in range(n)] for r in range(len(g))]
    seed = prog.assign(sp.Add(*[w * e for wr, er in zip(weights, jac_x)
                                for w, e in zip(wr, er) if e != 0 and not e.is_Number]),
                       "vjp")
    grad = prog.gradient(seed, z + params, cache, name="v")
    model = SymbolicModel(robot, z, theta, params, g, jac_x, jac_theta, jac_p, ik, prog,
                          subsets(robot.m, robot.dof), enumerate_schemes(robot.m, robot.dof),
                          [], jac_x)
    model.chain = ChainKernels(weights, (grad[:n], grad[n:]))
    t2 = time.perf_counter()
    model.timings = {"closure": t1 - t0, "indicators": t2 - t1}
    check_architecture(model, check_samples)
    model.timings["check"] = time.perf_counter() - t2
    return model
