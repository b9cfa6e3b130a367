#!/usr/bin/env bash
# Whole-process time of the commands of issue 18's table, as a user runs them (the release
# binary, a fresh process per run, output to a file or /dev/null), with the PyAMG and RTAMT
# figures measured in the same run and the ratios.
#
#   bash benches/cli.sh [RUNS]        RUNS per command (default 5); prints Markdown
#
# Inputs, generated under target/bench-cli/ (deterministic):
#   - scenario1024.toml: 1024 x 1024 cells (x, y in [0, 1], cell 2^-10), one goal box, 37
#     keep-out boxes (a 6 x 6 lattice and one long wall);
#   - trace1e6.csv: `time,x`, 10^6 samples of the AR(1) walk of benches/stl.rs and
#     benches/rtamt_baseline.py (SplitMix64, seed 0x5EED, period 1 s), x written with 17
#     significant digits (Python's repr), 27 MB;
#   - automaton6.toml: a three-step sequence and a keep-out box on 80 x 80 cells, 6 phases
#     (issue 21's target: compile and solve in <= 50 ms whole process);
#   - the formulas of benches/stl.rs: `(x<0.5) and (x>-0.5)` and
#     `G[0,1000]((x>0.5) -> F[0,100](x<0.0))`.
# Ours: median (and min) wall time and CPU time (user + sys of the process) over RUNS.
# PyAMG: benches/laplace_baseline.py on the same mask (taken from `solve --format npy`),
# Ruge-Stuben setup + CG solve to 1e-8 in-process, best of 3 (no Python start-up, no file
# output: the ratio flatters PyAMG). Needs target/venv-bench (numpy, scipy, pyamg of
# benches/requirements-bench.txt; created on first use). RTAMT: benches/rtamt_baseline.py
# (its own venv .venv-rtamt), offline `evaluate`, µs per sample on 10^5 samples, best of 3;
# our per-sample figure is the whole process with --all --json divided by 10^6.
# Set SKIP_BASELINES=1 to time only ours, HCLBF_BIN=PATH to time another build (the
# ours table is then that build).
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${1:-5}"
bin="${HCLBF_BIN:-$PWD/target/release/hclbf}"
[ -x "$bin" ] || cargo build --release
dir=target/bench-cli
mkdir -p "$dir"

# --- inputs ---------------------------------------------------------------------------
python3 - "$dir" <<'EOF'
import os, sys
d = sys.argv[1]
boxes = []
for a in range(6):
    for b in range(6):
        x0, y0 = 0.12 + a * 0.14, 0.12 + b * 0.14
        boxes.append((x0, x0 + 0.06, y0, y0 + 0.06))
boxes.append((0.05, 0.95, 0.955, 0.97))  # a wall along the top
assert len(boxes) == 37
terms = ["F[0,30](x >= 0.90 & x <= 0.96 & y >= 0.02 & y <= 0.08)"]
terms += [f"G[0,30] !(x >= {a:.3f} & x <= {b:.3f} & y >= {c:.3f} & y <= {e:.3f})" for a, b, c, e in boxes]
with open(os.path.join(d, "scenario1024.toml"), "w") as f:
    f.write('name = "bench1024"\n\n[workspace]\nx = [0.0, 1.0]\ny = [0.0, 1.0]\ncell = 0.0009765625\n\n')
    f.write('[spec]\nformula = """\n' + "\n& ".join(terms) + '\n"""\n\n[[start]]\nx = 0.05\ny = 0.05\n')
# Issue 21's automaton: a three-step sequence beside a keep-out box, 3 goals x 2 stretches
# = 6 phases on 80 x 80 cells.
with open(os.path.join(d, "automaton6.toml"), "w") as f:
    f.write('name = "automaton6"\n\n[workspace]\nx = [-0.40, 0.40]\ny = [-0.40, 0.40]\ncell = 0.01\n\n')
    f.write('[spec]\nformula = """\n'
            'F[0,15]((x >= -0.30 & x <= -0.20 & y >= 0.20 & y <= 0.30) & F[0,20]((x >= 0.20 & x <= 0.30 & y >= -0.30 & y <= -0.20) & F[0,20](x >= 0.20 & x <= 0.30 & y >= 0.20 & y <= 0.30)))\n'
            '& G[0,50] !(x >= -0.08 & x <= 0.08 & y >= -0.08 & y <= 0.08)\n"""\n\n[[start]]\nx = -0.30\ny = -0.30\n')
csv = os.path.join(d, "trace1e6.csv")
if not os.path.exists(csv):
    SEED, MASK = 0x5EED, (1 << 64) - 1
    state, x, out = SEED, 0.0, ["time,x"]
    for k in range(1_000_000):
        state = (state + 0x9E3779B97F4A7C15) & MASK
        z = state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        z ^= z >> 31
        u = (z >> 11) * (1.0 / (1 << 53)) * 2.0 - 1.0
        x = 0.99 * x + 0.1 * u
        out.append(f"{k},{x!r}")
    with open(csv + ".tmp", "w") as f:
        f.write("\n".join(out) + "\n")
    os.replace(csv + ".tmp", csv)
EOF

