#!/bin/sh
# Self-gravity side by side: talus's direct, direct-f32, tree and fmm fields against REBOUND's tree
# (theta 0.5, quadrupoles) and direct sum on the same bodies (N uniform in a ball).
#   benches/gravity/compare.sh [--grains N ...] [--threads T] [--rounds K]
# Needs python3 with `rebound` (pip install rebound); installs nothing. One thread by default
# (REBOUND's tree is serial). Per N it alternates talus and REBOUND K times (default 3: the
# machine is shared and its speed drifts between runs) and prints each round's ms per
# evaluation, then the median of the rounds' ratios.
set -eu
cd "$(dirname "$0")/../.."
GRAINS=""
THREADS=1
ROUNDS=3
while [ $# -gt 0 ]; do
  case "$1" in
    --grains) GRAINS="$GRAINS $2"; shift 2 ;;
    --threads) THREADS="$2"; shift 2 ;;
    --rounds) ROUNDS="$2"; shift 2 ;;
    *) echo "usage: $0 [--grains N ...] [--threads T] [--rounds K]" >&2; exit 2 ;;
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
  : > "$WORK/rounds.txt"
  for R in $(seq "$ROUNDS"); do
    if [ "$R" = 1 ]; then
      RAYON_NUM_THREADS=$THREADS "$BED" --grains "$N" --write "$WORK/bodies.csv" > "$WORK/talus.txt"
    else
      RAYON_NUM_THREADS=$THREADS "$BED" --grains "$N" --field fmm > "$WORK/talus.txt"
    fi
    OMP_NUM_THREADS=1 python3 benches/gravity/rebound_eval.py "$WORK/bodies.csv" 0.5 > "$WORK/rebound.txt"
    if [ "$R" = 1 ]; then cat "$WORK/talus.txt" "$WORK/rebound.txt"; fi
    awk -v r="$R" '
      { v[$1] = $2 }
      END {
        printf "round %s talus_fmm_ms_per_eval %s rebound_tree_ms_per_eval %s ratio %.2f\n", r,
          v["talus_fmm_ms_per_eval"], v["rebound_tree_ms_per_eval"],
          v["rebound_tree_ms_per_eval"] / v["talus_fmm_ms_per_eval"]
      }' "$WORK/talus.txt" "$WORK/rebound.txt" | tee -a "$WORK/rounds.txt"
  done
  sort -n -k8 "$WORK/rounds.txt" | awk '
    { fmm[NR] = $4; reb[NR] = $6; ratio[NR] = $8 }
    END {
      m = int((NR + 1) / 2)
      printf "talus_ms_per_eval %s (fmm, median round)\nrebound_ms_per_eval %s (tree)\nratio %.2f (rebound tree / talus fmm, median of %d rounds)\n",
        fmm[m], reb[m], ratio[m], NR
    }'
  echo
done
