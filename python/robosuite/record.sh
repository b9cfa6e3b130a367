#!/usr/bin/env bash
# Regenerate the robosuite evidence in one command (docs/ROBOSUITE.md):
#   1. the pinned venv .venv-robosuite (python/robosuite/requirements.txt),
#   2. the hclbf bindings: $HCLBF_WHEEL if set, else built from python/ with maturin (release),
#   3. the tests (test_scene.py, test_record.py) and the probes (docs/robosuite/*.jsonl),
#   4. every episode (goal policy and, since issue 7, the learned one) into
#      tests/robosuite/episodes/ (written to a scratch folder first, moved
#      into place only when all of them were recorded: never a half-regenerated set),
#   5. the picture docs/robosuite/scene.png (MuJoCo offscreen, EGL on the CPU) and the table
#      of episodes docs/robosuite/episodes.md.
# Usage: python/robosuite/record.sh            (from anywhere)
#        HCLBF_WHEEL=/path/hclbf-*.whl python/robosuite/record.sh
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$HERE/../.." && pwd)"
VENV="$REPO/.venv-robosuite"
PY="$VENV/bin/python"
OUT="$REPO/tests/robosuite/episodes"
PIC="$REPO/docs/robosuite/scene.png"

if [ ! -x "$PY" ]; then
  echo "record.sh: creating $VENV" >&2
  python3 -m venv "$VENV"
fi
"$PY" -m pip install --quiet --disable-pip-version-check -r "$HERE/requirements.txt"

if [ -n "${HCLBF_WHEEL:-}" ]; then
  wheel="$HCLBF_WHEEL"
else
  if [ ! -f "$REPO/python/Cargo.toml" ]; then
    echo "record.sh: no bindings crate at python/Cargo.toml; set HCLBF_WHEEL to a built hclbf wheel" >&2
    exit 2
  fi
  "$PY" -m pip install --quiet --disable-pip-version-check "maturin>=1.9,<2"
  wheels="$REPO/target/robosuite-wheels"
  rm -rf "$wheels"
  "$VENV/bin/maturin" build --release --quiet -m "$REPO/python/Cargo.toml" -o "$wheels" >&2
  wheel="$(ls "$wheels"/hclbf-*.whl | head -n 1)"
fi
"$PY" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps "$wheel"

cd "$HERE"
"$PY" -m pytest -q -p no:cacheprovider test_scene.py test_record.py

# The measurements docs/ROBOSUITE.md quotes (reach at two heights, OSC tracking at our
# speeds, the recorder's loop at kp 2000 and robosuite's default 150); SKIP_PROBES=1 skips.
if [ "${SKIP_PROBES:-0}" != 1 ]; then
  probes="$REPO/docs/robosuite"
  mkdir -p "$probes"
  for z in 0.9 1.0; do
    "$PY" -u probe.py reach --z "$z" 2>/dev/null | grep '^{' > "$probes/reach-z$z.jsonl.tmp"
    mv "$probes/reach-z$z.jsonl.tmp" "$probes/reach-z$z.jsonl"
  done
  { for kp in 2000 150; do
      "$PY" -u probe.py track --kp "$kp" 2>/dev/null | grep '^{'
      "$PY" -u probe.py relative --kp "$kp" 2>/dev/null | grep '^{'
    done; } > "$probes/tracking.jsonl.tmp"
  mv "$probes/tracking.jsonl.tmp" "$probes/tracking.jsonl"
fi

mkdir -p "$REPO/tests/robosuite"
scratch="$(mktemp -d "$REPO/tests/robosuite/.episodes.XXXXXX")"
trap 'rm -rf "$scratch"' EXIT
"$PY" record.py --out "$scratch"
rm -rf "$OUT"
mv "$scratch" "$OUT"
chmod 755 "$OUT"
trap - EXIT

# Offscreen rendering needs an EGL (Debian: libegl1, libegl-mesa0, libgl1-mesa-dri) or
# OSMesa (libosmesa6, then MUJOCO_GL=osmesa) library; no GPU or display.
MUJOCO_GL="${MUJOCO_GL:-egl}" "$PY" render.py \
  "$OUT/tabletop-barrier-goal-0.json" "$OUT/tabletop-clf-cbf-goal-0.json" "$OUT/tabletop-none-goal-0.json" \
  --out "$PIC"
"$PY" summarize.py "$OUT" --out "$REPO/docs/robosuite/episodes.md"
echo "record.sh: $(ls "$OUT" | wc -l) episodes in $OUT, picture $PIC"
