#!/usr/bin/env python3
"""Generate the RTAMT differential-test fixtures under tests/fixtures/rtamt/.

Usage (from anywhere, with any Python 3.8-3.12 as python3):

    python3 scripts/rtamt_fixtures.py           # (re)write the fixtures
    python3 scripts/rtamt_fixtures.py --check   # regenerate in memory, fail if they differ

On first use it creates the gitignored venv `.venv-rtamt` at the repository root, installs
the pins of `scripts/requirements-rtamt.txt` (rtamt 0.4.10 + antlr4-python3-runtime 4.7)
and re-executes itself there (see `scripts/rtamt_venv.py`). Everything is seeded, so the
output is byte-for-byte reproducible; `tests/rtamt.rs` replays it without Python.

How RTAMT is driven (read from rtamt 0.4.10's source, see docs/RTAMT.md):
- `rtamt.StlDiscreteTimeSpecification()` with the default `Semantics.STANDARD` and
  `Language.PYTHON` is an offline+online spec; `evaluate(dataset)` runs the *offline*
  discrete-time interpreter (`StlDiscreteTimeOfflineAstVisitor`).
- `dataset = {'time': [...], 'x': [...], ...}`. The time stamps are only used to count
  sampling-period violations; operator bounds are converted to sample counts by dividing
  them by the period given to `set_sampling_period(period, 's')` (a bound that is not an
  exact multiple raises). Bounds without a unit are in seconds.
- It returns `[[t_i, rho_i] for every sample i]`: one value per input sample, including
  the tail where a future window runs past the end (there it pads with +inf for `always`
  and -inf for `eventually`/`until`, the neutral elements of min/max).
- RTAMT 0.4.10's `evaluate` crashes on a one-sample trace (`UnboundLocalError` in its
  period-violation check, which reads the gap between consecutive stamps). For n == 1 we
  therefore run the same interpreter steps minus that check (`_evaluate_without_period_check`);
  for every n >= 2 case both paths are run and must agree, which validates the workaround.

`precedence.json` holds unparenthesised precedence probes (`precedence_cases`): for each,
RTAMT's robustness of the text and of both possible groupings, and which grouping RTAMT
reads; everywhere else every operand is parenthesised, so precedence cannot matter.

Each formula is checked three ways before it is written: RTAMT parses and evaluates it, an
independent naive evaluator of the textbook definitions (`reference`) agrees with RTAMT at
every index (a disagreement is reported and stops the script, so a fixture never encodes an
RTAMT value we have not understood), and the operator coverage is counted and asserted.
"""

import argparse
import json
import math
import os
import random
import sys
from decimal import Decimal

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import rtamt_venv  # noqa: E402

rtamt_venv.ensure()

import rtamt  # noqa: E402

SEED = 20261212
OUT_DIR = os.path.join(rtamt_venv.REPO, "tests", "fixtures", "rtamt")
INF = float("inf")

# The value grid of constants and most signals: coarse, so that x == c and ties between
# subformulas happen often (min/max tie-breaking and zero robustness get exercised).
GRID_STEP = 0.25
GRID_K = 6  # values k * 0.25 for k in [-6, 6], i.e. [-1.5, 1.5]
# Periods as decimal strings: bounds are written as exact decimal multiples of them (RTAMT
# divides the literal bound exactly, so `3 * 0.1` must be written `0.3`, not
# `0.30000000000000004`). 0.1 is not a binary fraction, which exercises our tolerance for
# bound/period quotients such as 0.3 / 0.1 = 2.9999999999999996.
PERIODS = ["1", "1", "1", "0.5", "0.5", "0.25", "2", "0.1"]
CMP_OPS = [">=", ">", "<=", "<", "==", "!="]
FLIP = {">=": "<=", ">": "<", "<=": ">=", "<": ">", "==": "==", "!=": "!="}
# RTAMT's offline bounded until is O(n * b^2) in Python; keep its windows modest.
MAX_UNTIL_SAMPLES = 70


# ---------------------------------------------------------------------------------------
# Formula trees. A node is a dict: {"k": kind, ...}; "style" picks one of our parser's
# alternative spellings, chosen at generation time so rendering is deterministic.
# Intervals are (lo, hi) in samples, hi None for the unbounded forms.


