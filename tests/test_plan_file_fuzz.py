"""Fuzz suite: hostile plan and design files through their readers and the CLI.

A small 4RPR plan (6 MRPs, 2 check points, `plan.plan` on a 3 x 3 grid, written once) is
mutated with a seeded RNG: keys dropped and renamed, wrong JSON types at every level, NaN,
Infinity, 1e999, -0.0, huge integers and arrays, deep nesting, unknown scheme labels, wrong
actuator names, duplicated keys, non-UTF-8 bytes, a byte-order mark, truncated and empty files,
a folder and a missing path. Every case goes through ``identify.read_design`` and
``plan.read`` (points and check points), and a seeded sample through ``mrpgen simulate
--design`` and ``mrpgen identify --design`` in a subprocess. Each input is either

* accepted with a correct result: every point is the nominal model's MRP of the scheme the file
  names (its indicator zero, the locked readings those of the file, its kind that of a finite
  difference along the locked curve, inside the strokes), the weight the file's (or 1), the
  sweep bounded by the driver's stroke; or
* refused by one MrpgenError line that names the file and the place (``points[3].weight``),
  and on the CLI by that line after ``mrpgen: error:``, exit 2.

Never a traceback, an "internal error", another exception type, or a hang. Deterministic:
MRPGEN_FUZZ_SEED (default 0), MRPGEN_FUZZ_PLAN_CASES (default 300 random cases),
MRPGEN_FUZZ_PLAN_CLI (default 12 sampled for the CLI). The named regression cases below are
the bugs this suite found.
"""

from __future__ import annotations

import copy
import json
import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
from fuzz.runner import ROOT, TRACEBACK, mrpgen_argv

from mrpgen import description
from mrpgen import identify as ident
from mrpgen.errors import MrpgenError
from mrpgen.experiments import plan as PL
from mrpgen.package import load_package

SEED = int(os.environ.get("MRPGEN_FUZZ_SEED", "0"))
CASES = int(os.environ.get("MRPGEN_FUZZ_PLAN_CASES", "300"))
CLI_CASES = int(os.environ.get("MRPGEN_FUZZ_PLAN_CLI", "12"))
ROBOT = ROOT / "robots" / "4rpr.yaml"
GEN = ["-g", ROOT / "generated" / "fourrpr"]
KEYS = ("points", "check")
LABELS = [sc.label for sc in load_package(ROOT / "generated" / "fourrpr").SCHEMES]
HUGE_INT = 10**400  # beyond the float range
#: values of every JSON type, finite and not
HOSTILE = [None, True, False, 0, -0.0, 1, -1, 0.5, 1e308, 5e-324, math.inf, -math.inf,
           math.nan, HUGE_INT, "", "x", "0.5", "theta1", [], [0.5], [[0.5]], {}, {"a": 1},
           "é" * 3000, [0.0] * 20000, [[[[[[[[0.25]]]]]]]]]


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    """(robot, package, the plan dict, its path, the readers' results on it)."""
    robot = description.load(ROBOT)
    pkg = load_package(ROOT / "generated" / "fourrpr")
    doc = PL.plan(robot, pkg, 6, dx=1e-4, grid=3, do_refine=False, processes=1, check=2)
    path = tmp_path_factory.mktemp("plan") / "plan.json"
    PL.write(doc, path)
    doc = json.loads(path.read_text())
    return robot, pkg, doc, path, results(robot, pkg, path)


def results(robot, pkg, path) -> dict:
    """reader name -> its result or the MrpgenError; any other exception propagates."""
    out = {}
    for key in KEYS:
        for name, fn in (("design", ident.read_design), ("plan", PL.read)):
            try:
                out[name, key] = fn(robot, pkg, path, key)
            except MrpgenError as exc:
                out[name, key] = exc
    return out


# ----------------------------------------------------------------------------- the oracle


