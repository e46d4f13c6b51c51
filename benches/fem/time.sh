#!/bin/sh
# Time of a finite-element bound on a shape, by resolution: the ellipsoid 1 : 0.8 : 0.6 with
# a core of radius fraction 0.5, `talus analytic bounds --spin 0.8` at each resolution.
#   benches/fem/time.sh [RESOLUTION ...]      (default: 4 6 8 10)
# Prints per resolution the unknowns, the solve's seconds (mesh, assembly, factor, both
# load cases, stress recovery; from the output's `fem.seconds`), the command's wall time and
# the shell's and core's lower-bound cohesion (highest over the region), to show the
# convergence that the time buys. Threads: rayon's default (all cores).
set -eu
cd "$(dirname "$0")/../.."
LEVELS="${*:-4 6 8 10}"
cargo build --release --bin talus >/dev/null 2>&1 || cargo build --release --bin talus
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
printf "%-10s %-9s %-9s %-9s %-12s %-12s\n" resolution unknowns solve_s wall_s shell_lower core_lower
for n in $LEVELS; do
  cat > "$WORK/study.toml" <<TOML
friction_angle_deg = 35.0
fem = { resolution = $n }
[shape]
model = "ellipsoid"
axes = [1.0, 0.8, 0.6]
[layout]
model = "core-shell"
core_radius = 0.5
TOML
  start=$(date +%s.%N)
  target/release/talus analytic bounds --config "$WORK/study.toml" --spin 0.8 --json > "$WORK/out.json"
  end=$(date +%s.%N)
  python3 - "$WORK/out.json" "$n" "$start" "$end" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
wall = float(sys.argv[4]) - float(sys.argv[3])
print(f"{sys.argv[2]:<10} {d['fem']['unknowns']:<9} {d['fem']['seconds']:<9.2f} {wall:<9.2f} "
      f"{d['shell']['highest_cohesion_global']:<12.6f} {d['core']['highest_cohesion_global']:<12.6f}")
PY
done
