//! Lower and upper bounds of the cohesion at failure, per region.
//!
//! Naming follows HSS15: the **highest cohesion** of a region is its lower-bound condition
//! (the cohesion at which the most sensitive element of the elastic field just yields: a body
//! with more cohesion is certainly safe); the **lowest cohesion** is its upper-bound condition
//! (the cohesion at which the region-averaged stress yields, Holsapple 2008: a body with less
//! cohesion certainly fails). The actual cohesion at failure lies between them.

use super::elastic::ElasticField;
use crate::layout::Region;
use crate::stress::PrincipalStresses;
use crate::yield_criterion::YieldCriterion;
use std::f64::consts::FRAC_PI_2;

/// A point of the body, by normalised radius and latitude (degrees; 0 = equator).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PointLocation {
    /// Distance from the centre, normalised by the body radius.
    pub radius: f64,
    /// Latitude in degrees (0 at the equator, 90 at the pole).
    pub latitude_deg: f64,
}

/// The bounds of one region at one spin.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RegionBounds {
    /// Region name (`shell`, `core`, `body`).
    pub region: String,
    /// Upper-bound condition: cohesion at which the region-averaged stress yields
    /// (normalised by π ρ² G R²; negative means no cohesion is needed).
    pub lowest_cohesion: f64,
    /// Lower-bound condition at HSS15's point: the inner equatorial boundary of a shell,
    /// or the centre of a solid region.
    pub highest_cohesion: f64,
    /// Where [`RegionBounds::highest_cohesion`] is evaluated.
    pub highest_cohesion_location: PointLocation,
    /// The strict elastic lower bound: the maximum of the pointwise cohesion demand over the
    /// whole region (≥ `highest_cohesion`; the free surface can govern at low spin).
    pub highest_cohesion_global: f64,
    /// Where the maximum sits.
    pub highest_cohesion_global_location: PointLocation,
    /// Principal values of the region-averaged stress, σ1 ≥ σ2 ≥ σ3.
    pub average_principal_stress: [f64; 3],
}

/// HSS15's most sensitive point of a region: the inner equatorial boundary, or the centre.
pub fn seed_point(region: &Region) -> PointLocation {
    PointLocation {
        radius: region.inner_radius,
        latitude_deg: 0.0,
    }
}

/// Cohesion demanded by the averaged stress of `region` (upper-bound condition).
pub fn averaged_demand(
    field: &ElasticField,
    region: &Region,
    criterion: &dyn YieldCriterion,
    friction_angle: f64,
) -> f64 {
    let avg = field.region_average(region.inner_radius, region.outer_radius);
    let p = PrincipalStresses::from_unsorted([avg[(0, 0)], avg[(1, 1)], avg[(2, 2)]]);
    criterion.cohesion_at_yield(&p, friction_angle)
}

/// Cohesion demanded by the elastic stress at one point.
pub fn point_demand(
    field: &ElasticField,
    at: PointLocation,
    criterion: &dyn YieldCriterion,
    friction_angle: f64,
) -> f64 {
    let p = field.principal_on_meridian(at.radius, at.latitude_deg.to_radians());
    criterion.cohesion_at_yield(&p, friction_angle)
}

/// The maximum pointwise cohesion demand over `region` and where it sits.
///
/// The field depends on the point only through (r, |latitude|), so the search covers the
/// quarter meridian; a 41 × 31 grid seeds a bounded pattern search from the best three grid
/// points and from HSS15's point, refined to 1e-9 in radius and latitude.
pub fn global_point_demand(
    field: &ElasticField,
    region: &Region,
    criterion: &dyn YieldCriterion,
    friction_angle: f64,
) -> (f64, PointLocation) {
    let (a, b) = (region.inner_radius, region.outer_radius);
    let at = |r: f64, lat: f64| field.principal_on_meridian(r, lat);
    let eval = |r: f64, lat: f64| criterion.cohesion_at_yield(&at(r, lat), friction_angle);
    // the demand at (r, lat) if it is at least `floor`: one yield-function call rules out
    // most points without finding their roots
    let at_least = |r: f64, lat: f64, floor: f64| {
        criterion.cohesion_at_yield_if_at_least(&at(r, lat), friction_angle, floor)
    };
    let (nr, nl) = (41usize, 31usize);
    let grid = top_grid_points(nr, nl, (a, b), &at, criterion, friction_angle);
    // HSS15's point first, so that it is reported when it ties with the maximum
    let mut starts: Vec<(f64, f64, f64)> = vec![(eval(a, 0.0), a, 0.0)];
    starts.extend(grid);
    let mut best = (f64::NEG_INFINITY, a, 0.0);
    for (v0, r0, l0) in starts {
        let (mut v, mut r, mut l) = (v0, r0, l0);
        let (mut hr, mut hl) = (
            (b - a).max(1e-12) / (nr - 1) as f64,
            FRAC_PI_2 / (nl - 1) as f64,
        );
        while hr > 1e-10 || hl > 1e-10 {
            let mut moved = false;
            for (dr, dl) in [(hr, 0.0), (-hr, 0.0), (0.0, hl), (0.0, -hl)] {
                let (rt, lt) = ((r + dr).clamp(a, b), (l + dl).clamp(0.0, FRAC_PI_2));
                match at_least(rt, lt, v) {
                    Some(vt) if vt > v => {
                        (v, r, l) = (vt, rt, lt);
                        moved = true;
                    }
                    _ => {}
                }
            }
            if !moved {
                hr *= 0.5;
                hl *= 0.5;
            }
        }
        if v > best.0 + 1e-12 * (1.0 + best.0.abs()) || best.0 == f64::NEG_INFINITY {
            best = (v, r, l);
        }
    }
    (
        best.0,
        PointLocation {
            radius: best.1,
            latitude_deg: best.2.to_degrees(),
        },
    )
}