# --- ours -----------------------------------------------------------------------------
simple='(x<0.5) and (x>-0.5)'
nested='G[0,1000]((x>0.5) -> F[0,100](x<0.0))'
sc="$dir/scenario1024.toml"
tr="$dir/trace1e6.csv"
python3 - "$runs" "$bin" "$dir" "$sc" "$tr" "$simple" "$nested" <<'EOF' | tee "$dir/ours.tsv"
import os, resource, statistics, subprocess, sys, time
runs, bin, d, sc, tr, simple, nested = sys.argv[1:]
runs = int(runs)
cases = [
    ("solve", "solve 1024², no output", [bin, "solve", sc]),
    ("solve-json", "solve 1024², --out f.json", [bin, "solve", sc, "--out", f"{d}/f.json"]),
    ("solve-npy", "solve 1024², --format npy", [bin, "solve", sc, "--out", f"{d}/f.npy", "--format", "npy"]),
    ("rob", "robustness 10⁶, simple", [bin, "robustness", "--formula", simple, "--trace", tr]),
    ("rob-all", "robustness 10⁶, simple, --all", [bin, "robustness", "--formula", simple, "--trace", tr, "--all"]),
    ("rob-all-json", "robustness 10⁶, simple, --all --json", [bin, "robustness", "--formula", simple, "--trace", tr, "--all", "--json"]),
    ("rob-nested-all-json", "robustness 10⁶, G/F, --all --json", [bin, "robustness", "--formula", nested, "--trace", tr, "--all", "--json"]),
    ("automaton", "solve a 6-phase automaton, 80², no output", [bin, "solve", f"{d}/automaton6.toml"]),
    ("certify", "certify examples/tabletop.toml", [bin, "certify", "examples/tabletop.toml", "--out", f"{d}/reports", "--counterexamples", f"{d}/cx"]),
]
for key, label, cmd in cases:
    walls, cpus = [], []
    for _ in range(runs):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        r = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        walls.append(time.perf_counter() - t0)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
        if r.returncode not in (0, 1):
            sys.exit(f"{label}: exit {r.returncode}: {r.stderr.decode()}")
    print(f"{key}\t{label}\t{statistics.median(walls):.4f}\t{min(walls):.4f}\t{statistics.median(cpus):.4f}", flush=True)
EOF

# --- baselines ------------------------------------------------------------------------
if [ "${SKIP_BASELINES:-0}" != 1 ]; then
  venv=target/venv-bench
  if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --disable-pip-version-check -r benches/requirements-bench.txt
  fi
  # The mask of the solved phase, in laplace_baseline.py's grid format.
  "$bin" solve "$sc" --out "$dir/m.npy" --format npy >/dev/null
  mkdir -p target/laplace-grids
  "$venv/bin/python" - "$dir/m.kinds.npy" target/laplace-grids/cli1024.txt <<'EOF'
import sys
import numpy as np
k = np.load(sys.argv[1])
ny, nx = k.shape
with open(sys.argv[2], "w") as f:
    f.write(f"{nx} {ny}\n")
    for j in range(ny):
        f.write("".join(".G#"[c] for c in k[j]) + "\n")
EOF
  "$venv/bin/python" benches/laplace_baseline.py cli1024 | tee "$dir/pyamg.txt"
  python3 benches/rtamt_baseline.py --json "$dir/rtamt.json" --repeat 3 | tee "$dir/rtamt.txt"
fi

# --- table ----------------------------------------------------------------------------
python3 - "$dir" "$runs" <<'EOF'
import datetime, json, os, re, subprocess, sys
d, runs = sys.argv[1], sys.argv[2]
ours = {}
for line in open(os.path.join(d, "ours.tsv")):
    key, label, med, lo, cpu = line.rstrip("\n").split("\t")
    ours[key] = (label, float(med), float(lo), float(cpu))
pyamg = rtamt = None
if os.path.exists(os.path.join(d, "pyamg.txt")):
    m = re.search(r"pyamg-rs\s+time=\s*([\d.]+) ms\s+cpu=\s*([\d.]+) ms", open(os.path.join(d, "pyamg.txt")).read())
    pyamg = (float(m.group(1)) / 1e3, float(m.group(2)) / 1e3) if m else None
if os.path.exists(os.path.join(d, "rtamt.json")):
    rtamt = json.load(open(os.path.join(d, "rtamt.json")))
def us_per_sample(seconds):
    return seconds / 1e6 * 1e6  # seconds for 10^6 samples -> µs per sample
model = next(l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name"))
print()
print(f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC, {subprocess.check_output(['nproc']).decode().strip()} cores, {model}, "
      f"load average {' '.join(open('/proc/loadavg').read().split()[:3])} (at the end), {runs} runs each")
print()
print("| command (whole process) | median wall (s) | min wall (s) | median CPU (s) | baseline | ratio (baseline / ours, wall) |")
print("| --- | ---: | ---: | ---: | --- | ---: |")
for key, (label, med, lo, cpu) in ours.items():
    base, ratio = "", ""
    if key.startswith("solve") and pyamg:
        base = f"PyAMG setup + solve {pyamg[0]:.3f} s (CPU {pyamg[1]:.3f} s)"
        ratio = f"{pyamg[0] / med:.1f}×"
    if key == "rob-all-json" and rtamt:
        base = f"RTAMT {rtamt['and']:.2f} µs/sample"
        ratio = f"{rtamt['and'] / us_per_sample(med):.0f}×"
    if key == "rob-nested-all-json" and rtamt:
        base = f"RTAMT {rtamt['always_implies_eventually']:.2f} µs/sample"
        ratio = f"{rtamt['always_implies_eventually'] / us_per_sample(med):.0f}×"
    print(f"| {label} | {med:.3f} | {lo:.3f} | {cpu:.3f} | {base} | {ratio} |")
EOF
