"""The workspace / MRP map of a plan (``mrpgen plan ... --map map.png``, docs/plan.md).

Top view (x, y): the base points and their polygon, the platform at home with its legs, and
for every planned MRP a stretch of its 1-DOF curve (``pkg.trace`` from the MRP pose, both
ways, at the nominal parameters: the watched leg's platform point along the curve) and the MRP
itself (that point at the MRP pose), coloured by actuation scheme.
"""

from __future__ import annotations

import numpy as np

from .. import description as d

CURVE_STEP = 0.002  # arc length per traced point (pose coordinates)
CURVE_STEPS = 100  # traced points each way from the MRP


def _point(robot, leg: int, x: np.ndarray) -> np.ndarray:
    """The platform point of leg ``leg`` at pose x (the pose for a point platform)."""
    if robot.platform_type == "point":
        return np.asarray(x[:robot.dim], dtype=float)
    b = robot.platform_point(robot.legs[leg].platform)
    return x[:robot.dim] + d.platform_rotation(robot, x) @ b


def curve(robot, pkg, pt: dict) -> np.ndarray:
    """The watched leg's platform point along the 1-DOF curve through the plan point ``pt``
    (rows x, y[, z]); both ways, CURVE_STEPS each."""
    s = int(pt["scheme_index"])
    theta = np.array([pt["expected"][n] for n in pkg.ACTUATORS])
    leg = list(pkg.ACTUATORS).index(pt["passive"])
    parts = []
    for direction in (-1.0, 1.0):
        c = pkg.trace(s, theta, pt["guess"], None, CURVE_STEP, CURVE_STEPS, direction)
        q = [_point(robot, leg, x) for x in c.poses if np.all(np.isfinite(x))]
        parts.append(q[::-1] if direction < 0 else q)
    rows = parts[0] + parts[1]
    return np.array(rows) if rows else np.zeros((0, robot.dim))


def plan_map(robot, pkg, out: dict, path) -> None:
    """Write the map of plan ``out`` (the dict of ``plan.plan``) to the PNG ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 7.0), dpi=120)
    base = np.array([robot.base_point(n) for n in robot.base_points])[:, :2]
    ring = np.vstack([base, base[:1]]) if len(base) > 2 else base
    ax.plot(ring[:, 0], ring[:, 1], "-", color="0.6", lw=1)
    ax.plot(base[:, 0], base[:, 1], "ks", ms=6, label="base points")
    home = np.asarray(pkg.HOME, dtype=float)
    plat = np.array([_point(robot, i, home)[:2] for i in range(len(robot.legs))])
    for i, leg in enumerate(robot.legs):
        a = np.asarray(robot.base_point(leg.base))[:2]
        ax.plot([a[0], plat[i, 0]], [a[1], plat[i, 1]], "-", color="0.8", lw=0.8)
    ring_order = np.argsort(np.arctan2(*(plat - plat.mean(axis=0)).T[::-1]))
    pring = np.vstack([plat[ring_order], plat[ring_order[:1]]])  # outline, by angle
    ax.plot(pring[:, 0], pring[:, 1], "-", color="0.3", lw=1.5, label="platform at home")
    schemes = sorted({int(p["scheme_index"]) for p in out["points"]})
    cmap = plt.get_cmap("tab20", max(len(schemes), 1))
    for j, s in enumerate(schemes):
        pts = [p for p in out["points"] if int(p["scheme_index"]) == s]
        col = cmap(j)
        for p in pts:
            c = curve(robot, pkg, p)
            if len(c):
                ax.plot(c[:, 0], c[:, 1], "-", color=col, lw=0.8, alpha=0.7)
        P = np.array([p["point"][:2] for p in pts])
        ax.plot(P[:, 0], P[:, 1], "o", color=col, ms=5, mec="k", mew=0.4,
                label=f"scheme {s} ({len(pts)})")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    view = "" if robot.dim == 2 else " (top view)"
    ax.set_title(f"{out['robot']}: {out['mrps']} planned MRPs, {out['criterion']}-optimal"
                 f"{view}", fontsize=10)
    ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0), ncol=1 +
              len(schemes) // 24)
    fig.tight_layout()
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
