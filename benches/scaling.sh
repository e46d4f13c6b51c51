#!/usr/bin/env bash
# Thread scaling of talus on one bed: one-thread and two-thread runs of examples/bench_bed
# alternating run by run, so that the machine's drift (it is shared) hits both alike.
#
#   benches/scaling.sh RUNS BED.data [THREADS=2]
#
# BED.data: a LAMMPS data file (benches/lammps/compare.sh leaves one in
# ${TMPDIR:-/tmp}/talus-lammps-3000/packing_3000.data). Prints per run the two rates and their
# ratio, then the medians and the median of the per-run ratios:
#   talus_1_thread_particle_steps_per_s X
#   talus_N_threads_particle_steps_per_s Y
#   scaling S          (median of the per-run ratios Y_k / X_k)
set -euo pipefail
[ $# -ge 2 ] || { echo "usage: $0 RUNS BED.data [THREADS=2]" >&2; exit 2; }
runs=$1 bed=$2 threads=${3:-2}
[ -f "$bed" ] || { echo "missing bed file $bed (run benches/lammps/compare.sh once to make it)" >&2; exit 2; }
top="$(cd "$(dirname "$0")/.." && pwd)"
(cd "$top" && cargo build --release --quiet --example bench_bed)
bin="$top/target/release/examples/bench_bed"
rate() { "$bin" "$bed" 500 5000 "$1" 2>/dev/null | awk '/talus_particle_steps_per_s/ {print $2}'; }
out=$(mktemp)
for r in $(seq "$runs"); do
  one=$(rate 1)
  many=$(rate "$threads")
  echo "run $r: 1 thread $one, $threads threads $many" >&2
  echo "$one $many" >>"$out"
done
python3 - "$out" "$threads" <<'PY'
import sys, statistics
rows = [tuple(map(float, l.split())) for l in open(sys.argv[1])]
one, many = zip(*rows)
print(f"talus_1_thread_particle_steps_per_s {statistics.median(one):.6e}")
print(f"talus_{sys.argv[2]}_threads_particle_steps_per_s {statistics.median(many):.6e}")
print(f"scaling {statistics.median(m / o for o, m in rows):.3f}")
PY
rm -f "$out"
