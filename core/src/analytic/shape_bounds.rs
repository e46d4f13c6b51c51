//! Bounds and critical spins of each region of a shape from its finite-element field
//! ([`ShapeField`]), with the names of the sphere's ([`super::bounds`]): the **highest
//! cohesion** (lower-bound condition) is the largest cohesion any node of the region demands,
//! the **lowest cohesion** (upper-bound condition) the cohesion the region-averaged stress
//! demands.

use super::critical_spin::{first_crossing, first_spin_where};
use super::shape_field::{ShapeField, ShapePoint, principal};
use crate::analytic::critical_spin::RegionCriticalSpins;
use crate::yield_criterion::YieldCriterion;
use rayon::prelude::*;

/// The bounds of one region of a shape at one spin.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ShapeRegionBounds {
    /// Region name.
    pub region: String,
    /// Upper-bound condition: the cohesion at which the region-averaged stress yields.
    pub lowest_cohesion: f64,
    /// Lower-bound condition at HSS15's point (the inner equatorial point on +x, or the
    /// centre).
    pub highest_cohesion: f64,
    /// Where [`ShapeRegionBounds::highest_cohesion`] is evaluated.
    pub highest_cohesion_location: ShapePoint,
    /// The strict lower bound: the largest nodal demand of the region.
    pub highest_cohesion_global: f64,
    /// Where it sits.
    pub highest_cohesion_global_location: ShapePoint,
    /// Principal values of the region-averaged stress, σ1 ≥ σ2 ≥ σ3.
    pub average_principal_stress: [f64; 3],
}

/// The largest nodal demand of region `region` at spin `spin`, and the node's index.
pub fn most_demanding_node(
    field: &ShapeField,
    region: usize,
    spin: f64,
    criterion: &dyn YieldCriterion,
    friction_angle: f64,
) -> (f64, usize) {
    let count = field.gravity[region].nodes.len();
    let mut best = (f64::NEG_INFINITY, 0);
    for k in 0..count {
        let p = field.nodal_principal(region, k, spin);
        let v = if best.0 == f64::NEG_INFINITY {
            Some(criterion.cohesion_at_yield(&p, friction_angle))
        } else {
            criterion.cohesion_at_yield_if_at_least(&p, friction_angle, best.0)
        };
        if let Some(v) = v.filter(|&v| v > best.0) {
            best = (v, k);
        }
    }
    best
}

/// All bounds of region `region` at spin `spin`.
pub fn shape_region_bounds(
    field: &ShapeField,
    region: usize,
    spin: f64,
    criterion: &dyn YieldCriterion,
    friction_angle: f64,
) -> ShapeRegionBounds {
    let average = principal(&field.average_voigt(region, spin));
    let (global, at) = most_demanding_node(field, region, spin, criterion, friction_angle);
    // a region assigned by element has no HSS15 point: its strict bound stands in
    let seed = if field.by_element {
        at
    } else {
        field.seed_node(region)
    };
    ShapeRegionBounds {
        region: field.regions[region].name.clone(),
        lowest_cohesion: criterion.cohesion_at_yield(&average, friction_angle),
        highest_cohesion: criterion
            .cohesion_at_yield(&field.nodal_principal(region, seed, spin), friction_angle),
        highest_cohesion_location: field.location(region, seed),
        highest_cohesion_global: global,
        highest_cohesion_global_location: field.location(region, at),
        average_principal_stress: average.0,
    }
}

/// Critical spins of region `region` with cohesion `cohesion`.
pub fn shape_region_spins(
    field: &ShapeField,
    region: usize,
    cohesion: f64,
    criterion: &dyn YieldCriterion,
    friction_angle: f64,
) -> RegionCriticalSpins {
    let seed = field.seed_node(region);
    let count = field.gravity[region].nodes.len();
    let any_node_yields = |w: f64| {
        (0..count).into_par_iter().any(|k| {
            let p = field.nodal_principal(region, k, w);
            criterion
                .cohesion_at_yield_if_at_least(&p, friction_angle, cohesion)
                .is_some()
        })
    };
    RegionCriticalSpins {
        region: field.regions[region].name.clone(),
        cohesion,
        lower_bound_spin: (!field.by_element)
            .then(|| {
                first_crossing(
                    |w| {
                        criterion.cohesion_at_yield(
                            &field.nodal_principal(region, seed, w),
                            friction_angle,
                        )
                    },
                    cohesion,
                )
            })
            .flatten(),
        lower_bound_spin_global: first_spin_where(any_node_yields),
        upper_bound_spin: first_crossing(
            |w| {
                criterion
                    .cohesion_at_yield(&principal(&field.average_voigt(region, w)), friction_angle)
            },
            cohesion,
        ),
    }
}
