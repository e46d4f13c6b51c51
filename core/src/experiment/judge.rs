//! The yield criteria of an experiment, side by side: names for the outputs, the cohesion a
//! stress state demands, and the analytic bounds of every region under every criterion.

use crate::analytic::critical_spin::region_critical_spins;
use crate::analytic::shape_bounds::shape_region_spins;
use crate::analytic::shape_field::ShapeField;
use crate::layout::Region;
use crate::stress::PrincipalStresses;
use crate::yield_criterion::YieldCriterion;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The critical spins (normalised by sqrt(π G ρ)) of one region under one criterion; `None`
/// where the bound is never reached below the scan's end.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RegionSpins {
    /// The region's bulk cohesion the bounds are computed for (normalised).
    pub cohesion: f64,
    /// Lower bound at HSS15's point (inner equator of a shell, centre of a core).
    pub lower_bound_spin: Option<f64>,
    /// Lower bound from the maximum demand over the region.
    pub lower_bound_spin_global: Option<f64>,
    /// Upper bound (the region-averaged stress yields).
    pub upper_bound_spin: Option<f64>,
}

impl RegionSpins {
    /// The spins of `s`, computed for bulk cohesion `cohesion`.
    fn of(cohesion: f64, s: &crate::analytic::critical_spin::RegionCriticalSpins) -> Self {
        Self {
            cohesion,
            lower_bound_spin: s.lower_bound_spin,
            lower_bound_spin_global: s.lower_bound_spin_global,
            upper_bound_spin: s.upper_bound_spin,
        }
    }
}

/// Column names for the criteria: the model name (`mohr_coulomb`) where it is unique in the
/// list, else the label made lower-case with `_` for every other character.
pub fn column_names(criteria: &[Box<dyn YieldCriterion>]) -> Vec<String> {
    let model = |c: &dyn YieldCriterion| {
        serde_json::to_value(c)
            .ok()
            .and_then(|v| v.get("model").and_then(|m| m.as_str()).map(String::from))
            .unwrap_or_else(|| c.label())
    };
    let models: Vec<String> = criteria.iter().map(|c| model(c.as_ref())).collect();
    let slug = |s: &str| {
        s.chars()
            .map(|ch| {
                if ch.is_ascii_alphanumeric() {
                    ch.to_ascii_lowercase()
                } else {
                    '_'
                }
            })
            .collect::<String>()
            .split('_')
            .filter(|p| !p.is_empty())
            .collect::<Vec<_>>()
            .join("_")
    };
    criteria
        .iter()
        .zip(&models)
        .map(|(c, m)| {
            if models.iter().filter(|o| *o == m).count() == 1 {
                slug(m)
            } else {
                slug(&c.label())
            }
        })
        .collect()
}

/// The cohesion each criterion demands of `stress` (signed; normalised by `unit`).
pub fn demands(
    stress: &PrincipalStresses,
    criteria: &[Box<dyn YieldCriterion>],
    friction_angle: f64,
    unit: f64,
) -> Vec<f64> {
    criteria
        .iter()
        .map(|c| c.cohesion_at_yield(stress, friction_angle) / unit)
        .collect()
}

/// Per criterion label, per region name: the critical spins of the region with its own
/// cohesion `cohesion[k]` (normalised).
pub fn bounds_by_criterion(
    regions: &[Region],
    cohesion: &[f64],
    criteria: &[Box<dyn YieldCriterion>],
    friction_angle: f64,
    poisson_ratio: f64,
) -> BTreeMap<String, BTreeMap<String, RegionSpins>> {
    criteria
        .iter()
        .map(|c| {
            let per_region = regions
                .iter()
                .zip(cohesion)
                .map(|(g, &coh)| {
                    let s =
                        region_critical_spins(g, coh, c.as_ref(), friction_angle, poisson_ratio);
                    (g.name.clone(), RegionSpins::of(coh, &s))
                })
                .collect();
            (c.label(), per_region)
        })
        .collect()
}

/// [`bounds_by_criterion`] for regions assigned element by element: the critical spins of
/// each region of the finite-element `field` with its own cohesion `cohesion[k]`. There is no
/// HSS15 point (`lower_bound_spin` is null); the lower bound is the largest demand over the
/// region's nodes (`lower_bound_spin_global`).
pub fn fem_bounds_by_criterion(
    field: &ShapeField,
    cohesion: &[f64],
    criteria: &[Box<dyn YieldCriterion>],
    friction_angle: f64,
) -> BTreeMap<String, BTreeMap<String, RegionSpins>> {
    criteria
        .iter()
        .map(|c| {
            let per_region = field
                .regions
                .iter()
                .zip(cohesion)
                .enumerate()
                .map(|(k, (g, &coh))| {
                    let s = shape_region_spins(field, k, coh, c.as_ref(), friction_angle);
                    (g.name.clone(), RegionSpins::of(coh, &s))
                })
                .collect();
            (c.label(), per_region)
        })
        .collect()
}

/// Per criterion label, per region name: the demand at the peak (`demands[region][criterion]`).
pub fn keyed_demands(
    regions: &[Region],
    criteria: &[Box<dyn YieldCriterion>],
    demands: &[Vec<f64>],
) -> BTreeMap<String, BTreeMap<String, f64>> {
    criteria
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let per_region = regions
                .iter()
                .zip(demands)
                .map(|(g, d)| (g.name.clone(), d[k]))
                .collect();
            (c.label(), per_region)
        })
        .collect()
}
