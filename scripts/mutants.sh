#!/usr/bin/env bash
# Mutation testing of the safety core with cargo-mutants: does some test fail when a line of
# the code that carries the safety claims is changed? Results and the reasons for every
# survivor go to docs/MUTANTS.md. Slow (an incremental release build per mutant), so not in
# CI's default run.
#
#   scripts/mutants.sh [MODULE...]      run from the repository root
#
# MODULE is one of: filter field compile check stl prove judge (default: all, in that
# order; `check` is src/sim/check.rs). Each module is mutated with the fast test subset
# that covers it (below), in release mode, in place: the working tree must be clean (every
# mutant is restored after its test; `git status` shows any that were not, and cargo-mutants
# marks each changed line with `/* ~ changed by cargo-mutants ~ */`). Do not edit the tree
# while it runs. Output: mutants.out/<module>/ (outcomes.json, caught.txt, missed.txt,
# timeout.txt, unviable.txt) and one summary line per module on stdout.
#
# Needs cargo-mutants on PATH (`cargo install cargo-mutants --locked`, or with
# `--root DIR` and DIR/bin on PATH). MUTANTS_TIMEOUT (seconds per mutant's test, default
# 300) and MUTANTS_ARGS (extra cargo-mutants arguments, e.g. `--shard 0/4`) are honoured.
# Exit status: 0 when every module ran with no missed mutant, 1 when some were missed or
# timed out, 2 on a usage error or a dirty tree.

set -u

command -v cargo-mutants >/dev/null 2>&1 || {
    echo "mutants.sh: cargo-mutants is not on PATH; install it with: cargo install cargo-mutants --locked" >&2
    exit 2
}
[ -f Cargo.toml ] && [ -d crates/core ] || {
    echo "mutants.sh: run from the repository root" >&2
    exit 2
}
if [ -n "$(git status --porcelain --untracked-files=no)" ]; then
    echo "mutants.sh: the working tree has changes; commit or stash them first (mutants run in place)" >&2
    exit 2
fi

# module -> files to mutate, package, tests (cargo test arguments after the package).
# The subsets are the suites that judge each module against an independent reference:
# unit tests of the crate, plus the property suites that exercise it.
spec() {
    case $1 in
    filter) echo "crates/core/src/filter/*.rs|hclbf-core|--lib" ;;
    field) echo "crates/core/src/field/*.rs|hclbf-core|--lib" ;;
    compile) echo "crates/core/src/compile/*.rs|hclbf-core|--lib" ;;
    stl) echo "crates/core/src/stl/*.rs|hclbf-core|--lib" ;;
    check) echo "src/sim/check.rs|hclbf|--lib sim::" ;;
    prove) echo "src/prove/*.rs|hclbf|--lib prove::" ;;
    judge) echo "src/judge/*.rs|hclbf|--lib judge::" ;;
    *) return 1 ;;
    esac
}

modules=("$@")
[ ${#modules[@]} -eq 0 ] && modules=(filter field compile check stl prove judge)
for m in "${modules[@]}"; do
    spec "$m" >/dev/null || {
        echo "mutants.sh: unknown module '$m' (filter field compile check stl prove judge)" >&2
        exit 2
    }
done

status=0
mkdir -p mutants.out
for m in "${modules[@]}"; do
    IFS='|' read -r files package tests <<<"$(spec "$m")"
    file_args=()
    for f in $files; do
        case $f in */tests.rs) continue ;; esac
        file_args+=(--file "$f")
    done
    start=$(date +%s)
    # shellcheck disable=SC2086
    cargo mutants --in-place --package "$package" "${file_args[@]}" \
        --cargo-arg=--release --timeout "${MUTANTS_TIMEOUT:-300}" \
        --output "mutants.out/$m" ${MUTANTS_ARGS:-} \
        -- $tests >"mutants.out/$m.log" 2>&1
    rc=$?
    secs=$(($(date +%s) - start))
    out="mutants.out/$m/mutants.out"
    count() { [ -f "$out/$1.txt" ] && wc -l <"$out/$1.txt" | tr -d ' ' || echo 0; }
    caught=$(count caught)
    missed=$(count missed)
    timeout=$(count timeout)
    unviable=$(count unviable)
    echo "$m: $caught caught, $missed missed, $timeout timeout, $unviable unviable in ${secs} s (cargo-mutants exit $rc; log mutants.out/$m.log)"
    [ "$missed" != 0 ] || [ "$timeout" != 0 ] && status=1
    # cargo-mutants exits 2 for missed mutants, 3 for timeouts; anything else is trouble.
    case $rc in 0 | 2 | 3) ;; *) status=1 ;; esac
done
if [ -n "$(git status --porcelain --untracked-files=no)" ]; then
    echo "mutants.sh: the tree was left changed: git diff shows the mutant; git checkout -- . restores it" >&2
    status=1
fi
exit $status