def pred(var, op, c, flipped):
    return {"k": "pred", "var": var, "op": op, "c": c, "flipped": flipped}


def fmt_num(v):
    if v == int(v):
        return str(int(v))
    return repr(v)


def fmt_seconds(samples, period):
    return format((Decimal(samples) * Decimal(period)).normalize(), "f")


def fmt_interval(iv, period, style):
    lo, hi = iv
    sep = ":" if style else ","
    return f"[{fmt_seconds(lo, period)}{sep}{fmt_seconds(hi, period)}]"


def render(node, period, ours):
    """The formula text: `ours` picks the spelling variant for our parser, else RTAMT's
    canonical keywords. Every operand is parenthesised so no precedence rule matters."""
    k = node["k"]
    st = node.get("style", 0) if ours else 0

    def sub(n):
        return "(" + render(n, period, ours) + ")"

    if k == "pred":
        op = node["op"]
        if not ours and op == "!=":
            op = "!=="  # RTAMT spells not-equal `!==`
        c = fmt_num(node["c"])
        if node["flipped"]:
            return f"{c} {FLIP.get(op, op)} {node['var']}"
        return f"{node['var']} {op} {c}"
    if k == "not":
        return ("not ", "!")[st] + sub(node["a"])
    if k in ("and", "or", "implies"):
        word = {"and": ("and", "&"), "or": ("or", "|"), "implies": ("implies", "->")}[k][st]
        return f"{sub(node['a'])} {word} {sub(node['b'])}"
    if k in ("always", "eventually"):
        word = {"always": ("always", "G"), "eventually": ("eventually", "F")}[k][st % 2]
        iv = node["iv"]
        if iv[1] is None:
            return f"{word} {sub(node['a'])}"
        return f"{word}{fmt_interval(iv, period, st // 2)} {sub(node['a'])}"
    if k == "until":
        word = ("until", "U")[st % 2]
        iv = node["iv"]
        if iv[1] is None:
            return f"{sub(node['a'])} {word} {sub(node['b'])}"
        return f"{sub(node['a'])} {word}{fmt_interval(iv, period, st // 2)} {sub(node['b'])}"
    raise ValueError(k)


def variables(node, acc=None):
    acc = set() if acc is None else acc
    if node["k"] == "pred":
        acc.add(node["var"])
    for key in ("a", "b"):
        if key in node:
            variables(node[key], acc)
    return acc


def depth(node):
    return 1 + max((depth(node[key]) for key in ("a", "b") if key in node), default=0)


# ---------------------------------------------------------------------------------------
# Independent reference: the definitions, evaluated naively (no sliding windows, no
# recursion tricks), to make sure every fixture value is one we understand.


def reference(node, cols, n):
    k = node["k"]
    if k == "pred":
        x, c, op = cols[node["var"]], node["c"], node["op"]
        if op in (">=", ">"):
            return [v - c for v in x]
        if op in ("<=", "<"):
            return [c - v for v in x]
        if op == "==":
            return [-abs(v - c) for v in x]
        return [abs(v - c) for v in x]
    a = reference(node["a"], cols, n)
    if k == "not":
        return [-v for v in a]
    if k in ("and", "or", "implies"):
        b = reference(node["b"], cols, n)
        if k == "and":
            return [min(p, q) for p, q in zip(a, b)]
        if k == "or":
            return [max(p, q) for p, q in zip(a, b)]
        return [max(-p, q) for p, q in zip(a, b)]
    lo, hi = node["iv"]
    b = reference(node["b"], cols, n) if k == "until" else None
    out = []
    for i in range(n):
        last = n - 1 if hi is None else min(i + hi, n - 1)
        js = range(i + lo, last + 1)
        if k == "always":
            out.append(min((a[j] for j in js), default=INF))
        elif k == "eventually":
            out.append(max((a[j] for j in js), default=-INF))
        else:
            best = -INF
            for j in js:
                best = max(best, min([b[j]] + [a[t] for t in range(i, j)]))
            out.append(best)
    return out


# ---------------------------------------------------------------------------------------
# RTAMT driver.