def passive_kind(pkg, s, k, theta, x) -> str | None:
    """min / max of the passive reading along the locked curve at the MRP: a second difference
    of the generated fk in the driver (steps 2e-4, 2e-5, 2e-6, not the reader's: the first
    whose fk succeeds), None when none does."""
    sc = pkg.SCHEMES[s]
    sel = sorted([*sc.locked, sc.driver])
    for h in (2e-4, 2e-5, 2e-6):
        vals = []
        for t in (-h, h):
            th = np.array(theta, dtype=float)
            th[sc.driver] += t
            res = pkg.fk(th, sel, x, pkg.NOMINAL)
            if res.ok:
                vals.append(pkg.ik(res.x, pkg.NOMINAL)[sc.passive[k]])
        if len(vals) == 2:
            return "min" if vals[0] + vals[1] - 2 * theta[sc.passive[k]] > 0 else "max"
    return None


def fin(v) -> bool:
    """A finite JSON number (not a bool)."""
    try:
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    except OverflowError:
        return False


def scheme_named(pkg, raw) -> int:
    labels = [sc.label for sc in pkg.SCHEMES]
    return raw["scheme"] if isinstance(raw["scheme"], int) else labels.index(raw["scheme"])


def check_design_result(pkg, doc, key, got) -> list[str]:
    """read_design's points against the file: scheme, k, locked readings, guess."""
    bad = []
    for (s, k, theta, guess, j), raw in zip(got, doc[key]):
        sc = pkg.SCHEMES[s]
        extra = set(raw) - set(ident.DESIGN_KEYS + ident.PLAN_KEYS)
        if extra:  # a misspelt key read as its default
            bad.append(f"{key}[{j}]: accepted with unknown keys {sorted(extra)}")
        if s != scheme_named(pkg, raw):
            bad.append(f"{key}[{j}]: scheme {s}, the file names {raw['scheme']!r}")
        want_k = sc.passive.index(list(pkg.ACTUATORS).index(raw["passive"])) \
            if "passive" in raw else 0
        if k != want_k:
            bad.append(f"{key}[{j}]: passive k {k}, the file's {want_k}")
        for q in sc.locked:
            v = raw["locked"][pkg.ACTUATORS[q]]
            if not (fin(v) and theta[q] == float(v)):
                bad.append(f"{key}[{j}]: locked {pkg.ACTUATORS[q]} {theta[q]} from {v!r}")
        g = raw.get("guess")
        if g is not None and not (isinstance(g, list) and guess is not None and len(g) ==
                                  len(guess) and all(fin(a) and float(a) == b
                                                     for a, b in zip(g, guess))):
            bad.append(f"{key}[{j}]: guess {guess} from {g!r}")
    if len(got) != len(doc[key]):
        bad.append(f"{key}: {len(got)} points read of {len(doc[key])}")
    return bad


def check_plan_result(robot, pkg, doc, key, got) -> list[str]:
    """plan.read's design points: model MRPs of the file's schemes and locked readings,
    inside the strokes, of the right kind; the file's weight; a bounded sweep."""
    dps, ks, ws = got
    locked = []  # the readings locked at, as read_design's readings
    for dp in dps:
        th = np.zeros(pkg.M)
        th[list(dp.locked)] = list(dp.locked.values())
        locked.append(th)
    bad = check_design_result(pkg, doc, key, [
        (dp.scheme, k, th, np.array(raw["guess"], dtype=float), j)
        for j, (dp, k, th, raw) in enumerate(zip(dps, ks, locked, doc[key]))])
    lo, hi = pkg.STROKES.T
    for j, (dp, k, w, raw) in enumerate(zip(dps, ks, ws, doc[key])):
        sc = pkg.SCHEMES[dp.scheme]
        F = pkg.indicators(dp.pose, pkg.NOMINAL)[sc.indicators[k]]
        lock = list(sc.locked)
        if abs(F) > 1e-9 or np.abs(pkg.ik(dp.pose, pkg.NOMINAL)[lock] - dp.theta[lock]).max() \
                > 1e-9 or np.abs(pkg.ik(dp.pose, pkg.NOMINAL) - dp.theta).max() > 1e-9:
            bad.append(f"{key}[{j}]: not a model MRP (indicator {F:.3g})")
        if not np.all((lo <= dp.theta) & (dp.theta <= hi)):
            bad.append(f"{key}[{j}]: a reading outside its stroke")
        if dp.kind != passive_kind(pkg, dp.scheme, k, dp.theta, dp.pose):
            bad.append(f"{key}[{j}]: kind {dp.kind}, the model's is not")
        if raw.get("kind", dp.kind) != dp.kind:
            bad.append(f"{key}[{j}]: the file says {raw['kind']!r}, read as {dp.kind}")
        want_w = raw.get("weight", 1.0)
        if not (fin(want_w) and w == want_w and math.isfinite(w) and w > 0):
            bad.append(f"{key}[{j}]: weight {w!r} from {want_w!r}")
        width = hi[dp.driver] - lo[dp.driver]
        span = dp.span(1e-4)
        if not (0 <= dp.clearance <= width and 0 < span < width and dp.margin_scale == 1.0):
            bad.append(f"{key}[{j}]: sweep unbounded (clearance {dp.clearance!r}, span "
                       f"{span!r}, margin_scale {dp.margin_scale!r})")
        if "clearance" in raw and dp.clearance != raw["clearance"]:
            bad.append(f"{key}[{j}]: clearance {dp.clearance!r} from {raw['clearance']!r}")
        if dp.P.shape != (robot.dim,) or not np.all(np.isfinite(dp.P)):
            bad.append(f"{key}[{j}]: point {dp.P!r}")
        if not 0 <= dp.driver_indicator <= 1 + 1e-9:
            bad.append(f"{key}[{j}]: driver_indicator {dp.driver_indicator!r}")
    return bad


