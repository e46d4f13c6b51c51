"""Time REBOUND's gravity on the bodies of a CSV (m,x,y,z; G = 1): one leapfrog step (sim.steps(1)) of
negligible length is one tree build and walk (or one direct sum). Prints
rebound_<gravity>_ms_per_eval (best of several steps)."""
import sys
import time

import rebound


def best_step_ms(bodies, gravity, theta):
    sim = rebound.Simulation()
    sim.G = 1.0
    sim.integrator = "leapfrog"
    sim.dt = 1e-12
    sim.gravity = gravity
    if gravity == "tree":
        sim.opening_angle2 = theta * theta
        sim.boundary = "open"
        sim.root_size = 4.0  # one root box holding the unit ball
        sim.N_root_x = sim.N_root_y = sim.N_root_z = 1
    for m, x, y, z in bodies:
        sim.add(m=m, x=x, y=y, z=z)
    sim.steps(1)
    best, reps, start = float("inf"), 0, time.perf_counter()
    while reps < 3 or (time.perf_counter() - start < 1.0 and reps < 50):
        t = time.perf_counter()
        sim.steps(1)
        best = min(best, (time.perf_counter() - t) * 1e3)
        reps += 1
    return best


def main():
    path, theta = sys.argv[1], float(sys.argv[2]) if len(sys.argv) > 2 else 0.5
    with open(path) as f:
        next(f)
        bodies = [tuple(float(v) for v in line.split(",")) for line in f]
    print(f"rebound_tree_ms_per_eval {best_step_ms(bodies, 'tree', theta):.3f}")
    if len(bodies) <= 30000:
        print(f"rebound_direct_ms_per_eval {best_step_ms(bodies, 'basic', theta):.3f}")


if __name__ == "__main__":
    main()
