#!/bin/sh
# Self-gravity side by side: talus's direct, tree and fmm fields against REBOUND's tree
# (theta 0.5, quadrupoles) and direct sum on the same bodies (N uniform in a ball).
#   benches/gravity/compare.sh [--grains N ...] [--threads T]
# Needs python3 with `rebound` (pip install rebound); installs nothing. One thread by default
# (REBOUND's tree is serial); prints per N the ms per evaluation and the ratios.
set -eu
cd "$(dirname "$0")/../.."
GRAINS=""
THREADS=1
while [ $# -gt 0 ]; do
  case "$1" in
    --grains) GRAINS="$GRAINS $2"; shift 2 ;;
    --threads) THREADS="$2"; shift 2 ;;
    *) echo "usage: $0 [--grains N ...] [--threads T]" >&2; exit 2 ;;
  esac
done
[ -n "$GRAINS" ] || GRAINS="3000 30000 300000"
if ! python3 -c "import rebound" 2>/dev/null; then
  echo "compare.sh: python3 module 'rebound' is missing (pip install rebound)" >&2
  exit 1
fi
cargo build --release --example gravity_bed >/dev/null 2>&1 || cargo build --release --example gravity_bed
BED=target/release/examples/gravity_bed
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
for N in $GRAINS; do
  RAYON_NUM_THREADS=$THREADS "$BED" --grains "$N" --write "$WORK/bodies.csv" > "$WORK/talus.txt"
  OMP_NUM_THREADS=1 python3 benches/gravity/rebound_eval.py "$WORK/bodies.csv" 0.5 > "$WORK/rebound.txt"
  cat "$WORK/talus.txt" "$WORK/rebound.txt"
  awk '
    { v[$1] = $2 }
    END {
      printf "talus_ms_per_eval %s (fmm)\nrebound_ms_per_eval %s (tree)\nratio %.2f (rebound tree / talus fmm)\n",
        v["talus_fmm_ms_per_eval"], v["rebound_tree_ms_per_eval"],
        v["rebound_tree_ms_per_eval"] / v["talus_fmm_ms_per_eval"]
    }' "$WORK/talus.txt" "$WORK/rebound.txt"
  echo
done