def judge(robot, pkg, doc, path, got: dict, place: str | None) -> list[str]:
    """Problems of the readers' results on one file (doc: its JSON, None when not JSON)."""
    bad = []
    for (name, key), res in got.items():
        if isinstance(res, MrpgenError):
            msg = str(res)
            if "\n" in msg or len(msg) > 500 or str(path) not in msg:
                bad.append(f"{name}/{key}: message not one short line naming the file: "
                           f"{msg[:300]!r}")
            if place and place.startswith(key + "[") and place not in msg:
                bad.append(f"{name}/{key}: message does not name {place}: {msg[:300]!r}")
        elif doc is None:
            bad.append(f"{name}/{key}: accepted a file that is not JSON")
        elif name == "design":
            bad += [f"design: {b}" for b in check_design_result(pkg, doc, key, res)]
        else:
            bad += [f"plan: {b}" for b in check_plan_result(robot, pkg, doc, key, res)]
    return bad


def run_case(base, folder: Path, name: str, data: bytes | None, place=None,
             path: Path | None = None) -> tuple[Path, dict]:
    robot, pkg, *_ = base
    path = path or folder / f"{name}.json"
    if data is not None:
        path.write_bytes(data)
    try:
        doc = json.loads(data.decode("utf-8-sig"), parse_int=lambda t: int(t) if len(t) < 4300
                         else HUGE_INT) if data is not None else None
    except (UnicodeDecodeError, ValueError, RecursionError):
        doc = None
    try:
        got = results(robot, pkg, path)
    except Exception as exc:  # noqa: BLE001 - the point of the suite
        pytest.fail(f"{name}: {type(exc).__name__}: {str(exc)[:300]}", pytrace=False)
    bad = judge(robot, pkg, doc, path, got, place)
    if bad:
        pytest.fail(f"{name}: " + "; ".join(bad[:4]), pytrace=False)
    return path, got


# ----------------------------------------------------------------------------- mutations


def dumps(doc) -> bytes:
    return (json.dumps(doc, indent=1) + "\n").encode()


def paths(doc, prefix=()):
    """Every (path, value) of the document, containers included."""
    yield prefix, doc
    items = doc.items() if isinstance(doc, dict) else enumerate(doc) \
        if isinstance(doc, list) else ()
    for k, v in items:
        if isinstance(v, list) and len(v) > 8:  # long lists: a few entries
            continue
        yield from paths(v, prefix + (k,))


def place_of(path) -> str | None:
    """'points[3].weight' of a path inside a point ('points[3]' for deeper ones)."""
    if len(path) >= 2 and path[0] in KEYS and isinstance(path[1], int):
        head = f"{path[0]}[{path[1]}]"
        return head + (f".{path[2]}" if len(path) == 3 and path[2] in
                       ("weight", "guess", "clearance", "point", "driver_indicator",
                        "margin_scale", "scheme", "passive", "locked") else "")
    return None


