"""Same robot file -> byte-identical generated code, across processes with different string hash
seeds (PYTHONHASHSEED changes set and dict-of-str iteration order; test_golden.py generates in
this process only, under whatever seed it got)."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys

import pytest
from conftest import ROOT

CHILD = """
import hashlib, json, sys
from mrpgen.codegen.build import generate
out = {}
for path in sys.argv[1:]:
    files = generate(path).files
    out[path] = {n: hashlib.sha256(t.encode()).hexdigest() for n, t in sorted(files.items())}
print(json.dumps(out))
"""
PLANAR = ["robots/4rpr.yaml", "tests/data/fourrpr20.yaml"]
# hexapod7 takes ~7 s of CPU a generation: one pinned seed here, compared with the shipped
# generated/hexapod7 (made under another seed; test_golden regenerates it under a random one)
HEXAPOD = "robots/hexapod7.yaml"
SEEDS = {"0": PLANAR, "1": PLANAR, "12345": PLANAR + [HEXAPOD]}


@pytest.fixture(scope="module")
def hashes():
    """seed -> robot file -> file name -> sha256, each seed generated in its own process."""
    procs = {}
    for seed, robots in SEEDS.items():
        env = dict(os.environ, PYTHONHASHSEED=seed)
        procs[seed] = subprocess.Popen([sys.executable, "-c", CHILD, *robots], cwd=ROOT,
                                       env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                       text=True)
    out = {}
    for seed, p in procs.items():
        stdout, stderr = p.communicate(timeout=300)
        assert p.returncode == 0, stderr
        out[seed] = json.loads(stdout)
    return out


@pytest.mark.parametrize("robot", PLANAR)
def test_generation_is_identical_across_hash_seeds(hashes, robot):
    runs = {seed: h[robot] for seed, h in hashes.items()}
    assert len(runs) == 3
    first_seed, first = next(iter(runs.items()))
    assert len(first) >= 4  # C source, header, Python module, binding at least
    for seed, files in runs.items():
        assert files == first, f"{robot}: PYTHONHASHSEED={seed} and {first_seed} differ in " + \
            ", ".join(sorted(n for n in set(files) | set(first) if files.get(n) != first.get(n)))


@pytest.mark.parametrize("robot", ["robots/4rpr.yaml", HEXAPOD])
def test_shipped_generated_code_is_what_every_seed_gives(hashes, robot):
    """generated/<robot>/ holds the bytes every hash seed produces."""
    files = hashes["12345"][robot]
    name = {"robots/4rpr.yaml": "fourrpr", HEXAPOD: "hexapod7"}[robot]
    for fname, digest in files.items():
        if fname.endswith(".casadi"):  # binary casadi extras are not kept in the repository
            continue
        shipped = hashlib.sha256((ROOT / "generated" / name / fname).read_bytes()).hexdigest()
        assert shipped == digest, f"generated/{name}/{fname} differs from a fresh build"
