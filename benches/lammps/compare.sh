#!/usr/bin/env bash
# Side-by-side throughput of talus and LAMMPS on the same settled bed, same step count, same
# thread/rank count, comparable model (Hertz + damping + tangential history + rolling).
#
#   benches/lammps/compare.sh [--threads N] [--grains 3000|30000|300000] [--runs R] [--steps S]
#                             [--pour-steps P]
#
# Prints, per run and then as medians:
#   talus_particle_steps_per_s X
#   lammps_particle_steps_per_s Y
#   ratio R            (R = X / Y)
# and, from the first run, each program's peak resident memory over the grains (binary and
# libraries included; LAMMPS's from GNU time, so with one rank only):
#   talus_peak_rss_bytes_per_grain M
#   lammps_peak_rss_bytes_per_grain L
# The bed is poured once per size and pour length and kept in ${TMPDIR:-/tmp}/talus-lammps-N.
# --pour-steps sets the lightly damped fall (default 6000 steps of 1e-4 s, then 3000 steps of
# quench and rest): enough for the 30-layer 3000-grain column, whose top falls about 0.9 m;
# the 100-layer 300 000-grain column's top falls about 3 m (0.8 s in free fall), so it needs
# about 15000 to be at rest (about 40 minutes on two ranks).
# Installs nothing: if LAMMPS (`lmp`, Debian package `lammps`) or, for N > 1, `mpirun`
# (Debian package `openmpi-bin`) is missing, it says so and exits 3.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
top="$(cd "$here/../.." && pwd)"
inputs="${TALUS_LAMMPS_INPUTS:-$here}"
threads=1 grains=3000 runs=3 steps=5000 pour=6000
while [ $# -gt 0 ]; do
  case "$1" in
    --threads) threads="$2"; shift 2 ;;
    --grains) grains="$2"; shift 2 ;;
    --runs) runs="$2"; shift 2 ;;
    --steps) steps="$2"; shift 2 ;;
    --pour-steps) pour="$2"; shift 2 ;;
    *) echo "unknown option $1; use --threads N --grains 3000|30000|300000 --runs R --steps S --pour-steps P" >&2; exit 2 ;;
  esac
done
case "$grains" in
  3000) dims=(10 10 30) ;;
  30000) dims=(30 25 40) ;;
  300000) dims=(60 50 100) ;;
  *) echo "--grains must be 3000, 30000 or 300000" >&2; exit 2 ;;
esac
[[ "$pour" =~ ^[0-9]+$ ]] || { echo "--pour-steps must be a whole number of steps" >&2; exit 2; }
command -v lmp >/dev/null || { echo "missing: LAMMPS executable 'lmp' (Debian: apt-get install lammps)" >&2; exit 3; }
[ "$threads" -eq 1 ] || command -v mpirun >/dev/null || { echo "missing: 'mpirun' for $threads ranks (Debian: apt-get install openmpi-bin)" >&2; exit 3; }
[ -f "$inputs/prep.in" ] || { echo "missing: LAMMPS inputs in $inputs (set TALUS_LAMMPS_INPUTS)" >&2; exit 3; }

work="${TMPDIR:-/tmp}/talus-lammps-$grains"
mkdir -p "$work"
cp "$inputs"/*.in "$work/"
cd "$work"
if [ "$pour" -eq 6000 ]; then data="packing_${grains}.data"; else data="packing_${grains}_pour${pour}.data"; fi
if [ ! -f "$data" ]; then
  echo "preparing the bed ($grains grains, $pour steps of fall) with LAMMPS prep.in ..." >&2
  prep=(lmp -log none -screen none -in prep.in -var nx "${dims[0]}" -var ny "${dims[1]}" -var nz "${dims[2]}"
        -var seed 4242 -var nfall "$pour" -var out "$data")
  if [ "$threads" -gt 1 ]; then
    OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 mpirun --oversubscribe -np "$threads" "${prep[@]}" >/dev/null
  else
    "${prep[@]}" >/dev/null
  fi
fi
(cd "$top" && cargo build --release --quiet --example bench_bed)
bin="$top/target/release/examples/bench_bed"

lammps_run() {
  local log
  if [ "$threads" -eq 1 ]; then
    if [ -x /usr/bin/time ]; then
      log=$(/usr/bin/time -f 'peak_rss_kib %M' lmp -log none -in bench.in -var data "$data" -var model full -var rx 1 -var ry 1 -var nwarm 500 -var nsteps "$steps" 2>&1)
    else
      log=$(lmp -log none -in bench.in -var data "$data" -var model full -var rx 1 -var ry 1 -var nwarm 500 -var nsteps "$steps")
    fi
  else
    log=$(OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 mpirun --oversubscribe -np "$threads" \
          lmp -log none -in bench.in -var data "$data" -var model full -var rx 1 -var ry 1 -var nwarm 500 -var nsteps "$steps")
  fi
  local secs
  secs=$(echo "$log" | grep '^Loop time' | tail -1 | awk '{print $4}')
  local kib
  kib=$(echo "$log" | awk '/^peak_rss_kib/ {print $2}')
  [ -z "$kib" ] || echo "$kib" >"$work/lammps_rss_kib"
  awk -v n="$grains" -v s="$steps" -v t="$secs" 'BEGIN { printf "%.6e\n", n * s / t }'
}

median() { sort -g | awk '{a[NR]=$1} END { if (NR % 2) print a[(NR+1)/2]; else printf "%.6e\n", (a[NR/2]+a[NR/2+1])/2 }'; }

t_all=() l_all=()
rm -f "$work/lammps_rss_kib"
for r in $(seq "$runs"); do
  talus_out=$("$bin" "$data" 500 "$steps" "$threads" 2>/dev/null)
  t=$(echo "$talus_out" | awk '/talus_particle_steps_per_s/ {print $2}')
  [ "$r" -gt 1 ] || talus_rss=$(echo "$talus_out" | awk '/talus_peak_rss_bytes_per_grain/ {print $2}')
  l=$(lammps_run)
  echo "run $r: talus_particle_steps_per_s $t lammps_particle_steps_per_s $l" >&2
  t_all+=("$t"); l_all+=("$l")
done
T=$(printf '%s\n' "${t_all[@]}" | median)
L=$(printf '%s\n' "${l_all[@]}" | median)
echo "grains $grains threads $threads steps $steps runs $runs pour_steps $pour"
echo "talus_particle_steps_per_s $T"
echo "lammps_particle_steps_per_s $L"
awk -v t="$T" -v l="$L" 'BEGIN { printf "ratio %.3f\n", t / l }'
[ -z "${talus_rss:-}" ] || echo "talus_peak_rss_bytes_per_grain $talus_rss"
if [ -f "$work/lammps_rss_kib" ]; then
  awk -v k="$(cat "$work/lammps_rss_kib")" -v n="$grains" 'BEGIN { printf "lammps_peak_rss_bytes_per_grain %.0f\n", k * 1024 / n }'
fi