def mutate(doc, rng) -> tuple[str, bytes, str | None]:
    """(description, file bytes, place a refusal must name) of one random mutation."""
    doc = copy.deepcopy(doc)
    where = [p for p, _ in paths(doc) if p]
    path = where[rng.integers(len(where))]
    parent = doc
    for k in path[:-1]:
        parent = parent[k]
    last = path[-1]
    op = rng.choice(["drop", "rename", "type", "type", "type", "scheme", "actuator",
                     "number", "nudge"])
    if op == "nudge" and len(path) >= 2 and path[0] in KEYS:  # locked readings moved
        pt = doc[path[0]][path[1]]
        q = list(pt["locked"])[rng.integers(len(pt["locked"]))]
        pt["locked"][q] += float(rng.uniform(-0.4, 0.4))
        return f"nudge {path[:2]}.locked.{q}", dumps(doc), place_of(path[:2])
    if op == "drop" and isinstance(parent, dict):
        del parent[last]
        return f"drop {path}", dumps(doc), place_of(path[:2])
    if op == "rename" and isinstance(parent, dict):
        parent[last.upper() if rng.random() < 0.5 else last + "_x"] = parent.pop(last)
        return f"rename {path}", dumps(doc), place_of(path[:2])
    if op == "scheme" and len(path) >= 2 and path[0] in KEYS:
        pt = doc[path[0]][path[1]]
        pt["scheme"] = rng.choice([f"lock nothing {rng.integers(99)}", int(rng.integers(-3, 30)),
                                   rng.choice(LABELS)])
        return f"scheme {path[:2]} = {pt['scheme']!r}", dumps(doc), place_of(path[:2])
    if op == "actuator" and len(path) >= 2 and path[0] in KEYS:
        pt = doc[path[0]][path[1]]
        field = rng.choice(["passive", "driver", "locked"])
        name = rng.choice(["theta1", "theta2", "theta3", "theta4", "theta9", "THETA1", " "])
        if field == "locked":
            pt["locked"][name] = pt["locked"].pop(next(iter(pt["locked"])))
        else:
            pt[field] = name
        return f"actuator {path[:2]}.{field} = {name!r}", dumps(doc), place_of(path[:2])
    if op == "number" and isinstance(parent[last], (int, float)):
        text = dumps(doc).decode()
        value = rng.choice(["1e999", "-1e999", "NaN", "Infinity", "-0.0", "1" + "0" * 5000,
                           "1e-400", "0"])
        parent[last] = "@@@"
        text = dumps(doc).decode().replace('"@@@"', value, 1)
        return f"number {path} = {value[:12]}", text.encode(), place_of(path)
    value = HOSTILE[rng.integers(len(HOSTILE))]
    parent[last] = value
    return f"type {path} = {repr(value)[:20]}", dumps(doc), place_of(path)


def text_mutations(data: bytes, rng) -> list[tuple[str, bytes, str | None]]:
    """Byte-level cases of the plan's text."""
    out = [("empty", b"", None), ("blank", b" \n\t\n", None), ("bom", b"\xef\xbb\xbf" + data,
                                                              None),
           ("null", b"null", None), ("list", b"[]", None), ("number", b"3", None),
           ("deep", b"[" * 100_000 + b"]" * 100_000, None),
           ("deep object", b'{"points": ' + b'{"a": ' * 5000 + b"1" + b"}" * 5001, None),
           ("huge int", b'{"points": [' + b"9" * 5000 + b"]}", None),
           ("latin-1", data.replace(b'"theta2"', b'"th\xe9ta2"', 1), None),
           ("utf-16", data.decode().encode("utf-16"), None),
           ("nul", data[:50] + b"\x00" + data[50:], None),
           ("duplicate weight", data.replace(b'"weight":', b'"weight": 0.5, "weight":', 1),
            "points"),
           ("duplicate points", data.replace(b'"points":', b'"points": [], "points":', 1),
            None)]
    for n in rng.integers(1, len(data) - 1, 8):
        out.append((f"truncated at {n}", data[:n], None))
    for n in rng.integers(0, len(data), 4):
        out.append((f"byte 0x{int(n) % 256:02x} at {n}",
                    data[:n] + bytes([0x80 + int(n) % 128]) + data[n:], None))
    return out


