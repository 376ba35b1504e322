"""The ctypes binding is safe: argtypes on every function, every array copied and its length
checked, bad names refused as by the Python engine. Run against a library built with
AddressSanitizer (preloaded into a child Python), so an out-of-bounds read or write fails."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap

import pytest
from conftest import ROOT

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")

SCRIPT = textwrap.dedent('''
    import math, sys
    import numpy as np
    from mrpgen.package import load_package

    pkg = load_package(sys.argv[1])
    import importlib
    binding = importlib.import_module(pkg.__name__ + ".cbinding")
    lib = binding.load(["-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-g"])
    M, NP, NQ = pkg.M, pkg.NPOSE, pkg.NPARAMS
    x0, th0, p0 = list(pkg.HOME), list(pkg.ik(pkg.HOME)), list(pkg.NOMINAL)
    bad_vectors = lambda n: [[0.1] * (n - 1), [0.1] * (n + 1), [], [[0.1] * n] * 2, ["a"] * n,
                             "abc", [1j] * n, [[]] * n]
    refused = calls = 0

    def attempt(f, *args, **kw):
        """A bad call must be refused (ValueError) or end in a status other than OK."""
        global refused, calls
        calls += 1
        try:
            out = f(*args, **kw)
        except ValueError:
            refused += 1
            return
        except RuntimeError:  # a kernel's status other than OK
            refused += 1
            return
        status = getattr(out, "status", out[1] if isinstance(out, tuple) and len(out) == 2
                         and isinstance(out[1], int) else None)
        if isinstance(out, dict):
            status = 0 if out["status"] == "ok" else 1
        if status not in (None, 0):
            refused += 1
        else:
            print("accepted:", getattr(f, "__name__", f), args[:1], kw)

    for name in ("closure", "jacobian_pose", "jacobian_theta", "jacobian_params",
                 "closure_and_jacobian"):
        f = getattr(lib, name)
        for bad in bad_vectors(NP):
            attempt(f, bad, th0, p0)
        for bad in bad_vectors(M):
            attempt(f, x0, bad, p0)
        for bad in bad_vectors(NQ):
            attempt(f, x0, th0, bad)
        # NaN in: a status, or outputs that do not depend on x and are finite
        try:
            outs = f([math.nan] * NP, th0, p0)
            outs = outs if isinstance(outs, tuple) else (outs,)
            assert all(np.isfinite(o).all() for o in outs), name
        except RuntimeError:
            pass
    for name in ("ik", "indicators"):
        for bad in bad_vectors(NP):
            attempt(getattr(lib, name), bad, p0)
    for s in (-1, len(pkg.SUBSETS), 2**40, 1.5, None, True):
        attempt(lib.indicators_gradient, s, x0, p0)
        attempt(lib.indicator_gradient, s, x0, p0)
    for bad in bad_vectors(M):
        attempt(lib.fk, bad, list(range(pkg.DOF)))
        attempt(lib.mrp, 0, bad)
        attempt(lib.trace, 0, bad, n_steps=3)
        attempt(lib.fit_pose, bad)
    for sel in ([0] * (pkg.DOF + 1), [0] * (pkg.DOF - 1), [], [1.5] * pkg.DOF, [M] * pkg.DOF,
                [-1] * pkg.DOF, [2**40] * pkg.DOF):
        attempt(lib.fk, th0, sel)
    for scheme, k in ((-1, 0), (len(pkg.SCHEMES), 0), (0, -1), (0, 5), (0, 2**40), ("a", 0)):
        attempt(lib.mrp, scheme, th0, k=k)
    for steps in (-1, 10**9, 2**40, 1.5):
        attempt(lib.trace, 0, th0, n_steps=steps)
    attempt(lib.trace, len(pkg.SCHEMES), th0, n_steps=3)
    # batched entry points: wrong widths, wrong row counts, bad selects are refused
    bad_rows = lambda n: [[[0.1] * (n - 1)] * 3, [0.1] * (3 * n + 1), [[[0.1] * n]] * 2, "abc",
                          [[1j] * n] * 2, [[None] * n]]
    for name in ("ik_many", "indicators_many"):
        for bad in bad_rows(NP):
            attempt(getattr(lib, name), bad, p0)
        for bad in bad_vectors(NQ):
            attempt(getattr(lib, name), [x0] * 2, bad)
    sel0 = list(range(pkg.DOF))
    for bad in bad_rows(M):
        attempt(lib.fk_many, bad, sel0)
        attempt(lib.mrp_many, [0, 0, 0], bad)
    for bad in ([x0], [x0] * 3, [x0[:-1]] * 2):
        attempt(lib.fk_many, [th0] * 2, sel0, guess=bad)
        attempt(lib.mrp_many, [0, 0], [th0] * 2, guess=bad)
    for sel in ([0] * (pkg.DOF + 1), [], [1.5] * pkg.DOF, [2**40] * pkg.DOF):
        attempt(lib.fk_many, [th0] * 2, sel)
    for scheme, k in (([0], [0, 0]), ([0, 0, 0], [0, 0]), ([0, 0], [0]), (["a", 0], [0, 0]),
                      ([2**40, 0], [0, 0])):
        attempt(lib.mrp_many, scheme, [th0] * 2, k=k)
    # out-of-range schemes, k and selects: a status per item, never a read out of bounds
    out = lib.mrp_many([-1, len(pkg.SCHEMES), 0, 0], [th0] * 4, k=[0, 0, -1, 99])
    assert np.all(out.status == pkg.BAD_ARGUMENT), out.status
    out = lib.fk_many([th0] * 2, [-1] * pkg.DOF)
    assert np.all(out.status == pkg.BAD_ARGUMENT), out.status
    assert lib._fn["ik_many"](-1, None, None, None, None) == pkg.BAD_ARGUMENT
    assert lib._fn["mrp_many"](2, None, None, None, None, None, 0.1, None, None, None, None,
                               None) == pkg.BAD_ARGUMENT
    readings = np.array([th0] * 4)
    good = dict(schemes=[0] * 4, readings=readings)
    for change in (dict(schemes=[0] * 3), dict(schemes=[0] * 5), dict(passive=[0]),
                   dict(passive=[0] * 7), dict(weights=[1.0]), dict(weights=[1.0] * 9),
                   dict(readings=readings[:, :-1]), dict(readings=readings.ravel()[:-1]),
                   dict(calibrate=["nope"]), dict(max_iter=-1), dict(max_iter=10**9),
                   dict(max_iter=2**40), dict(params0=[0.0]), dict(schemes=[2**40] * 4)):
        attempt(lib.calibrate, **{**good, **change})
    for args in (dict(schemes=[], readings=np.zeros((0, M))),
                 dict(schemes=[0] * 4, readings=np.full((4, M), np.nan)),
                 dict(schemes=[-5, 10**6, 0, 1], readings=readings)):
        lib.calibrate(**args)
    print(f"refused {refused} of {calls}")
''')


def test_bad_inputs_never_reach_the_c(tmp_path):
    libasan = subprocess.run(["gcc", "-print-file-name=libasan.so"], capture_output=True,
                             text=True).stdout.strip()
    if not os.path.isabs(libasan):
        pytest.skip("no libasan")
    script = tmp_path / "attack.py"
    script.write_text(SCRIPT)
    env = {**os.environ, "LD_PRELOAD": libasan, "ASAN_OPTIONS": "detect_leaks=0",
           "MRPGEN_CACHE": str(tmp_path / "cache")}
    res = subprocess.run([sys.executable, str(script), str(ROOT / "generated" / "fourrpr")],
                         capture_output=True, text=True, timeout=600, env=env)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    assert "ERROR: AddressSanitizer" not in res.stderr and "runtime error" not in res.stderr
    last = res.stdout.strip().splitlines()[-1].split()
    refused, calls = int(last[1]), int(last[3])
    assert calls > 150 and refused == calls, res.stdout


def test_unknown_names_same_message_in_both_engines():
    import importlib

    from mrpgen.package import load_package

    pkg = load_package(ROOT / "generated" / "fourrpr")
    cal = importlib.import_module(pkg.__name__ + ".calibration")
    readings = [list(pkg.ik(pkg.HOME))] * 3
    messages = []
    for engine in (cal.calibrate, pkg.c_library().calibrate):
        with pytest.raises(ValueError) as info:
            engine([0, 0, 0], readings, calibrate=["LH", "nope"])
        messages.append(str(info.value))
    assert messages[0] == messages[1] == "unknown parameters: nope"
