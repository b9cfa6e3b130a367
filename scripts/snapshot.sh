#!/usr/bin/env bash
# Bit-for-bit snapshot of what an `hclbf` binary computes from the repository's committed
# inputs, to show that a refactor changes no result.
#
#   scripts/snapshot.sh BIN OUTDIR        run from the repository root
#   scripts/snapshot.sh --compare A B     compare two snapshot folders
#
# The first form runs a fixed, deterministic list of `BIN` commands (audit, solve, plot,
# simulate, replay of every simulated run, prove, certify, replay of every counterexample
# and robosuite episode, robustness, train-policy, input errors, --help) and writes, under OUTDIR,
# one `<section>/<name>.txt` per command (the command line, its exit code, its stdout and
# its stderr) and, under `<section>/<name>/`, every file the command wrote (reports,
# pictures, counterexamples, trajectories, fields, prover output). Exit codes of `BIN` are
# data, not failures. What legitimately varies between runs is normalised afterwards, in
# text files only (PNG and NPY files are left byte for byte as written):
#   - the absolute OUTDIR, the binary's path and the repository root -> @OUT@, @BIN@, @REPO@
#     (and the binary always runs with argv[0] = `hclbf`, which clap prints in usage lines)
#   - wall-clock times: JSON `"seconds": <number>` -> `"seconds": "@SECONDS@"`; the
#     `…, N boxes, X.XX s` figure of certify, `prove`'s `(… X.XX s)` / `depth N, X.XX s;`,
#     train-policy's `in X.X s;` -> `@SECONDS@`
# Two runs of the same binary must give identical OUTDIRs (`--compare` or `diff -r`); two
# binaries that compute the same give identical OUTDIRs.
#
# Determinism: the prover searches in parallel (rayon) and stops at its first
# counterexample, so with several threads the box counts of a refuted claim depend on
# scheduling. The snapshot therefore runs every command with RAYON_NUM_THREADS=1 (override
# with SNAPSHOT_RAYON_THREADS) and gets its speed from running SNAPSHOT_JOBS (default 2)
# commands at a time instead. Each command is limited to SNAPSHOT_TIMEOUT seconds
# (default 900; exit code 124 is then recorded). Needs bash >= 4.3, python3, coreutils.
# Per-section timing goes to stderr. Exit status: 0 when the snapshot was written (whatever
# the commands' exit codes), 2 on a usage error.

set -u

usage() {
    sed -n '5,6p' "$0" | sed 's/^# \{0,3\}//' >&2
    exit 2
}