# ----------------------------------------------------------------------------- tests


def test_the_base_plan_is_read_correctly(base):
    robot, pkg, doc, path, got = base
    assert not judge(robot, pkg, doc, path, got, None)
    assert not any(isinstance(v, MrpgenError) for v in got.values())
    assert len(got["plan", "points"][0]) == 6 and len(got["plan", "check"][0]) == 2


def test_random_mutations(base, tmp_path):
    """CASES seeded structural mutations; every one accepted correctly or refused well."""
    robot, pkg, doc, *_ = base
    rng = np.random.default_rng([SEED, 1])
    refused = 0
    for i in range(CASES):
        what, data, place = mutate(doc, rng)
        _, got = run_case(base, tmp_path, f"case{i}", data, place)
        refused += any(isinstance(v, MrpgenError) for v in got.values())
    assert refused > CASES // 3  # the mutations reach the checks


def test_text_mutations(base, tmp_path):
    robot, pkg, doc, path, ref = base
    rng = np.random.default_rng([SEED, 2])
    for i, (what, data, place) in enumerate(text_mutations(path.read_bytes(), rng)):
        p, got = run_case(base, tmp_path, f"text{i}", data, place)
        if what == "bom":  # a byte-order mark is harmless: the same result
            assert [dp.pose.tolist() for dp in got["plan", "points"][0]] == \
                [dp.pose.tolist() for dp in ref["plan", "points"][0]]
        if what.startswith(("empty", "deep", "huge", "latin", "utf-16", "nul", "duplicate")):
            assert all(isinstance(v, MrpgenError) for v in got.values()), what


def test_paths_that_are_not_files(base, tmp_path):
    robot, pkg, *_ = base
    (tmp_path / "folder.json").mkdir()
    for p in (tmp_path / "folder.json", tmp_path / "missing.json"):
        _, got = run_case(base, tmp_path, p.name, None, path=p)
        assert all(isinstance(v, MrpgenError) for v in got.values())
    with pytest.raises(MrpgenError, match="null"):
        PL.read(robot, pkg, str(tmp_path / "a\0b.json"))


def refuse(base, tmp_path, edit, needle, key="points", reader=PL.read):
    """The plan edited by ``edit(doc)`` is refused by ``reader`` with ``needle``."""
    robot, pkg, doc, *_ = base
    doc = copy.deepcopy(doc)
    edit(doc)
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(MrpgenError) as exc:
        reader(robot, pkg, path, key)
    msg = str(exc.value)
    assert needle in msg and str(path) in msg and "\n" not in msg, msg
    return msg


def setter(key, j, field, value):
    def edit(doc):
        doc[key][j][field] = value
    return edit


def first_locked(value):
    def edit(doc):
        locked = doc["points"][1]["locked"]
        locked[next(iter(locked))] = value
    return edit


