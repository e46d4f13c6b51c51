//! The pull probe: a quasi-static loading and unloading cycle of two equal spheres at imposed
//! separation, through the real engine (the same pair list, contact pass and contact law as a
//! run). It measures what an adhesive law does where an impact cannot show it: the force on
//! the way in and on the way out, the largest pull (the pull-off force under displacement
//! control), the gap at which the contact breaks, and the energy the cycle dissipates.
//!
//! The grains are placed at rest at each separation (the quasi-static limit: dashpots do not
//! act), first approaching from a gap to the deepest overlap, then retracting past the law's
//! reach. The force is the engine's signed normal force of the pair (positive = repulsive).

use super::boundary::Boundary;
use super::config::PairTable;
use super::contact::ContactLaw;
use super::particles::{Particles, Vec3};
use super::simulation::{EngineError, Simulation};

/// The cycle to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PullSetup {
    /// Radius of each sphere (length).
    pub radius: f64,
    /// Density of each sphere (mass / length³).
    pub density: f64,
    /// Deepest overlap of the cycle (length, > 0).
    pub depth: f64,
    /// Separation increments on each leg (≥ 10).
    pub steps: usize,
}

/// One separation of the cycle.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PullRow {
    /// Overlap ξ (length; negative: a gap).
    pub overlap: f64,
    /// Signed normal force (positive = repulsive).
    pub normal_force: f64,
    /// Whether the engine evaluated the pair as a contact.
    pub active: bool,
    /// On the way in (`true`) or out.
    pub loading: bool,
}

/// What the cycle measured.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PullResult {
    /// Largest attraction on the way out, −min F_n (force, ≥ 0).
    pub max_attraction: f64,
    /// Normal force when the contact formed on the way in (force; negative: a pull at touch).
    pub force_at_formation: f64,
    /// Overlap at which the contact broke on the way out, midway between the last step with
    /// the contact and the first without (length; negative: a gap). `None`: it never broke.
    pub break_overlap: Option<f64>,
    /// Normal force at the last step with the contact on the way out.
    pub force_at_break: f64,
    /// Energy the cycle dissipated, ∮ F_n dξ (trapezoids; energy, ≥ 0 for a passive law).
    pub dissipated: f64,
    /// Every separation of the cycle, in order.
    pub series: Vec<PullRow>,
}

/// Run the cycle: from a gap of a quarter of `depth` in to `depth`, then out to a gap of the
/// law's reach plus a quarter of `depth` (twice the reach, at least).
pub fn pull(law: ContactLaw, s: &PullSetup) -> Result<PullResult, EngineError> {
    if !(s.radius > 0.0 && s.density > 0.0 && s.depth > 0.0 && s.depth < s.radius) || s.steps < 10 {
        return Err(EngineError::Unresolved(format!(
            "the pull cycle needs a positive radius and density, a depth in (0, radius) and at \
             least 10 steps (got radius {}, density {}, depth {}, steps {})",
            s.radius, s.density, s.depth, s.steps
        )));
    }
    let reach = law.reach(0.5 * s.radius);
    let start = -0.25 * s.depth;
    let end = -(reach + 0.25 * s.depth).max(2.0 * reach);
    let mut sim = pair_at_rest(law, s, reach);
    let mut series = Vec::with_capacity(2 * s.steps + 2);
    for (from, to, loading) in [(start, s.depth, true), (s.depth, end, false)] {
        for k in 0..=s.steps {
            let overlap = from + (to - from) * k as f64 / s.steps as f64;
            let (normal_force, active) = force_at(&mut sim, s.radius, overlap)?;
            series.push(PullRow {
                overlap,
                normal_force,
                active,
                loading,
            });
        }
    }
    let result = summarise(series);
    check_passive(&result)?;
    Ok(result)
}

/// Two spheres at rest (placed by [`force_at`] before every evaluation), with a skin that
/// covers the whole cycle (so the pair stays listed).
fn pair_at_rest(law: ContactLaw, s: &PullSetup, reach: f64) -> Simulation {
    let mut p = Particles::default();
    p.push(Vec3::zeros(), s.radius, s.density, 0);
    p.push(Vec3::zeros(), s.radius, s.density, 0);
    let skin = 2.0 * (s.depth + reach) + 0.1 * s.radius;
    let mut sim = Simulation::new(
        p,
        PairTable::single("pull", law),
        Vec::new(),
        Boundary::default(),
        1.0,
        skin,
    );
    sim.watchdog.stop_overlap = 0.99;
    sim.watchdog.warn_overlap = 1.0;
    sim
}