# ---------------------------------------------------------------------------------------
# --compare A B
# ---------------------------------------------------------------------------------------
compare() {
    local a=$1 b=$2
    [ -d "$a" ] || { echo "snapshot: --compare: $a is not a folder" >&2; exit 2; }
    [ -d "$b" ] || { echo "snapshot: --compare: $b is not a folder" >&2; exit 2; }
    local tmp
    tmp=$(mktemp -d) || exit 2
    # shellcheck disable=SC2064
    trap "rm -rf '$tmp'" EXIT
    (cd "$a" && find . -mindepth 1 \( -type f -printf 'f %P\n' \) -o \( -type d -printf 'd %P/\n' \) -o -printf 'o %P\n' | LC_ALL=C sort) >"$tmp/a"
    (cd "$b" && find . -mindepth 1 \( -type f -printf 'f %P\n' \) -o \( -type d -printf 'd %P/\n' \) -o -printf 'o %P\n' | LC_ALL=C sort) >"$tmp/b"
    LC_ALL=C comm -23 "$tmp/a" "$tmp/b" | cut -c3- >"$tmp/only_a"
    LC_ALL=C comm -13 "$tmp/a" "$tmp/b" | cut -c3- >"$tmp/only_b"
    LC_ALL=C comm -12 "$tmp/a" "$tmp/b" | sed -n 's/^f //p' >"$tmp/common"
    : >"$tmp/same"
    : >"$tmp/diff"
    while IFS= read -r f; do
        if cmp -s "$a/$f" "$b/$f"; then echo "$f" >>"$tmp/same"; else echo "$f" >>"$tmp/diff"; fi
    done <"$tmp/common"
    local nsame ndiff nonlya nonlyb
    nsame=$(wc -l <"$tmp/same")
    ndiff=$(wc -l <"$tmp/diff")
    nonlya=$(wc -l <"$tmp/only_a")
    nonlyb=$(wc -l <"$tmp/only_b")
    echo "snapshot compare: $a vs $b"
    echo "  files identical:  $nsame"
    echo "  files differing:  $ndiff"
    echo "  only in $a: $nonlya"
    echo "  only in $b: $nonlyb"
    if [ "$ndiff" -gt 0 ]; then
        echo "differing files:"
        head -n 40 "$tmp/diff" | sed 's/^/  /'
        [ "$ndiff" -gt 40 ] && echo "  … and $((ndiff - 40)) more"
        # The first lines of the first few text differences, to see what kind they are.
        local shown=0 f
        while IFS= read -r f && [ "$shown" -lt 3 ]; do
            case "$f" in *.png | *.npy | *.safetensors) continue ;; esac
            echo "--- diff $f (first 12 lines)"
            diff "$a/$f" "$b/$f" | head -n 12 | cut -c1-200
            shown=$((shown + 1))
        done <"$tmp/diff"
    fi
    if [ "$nonlya" -gt 0 ]; then
        echo "only in $a:"
        head -n 20 "$tmp/only_a" | sed 's/^/  /'
        [ "$nonlya" -gt 20 ] && echo "  … and $((nonlya - 20)) more"
    fi
    if [ "$nonlyb" -gt 0 ]; then
        echo "only in $b:"
        head -n 20 "$tmp/only_b" | sed 's/^/  /'
        [ "$nonlyb" -gt 20 ] && echo "  … and $((nonlyb - 20)) more"
    fi
    if [ "$ndiff" -eq 0 ] && [ "$nonlya" -eq 0 ] && [ "$nonlyb" -eq 0 ]; then
        echo "IDENTICAL"
        exit 0
    fi
    echo "DIFFERENT"
    exit 1
}