def _spec(formula, period, names):
    spec = rtamt.StlDiscreteTimeSpecification()
    for name in names:
        spec.declare_var(name, "float")
    spec.spec = formula
    spec.parse()
    spec.set_sampling_period(float(period), "s", 0.1)
    return spec


def _evaluate_without_period_check(spec, dataset):
    """RTAMT's offline `evaluate`, step for step, minus the period-violation check that
    crashes on one-sample traces (see the module doc)."""
    interp = spec.offline_interpreter
    interp.set_ast(spec.ast)
    interp.set_variable_to_ast_from_dataset(dataset)
    interp.ast.offline_results["time"] = dataset["time"]
    rob = interp.visitAst(interp.ast, len(dataset["time"]))
    return list(rob[-1])


def rtamt_robustness(formula, period, cols):
    n = len(next(iter(cols.values())))
    names = sorted(cols)
    times = [i * float(period) for i in range(n)]

    def dataset():
        # fresh lists: RTAMT's timed operators extend their operand lists in place
        d = {"time": list(times)}
        d.update({name: list(cols[name]) for name in names})
        return d

    direct = _evaluate_without_period_check(_spec(formula, period, names), dataset())
    if n >= 2:
        spec = _spec(formula, period, names)
        out = spec.evaluate(dataset())
        if len(out) != n or [t for t, _ in out] != times:
            raise AssertionError(f"{formula}: RTAMT returned {len(out)} samples for {n}")
        if spec.sampling_violation_counter != 0:
            raise AssertionError(f"{formula}: RTAMT counted period violations")
        values = [v for _, v in out]
        if values != direct:
            raise AssertionError(f"{formula}: evaluate {values} != workaround {direct}")
    if len(direct) != n:
        raise AssertionError(f"{formula}: RTAMT returned {len(direct)} samples for {n}")
    return [float(v) for v in direct]


# ---------------------------------------------------------------------------------------
# Random generation.


