"""The 10-leg spatial robot (210 six-leg subsets) generates within the scaling targets of issue
8 (<= 120 s, generated code well under the 1 MB octapod8 budget per 28 subsets): nothing per
subset is generated but the shared-minor indicators (bench/scaling.py measures the full build)."""

from __future__ import annotations

import time

from conftest import ROOT

from mrpgen.codegen.build import generate

RUNTIME = {"mrp_runtime.c", "mrp_runtime.h", "mrp_csv.c", "mrp_calibrate_main.c",
           "mrp_runtime.py"}


def test_decapod10_generates_in_bounded_time_and_size():
    t0 = time.perf_counter()
    res = generate(ROOT / "tests" / "data" / "decapod10.yaml")
    elapsed = time.perf_counter() - t0
    assert len(res.model.subsets) == 210 and len(res.model.schemes) == 1260
    assert res.robot.warnings == ()
    # generated code: not the verbatim runtime, not the optional casadi extras (bounded on
    # their own: no MRP conditional beyond 64 branches, F without Jacobians beyond 8 subsets)
    own = sum(len(text.encode()) for name, text in res.files.items()
              if name not in RUNTIME and not name.startswith("casadi_"))
    extras = sum(len(text.encode()) for name, text in res.files.items()
                 if name.startswith("casadi_"))
    assert extras < 2_000_000, extras  # 1.0 MB measured
    assert own < 1_500_000, own  # 0.91 MB measured
    assert res.ops < 30_000, res.ops  # 14 200 measured
    assert elapsed < 120, elapsed  # about 8 s without the compiler on 2 shared cores