# Named regressions: each was accepted silently, or a traceback, before the fix.
@pytest.mark.parametrize("field, value, needle", [
    ("weight", math.inf, "points[2].weight: must be a number > 0"),  # 1e999 was accepted
    ("weight", HUGE_INT, "points[2].weight"),  # OverflowError
    ("clearance", "0.02", "points[2].clearance: must be a number in [0, 0.73]"),  # ValueError
    ("clearance", [0.02], "points[2].clearance"),  # TypeError
    ("clearance", 1e300, "points[2].clearance"),  # the plant's second sweep is this wide
    ("clearance", math.nan, "points[2].clearance"),
    ("clearance", -0.5, "points[2].clearance"),
    ("point", "P", "points[2].point: expected 2 finite numbers"),  # internal error
    ("point", [[0.1, 0.2]], "points[2].point"),  # a (1, 2) array
    ("point", [0.1], "points[2].point"),
    ("point", {"x": 1}, "points[2].point"),  # TypeError
    ("point", [math.nan, 0.2], "points[2].point"),
    ("driver_indicator", {}, "points[2].driver_indicator"),  # TypeError
    ("driver_indicator", True, "points[2].driver_indicator"),  # a bool as 1.0
    ("driver_indicator", math.nan, "points[2].driver_indicator"),
    ("margin_scale", 1e12, "points[2].margin_scale"),  # swept the driver to 1.25e8 m
    ("margin_scale", "1", "points[2].margin_scale"),
    ("curvature", -1.0, "points[2].curvature"),  # flipped: every plant record rejected
    ("kind", "banana", "points[2].kind"),  # ignored silently
    ("scheme_index", -1, "points[2].scheme_index"),  # contradicts "scheme", ignored
    ("driver", "theta9", "points[2].driver"),  # ignored
    ("wieght", 0.5, "points[2]: unknown key 'wieght'"),  # a misspelt weight defaulted to 1
    ("driver_from", "x", "points[2].driver_from"),
])
def test_regression_bad_point_field(base, tmp_path, field, value, needle):
    refuse(base, tmp_path, setter("points", 2, field, value), needle)


def test_regression_tiny_curvature_does_not_set_the_sweep(base, tmp_path):
    """curvature 1e-300 in the file made the sweep sqrt(2 dx / 1e-300) ~ 1e148 m wide (an
    OverflowError or an endless sweep on the plant); the model's curvature is used."""
    robot, pkg, doc, *_ = base
    doc = copy.deepcopy(doc)
    doc["points"][0]["curvature"] = 1e-300
    path = tmp_path / "tiny.json"
    path.write_text(json.dumps(doc))
    dp = PL.read(robot, pkg, path)[0][0]
    assert dp.curvature == pytest.approx(base[4]["plan", "points"][0][0].curvature, rel=1e-9)
    assert dp.span(1e-4) < 0.05


def test_regression_missing_clearance_is_no_wider_sweep(base, tmp_path):
    """A design-format point (no clearance) read as clearance inf: a failed first sweep then
    swept inf (OverflowError in the plant). Without a clearance there is no second sweep."""
    robot, pkg, doc, *_ = base
    doc = copy.deepcopy(doc)
    for pt in doc["points"]:
        for q in ("clearance", "curvature", "kind", "weight", "point", "driver_indicator",
                  "margin_scale"):
            del pt[q]
    path = tmp_path / "minimal.json"
    path.write_text(json.dumps(doc))
    dps, _, ws = PL.read(robot, pkg, path)
    assert [dp.clearance for dp in dps] == [0.0] * 6 and ws == [1.0] * 6
    assert [dp.kind for dp in dps] == [dp.kind for dp in base[4]["plan", "points"][0]]


@pytest.mark.parametrize("edit, needle, reader", [
    (first_locked(HUGE_INT), "not a finite number", ident.read_design),  # OverflowError
    (setter("points", 1, "guess", [0.2, HUGE_INT, 0.0]), "points[1].guess", ident.read_design),
    (lambda doc: doc["points"][1]["guess"].__setitem__(2, 1e15),  # the runtime's mrp says
     "points[1].guess: a coordinate beyond 1e+06", PL.read),  # OK at a pose off the locked
    (setter("points", 1, "passive", ["theta1"]), "points[1].passive: expected an actuator "
     "name", ident.read_design),  # its str() was looked up
    (setter("points", 1, "scheme", "x" * 100_000), "points[1].scheme: no scheme 'xxx",
     ident.read_design),
    (lambda doc: doc.update(robot="hexapod7"), "robot: the file is for 'hexapod7'",
     ident.read_design),  # another robot's plan was read
    (lambda doc: doc.update(format="mrpgen-plan-9"), "format:", PL.read),
    (lambda doc: doc["points"][2]["locked"].__setitem__("theta1", 0.63),  # was simulated
     "points[2]: the model MRP has theta3 = 0.0124458, outside its stroke [0.02, 0.75]",
     PL.read),
])
def test_regression_bad_values(base, tmp_path, edit, needle, reader):
    refuse(base, tmp_path, edit, needle, reader=reader)


