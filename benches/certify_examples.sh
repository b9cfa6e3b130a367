#!/usr/bin/env bash
# Whole-process time of `hclbf certify` on every shipped example, as a user runs it (the
# release binary, a fresh report folder, no learned policy), best of N runs (default 3), wall
# time and CPU time (user + system: on a loaded machine the wall time is inflated, the CPU
# time much less so; with rayon the CPU time exceeds the wall time on an idle machine).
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
echo "| example | verdict | best of $runs wall (s) | CPU of that run (s) | all runs wall (s) |"
echo "| --- | --- | ---: | ---: | --- |"
for f in examples/*.toml; do
  times=()
  cpus=()
  verdict=""
  for _ in $(seq "$runs"); do
    # The whole output to a file (a pipe into `head` would end the process early by SIGPIPE).
    /usr/bin/time -f "%e %U %S" -o "$out/time" "$bin" certify "$f" --out "$out/r" \
      --counterexamples "$out/cx" > "$out/stdout" 2>/dev/null || true
    verdict=$(head -n 1 "$out/stdout" | awk '{print $2}')
    read -r wall user sys < <(tail -n 1 "$out/time")
    times+=("$wall")
    cpus+=("$(echo "$user + $sys" | bc -l)")
  done
  best_i=0
  for i in "${!times[@]}"; do
    if (( $(echo "${times[$i]} < ${times[$best_i]}" | bc -l) )); then best_i=$i; fi
  done
  printf '| %s | %s | %.2f | %.2f | %s |\n' "$(basename "$f")" "$verdict" "${times[$best_i]}" "${cpus[$best_i]}" "$(printf '%.2f ' "${times[@]}")"
done