[ $# -ge 1 ] || usage
if [ "$1" = "--compare" ]; then
    [ $# -eq 3 ] || usage
    compare "$2" "$3"
fi
case "$1" in -h | --help) usage ;; esac
[ $# -eq 2 ] || usage

# ---------------------------------------------------------------------------------------
# Snapshot
# ---------------------------------------------------------------------------------------
[ -x "$1" ] && [ -f "$1" ] || { echo "snapshot: $1 is not an executable file" >&2; exit 2; }
[ -f examples/tabletop.toml ] && [ -d tests/robosuite/episodes ] && [ -d counterexamples ] || {
    echo "snapshot: run from the repository root (examples/, counterexamples/, tests/robosuite/episodes/ not found here)" >&2
    exit 2
}
command -v python3 >/dev/null || { echo "snapshot: python3 is needed" >&2; exit 2; }
if [ -e "$2" ] && [ -n "$(ls -A "$2" 2>/dev/null)" ]; then
    echo "snapshot: $2 exists and is not empty; give a new folder" >&2
    exit 2
fi
mkdir -p "$2" || exit 2
BIN=$(cd "$(dirname "$1")" && pwd -P)/$(basename "$1")
OUT=$(cd "$2" && pwd -P)
REPO=$(pwd -P)
JOBS=${SNAPSHOT_JOBS:-2}
TIMEOUT=${SNAPSHOT_TIMEOUT:-900}

# On an interrupt, stop the commands still running (this script's own jobs only).
trap 'kill $(jobs -p) 2>/dev/null; exit 130' INT TERM

export LC_ALL=C TZ=UTC
export RAYON_NUM_THREADS=${SNAPSHOT_RAYON_THREADS:-1}
unset RUST_BACKTRACE RUST_LIB_BACKTRACE RUST_LOG HCLBF_GATE_DIR HCLBF_EPISODES HCLBF_COUNTEREXAMPLES

now() { echo "${EPOCHREALTIME:-$(date +%s.%N)}"; }
T0=$(now)
SECTION=""
SECTION_T=$T0
SECTION_N=0
TOTAL_N=0

# Waits for the running commands, then prints the finished section's time.
end_section() {
    wait
    if [ -n "$SECTION" ]; then
        awk -v a="$SECTION_T" -v b="$(now)" -v s="$SECTION" -v n="$SECTION_N" \
            'BEGIN { printf "snapshot: %-22s %4d commands %8.1f s\n", s, n, b - a }' >&2
    fi
}

section() {
    end_section
    SECTION=$1
    SECTION_T=$(now)
    SECTION_N=0
    mkdir -p "$OUT/$SECTION"
}

# run NAME ARGS…: runs BIN ARGS… in the background (at most JOBS at a time) and writes
# $OUT/$SECTION/NAME.txt: the command, its exit code, its stdout and its stderr.
run() {
    local name=$1
    shift
    while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do wait -n; done
    SECTION_N=$((SECTION_N + 1))
    TOTAL_N=$((TOTAL_N + 1))
    local rec="$OUT/$SECTION/$name.txt"
    (
        # argv[0] is `hclbf` whatever the binary's file is called (clap prints it in usage).
        timeout "$TIMEOUT" bash -c 'exec -a hclbf "$0" "$@"' "$BIN" "$@" \
            >"$rec.stdout" 2>"$rec.stderr" </dev/null
        rc=$?
        {
            printf 'command: hclbf'
            for a in "$@"; do
                if [[ $a =~ ^[A-Za-z0-9_./@:=,+-]+$ ]]; then
                    printf ' %s' "$a"
                else
                    printf " '%s'" "${a//\'/\'\\\'\'}"
                fi
            done
            printf '\nexit: %s\n--- stdout ---\n' "$rc"
            cat "$rec.stdout"
            printf '\n--- stderr ---\n'
            cat "$rec.stderr"
        } >"$rec"
        rm -f "$rec.stdout" "$rec.stderr"
    ) &
}

# A folder for the files of command NAME in the current section.
dir_for() {
    mkdir -p "$OUT/$SECTION/$1"
    echo "$OUT/$SECTION/$1"
}

SCENARIOS=(examples/*.toml examples/failing/*.toml)
FILTERS=(none paper barrier clf-cbf)
POLICIES=(goal adversarial adversarial-gradient random learned)
name_of() { basename "$1" .toml; }

# Times whose phase `solve` and `plot` draw, per scenario (0 always; then a time after every
# interval has closed, and for moving_obstacle the keep-out box's lookahead 1.5 s, its
# interval and after it).
times_of() {
    case "$(name_of "$1")" in
        moving_obstacle) echo "0 1.5 8 12.5 31" ;;
        several_goals) echo "0 25 41" ;;
        maze) echo "0 121" ;;
        narrow_passage) echo "0 61" ;;
        *) echo "0 31" ;;
    esac
}
goals_of() {
    case "$(name_of "$1")" in several_goals) echo "0 1" ;; *) echo "0" ;; esac
}

echo "snapshot: $BIN -> $OUT (jobs $JOBS, RAYON_NUM_THREADS=$RAYON_NUM_THREADS)" >&2

# --- audit ------------------------------------------------------------------------------
section audit
for s in "${SCENARIOS[@]}"; do
    n=$(name_of "$s")
    run "$n.json" audit "$s" --json
    run "$n" audit "$s"
done
k=0
for f in \
    'F[0,30](x >= 0.2 & x <= 0.3 & y >= 0.2 & y <= 0.3) & G[0,30] !(x >= -0.1 & x <= 0.05 & y >= -0.05 & y <= 0.15)' \
    'G[0,5] !(x > 1 | y < 2) & F[0,3](z < 1)' \
    'F[0,10](x > 0.5) U[0,2] (y < 0.1)' \
    'G[0,5] !F[0,1](x > 1)' \
    'x > 0 &&& y'; do
    run "formula-$k.json" audit --formula="$f" --json
    run "formula-$k" audit --formula="$f"
    k=$((k + 1))
done
run self-check.json audit --self-check --cases 24 --seed 0 --json

# --- solve ------------------------------------------------------------------------------
section solve
for s in "${SCENARIOS[@]}"; do
    n=$(name_of "$s")
    d=$(dir_for "$n")
    for g in $(goals_of "$s"); do
        for t in $(times_of "$s"); do
            tag="t$t-g$g"
            run "$n-$tag.npy" solve "$s" --at "$t" --goal "$g" --format npy --out "$d/$tag.npy"
            run "$n-$tag.json" solve "$s" --at "$t" --goal "$g" --out "$d/$tag.json"
        done
    done
done
run tabletop-print solve examples/tabletop.toml

# --- plot -------------------------------------------------------------------------------
section plot
for s in "${SCENARIOS[@]}"; do
    n=$(name_of "$s")
    d=$(dir_for "$n")
    for t in $(times_of "$s"); do
        run "$n-t$t.png" plot "$s" --at "$t" --out "$d/t$t.png"
        run "$n-t$t.svg" plot "$s" --at "$t" --out "$d/t$t.svg"
    done
    run "$n-logw.png" plot "$s" --shade log-w --out "$d/logw.png"
    run "$n-logw.svg" plot "$s" --shade log-w --size 300 --out "$d/logw.svg"
done
run several_goals-g1.png plot examples/several_goals.toml --goal 1 --out "$(dir_for several_goals)/g1.png"

# --- simulate ---------------------------------------------------------------------------
section simulate
for s in "${SCENARIOS[@]}"; do
    n=$(name_of "$s")
    d=$(dir_for "$n")
    for f in "${FILTERS[@]}"; do
        for p in "${POLICIES[@]}"; do
            run "$n-$f-$p" simulate "$s" --filter "$f" --policy "$p" --out "$d/$f-$p.json"
        done
    done
    run "$n-default" simulate "$s" --out "$d/default.json"
done
d=$(dir_for tabletop)
run tabletop-options simulate examples/tabletop.toml --start=0.3,-0.3 --steps 250 --dt 0.02 --seed 7 --no-stop --policy random --out "$d/options.json"
run tabletop-onnx simulate examples/tabletop.toml --policy-path tests/fixtures/onnx/actor.onnx --out "$d/onnx.json"
run tabletop-safetensors simulate examples/tabletop.toml --policy-path policies/cube_sac.safetensors --filter clf-cbf --out "$d/safetensors.json"

# --- replay of every simulated trajectory -----------------------------------------------
section replay-simulated
for s in "${SCENARIOS[@]}"; do
    n=$(name_of "$s")
    for t in "$OUT/simulate/$n"/*.json; do
        [ -f "$t" ] || continue
        run "$n-$(basename "$t" .json)" replay "$t" --scenario "$s" --json
    done
done
run tabletop-default-text replay "$OUT/simulate/tabletop/default.json" --scenario examples/tabletop.toml

# --- prove ------------------------------------------------------------------------------
section prove
for s in "${SCENARIOS[@]}"; do
    n=$(name_of "$s")
    d=$(dir_for "$n")
    run "$n.json" prove "$s" --json --counterexample "$d/counterexample.json" --picture "$d/picture.png"
    run "$n-picture.svg" prove "$s" --picture "$d/picture.svg"
    run "$n-max-dt.json" prove "$s" --json --max-dt
    run "$n-max-dt" prove "$s" --max-dt
    for f in none paper barrier clf-cbf; do
        run "$n-$f.json" prove "$s" --filter "$f" --json --counterexample "$d/counterexample-$f.json"
    done
done
d=$(dir_for tabletop)
run tabletop-margin.json prove examples/tabletop.toml --filter barrier --margin 0.005 --level 0.9 --json
run tabletop-no-lemma.json prove examples/tabletop.toml --filter barrier --no-check-lemma --dt 0.02 --json
run tabletop-paper-dt.json prove examples/tabletop.toml --filter paper --dt 0.2 --json --counterexample "$d/counterexample-paper-dt.json"

section replay-prover
for s in "${SCENARIOS[@]}"; do
    n=$(name_of "$s")
    for c in "$OUT/prove/$n"/counterexample*.json; do
        [ -f "$c" ] || continue
        run "$n-$(basename "$c" .json).json" replay "$c" --json
        run "$n-$(basename "$c" .json)" replay "$c" --scenario "$s"
    done
done

# --- certify ----------------------------------------------------------------------------
section certify
for s in "${SCENARIOS[@]}"; do
    n=$(name_of "$s")
    d=$(dir_for "$n")
    run "$n" certify "$s" --out "$d/report" --counterexamples "$d/counterexamples"
done
for s in "${SCENARIOS[@]}"; do
    n=$(name_of "$s")-learned
    d=$(dir_for "$n")
    run "$n" certify "$s" --policy learned --out "$d/report" --counterexamples "$d/counterexamples"
done
d=$(dir_for moving_obstacle-allow)
run moving_obstacle-allow certify examples/moving_obstacle.toml --cases 4 --allow-inconclusive --out "$d/report" --counterexamples "$d/counterexamples"
d=$(dir_for tabletop-seed11)
run tabletop-seed11 certify examples/tabletop.toml --cases 32 --seed 11 --out "$d/report" --counterexamples "$d/counterexamples"
d=$(dir_for tabletop-onnx)
run tabletop-onnx certify examples/tabletop.toml --policy-path tests/fixtures/onnx/actor.onnx --cases 4 --seed 3 --out "$d/report" --counterexamples "$d/counterexamples"
d=$(dir_for paper_thin_wall-seed5)
run paper_thin_wall-seed5 certify examples/failing/paper_thin_wall.toml --cases 8 --seed 5 --evidence tests/robosuite/episodes --out "$d/report" --counterexamples "$d/counterexamples"

section replay-certified
for c in "$OUT"/certify/*/counterexamples/*.json; do
    [ -f "$c" ] || continue
    n=$(basename "$(dirname "$(dirname "$c")")")
    run "$n-$(basename "$c" .json)" replay "$c" --json
done

# --- replay of the committed counterexamples and robosuite episodes ---------------------
section replay-counterexamples
for c in counterexamples/*.json; do
    [ -f "$c" ] || continue
    run "$(basename "$c" .json).json" replay "$c" --json
    run "$(basename "$c" .json)" replay "$c"
done

section replay-episodes
# Each episode names the scenario it was recorded with (`scenario_path`, else
# examples/<scenario>.toml), as tests/robosuite_replay.rs reads it.
while IFS=$'\t' read -r e sc; do
    run "$(basename "$e" .json)" replay "$e" --scenario "$sc" --json
done < <(python3 - tests/robosuite/episodes/*.json <<'EOF'
import json, sys
for path in sys.argv[1:]:
    with open(path) as f:
        d = json.load(f)
    print(f"{path}\t{d.get('scenario_path') or 'examples/' + d['scenario'] + '.toml'}")
EOF
)
run tabletop-barrier-goal-0-text replay tests/robosuite/episodes/tabletop-barrier-goal-0.json --scenario examples/tabletop.toml

# --- robustness -------------------------------------------------------------------------
section robustness
# CSV traces made from the RTAMT fixtures (tests/rtamt.rs): every 10th case of every
# fixture file, its formula in our syntax, its signals as columns, its period as --period;
# plus the time-column trace of tests/cli.rs. The CSVs are kept in robustness/inputs/.
mkdir -p "$OUT/robustness/inputs"
python3 - "$OUT/robustness/inputs" tests/fixtures/rtamt/*.json <<'EOF'
import json, sys, os
out = sys.argv[1]
cases = []
for path in sys.argv[2:]:
    with open(path) as f:
        doc = json.load(f)
    for i, c in enumerate(doc["cases"]):
        if i % 10:
            continue
        names = sorted(c["signals"])
        n = len(c["signals"][names[0]])
        with open(os.path.join(out, c["id"] + ".csv"), "w") as f:
            f.write(",".join(names) + "\n")
            for k in range(n):
                f.write(",".join(repr(float(c["signals"][v][k])) for v in names) + "\n")
        cases.append((c["id"], repr(float(c["period"])), c["formula"]))
with open(os.path.join(out, "cases.tsv"), "w") as f:
    for row in cases:
        f.write("\t".join(row) + "\n")
with open(os.path.join(out, "cli-trace.csv"), "w") as f:
    f.write("time,x,y\n0,0.1,0\n0.5,0.3,1\n1.0,0.6,2\n1.5,0.2,3\n")
EOF
while IFS=$'\t' read -r id period formula; do
    run "$id" robustness --formula="$formula" --trace "$OUT/robustness/inputs/$id.csv" --period "$period" --all --json
done <"$OUT/robustness/inputs/cases.tsv"
t="$OUT/robustness/inputs/cli-trace.csv"
run cli-G-ok robustness --formula 'G[0,1](x >= 0.05)' --trace "$t"
run cli-G-bad robustness --formula 'G[0,1](x >= 0.2)' --trace "$t"
run cli-F-all.json robustness --formula 'F[1,1](x > 0)' --trace "$t" --all --json
run cli-U-all robustness --formula '(x > 0.05) U[0,1] (y >= 2)' --trace "$t" --all
run cli-bad-var robustness --formula 'G[0,1](z > 0)' --trace "$t"

# --- train-policy (a short run) ---------------------------------------------------------
section train-policy
d=$(dir_for short)
run short train-policy --steps 300 --seed 1 --out "$d/actor.safetensors"
section train-policy-use
d="$OUT/train-policy/short/actor.safetensors"
if [ -f "$d" ]; then
    run simulate-trained simulate examples/tabletop.toml --policy-path "$d" --out "$(dir_for simulate-trained)/trajectory.json"
fi

# --- input errors (exit 2, the message) -------------------------------------------------
section errors
run solve-goal solve examples/tabletop.toml --goal 3
run solve-at solve examples/tabletop.toml --at=-1
run solve-at-flag solve examples/tabletop.toml --at -1
run plot-ext plot examples/tabletop.toml --out "$OUT/errors/x.gif"
run replay-wrong-scenario replay tests/robosuite/episodes/tabletop-barrier-goal-0.json --scenario examples/maze.toml
run replay-missing replay counterexamples/does-not-exist.json
run simulate-policy-path simulate examples/tabletop.toml --policy goal --policy-path policies/cube_sac.safetensors
run certify-missing certify examples/does-not-exist.toml --out "$OUT/errors/none"
run robustness-missing robustness --formula 'x > 0' --trace /nonexistent.csv
run no-args robustness

section help
run help --help
run version --version
for c in robustness certify audit solve simulate replay plot train-policy prove; do
    run "$c" "$c" --help
done
end_section

# --- normalisation ----------------------------------------------------------------------
python3 - "$OUT" "$BIN" "$REPO" <<'EOF'
import os, re, sys
out, binary, repo = (os.fsencode(a) for a in sys.argv[1:4])
# Longest first, so that an OUTDIR or binary inside the repository keeps its own name.
paths = sorted([(out, b"@OUT@"), (binary, b"@BIN@"), (repo, b"@REPO@")],
               key=lambda p: -len(p[0]))
num = rb"-?[0-9]+(?:\.[0-9]+)?(?:[eE][-+]?[0-9]+)?"
subs = [
    # JSON wall-clock durations (prove --json, report.json, prover counterexamples).
    (re.compile(rb'("seconds"\s*:\s*)' + num), rb'\1"@SECONDS@"'),
    # certify's prover figure and report.md: "…, 26526 boxes, 0.08 s".
    (re.compile(rb"(boxes, )[0-9]+\.[0-9]+( s)"), rb"\1@SECONDS@\2"),
    # prove text: "verdict: … E = 0, 0.12 s)", "depth 7, 0.03 s;", "  dt = 0.05: proved (0.12 s)".
    (re.compile(rb"(E = [^,\n]*, )[0-9]+\.[0-9]+( s\))"), rb"\1@SECONDS@\2"),
    (re.compile(rb"(depth [0-9]+, )[0-9]+\.[0-9]+( s;)"), rb"\1@SECONDS@\2"),
    (re.compile(rb"(?m)^(  dt = [^:\n]+: [a-z-]+ \()[0-9]+\.[0-9]+( s\))"), rb"\1@SECONDS@\2"),
    # train-policy: "trained 300 steps (seed 1) in 2.3 s;".
    (re.compile(rb"(trained [0-9]+ steps \(seed [0-9]+\) in )[0-9]+\.[0-9]+( s)"), rb"\1@SECONDS@\2"),
]
binary_ext = (b".png", b".npy", b".safetensors", b".onnx")
for root, dirs, files in os.walk(out):
    dirs.sort()
    for name in sorted(files):
        if name.endswith(binary_ext):
            continue
        path = os.path.join(root, name)
        with open(path, "rb") as f:
            data = f.read()
        new = data
        for p, placeholder in paths:
            if p and p != b"/":
                new = new.replace(p, placeholder)
        for rx, rep in subs:
            new = rx.sub(rep, new)
        if new != data:
            with open(path, "wb") as f:
                f.write(new)
EOF

awk -v a="$T0" -v b="$(now)" -v n="$TOTAL_N" -v o="$OUT" \
    'BEGIN { printf "snapshot: %d commands in %.1f s -> %s\n", n, b - a, o }' >&2
exit 0
