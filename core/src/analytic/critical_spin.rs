//! Critical spins: for a given cohesion, the smallest spin at which each bound is reached.

use super::bounds::{averaged_demand, global_point_demand, point_demand, seed_point};
use super::elastic::ElasticField;
use crate::layout::Region;
use crate::yield_criterion::YieldCriterion;

/// Highest spin searched (normalised). Far above the escape spin sqrt(8/3); a bound not reached
/// by then is reported as `None`.
pub const MAX_SPIN: f64 = 4.0;
/// Scan step before bisection (normalised spin).
const SCAN_STEP: f64 = 0.005;

/// Critical spins of one region for one cohesion.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RegionCriticalSpins {
    /// Region name.
    pub region: String,
    /// The cohesion used (normalised by π ρ² G R²).
    pub cohesion: f64,
    /// Lower-bound spin: HSS15's most sensitive point first yields.
    pub lower_bound_spin: Option<f64>,
    /// Lower-bound spin from the maximum over the whole region (≤ `lower_bound_spin`).
    pub lower_bound_spin_global: Option<f64>,
    /// Upper-bound spin: the region-averaged stress yields.
    pub upper_bound_spin: Option<f64>,
}

/// The smallest spin in [0, MAX_SPIN] with `demand(spin) >= cohesion`, by a scan and then
/// bisection to 1e-12. `Some(0.0)` if the demand already exceeds the cohesion at rest.
pub fn first_crossing(demand: impl Fn(f64) -> f64, cohesion: f64) -> Option<f64> {
    first_spin_where(|w| demand(w) - cohesion >= 0.0)
}

/// The smallest spin in [0, MAX_SPIN] at which `reached` holds (`Some(0.0)` if it holds at
/// rest), by [`first_spin_after`] with the scan step of the critical spins.
pub fn first_spin_where(reached: impl Fn(f64) -> bool) -> Option<f64> {
    if reached(0.0) {
        return Some(0.0);
    }
    first_spin_after(0.0, SCAN_STEP, reached)
}

/// The first spin in (`from`, MAX_SPIN] at which `reached` holds: a scan in steps of `step`
/// finds the first sample where it does, and bisection between it and the sample before
/// narrows the change to 1e-12. `None` if no sample holds. A predicate that changes more
/// than once within one step is seen at its first change only where a sample shows it.
pub fn first_spin_after(from: f64, step: f64, reached: impl Fn(f64) -> bool) -> Option<f64> {
    let n = ((MAX_SPIN - from) / step).ceil() as usize;
    let mut lo = from;
    for i in 1..=n {
        let hi = (from + i as f64 * step).min(MAX_SPIN);
        if reached(hi) {
            let (mut a, mut b) = (lo, hi);
            while b - a > 1e-12 {
                let m = 0.5 * (a + b);
                if reached(m) {
                    b = m;
                } else {
                    a = m;
                }
            }
            return Some(b);
        }
        lo = hi;
    }
    None
}

/// Critical spins of `region` with cohesion `cohesion`.
pub fn region_critical_spins(
    region: &Region,
    cohesion: f64,
    criterion: &dyn YieldCriterion,
    friction_angle: f64,
    poisson_ratio: f64,
) -> RegionCriticalSpins {
    let field = |w: f64| ElasticField::new(w, poisson_ratio);
    let at = seed_point(region);
    RegionCriticalSpins {
        region: region.name.clone(),
        cohesion,
        lower_bound_spin: first_crossing(
            |w| point_demand(&field(w), at, criterion, friction_angle),
            cohesion,
        ),
        lower_bound_spin_global: first_crossing(
            |w| global_point_demand(&field(w), region, criterion, friction_angle).0,
            cohesion,
        ),
        upper_bound_spin: first_crossing(
            |w| averaged_demand(&field(w), region, criterion, friction_angle),
            cohesion,
        ),
    }
}