/// The three most demanding points of an `nr` × `nl` grid over radii `span` and latitudes
/// [0, π/2], as (demand, r, latitude), in the order a stable sort by descending demand gives
/// (ties: grid order). The three points of largest Mohr-Coulomb demand (a cheap guess of the
/// ranking) are judged first, so that the third best rules out most others with one
/// [`YieldCriterion::cohesion_at_yield_if_at_least`] call each.
fn top_grid_points(
    nr: usize,
    nl: usize,
    (a, b): (f64, f64),
    at: &impl Fn(f64, f64) -> PrincipalStresses,
    criterion: &dyn YieldCriterion,
    friction_angle: f64,
) -> Vec<(f64, f64, f64)> {
    // ½(σ1 − σ3) sec φ + ½(σ1 + σ3) tan φ with the trigonometry done once
    let (sec, tan) = (1.0 / friction_angle.cos(), friction_angle.tan());
    let guess =
        |p: &PrincipalStresses| 0.5 * (p.max() - p.min()) * sec + 0.5 * (p.max() + p.min()) * tan;
    let mut points: Vec<(PrincipalStresses, f64, f64)> = Vec::with_capacity(nr * nl);
    for i in 0..nr {
        let r = a + (b - a) * i as f64 / (nr - 1) as f64;
        for j in 0..nl {
            let lat = FRAC_PI_2 * j as f64 / (nl - 1) as f64;
            points.push((at(r, lat), r, lat));
        }
    }
    let mut first: Vec<(f64, usize)> = Vec::with_capacity(4);
    for (k, (p, _, _)) in points.iter().enumerate() {
        let g = guess(p);
        let place = first.iter().position(|o| g > o.0).unwrap_or(first.len());
        if place < 3 {
            first.insert(place, (g, k));
            first.truncate(3);
        }
    }
    let order = first
        .iter()
        .map(|&(_, k)| k)
        .chain((0..points.len()).filter(|k| first.iter().all(|o| o.1 != *k)));
    // the best three so far as (demand, grid index), best first
    let mut best: Vec<(f64, usize)> = Vec::with_capacity(4);
    for k in order {
        let p = &points[k].0;
        let value = if best.len() < 3 {
            Some(criterion.cohesion_at_yield(p, friction_angle))
        } else {
            criterion.cohesion_at_yield_if_at_least(p, friction_angle, best[2].0)
        };
        let Some(v) = value else { continue };
        let beats = |o: &(f64, usize)| v > o.0 || (v == o.0 && k < o.1);
        let place = best.iter().position(beats).unwrap_or(best.len());
        if place < 3 {
            best.insert(place, (v, k));
            best.truncate(3);
        }
    }
    best.into_iter()
        .map(|(v, k)| (v, points[k].1, points[k].2))
        .collect()
}

/// All bounds of one region at the spin of `field`.
pub fn region_bounds(
    field: &ElasticField,
    region: &Region,
    criterion: &dyn YieldCriterion,
    friction_angle: f64,
) -> RegionBounds {
    let avg = field.region_average(region.inner_radius, region.outer_radius);
    let avg_p = PrincipalStresses::from_unsorted([avg[(0, 0)], avg[(1, 1)], avg[(2, 2)]]);
    let at = seed_point(region);
    let (global, global_at) = global_point_demand(field, region, criterion, friction_angle);
    RegionBounds {
        region: region.name.clone(),
        lowest_cohesion: criterion.cohesion_at_yield(&avg_p, friction_angle),
        highest_cohesion: point_demand(field, at, criterion, friction_angle),
        highest_cohesion_location: at,
        highest_cohesion_global: global,
        highest_cohesion_global_location: global_at,
        average_principal_stress: avg_p.0,
    }
}