/// Place the spheres at `overlap` and evaluate the pair: (signed normal force, active).
fn force_at(sim: &mut Simulation, radius: f64, overlap: f64) -> Result<(f64, bool), EngineError> {
    let half = radius - 0.5 * overlap;
    sim.particles.position[0] = Vec3::new(-half, 0.0, 0.0);
    sim.particles.position[1] = Vec3::new(half, 0.0, 0.0);
    sim.compute_forces()?;
    if sim.neighbors.pairs.is_empty() {
        return Ok((0.0, false));
    }
    let f = sim.pair_force(0);
    Ok((f.normal_force, f.active))
}

/// Relative size, against the cycle's total work Σ |F| |dξ|, of a negative loop energy that
/// is taken for rounding rather than for a law that creates energy.
const MAX_CREATED_ENERGY: f64 = 1e-9;

/// Refuse a cycle that returned more energy than it took: no passive law (springs, dashpots,
/// adhesion, friction) does that, so a plugin's force or memory is wrong.
fn check_passive(r: &PullResult) -> Result<(), EngineError> {
    let work: f64 = r
        .series
        .windows(2)
        .map(|w| {
            0.5 * (w[0].normal_force.abs() + w[1].normal_force.abs())
                * (w[1].overlap - w[0].overlap).abs()
        })
        .sum();
    if r.dissipated < -MAX_CREATED_ENERGY * work {
        return Err(EngineError::Unresolved(format!(
            "the press-and-pull cycle returned {:.3e} more energy than it took ({:.3e} of \
             work in all): the law creates energy, which no passive contact does; check its \
             force and memory",
            -r.dissipated, work
        )));
    }
    Ok(())
}

/// The cycle's figures from its rows.
fn summarise(series: Vec<PullRow>) -> PullResult {
    let out: Vec<&PullRow> = series.iter().filter(|r| !r.loading).collect();
    let max_attraction = out
        .iter()
        .filter(|r| r.active)
        .map(|r| -r.normal_force)
        .fold(0.0, f64::max);
    let force_at_formation = series
        .iter()
        .find(|r| r.loading && r.active)
        .map_or(0.0, |r| r.normal_force);
    let broke = out.windows(2).find(|w| w[0].active && !w[1].active);
    let (break_overlap, force_at_break) = match broke {
        Some(w) => (Some(0.5 * (w[0].overlap + w[1].overlap)), w[0].normal_force),
        None => (None, out.last().map_or(0.0, |r| r.normal_force)),
    };
    // ∮ F dξ: the rows run in along the way in and back out, so one sum over the whole path
    let dissipated = series
        .windows(2)
        .map(|w| 0.5 * (w[0].normal_force + w[1].normal_force) * (w[1].overlap - w[0].overlap))
        .sum::<f64>();
    PullResult {
        max_attraction,
        force_at_formation,
        break_overlap,
        force_at_break,
        dissipated,
        series,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A loop on a linear spring k = 1 to overlap 1: in along F = ξ, out along F = `out` ξ.
    fn cycle(out: f64) -> PullResult {
        let row = |overlap: f64, loading: bool| PullRow {
            overlap,
            normal_force: if loading { overlap } else { out * overlap },
            active: true,
            loading,
        };
        let mut series: Vec<PullRow> = (0..=10).map(|k| row(0.1 * k as f64, true)).collect();
        series.extend((0..=10).rev().map(|k| row(0.1 * k as f64, false)));
        summarise(series)
    }

    #[test]
    fn an_elastic_loop_dissipates_nothing_and_passes() {
        let r = cycle(1.0);
        assert!(r.dissipated.abs() < 1e-12, "{}", r.dissipated);
        check_passive(&r).unwrap();
    }

    #[test]
    fn a_loop_that_returns_more_than_it_took_is_refused() {
        // out along 1.5 ξ: the cycle returns 0.25 more than the 0.5 it took
        let r = cycle(1.5);
        assert!((r.dissipated + 0.25).abs() < 1e-9, "{}", r.dissipated);
        let e = check_passive(&r).unwrap_err().to_string();
        assert!(e.contains("creates energy"), "{e}");
        // a hysteretic law (out along 0.5 ξ) dissipates 0.25 and passes
        let r = cycle(0.5);
        assert!((r.dissipated - 0.25).abs() < 1e-9, "{}", r.dissipated);
        check_passive(&r).unwrap();
    }
}
