"""Robot-file fuzz cases: named regression cases and seeded random mutations of robots/4rpr.yaml.

A case is a robot file (name and bytes). ``inert`` marks a mutation of text that must end up in
comments or docstrings only (title, doc, unit, file name): when it builds, the generated code
must equal the unmutated build once comments and docstrings are removed. ``reject`` marks input
that the loader must refuse with a one-line error (exit 2).
"""

from __future__ import annotations

import json
import random
from dataclasses import dataclass

import yaml

from .runner import ROOT

BASE = (ROOT / "robots" / "4rpr.yaml").read_text()
BASE_DATA = yaml.safe_load(BASE)

# lines of robots/4rpr.yaml that the named cases edit (each occurs exactly once)
TITLE = "title: Planar 4RPR RA-PKM (3 DOF, 4 prismatic actuators)"
NAME = "name: fourrpr"
K = "k:  {nominal: 0.15, unit: m, doc: side of the equilateral platform triangle}"
B = "B: [k, 0]"
OFFSET = "offset: L1,"
POSE = "pose: [0.2, 0.2, 0.0]"
STROKE1 = "offset: L1, stroke: [0.02, 0.75]}"
DOF = "dof: 3"
LEG4_ACT = "actuator: theta4,"
LEG1_NAME = "{name: leg1,"


@dataclass(frozen=True)
class RobotCase:
    id: str
    filename: str
    data: bytes
    inert: bool = False
    reject: bool = False

    @property
    def text(self) -> str:
        return self.data.decode("utf-8", "replace")


def q(text: str) -> str:
    """A YAML double-quoted scalar for any text (JSON strings are YAML)."""
    return json.dumps(text)


def edit(*pairs: tuple[str, str]) -> str:
    text = BASE
    for old, new in pairs:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    return text


def case(id: str, text: str | bytes, filename: str = "robot.yaml", **kw) -> RobotCase:
    data = text.encode() if isinstance(text, str) else text
    return RobotCase(id, filename, data, **kw)


def title(t: str) -> str:
    return edit((TITLE, f"title: {q(t)}"))


def k_field(key: str, value: str) -> str:
    """Parameter k with its ``key`` replaced: ``value`` is YAML for nominal, text otherwise."""
    old = {"nominal": "nominal: 0.15", "unit": "unit: m",
           "doc": "doc: side of the equilateral platform triangle"}[key]
    return edit((K, K.replace(old, f"{key}: {value if key == 'nominal' else q(value)}")))


def coord(value: str) -> str:
    """platform point B = [value, 0] (value is YAML text, quote it yourself)."""
    return edit((B, f"B: [{value}, 0]"))