@pytest.mark.parametrize("text, needle", [
    (b"[" * 100_000 + b"]" * 100_000, "nested too deeply"),  # RecursionError
    (b'{"points": [' + b"9" * 5000 + b"]}", r"points\[0\]: expected an object"),  # ValueError
    (b'{"points": [], "points": [{"scheme": 0}]}', "key 'points' given twice"),
    (b"\xff\xfe{}", "not UTF-8"),
    # the place of a syntax error as file:line:column (was "(... line 2 column 5 (char 16))")
    (b'{"points": [1,\n  2,, 3]}', r"bad\.json:2:5: not a JSON design file \(Expecting value\)$"),
    (b'\xef\xbb\xbf{"points": [1_0]}', r"bad\.json:1:14: not a JSON design file"),  # BOM
    (b'{"points": [{"scheme": 0}],\n "x": \xff}', r"bad\.json:2:7: not a JSON design file \(not "
     "UTF-8: byte 34\\)"),
])
def test_regression_bad_text(base, tmp_path, text, needle):
    robot, pkg, *_ = base
    path = tmp_path / "bad.json"
    path.write_bytes(text)
    for fn in (ident.read_design, PL.read):
        with pytest.raises(MrpgenError, match=needle):
            fn(robot, pkg, path)


def test_point_and_size_bounds(base, tmp_path, monkeypatch):
    """A list longer than MAX_DESIGN_POINTS, a file larger than MAX_DESIGN_BYTES: refused
    before any point is solved (the bounds lowered here to keep the files small)."""
    robot, pkg, doc, path, _ = base
    monkeypatch.setattr(ident, "MAX_DESIGN_POINTS", 5)
    with pytest.raises(MrpgenError, match="points: 6 points, at most 5"):
        PL.read(robot, pkg, path)
    assert len(PL.read(robot, pkg, path, "check")[0]) == 2
    monkeypatch.setattr(ident, "MAX_DESIGN_BYTES", 1000)
    with pytest.raises(MrpgenError, match="larger than 1000 bytes"):
        ident.read_design(robot, pkg, path)


def test_regression_bom_is_accepted(base, tmp_path):
    """A byte-order mark (Windows editors) was 'not a JSON design file'."""
    robot, pkg, doc, path, ref = base
    p = tmp_path / "bom.json"
    p.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    assert [x[2].tolist() for x in ident.read_design(robot, pkg, p)] == \
        [x[2].tolist() for x in ref["design", "points"]]


# ----------------------------------------------------------------------------- the CLI


@pytest.mark.parametrize("edit, extra", [
    # the file's curvature set the sweep: sqrt(2 dx / 1e-300) m, "internal error: ValueError:
    # Maximum allowed size exceeded"
    (lambda pt: pt.update(curvature=math.copysign(1e-300, pt["curvature"])), ["--dx", "1e-4"]),
    # no clearance read as inf: the second sweep of a point the plant misses was infinite,
    # "internal error: LinAlgError"; now the point is rejected with its reason
    (lambda pt: pt.pop("clearance"), ["--method", "events", "--true", "L1=0.03"]),
])
def test_regression_cli_sweep_is_bounded(base, tmp_path, edit, extra):
    doc = copy.deepcopy(base[2])
    for pt in doc["points"]:
        edit(pt)
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(doc))
    res = cli("simulate", ROBOT, *GEN, "--design", path, *extra, "-o", tmp_path / "m.csv",
              cwd=tmp_path)
    assert res.returncode == 0 and "MRP records written" in res.stdout, res.stderr[-300:]


def cli(*args, cwd):
    return subprocess.run(mrpgen_argv(*map(str, args)), cwd=cwd, capture_output=True,
                          text=True, timeout=120, stdin=subprocess.DEVNULL)


