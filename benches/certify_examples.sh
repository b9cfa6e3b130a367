#!/usr/bin/env bash
# Whole-process time of `hclbf certify` on every shipped example, as a user runs it (the
# release binary, a fresh report folder, no learned policy), best of N runs (default 3).
# Target (issue 17): <= 2 s each. Prints a Markdown table for benches/README.md.
# Usage: bash benches/certify_examples.sh [N]
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${1:-3}"
bin=target/release/hclbf
[ -x "$bin" ] || cargo build --release -p hclbf-cli
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), load $(cut -d' ' -f1 /proc/loadavg), $(date -u +%Y-%m-%dT%H:%MZ)"
echo
echo "| example | verdict | best of $runs (s) | all runs (s) |"
echo "| --- | --- | ---: | --- |"
for f in examples/*.toml; do
  times=()
  verdict=""
  for _ in $(seq "$runs"); do
    t0=$(date +%s.%N)
    line=$("$bin" certify "$f" --out "$out/r" --counterexamples "$out/cx" 2>/dev/null | head -n 1 || true)
    t1=$(date +%s.%N)
    verdict=$(echo "$line" | awk '{print $2}')
    times+=("$(echo "$t1 - $t0" | bc -l)")
  done
  best=$(printf '%s\n' "${times[@]}" | sort -g | head -n 1)
  printf '| %s | %s | %.2f | %s |\n' "$(basename "$f")" "$verdict" "$best" "$(printf '%.2f ' "${times[@]}")"
done