PY_PAYLOAD = '"""; __import__("os").system("touch PWNED_{tag}"); """'
C_PAYLOAD = '*/ __asm__("nop"); int pwned_{tag} = 1; /*'
BILLION = "\n".join(["lol0: &l0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
                    + [f"lol{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 9)}]" for i in range(1, 9)])
DIGITS400 = "1" + "0" * 399
DIGITS5000 = "1" + "0" * 4999


def regression_cases() -> list[RobotCase]:
    """Known reproducers and hand-written attacks, one per line of the table."""
    c = case
    return [
        # --- text that lands in generated comments/docstrings (banner) ---
        c("title-python-docstring-escape", title('x' + PY_PAYLOAD.format(tag="TITLE")),
          inert=True),
        c("title-c-comment-escape", title(C_PAYLOAD.format(tag="title")), inert=True),
        c("title-newline-then-code", title('a\n"""\nimport os; os.system("touch PWNED_NL")\n'
                                           '"""\n*/ int pwned_nl; /*'), inert=True),
        c("title-nul", title("a\0b"), inert=True),
        c("title-backslashes", title(r"C:\new\Users\N{x}\x4 \u12 end\\"), inert=True),
        c("title-trailing-backslash", title("ends with a backslash \\"), inert=True),
        c("title-quotes", title("it's \"quoted\" ''' and `tick` {{ 7*7 }} {% raw %}"),
          inert=True),
        c("title-line-separators", title("a\rb\x0bc\x0cd\x1ce\x85f\u2028g\u2029h"), inert=True),
        c("title-long", title("t" * 100_000), inert=True),
        c("doc-payloads", k_field("doc", PY_PAYLOAD.format(tag="DOC") + C_PAYLOAD.format(
            tag="doc") + "\0\\N"), inert=True),
        c("unit-payloads", k_field("unit", PY_PAYLOAD.format(tag="UNIT") + "\n*/\\"),
          inert=True),
        c("comment-payload", BASE + "\n# " + PY_PAYLOAD.format(tag="CMT") + " */\n", inert=True),
        # --- file names of the robot file (the banner names the file) ---
        c("filename-python-docstring-escape", BASE,
          'a"""; __import__("os").system("touch PWNED_FN"); """.yaml', inert=True),
        # (a file name cannot hold "/", so "*/" cannot close a C comment from there)
        c("filename-c-comment-star", BASE, 'x * int pwned_fn; *.yaml', inert=True),
        c("filename-backslash-escape", BASE, "back\\N{x}slash.yaml", inert=True),
        c("filename-newline", BASE, "new\nline.yaml", inert=True),
        c("filename-newline-bad-file", edit((DOF, "dof: three")), "bad\nname.yaml"),
        c("filename-space-bad-file", edit((DOF, "dof: three")), "with space.yaml"),
        c("filename-unicode-bad-file", edit((DOF, "dof: three")), "ｒｏｂｏｔ\u202e.yaml"),
        # --- names ---
        c("robot-name-trailing-newline", edit((NAME, 'name: "fourrpr\\n"')), reject=True),
        c("actuator-name-trailing-newline", edit((LEG4_ACT, 'actuator: "theta4\\n",')),
          reject=True),
        c("leg-name-trailing-newline", edit((LEG1_NAME, '{name: "leg1\\n",')), reject=True),
        c("robot-name-fullwidth", edit((NAME, "name: ｆｏｕｒｒｐｒ")), reject=True),
        c("robot-name-cyrillic-lookalike", edit((NAME, "name: fоurrpr")), reject=True),
        c("robot-name-65-chars", edit((NAME, "name: " + "r" * 65)), reject=True),
        c("robot-name-64-chars", edit((NAME, "name: " + "r" * 64))),
        c("robot-name-main", edit((NAME, "name: main"))),
        c("robot-name-NAN", edit((NAME, "name: NAN"))),
        c("robot-name-mrp-csv", edit((NAME, "name: mrp_csv")), reject=True),  # replaced the
        c("robot-name-mrp", edit((NAME, "name: mrp")), reject=True),  # runtime's mrp_csv.c
        c("robot-name-MRP-runtime", edit((NAME, "name: MRP_runtime")), reject=True),
        c("robot-name-mrpx", edit((NAME, "name: mrpx"))),
        c("parameter-name-python-builtin", edit(("k:  {nominal", "print:  {nominal"),
                                                (B, "B: [print, 0]"),
                                                ("D: [k/2, sqrt(3)/2*k]",
                                                 "D: [print/2, sqrt(3)/2*print]"))),
        c("parameter-name-reserved-c", edit(("k:  {nominal", "int:  {nominal")), reject=True),
        # --- expressions ---
        c("expr-huge-exponent-nominal", k_field("nominal", q("0.5**(10**10)"))),
        c("expr-huge-exponent-in-point", coord(q("k + 0.5**(10**10)"))),
        c("expr-pow-2-31-in-point", coord(q("k*(1 + (1/2)**(2**31))"))),
        c("expr-tiny-term-in-offset", edit((OFFSET, f"offset: {q('L1 + 0.5**(10**5)')},"))),
        c("expr-power-tower", coord(q("k" + "**k" * 40))),
        c("expr-deep-parentheses", coord(q("(" * 180 + "k" + ")" * 180))),
        c("expr-deep-unary", coord(q("-" * 498 + "k"))),
        c("expr-deep-sqrt", coord(q("sqrt(" * 45 + "k**2" + ")" * 45 + "**(2**-44)"))),
        c("expr-400-digit-int-unquoted-nominal", k_field("nominal", DIGITS400)),
        c("expr-400-digit-int-quoted-nominal", k_field("nominal", q(DIGITS400))),
        c("expr-400-digit-int-unquoted-stroke",
          edit((STROKE1, f"offset: L1, stroke: [0.02, {DIGITS400}]}}"))),
        c("expr-400-digit-int-unquoted-pose", edit((POSE, f"pose: [0.2, 0.2, {DIGITS400}]"))),
        c("expr-400-digit-int-unquoted-dof", edit((DOF, f"dof: {DIGITS400}"))),
        c("expr-5000-digit-int-unquoted", k_field("nominal", DIGITS5000)),
        c("expr-400-digit-int-in-point", coord(q(DIGITS400[:300] + "*k"))),
        c("expr-hash-comment-quoted", coord(q("k # c"))),
        c("expr-fullwidth-name", coord(q("ｋ")), reject=True),
        c("expr-fullwidth-function", edit(("D: [k/2, sqrt(3)/2*k]", 'D: [k/2, "ｓｑｒｔ(3)/2*k"]')),
          reject=True),
        c("expr-import", coord(q('__import__("os").system("touch PWNED_EXPR")')), reject=True),
        c("expr-attribute", coord(q("k.__class__")), reject=True),
        c("expr-lambda", coord(q("(lambda: k)()")), reject=True),
        c("expr-walrus", coord(q("(j := k)")), reject=True),
        c("expr-fstring", coord(q('f"{k}"')), reject=True),
        c("expr-exp-overflow", coord(q("exp(1000)*k")), reject=True),
        c("expr-nul", coord(q("k\0")), reject=True),
        # --- YAML constructs ---
        c("yaml-billion-laughs", BILLION + "\n" + BASE, reject=True),
        c("yaml-recursive-alias", edit((POSE, "pose: &p [0.2, 0.2, *p]")), reject=True),
        c("yaml-alias-reuse", edit((POSE, "pose: &p [0.2, 0.2, 0.0]")) + "extra: *p\n",
          reject=True),
        c("yaml-merge-key", edit((K, "k: {<<: {nominal: 0.15}}")), reject=True),
        c("yaml-python-object-apply", k_field("nominal", '!!python/object/apply:os.system '
                                                           '["touch PWNED_TAG"]'), reject=True),
        c("yaml-python-object-mapping", edit((K, 'k: !!python/object:os.system {a: 1}')),
          reject=True),
        c("yaml-python-name", k_field("nominal", "!!python/name:os.system"), reject=True),
        c("yaml-custom-tag", k_field("nominal", "!custom 0.15"), reject=True),
        c("yaml-binary-tag", k_field("nominal", "!!binary aGVsbG8="), reject=True),
        c("yaml-timestamp", k_field("nominal", "2001-12-14"), reject=True),
        c("yaml-set-tag", edit((POSE, "pose: !!set {a, b}")), reject=True),
        c("yaml-complex-key", edit((K, "? [k, j]\n  : 0.15")), reject=True),
        c("yaml-duplicate-top-key", BASE + "name: other\n", reject=True),
        c("yaml-duplicate-flow-key", edit((OFFSET, "offset: L1, offset: L4,")), reject=True),
        c("yaml-two-documents", BASE + "---\n" + BASE, reject=True),
        c("yaml-bom-crlf", ("\ufeff" + BASE).replace("\n", "\r\n")),
        c("yaml-tabs", BASE.replace("  A1: [0, 0]", "\tA1: [0, 0]"), reject=True),
        c("yaml-not-utf8", BASE.encode() + b"# \xff\xfe\n", reject=True),
        c("yaml-utf16", BASE.encode("utf-16"), reject=True),
        c("yaml-deep-nesting", "a: " + "[" * 3000 + "]" * 3000 + "\n", reject=True),
        c("yaml-deep-mapping", "a: " + "{a: " * 3000 + "1" + "}" * 3000 + "\n", reject=True),
        c("yaml-null-key", BASE + "~: 1\n", reject=True),
        c("yaml-key-with-nul", BASE + '"a\\0b": 1\n', reject=True),
        # --- types, keys ---
        c("type-dof-float", edit((DOF, "dof: 3.0")), reject=True),
        c("type-dof-bool", edit((DOF, "dof: yes")), reject=True),
        c("type-version-hex", edit(("mrpgen: 1", "mrpgen: 0x1")), reject=True),  # read as 1
        c("type-actuated-negative", BASE.replace("actuated: 2", "actuated: -1", 1), reject=True),
        c("type-joints-string", BASE.replace("joints: [R, P, R]", "joints: RPR", 1),
          reject=True),
        c("type-stroke-inf", edit((STROKE1, "offset: L1, stroke: [0.02, .inf]}")), reject=True),
        c("type-legs-mapping", BASE.split("legs:")[0] + "legs: {}\nhome: {pose: [0, 0, 0]}\n",
          reject=True),
        c("key-missing-home", BASE.split("home:")[0], reject=True),
        c("key-unknown-top", BASE + "colour: red\n", reject=True),
        c("mechanism-60-legs", many_legs(60)),
    ]


def many_legs(n: int) -> str:
    """The 4RPR with n - 4 more legs (distinct base points on the rectangle's edges)."""
    base, legs = [], []
    for i in range(n - 4):
        base.append(f"  E{i}: [{0.5 * (i + 1) / (n - 3):.6f}, 0]")
        legs.append(f"  - {{name: extra{i}, base: E{i}, platform: B, joints: [R, P, R], "
                    f"actuated: 2, actuator: t{i}, offset: 0}}")
    text = edit(("  A4: [0, LV]", "  A4: [0, LV]\n" + "\n".join(base)))
    return text.replace("\nhome:", "\n" + "\n".join(legs) + "\nhome:")


# ----------------------------------------------------------------------------- random mutations

NAMES = ["k", "L1", "A1", "theta1", "leg1", "x", "theta", "int", "main", "_k", "k-1", "1k",
         "ｋ", "kк", "k\n", "k ", "", "a" * 64, "a" * 65, "None", "True", "lambda", "sqrt",
         "pi", "NAN", "self", "print", "__init__", "𝓀", "k\0", "k*/", 'k"""']
EXPRS = ["0.5**(10**10)", "(1/2)**(2**31)", "k + 0.5**(10**5)", "k # c", "ｋ", "__import__('os')",
         "k.real", "(lambda: k)()", "[k for k in ()]", "k if k else k", "abs(k)", "sqrt(k, k)",
         "sqrt(-k)", "log(0)", "1/0", "1/(k-k)", "exp(710)", "10**400", "1e400", "-1e308*10",
         "k**-1", "(-k)**0.5", "k**k**k**k", "(" * 100 + "k" + ")" * 100, "k +", "k = 1",
         "k; k", "pi", "sqrt(3)/2*k", "k/2", "-k", "+k", "--k", "k^2", "k//2", "k%2", "k<<1",
         "'k'", "True", "None", "...", "k[0]", "k()", "sqrt(*k)", "sqrt(x=k)", "LH/2",
         "1e-320*k", "5e-324", "1" * 400, "0." + "0" * 400 + "1", "\0", "k\nk", "\u00a0k",
         "atan(k)*tan(k)", "asin(2)", "acos(k)", "k" * 501, '"""', "*/"]
SCALARS = [0, 1, -1, 2, 3, 6, 0.0, -0.0, 0.15, 1e-320, 1e308, -1e308, float("inf"),
           float("nan"), 10**400, 2**63, -(2**63), True, False, None, "", " ", "three", "planar",
           "spatial", "R", "P", "U", "S", "0x10", "010", "1:30", "1e-3", ".inf", "~", "yes",
           "\0", "\n", "*/", '"""', "\\N", "é", "\ud7ff", "x" * 1000]
YAML_SNIPPETS = ["&a 1", "*nope", "!!python/object/apply:os.system ['touch PWNED_R']",
                 "!custom x", "!!str 1", "!!int x", "!!float 1.5", "!!null ''", "!!bool yes",
                 "!!binary aGk=", "[&b 1, *b]", "{<<: {a: 1}}", "? a\n", "|\n  text\n",
                 ">-\n  folded", "'it''s'", '"\\x00\\uffff"', "%YAML 1.1", "- - -", "{a: 1, a: 2}",
                 "[" * 60 + "]" * 60, "@reserved", "`tick`", "1 # comment", "\t1"]


def _places(node, path=()):
    """(path, value) of every node of a parsed document."""
    yield path, node
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _places(value, (*path, key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _places(value, (*path, i))


def _random_value(rng: random.Random, depth: int = 0):
    r = rng.random()
    if r < 0.35:
        return rng.choice(SCALARS)
    if r < 0.6:
        return rng.choice(EXPRS)
    if r < 0.75:
        return rng.choice(NAMES)
    if r < 0.85 and depth < 3:
        return [_random_value(rng, depth + 1) for _ in range(rng.randrange(5))]
    if depth < 3:
        keys = NAMES + ["nominal", "doc", "pose", "name"]
        return {rng.choice(keys): _random_value(rng, depth + 1) for _ in range(rng.randrange(4))}
    return rng.choice(SCALARS)


def _set(doc, path, value):
    node = doc
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value


def _mutate_tree(rng: random.Random, doc) -> str:
    places = [p for p, _ in _places(doc) if p]
    path = rng.choice(places)
    parent = doc
    for p in path[:-1]:
        parent = parent[p]
    op = rng.choice(["value", "value", "value", "delete", "add", "rename", "dup"])
    if op == "value":
        _set(doc, path, _random_value(rng))
    elif op == "delete":
        del parent[path[-1]]
    elif op == "add" and isinstance(parent, dict):
        parent[rng.choice(NAMES + ["lenght", "nomnal", "titel"])] = _random_value(rng)
    elif op == "rename" and isinstance(parent, dict):
        key = path[-1]
        new = rng.choice(NAMES)
        items = [(new if k == key else k, v) for k, v in parent.items()]
        parent.clear()
        parent.update(items)
    elif isinstance(parent, list):
        parent.insert(path[-1], json.loads(json.dumps(parent[path[-1]])))
    else:
        _set(doc, path, _random_value(rng))
    return f"{op} {'.'.join(map(str, path))}"


def _mutate_text(rng: random.Random, text: str) -> tuple[str, str]:
    lines = text.split("\n")
    i = rng.randrange(len(lines))
    op = rng.choice(["snippet", "snippet", "dupline", "dropline", "chars", "indent"])
    if op == "snippet":
        line = lines[i]
        if ": " in line:
            head = line.split(": ", 1)[0]
            lines[i] = f"{head}: {rng.choice(YAML_SNIPPETS)}"
        else:
            lines.insert(i, rng.choice(YAML_SNIPPETS))
    elif op == "dupline":
        lines.insert(i, lines[i])
    elif op == "dropline":
        del lines[i]
    elif op == "chars" and lines[i]:
        j = rng.randrange(len(lines[i]))
        lines[i] = lines[i][:j] + rng.choice(["\0", "'", '"', "{", "[", "&", "*", ":", "#", "\\",
                                              "é", "\t", "%", "!", "|", "@"]) + lines[i][j:]
    else:
        lines[i] = " " * rng.randrange(1, 4) + lines[i]
    return "\n".join(lines), f"text {op} line {i + 1}"


def random_cases(n: int, seed: int) -> list[RobotCase]:
    """n seeded mutations of 4rpr.yaml, each of 1 to 3 edits of the tree or of the text."""
    out = []
    for i in range(n):
        rng = random.Random(f"robot-{seed}-{i}")
        doc = json.loads(json.dumps(BASE_DATA))
        ops = []
        text = None
        for _ in range(rng.choice([1, 1, 2, 3])):
            if text is None and rng.random() < 0.7:
                try:
                    ops.append(_mutate_tree(rng, doc))
                except (KeyError, IndexError, TypeError):
                    ops.append("noop")
            else:
                if text is None:
                    text = _dump(doc)
                text, what = _mutate_text(rng, text)
                ops.append(what)
        if text is None:
            text = _dump(doc)
        label = "; ".join(ops)
        out.append(RobotCase(f"robot-random-{seed}-{i:03d} ({label[:60]})", "robot.yaml",
                             text.encode("utf-8", "surrogatepass")))
    return out


#: pieces of hostile free text: comment and string terminators, escapes, trigraphs, template
#: syntax, format directives, line breaks and invisible characters
TEXT_PIECES = ["*/", "/*", "//", '"""', "'''", '"', "'", "\\", "\\N{x}", "\\x4", "\\u12", "??/",
               "???/", "??=", "?", "{{ 7*7 }}", "{%", "%}", "{#", "#", "%s%n", "\n", "\r", "\0",
               "\x0c", "\u2028", "\u202e", "\u200b", "é", "ｋ", "$(id)", "`id`",
               "__import__('os').system('touch PWNED_RT')", '__asm__("nop");', "#include <x>",
               "#define x", "\t", " ", "a", "-->", "EOF"]


def random_text_cases(n: int, seed: int) -> list[RobotCase]:
    """n robot files whose title, doc or unit is a random string of TEXT_PIECES (inert)."""
    out = []
    for i in range(n):
        rng = random.Random(f"text-{seed}-{i}")
        pieces = [rng.choice(TEXT_PIECES) for _ in range(rng.randrange(1, 12))]
        if rng.random() < 0.7:  # mostly text the loader accepts: printable, so it is built
            pieces = [p for p in pieces if p.isprintable() and p != "\u202e"] or ["a"]
        text = "".join(pieces)
        where = rng.choice(["title", "doc", "unit"])
        body = title(text) if where == "title" else k_field(where, text)
        out.append(RobotCase(f"text-random-{seed}-{i:03d} ({where} {text[:40]!r})", "robot.yaml",
                             body.encode("utf-8", "surrogatepass"), inert=True))
    return out


def _dump(doc) -> str:
    try:
        return yaml.safe_dump(doc, sort_keys=False, allow_unicode=True, width=10**6)
    except (yaml.YAMLError, ValueError):
        return yaml.safe_dump(doc, sort_keys=False, width=10**6)
