#!/usr/bin/env bash
# A/B throughput of two or more builds of examples/bench_bed on the same bed, alternating
# binaries run by run so that machine noise hits them alike (the machine is shared).
#
#   benches/ab_bed.sh THREADS RUNS BED.data BIN_A BIN_B [BIN_C ...]
#
# BED.data: a LAMMPS data file (benches/lammps/compare.sh leaves one in
# ${TMPDIR:-/tmp}/talus-lammps-3000/packing_3000.data). Copy each build's
# target/release/examples/bench_bed aside under its own name first. Prints, per binary, the
# median and the best particle-steps/s and the state fingerprint (equal fingerprints: the
# builds do the same arithmetic).
set -euo pipefail
[ $# -ge 5 ] || { echo "usage: $0 THREADS RUNS BED.data BIN_A BIN_B [BIN_C ...]" >&2; exit 2; }
threads=$1 runs=$2 bed=$3
shift 3
out=$(mktemp)
for _ in $(seq "$runs"); do
  for b in "$@"; do
    "$b" "$bed" 500 5000 "$threads" 2>"$out.err" | awk -v b="$b" '{print b, $2}' >>"$out"
    grep -o 'fingerprint [0-9a-f]*' "$out.err" | awk -v b="$b" '{print b, "fp", $2}' >>"$out.fp"
  done
done
python3 - "$out" "$out.fp" <<'PY'
import sys, statistics, collections
rates, fps = collections.defaultdict(list), collections.defaultdict(set)
for line in open(sys.argv[1]):
    b, v = line.split(); rates[b].append(float(v))
for line in open(sys.argv[2]):
    b, _, f = line.split(); fps[b].add(f)
for b, v in rates.items():
    print(f"{b}: median {statistics.median(v):.3e} best {max(v):.3e} runs {len(v)} fingerprint {','.join(sorted(fps[b]))}")
PY
rm -f "$out" "$out.err" "$out.fp"