class Gen:
    def __init__(self, seed):
        self.r = random.Random(seed)

    def const(self):
        if self.r.random() < 0.85:
            return self.r.randint(-GRID_K, GRID_K) * GRID_STEP
        return round(self.r.uniform(-1.5, 1.5), 3) or 0.0

    def length(self):
        u = self.r.random()
        if u < 0.15:
            return self.r.randint(1, 3)
        if u < 0.45:
            return self.r.randint(4, 12)
        return self.r.randint(13, 60)

    def signal(self, n):
        kind = self.r.choice(["grid", "grid", "walk", "walk", "flat", "dec3"])
        if kind == "grid":
            return [self.r.randint(-GRID_K, GRID_K) * GRID_STEP for _ in range(n)]
        if kind == "flat":
            v = self.r.randint(-GRID_K, GRID_K) * GRID_STEP
            # piecewise constant: long runs of equal values (ties inside every window)
            out, cur = [], v
            for _ in range(n):
                if self.r.random() < 0.15:
                    cur = self.r.randint(-GRID_K, GRID_K) * GRID_STEP
                out.append(cur)
            return out
        if kind == "walk":
            k = self.r.randint(-GRID_K, GRID_K)
            out = []
            for _ in range(n):
                k = max(-GRID_K, min(GRID_K, k + self.r.choice([-1, 0, 0, 1])))
                out.append(k * GRID_STEP)
            return out
        return [round(self.r.uniform(-1.5, 1.5), 3) or 0.0 for _ in range(n)]

    def interval(self, n, until):
        """(lo, hi) in samples, biased to windows at, past and far past the trace end."""
        r = self.r
        mode = r.choice(["short", "short", "mid", "beyond", "beyond", "far"])
        if mode == "short":
            lo = r.randint(0, 3)
            hi = lo + r.randint(0, 3)
        elif mode == "mid":
            lo = r.randint(0, max(0, n // 2))
            hi = lo + r.randint(0, max(0, n // 2))
        elif mode == "beyond":
            hi = n + r.randint(0, 15)
            lo = r.randint(0, hi) if r.random() < 0.7 else r.randint(min(n, hi), hi)
        else:
            hi = r.choice([100, 250, 1000]) if not until else r.randint(n, MAX_UNTIL_SAMPLES)
            lo = r.choice([0, 0, r.randint(0, n + 2)])
        if until:
            hi = min(hi, MAX_UNTIL_SAMPLES)
            lo = min(lo, hi)
        return (lo, hi)

    def pred(self, names):
        return pred(self.r.choice(names), self.r.choice(CMP_OPS), self.const(), self.r.random() < 0.3)

    def formula(self, d, names, n, kinds, unbounded_p):
        """A tree of height exactly d (a predicate has height 1)."""
        if d == 1:
            return self.pred(names)
        k = self.r.choice(kinds)
        style = self.r.randint(0, 3)
        high = self.formula(d - 1, names, n, kinds, unbounded_p)
        if k == "not":
            return {"k": k, "style": style % 2, "a": high}
        if k in ("always", "eventually"):
            iv = (0, None) if self.r.random() < unbounded_p else self.interval(n, False)
            return {"k": k, "style": style, "iv": iv, "a": high}
        low = self.formula(self.r.randint(1, d - 1), names, n, kinds, unbounded_p)
        a, b = (high, low) if self.r.random() < 0.5 else (low, high)
        if k == "until":
            iv = (0, None) if self.r.random() < unbounded_p else self.interval(n, True)
            return {"k": k, "style": style, "iv": iv, "a": a, "b": b}
        return {"k": k, "style": style % 2, "a": a, "b": b}


class LongGen(Gen):
    """Long traces (200-800 samples) with windows of 3-150 samples (until: 3-40), well
    inside the trace: many window slides, so evictions and ties in a sliding-window
    min/max (e.g. a monotone deque) are exercised far more than on the short traces."""

    def length(self):
        return self.r.randint(200, 800)

    def interval(self, n, until):
        lo = self.r.randint(0, 20)
        return (lo, lo + self.r.randint(3, 40 if until else 150))


BOOL = ["not", "and", "or", "implies"]
TEMPORAL = ["always", "eventually", "until"]


def random_cases(gen, prefix, count, depths, kinds, unbounded_p, top=None):
    cases = []
    for i in range(count):
        n = gen.length()
        period = gen.r.choice(PERIODS)
        names = ["x", "y"] if gen.r.random() < 0.4 else ["x"]
        d = gen.r.choice(depths)
        f = gen.formula(d, names, n, kinds, unbounded_p)
        if top is not None and d >= 2:
            # force the requested operator at the root (keeps every file on its topic)
            while f["k"] not in top:
                f = gen.formula(d, names, n, kinds, unbounded_p)
        cases.append(make_case(f"{prefix}-{i:03}", f, n, period, gen))
    return cases


def make_case(cid, f, n, period, gen, cols=None):
    names = sorted(variables(f))
    if cols is None:
        cols = {name: gen.signal(n) for name in names}
    return {"id": cid, "tree": f, "period": period, "cols": cols}


def edge_cases(gen):
    """Deterministic sweep of the boundary behaviour: every temporal operator, bounded
    and unbounded, on traces of length 1, 2, 3 and 7, with windows [0,0], [0,1], [1,1],
    [2,5] (starting past short traces) and [0,100] (far longer than any of them)."""
    cases = []
    windows = [(0, 0), (0, 1), (1, 1), (2, 5), (0, 100)]
    idx = 0
    for n in (1, 2, 3, 7):
        for k in TEMPORAL:
            for iv in windows + [(0, None)]:
                period = ["1", "0.5"][idx % 2]
                a = pred("x", [">=", "<", "==", ">", "<=", "!="][idx % 6], 0.25 * (idx % 3), idx % 4 == 0)
                if k == "until":
                    b = pred("x", ["<=", ">", "!=", "==", ">=", "<"][idx % 6], -0.25 * (idx % 3), False)
                    f = {"k": k, "style": idx % 4, "iv": iv, "a": a, "b": b}
                else:
                    f = {"k": k, "style": idx % 4, "iv": iv, "a": a}
                cases.append(make_case(f"edge-{idx:03}", f, n, period, gen))
                idx += 1
    for op in CMP_OPS:
        for flipped in (False, True):
            f = pred("x", op, 0.5, flipped)
            cols = {"x": [0.5, 0.25, 0.75, -0.5]}
            cases.append(make_case(f"edge-{idx:03}", f, 4, "1", gen, cols))
            idx += 1
    return cases


def check_coverage(cases):
    count = {}

    def bump(key):
        count[key] = count.get(key, 0) + 1

    def walk(node, n):
        k = node["k"]
        if k == "pred":
            bump("pred " + node["op"])
            if node["flipped"]:
                bump("pred flipped")
            return
        if "iv" in node:
            lo, hi = node["iv"]
            bump(f"{k} {'unbounded' if hi is None else 'bounded'}")
            if hi is not None and hi >= n:
                bump("window past trace end")
            if hi is not None and lo >= n:
                bump("window starts past trace end")
        else:
            bump(k)
        for key in ("a", "b"):
            if key in node:
                walk(node[key], n)

    for c in cases:
        n = len(next(iter(c["cols"].values())))
        walk(c["tree"], n)
        bump(f"depth {depth(c['tree'])}")
        bump(f"period {c['period']}")
        bump(f"{len(c['cols'])} variable(s)")
        if n == 1:
            bump("length 1")
    need = [f"pred {op}" for op in CMP_OPS] + ["pred flipped", "not", "and", "or", "implies"]
    need += [f"{k} {b}" for k in TEMPORAL for b in ("bounded", "unbounded")]
    need += ["window past trace end", "window starts past trace end", "length 1"]
    need += [f"depth {d}" for d in (2, 3, 4)] + ["period 1", "period 0.5", "period 0.1", "2 variable(s)"]
    missing = [key for key in need if count.get(key, 0) < 15]
    if missing:
        raise AssertionError(f"coverage too thin (< 15 occurrences): {missing}")
    return count


# Precedence probes: unparenthesised text, whose meaning depends on each parser's
# precedence and associativity rules. For `p op1 q op2 r` (and `pre p op q`) both
# groupings are evaluated by RTAMT on a trace where they differ, RTAMT's reading of the
# text is recorded, and it must be one of the two (and match the reference evaluator).
PREC_BINARY = [
    ("and", "and", None),
    ("or", "or", None),
    ("implies", "implies", None),
    ("until", "until", (0, None)),
    ("until02", "until[0,2]", (0, 2)),
]
PREC_PREFIX = [
    ("not", "not", None),
    ("always", "always", (0, None)),
    ("eventually", "eventually", (0, None)),
    ("always01", "always[0,1]", (0, 1)),
    ("eventually12", "eventually[1,2]", (1, 2)),
]


def _bin(kind, iv, a, b):
    if kind.startswith("until"):
        return {"k": "until", "iv": iv, "a": a, "b": b}
    return {"k": kind, "a": a, "b": b}


def _pre(kind, iv, a):
    if kind == "not":
        return {"k": "not", "a": a}
    return {"k": kind.rstrip("0123456789"), "iv": iv, "a": a}


def precedence_cases():
    r = random.Random(SEED + 2)
    p, q, z = (pred(v, ">", 0.0, False) for v in "xyz")
    text = {"x": "x > 0", "y": "y > 0", "z": "z > 0"}
    probes = []
    for k1, t1, iv1 in PREC_BINARY:
        for k2, t2, iv2 in PREC_BINARY:
            left = _bin(k2, iv2, _bin(k1, iv1, p, q), z)
            right = _bin(k1, iv1, p, _bin(k2, iv2, q, z))
            probes.append((f"prec-{k1}-{k2}", f"{text['x']} {t1} {text['y']} {t2} {text['z']}", left, right))
    for kp, tp, ivp in PREC_PREFIX:
        for k2, t2, iv2 in PREC_BINARY:
            left = _bin(k2, iv2, _pre(kp, ivp, p), q)
            right = _pre(kp, ivp, _bin(k2, iv2, p, q))
            probes.append((f"prec-{kp}-{k2}", f"{tp} {text['x']} {t2} {text['y']}", left, right))
    cases = []
    for cid, src, left, right in probes:
        names = sorted(variables(left))
        for _attempt in range(400):
            n = r.randint(2, 6)
            cols = {v: [r.randint(-4, 4) * GRID_STEP for _ in range(n)] for v in names}
            rob_l = rtamt_robustness(render(left, "1", False), "1", cols)
            rob_r = rtamt_robustness(render(right, "1", False), "1", cols)
            if rob_l != rob_r:
                break
        rob = rtamt_robustness(src, "1", cols)
        if rob_l == rob_r:
            reads_as = None  # the groupings are equivalent (associativity, or a -> (b or c))
        elif rob == rob_l:
            reads_as = "left"
        elif rob == rob_r:
            reads_as = "right"
        else:
            raise AssertionError(f"{cid}: RTAMT reads `{src}` as neither grouping")
        tree = right if reads_as == "right" else left
        cases.append(
            {
                "id": cid,
                "tree": tree,
                "text": src,
                "period": "1",
                "cols": cols,
                "groupings": {
                    "left": render(left, "1", False),
                    "right": render(right, "1", False),
                },
                "grouping_robustness": {
                    "left": [encode(v) for v in rob_l],
                    "right": [encode(v) for v in rob_r],
                },
                "rtamt_reads_as": reads_as,
            }
        )
    return cases


def encode(v):
    if v == INF:
        return "inf"
    if v == -INF:
        return "-inf"
    return v


def automaton_cases(seed, count):
    """The shapes the phase automaton compiles (issue 21; docs/STL.md, the fragment table),
    over `x` and `y`, on traces that visit the formula's boxes often, so that both
    satisfied and violated cases occur: a sequence F(A & F B), an until !C U A, a patrol
    G F A, a response G(A -> F B) and a disjunctive keep-out G !(A | B), each beside a goal.
    Intervals in samples, short (RTAMT's until is slow in Python)."""
    r = random.Random(seed)

    def box():
        def axis(var):
            lo = r.randint(-6, 4) * GRID_STEP
            hi = lo + r.randint(1, 3) * GRID_STEP
            ops = (r.choice([">=", ">"]), r.choice(["<=", "<"]))
            return {"k": "and", "a": pred(var, ops[0], lo, False), "b": pred(var, ops[1], hi, False)}

        return {"k": "and", "a": axis("x"), "b": axis("y")}

    def iv():
        lo = r.randint(0, 3)
        return (lo, lo + r.randint(1, 5))

    def f(kind, iv_, a):
        return {"k": kind, "iv": iv_, "a": a}

    shapes = ["sequence", "until", "patrol", "response", "keep-out"]
    cases = []
    for i in range(count):
        shape = shapes[i % len(shapes)]
        boxes = [box() for _ in range(3)]
        a, b, c = boxes
        if shape == "sequence":
            tree = f("eventually", iv(), {"k": "and", "a": a, "b": f("eventually", iv(), b)})
        elif shape == "until":
            tree = {"k": "until", "iv": iv(), "a": {"k": "not", "a": c}, "b": a}
        elif shape == "patrol":
            tree = f("always", iv(), f("eventually", iv(), a))
        elif shape == "response":
            tree = f("always", iv(), {"k": "implies", "a": a, "b": f("eventually", iv(), b)})
        else:
            tree = f("always", iv(), {"k": "not", "a": {"k": "or", "a": a, "b": c}})
        tree = {"k": "and", "a": tree, "b": f("eventually", iv(), b)}
        n = r.randint(12, 30)
        period = r.choice(["1", "0.5"])
        xs, ys = [], []
        for _ in range(n):
            if r.random() < 0.45:
                bx = r.choice(boxes)
                lo = [bx["a"]["a"]["c"], bx["b"]["a"]["c"]]
                hi = [bx["a"]["b"]["c"], bx["b"]["b"]["c"]]
                # on the lattice, edges included: strict bounds and ties get exercised
                xs.append(r.choice([lo[0], hi[0], round(r.uniform(lo[0], hi[0]), 3)]))
                ys.append(r.choice([lo[1], hi[1], round(r.uniform(lo[1], hi[1]), 3)]))
            else:
                xs.append(r.randint(-GRID_K, GRID_K) * GRID_STEP)
                ys.append(r.randint(-GRID_K, GRID_K) * GRID_STEP)
        cases.append({"id": f"auto-{shape}-{i:03}", "tree": tree, "period": period, "cols": {"x": xs, "y": ys}})
    return cases


def build():
    gen = Gen(SEED)
    groups = {
        "boolean": random_cases(gen, "bool", 70, [1, 2, 2, 3], BOOL, 0.0),
        "bounded": random_cases(gen, "bnd", 110, [2, 3, 3, 4], BOOL + TEMPORAL * 2, 0.0, TEMPORAL),
        "unbounded": random_cases(gen, "unb", 60, [2, 3, 4], BOOL + TEMPORAL * 2, 1.0, TEMPORAL),
        "mixed": random_cases(gen, "mix", 110, [2, 3, 4, 4], BOOL + TEMPORAL, 0.3),
        "edge": edge_cases(gen),
        # own generator stream, so adding this group left the other files unchanged
        "long": random_cases(LongGen(SEED + 1), "long", 24, [2, 3, 3], BOOL + TEMPORAL * 2, 0.2),
        "precedence": precedence_cases(),
        # own generator stream, so adding this group left the other files unchanged
        "automaton": automaton_cases(SEED + 2, 60),
    }
    all_cases = [c for cs in groups.values() for c in cs]
    coverage = check_coverage(all_cases)
    files = {}
    for name, cases in groups.items():
        out = []
        for c in cases:
            n = len(next(iter(c["cols"].values())))
            # precedence probes keep their unparenthesised text on both sides
            rt_formula = c.get("text") or render(c["tree"], c["period"], ours=False)
            ours = c.get("text") or render(c["tree"], c["period"], ours=True)
            rob = rtamt_robustness(rt_formula, c["period"], c["cols"])
            ref = reference(c["tree"], c["cols"], n)
            bad = [i for i in range(n) if not same(rob[i], ref[i])]
            if bad:
                i = bad[0]
                raise AssertionError(
                    f"{c['id']}: RTAMT disagrees with the definition at index {i}: "
                    f"{rob[i]} vs {ref[i]} for {rt_formula}"
                )
            case = {
                "id": c["id"],
                "formula": ours,
                "rtamt_formula": rt_formula,
                "period": float(c["period"]),
                "signals": c["cols"],
                "robustness": [encode(v) for v in rob],
            }
            for key in ("groupings", "grouping_robustness", "rtamt_reads_as"):
                if key in c:
                    case[key] = c[key]
            out.append(case)
        doc = {
            "generator": "scripts/rtamt_fixtures.py",
            "rtamt": rtamt_venv.RTAMT_VERSION,
            "seed": SEED,
            "how": "rtamt.StlDiscreteTimeSpecification() (Semantics.STANDARD, offline, "
            "discrete time), set_sampling_period(period, 's'), evaluate({'time': i*period, "
            "signals}); robustness has one entry per sample, +-inf as strings",
            "cases": out,
        }
        files[f"{name}.json"] = json.dumps(doc, indent=None, separators=(",", ":")) + "\n"
    return files, coverage, len(all_cases)


def same(p, q):
    if math.isinf(p) or math.isinf(q):
        return p == q
    return abs(p - q) <= 1e-12


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="fail if the committed fixtures differ")
    args = ap.parse_args()
    files, coverage, total = build()
    for key in sorted(coverage):
        print(f"{coverage[key]:5}  {key}")
    print(f"{total} cases, {sum(len(t) for t in files.values())} bytes")
    if args.check:
        stale = [
            name
            for name, text in files.items()
            if not os.path.exists(os.path.join(OUT_DIR, name))
            or open(os.path.join(OUT_DIR, name)).read() != text
        ]
        if stale:
            sys.exit(f"fixtures out of date: {stale}; rerun python3 scripts/rtamt_fixtures.py")
        print("fixtures up to date")
        return
    os.makedirs(OUT_DIR, exist_ok=True)
    for name, text in files.items():
        with open(os.path.join(OUT_DIR, name), "w") as fh:
            fh.write(text)
    print(f"wrote {len(files)} files to {OUT_DIR}")


if __name__ == "__main__":
    main()
