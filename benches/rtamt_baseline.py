#!/usr/bin/env python3
"""Time RTAMT 0.4.10's offline discrete-time robustness on the benches/stl.rs formulas.

Usage: python3 benches/rtamt_baseline.py [--json OUT] [--repeat R]

Runs inside the pinned venv `.venv-rtamt` (created on first use, see
scripts/rtamt_venv.py). The trace is the AR(1) walk of `ar1_trace` in benches/stl.rs,
reproduced bit for bit (SplitMix64, seed 0x5EED, same f64 operations), period 1 s.

Prints microseconds per sample for each formula (best of R runs, default 3) and, with
--json, writes {name: us_per_sample} for benches/compare_stl.sh.

Trace lengths: RTAMT's offline `always`/`eventually` cost O(b) per sample (a slice min
per output) and its bounded `until` O(b^2) per sample (a nested Python loop over the
window), independently of the trace length, so per-sample times from shorter traces
stand for the 10^6-sample ones of the Rust bench: 10^5 samples for the first two
formulas, 40 for `U[0,1000]` (which costs ~70 ms per sample).
"""

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "scripts"))
import rtamt_venv  # noqa: E402

rtamt_venv.ensure()

import rtamt  # noqa: E402

SEED = 0x5EED
MASK = (1 << 64) - 1

# (name, RTAMT formula, samples timed); names and formulas match benches/stl.rs HEADLINE.
FORMULAS = [
    ("and", "(x<0.5) and (x>-0.5)", 100_000),
    ("always_implies_eventually", "always[0,1000]((x>0.5) -> eventually[0,100](x<0.0))", 100_000),
    ("until", "(x<0.5) until[0,1000] (x<0.0)", 40),
]


def ar1_trace(n):
    state, x, xs = SEED, 0.0, []
    for _ in range(n):
        state = (state + 0x9E3779B97F4A7C15) & MASK
        z = state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        z ^= z >> 31
        u = (z >> 11) * (1.0 / (1 << 53)) * 2.0 - 1.0
        x = 0.99 * x + 0.1 * u
        xs.append(x)
    return xs


def time_formula(src, n, repeat):
    xs = ar1_trace(n)
    best = float("inf")
    for _ in range(repeat):
        spec = rtamt.StlDiscreteTimeSpecification()
        spec.declare_var("x", "float")
        spec.spec = src
        spec.parse()
        spec.set_sampling_period(1, "s")
        dataset = {"time": list(range(n)), "x": list(xs)}
        t0 = time.perf_counter()
        out = spec.evaluate(dataset)
        best = min(best, time.perf_counter() - t0)
        assert len(out) == n
    return best / n * 1e6


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", help="write {name: us_per_sample} here")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    results = {}
    print(f"{'formula':<28} {'samples':>8} {'us/sample':>12}")
    for name, src, n in FORMULAS:
        us = time_formula(src, n, args.repeat)
        results[name] = us
        print(f"{name:<28} {n:>8} {us:>12.3f}   {src}", flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=1)


if __name__ == "__main__":
    main()
