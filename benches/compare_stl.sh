#!/usr/bin/env bash
# Ours vs RTAMT 0.4.10 on the three headline formulas of benches/stl.rs.
#
# Usage: bash benches/compare_stl.sh
#
# 1. `cargo bench --bench stl -- stl_1e6` (10^6 samples per formula; criterion writes its
#    mean per evaluation to target/criterion/stl_1e6/<name>/new/estimates.json);
# 2. `python3 benches/rtamt_baseline.py` (creates the pinned venv .venv-rtamt on first use);
# 3. prints µs/sample for both and the speed-up RTAMT / ours, plus the machine facts that
#    benches/README.md records.
set -euo pipefail
cd "$(dirname "$0")/.."

cargo bench --bench stl -- stl_1e6
python3 benches/rtamt_baseline.py --json target/rtamt_baseline.json

python3 - <<'EOF'
import json, os, subprocess, datetime

N = 1_000_000  # samples per evaluation in benches/stl.rs
rtamt = json.load(open("target/rtamt_baseline.json"))
print()
print(f"date: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M UTC}")
print(f"nproc: {subprocess.check_output(['nproc']).decode().strip()}")
model = next(l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name"))
print(f"cpu: {model}")
print(f"load average (1, 5, 15 min): {open('/proc/loadavg').read().split()[:3]}")
print()
print("| formula | ours µs/sample | RTAMT µs/sample | RTAMT / ours |")
print("|---|---:|---:|---:|")
for name in ["and", "always_implies_eventually", "until"]:
    est = json.load(open(os.path.join("target/criterion/stl_1e6", name, "new/estimates.json")))
    ours = est["mean"]["point_estimate"] / N / 1000.0  # ns per evaluation -> µs per sample
    print(f"| `{name}` | {ours:.4f} | {rtamt[name]:.3f} | {rtamt[name] / ours:,.0f}× |")
EOF