def test_cli_sample(base, tmp_path):
    """A seeded sample of the cases through `simulate --design` and `identify --design`:
    a refused file is the API's message after `mrpgen: error:`, exit 2; an accepted one runs
    (exit 0 or 1), never a traceback or an internal error."""
    robot, pkg, doc, path, _ = base
    rng = np.random.default_rng([SEED, 3])
    cases = [mutate(doc, rng)[:2] for _ in range(CLI_CASES)]
    cases += [(w, d) for w, d, _ in text_mutations(path.read_bytes(), rng)
              if w in ("bom", "deep", "duplicate weight")]
    cases.append(("weight 1e999", path.read_bytes().replace(b'"weight": 1.0', b'"weight": 1e999',
                                                           1)))
    seen = set()
    for i, (what, data) in enumerate(cases):
        p = tmp_path / f"cli{i}.json"
        p.write_bytes(data)
        try:
            ident.read_design(robot, pkg, p)
            PL.read(robot, pkg, p)
            api = None
        except MrpgenError as exc:
            api = str(exc)
        seen.add(api is None)
        for argv in (["simulate", ROBOT, *GEN, "--design", p, "--method", "events", "-o",
                      tmp_path / f"cli{i}.csv"], ["identify", ROBOT, *GEN, "--design", p]):
            res = cli(*argv, cwd=tmp_path)
            text = res.stdout + res.stderr
            assert TRACEBACK not in text and "internal error" not in text, (what, text[-500:])
            if res.returncode == 2:
                assert res.stderr.count("\n") == 1 and str(p) in res.stderr, (what, res.stderr)
            else:
                assert res.returncode in (0, 1), (what, res.returncode, text[-300:])
            if argv[0] == "simulate" and api is not None:
                assert res.returncode == 2 and res.stderr == f"mrpgen: error: {api}\n", \
                    (what, res.stderr)
    assert seen == {True, False}  # the sample has accepted and refused files


@pytest.mark.parametrize("args, needle", [
    (["plan", ROBOT, *GEN, "--mrps", "100000", "--grid", "3"], "at most 108 feasible candidate"),
    (["plan", ROOT / "robots" / "3rps4.yaml", "-g", ROOT / "generated" / "threerps4", "--mrps",
      "100000"], "from at most 2500 candidate MRPs"),
    (["plan", ROBOT, *GEN, "--mrps", "6", "--check", "100000"], "--check 100000: asks for 300000"),
    (["simulate", ROBOT, *GEN, "--points", "design", "--mrps", "100000"], "--mrps 100000"),
    (["simulate", ROBOT, *GEN, "--points", "check", "--mrps", "2000"], "asks for 6000 MRPs"),
])
def test_counts_beyond_what_the_robot_gives_are_refused_at_once(tmp_path, args, needle):
    """N that would run for hours (or more MRPs than the candidates) is refused in seconds."""
    res = cli(*args, "-o", tmp_path / "out", cwd=tmp_path)
    assert res.returncode == 2 and needle in res.stderr, res.stderr
    assert res.stderr.count("\n") == 1 and not (tmp_path / "out").exists()


def test_crank_robot_plan_reads_back(tmp_path):
    """fivebar3 (crank drivers, margin_scale 1 / |crank| = 5): its own plan is read back with
    the plan's kind, curvature and margin scale (now the model's, computed by the reader), and
    another margin scale is refused."""
    robot = description.load(ROOT / "robots" / "fivebar3.yaml")
    pkg = load_package(ROOT / "generated" / "fivebar3")
    doc = PL.plan(robot, pkg, 12, dx=1e-5, grid=5, do_refine=False, processes=1)
    path = tmp_path / "plan.json"
    PL.write(doc, path)
    dps, _, ws = PL.read(robot, pkg, path)
    assert [dp.kind for dp in dps] == [pt["kind"] for pt in doc["points"]]
    assert [dp.margin_scale for dp in dps] == [pt["margin_scale"] for pt in doc["points"]]
    assert {pt["margin_scale"] for pt in doc["points"]} == {5.0}
    for dp, pt in zip(dps, doc["points"]):
        assert dp.curvature == pytest.approx(pt["curvature"], rel=1e-6)  # FD of a re-solve
    assert ws == [pt["weight"] for pt in doc["points"]]
    doc["points"][0]["margin_scale"] = 1.0
    path.write_text(json.dumps(doc))
    with pytest.raises(MrpgenError, match=r"points\[0\].margin_scale: 1 is not the driver's 5"):
        PL.read(robot, pkg, path)
