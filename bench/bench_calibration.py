"""Benchmark: the 4RPR calibration (32 MRP records, 5 parameters, to convergence).

    python bench/bench_calibration.py

Times, in this process (medians): the generated C driver (one ctypes call), the generated
Python driver, and the same Gauss-Newton done on the Pinocchio reference (MRPs located on the
reference, sensitivities by central differences on rebuilt models), with the ratios. The
records are exact MRPs of the simulated plant's geometry (METHOD.md §8: pi0 + (dL, -dL, -dL,
-dL, dL)), 16 per scheme of the paper (lock theta1+theta4; 3->2 and 2->3).
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from test_calibration import CAL, PKG, TRUE, exact_records  # noqa: E402

from mrpgen.description import load  # noqa: E402
from mrpgen.reference import calibration_ref  # noqa: E402


def median(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def main() -> None:
    robot = load(ROOT / "robots" / "4rpr.yaml")
    schemes, readings = exact_records(TRUE)
    lib = PKG.c_library()
    t_c, c = median(lambda: lib.calibrate(schemes, readings), 51)
    t_py, py = median(lambda: CAL.calibrate(schemes, readings), 11)
    records = [(PKG.SCHEMES[s].locked, PKG.SCHEMES[s].passive[0], t)
               for s, t in zip(schemes, readings, strict=True)]
    guesses = [CAL.fit_pose(t)[0] for t in readings]
    t_pin, hist = median(lambda: calibration_ref.calibrate(robot, records, guesses, PKG.NOMINAL),
                         1)

    def err(p):
        return float(np.mean(np.abs(np.asarray(p)[:5] - TRUE)))

    print(f"4RPR calibration: {len(schemes)} MRP records, 5 parameters, to convergence")
    print(f"  generated C driver      {t_c * 1e6:10.1f} us  ({len(c['history']) - 1} iterations, "
          f"final mean error {err(c['parameters']):.1e})")
    print(f"  generated Python driver {t_py * 1e3:10.2f} ms  ({len(py.iterations) - 1} "
          f"iterations, final mean error {err(list(py.parameters.values())):.1e})")
    print(f"  Pinocchio reference     {t_pin * 1e3:10.1f} ms  ({len(hist) - 1} iterations, "
          f"final mean error {err(hist[-1]):.1e})")
    print(f"  ratio Pinocchio / C {t_pin / t_c:8.0f}x   Pinocchio / Python {t_pin / t_py:6.0f}x   "
          f"Python / C {t_py / t_c:5.0f}x")


if __name__ == "__main__":
    main()
