//! `talus analytic spin-limits`: the spin limits of homogeneous ellipsoids against their
//! aspect ratio, from the volume-averaged stress (`talus_core::shape`, closed form), as
//! Holsapple's (2001, 2007) spin-limit curves. For a given cohesion and each friction angle
//! the averaged stress meets the criterion's demand at no more than the cohesion over a
//! range of spins: a body too flat or too long for its strength fails at rest and holds only
//! from a **lower limit** up (the spin relieves its self-gravity's deviator), and every body
//! fails above its **upper limit** (the upper-bound critical spin of `critical-spin`).
//!
//! Two families, each spinning about its z axis (the shortest axis or an intermediate one):
//! - oblate: semi-axes a = b, c = q a (the Maclaurin-like bodies);
//! - prolate: semi-axes a, b = c = q a (the long axis in the equatorial plane).
//!
//! Aspect ratio q from [`SMALLEST_RATIO`] to 1 (the sphere), spins normalised by sqrt(π G ρ),
//! cohesion by π ρ² G R² with R the radius of the sphere of equal volume. Writes
//! `spin_limits.csv` (family, aspect_ratio, friction_angle_deg, cohesion, lower_limit_spin,
//! upper_limit_spin; both empty where no spin up to [`MAX_SPIN`](talus_core::analytic::critical_spin::MAX_SPIN) holds the body, the upper
//! one empty where none breaks it; elastic_lower_bound_spin, the exact elastic field's lower
//! bound; fem_lower_bound_spin with `--fem N`) and `spin_limits.png/svg` (upper limits bold,
//! lower limits thin, elastic lower bounds dashed, finite elements as markers).

use crate::plot::{Panel, Series, Stroke, write_figure};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use talus_core::analytic::critical_spin::first_spin_after;
use talus_core::analytic::ellipsoid_elastic::lower_bound_spin;
use talus_core::analytic::shape_bounds::shape_region_spins;
use talus_core::analytic::shape_field::{RESOLUTION_RANGE, ShapeField};
use talus_core::error::ConfigError;
use talus_core::io::write_atomic;
use talus_core::layout::{Material, Region};
use talus_core::shape::{averaged_demand, ellipsoid_averaged_stress, equal_volume_axes};
use talus_core::yield_criterion::YieldCriterion;
use talus_plugins::shapes::ellipsoid::Ellipsoid;

/// Smallest aspect ratio sampled.
pub const SMALLEST_RATIO: f64 = 0.2;

/// The two ellipsoid families.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Family {
    /// a = b, c = q a.
    Oblate,
    /// a, b = c = q a.
    Prolate,
}

impl Family {
    /// The family's name in the CSV and the plots.
    pub fn name(self) -> &'static str {
        match self {
            Family::Oblate => "oblate",
            Family::Prolate => "prolate",
        }
    }

    /// Semi-axes (x, y, z) at aspect ratio `q`, scaled to unit equal-volume radius.
    pub fn axes(self, q: f64) -> [f64; 3] {
        equal_volume_axes(match self {
            Family::Oblate => [1.0, 1.0, q],
            Family::Prolate => [1.0, q, q],
        })
    }
}

/// Scan step of the spin, before bisection.
const SCAN_STEP: f64 = 0.002;

/// The range of spins (lower, upper limit) over which the homogeneous ellipsoid `axes`
/// (equal-volume units) with cohesion `cohesion` and friction angle `phi` (radians) holds
/// under `criterion`: the first spin at which the averaged stress's demand falls to the
/// cohesion (0 if it holds at rest) and the next at which it rises above it; `None` where no
/// spin up to [`MAX_SPIN`](talus_core::analytic::critical_spin::MAX_SPIN) does so.
pub fn spin_limits(
    axes: [f64; 3],
    cohesion: f64,
    phi: f64,
    criterion: &dyn YieldCriterion,
) -> (Option<f64>, Option<f64>) {
    let excess =
        |w: f64| averaged_demand(ellipsoid_averaged_stress(axes, w), criterion, phi) - cohesion;
    let holds = |w: f64| excess(w) <= 0.0;
    let lower = if holds(0.0) {
        Some(0.0)
    } else {
        first_spin_after(0.0, SCAN_STEP, holds)
    };
    let upper = lower.and_then(|l| first_spin_after(l, SCAN_STEP, |w| !holds(w)));
    (lower, upper)
}

/// One curve: the family, the friction angle (degrees) and per aspect ratio the (lower,
/// upper) spin limits.
pub type Curve = FamilyCurve<(Option<f64>, Option<f64>)>;

/// One family's curve at one friction angle (degrees): (aspect ratio, value) pairs.
pub type FamilyCurve<T> = (Family, f64, Vec<(f64, T)>);

/// What to compute: the criterion, the cohesion, the friction angles (degrees, each in
/// (0, 90)) and the number of aspect ratios (at least 3).
pub struct SpinLimits<'a> {
    /// The yield criterion.
    pub criterion: &'a dyn YieldCriterion,
    /// Normalised cohesion, ≥ 0.
    pub cohesion: f64,
    /// Friction angles, degrees.
    pub friction_angles_deg: Vec<f64>,
    /// Aspect ratios sampled from [`SMALLEST_RATIO`] to 1.
    pub samples: usize,
    /// With `Some(levels)`, also the finite elements' elastic lower-bound spin of each body
    /// (the first spin at which any node of its finite-element field yields, Poisson's ratio
    /// [`crate::analytic_cmd::DEFAULT_POISSON`]) at that resolution: a cross-check of the
    /// exact field's ([`SpinLimits::exact_curves`]).
    pub fem_resolution: Option<usize>,
}

/// Per family and friction angle, the (aspect ratio, elastic lower-bound spin) curve.
pub type ElasticCurve = FamilyCurve<Option<f64>>;

impl SpinLimits<'_> {
    fn check(&self) -> Result<(), ConfigError> {
        if self.cohesion.is_nan() || self.cohesion < 0.0 {
            return Err(ConfigError::new(
                "--cohesion",
                format!("got {}; expected a number ≥ 0", self.cohesion),
            ));
        }
        if self.friction_angles_deg.is_empty() {
            return Err(ConfigError::new(
                "--friction-angles",
                "empty; give angles in degrees, each in (0, 90), e.g. 20,30,40",
            ));
        }
        if let Some(bad) = self
            .friction_angles_deg
            .iter()
            .find(|&&p| !(p > 0.0 && p < 90.0))
        {
            return Err(ConfigError::new(
                "--friction-angles",
                format!("got {bad}; each angle must be in (0, 90) degrees"),
            ));
        }
        if let Some(n) = self.fem_resolution
            && !RESOLUTION_RANGE.admits(n as f64)
        {
            return Err(ConfigError::new(
                "--fem",
                format!("got {n}; expected a whole number of levels in {RESOLUTION_RANGE}"),
            ));
        }
        if self.samples < 3 {
            return Err(ConfigError::new(
                "--samples",
                format!("got {}; at least 3 aspect ratios are needed", self.samples),
            ));
        }
        Ok(())
    }

    /// The exact elastic lower-bound curves (`analytic::ellipsoid_elastic`: the first spin at
    /// which some point of the body's exact elastic field yields, Poisson's ratio
    /// [`crate::analytic_cmd::DEFAULT_POISSON`]), per family and friction angle.
    pub fn exact_curves(&self) -> Vec<ElasticCurve> {
        self.per_curve(|family, deg, q| {
            lower_bound_spin(
                family.axes(q),
                self.cohesion,
                self.criterion,
                deg.to_radians(),
                crate::analytic_cmd::DEFAULT_POISSON,
            )
        })
    }

    /// The finite-element lower-bound curves (empty without a resolution): one finite-element
    /// solve per family and aspect ratio, every friction angle on it.
    ///
    /// A body the mesh cannot resolve (its elements fold) has no value at that ratio;
    /// `unresolved` collects those as "family q".
    pub fn elastic_curves(&self, unresolved: &mut Vec<String>) -> Vec<ElasticCurve> {
        let Some(levels) = self.fem_resolution else {
            return Vec::new();
        };
        let body = [Region {
            name: "body".into(),
            inner_radius: 0.0,
            outer_radius: 1.0,
            material: Material {
                cohesion: self.cohesion,
            },
        }];
        let mut out = Vec::new();
        for family in [Family::Oblate, Family::Prolate] {
            let mut per_angle: Vec<Vec<(f64, Option<f64>)>> =
                vec![Vec::new(); self.friction_angles_deg.len()];
            for q in self.ratios() {
                let shape = Ellipsoid {
                    axes: family.axes(q),
                };
                let field = ShapeField::solve(
                    &shape,
                    None,
                    &body,
                    crate::analytic_cmd::DEFAULT_POISSON,
                    levels,
                );
                if field.is_err() {
                    unresolved.push(format!("{} {q:.3}", family.name()));
                }
                for (k, deg) in self.friction_angles_deg.iter().enumerate() {
                    let spin = field.as_ref().ok().and_then(|f| {
                        shape_region_spins(f, 0, self.cohesion, self.criterion, deg.to_radians())
                            .lower_bound_spin_global
                    });
                    per_angle[k].push((q, spin));
                }
            }
            for (k, curve) in per_angle.into_iter().enumerate() {
                out.push((family, self.friction_angles_deg[k], curve));
            }
        }
        out
    }

    fn ratios(&self) -> Vec<f64> {
        let n = self.samples;
        (0..n)
            .map(|i| SMALLEST_RATIO + (1.0 - SMALLEST_RATIO) * i as f64 / (n - 1) as f64)
            .collect()
    }

    /// Per family and friction angle, the (aspect ratio, (lower, upper limit)) curve.
    pub fn curves(&self) -> Vec<Curve> {
        self.per_curve(|family, deg, q| {
            spin_limits(
                family.axes(q),
                self.cohesion,
                deg.to_radians(),
                self.criterion,
            )
        })
    }

    /// `value(family, friction angle in degrees, aspect ratio)` at every ratio, per family
    /// and friction angle (oblate first, angles in the given order).
    fn per_curve<T>(&self, value: impl Fn(Family, f64, f64) -> T) -> Vec<FamilyCurve<T>> {
        let mut out = Vec::new();
        for family in [Family::Oblate, Family::Prolate] {
            for &deg in &self.friction_angles_deg {
                let curve = self
                    .ratios()
                    .into_iter()
                    .map(|q| (q, value(family, deg, q)))
                    .collect();
                out.push((family, deg, curve));
            }
        }
        out
    }

    /// Compute and write the CSV and the figure into `out`; the files written, and the bodies
    /// the finite elements could not resolve (see [`SpinLimits::elastic_curves`]).
    pub fn write(&self, out: &Path) -> Result<(Vec<PathBuf>, Vec<String>), ConfigError> {
        self.check()?;
        std::fs::create_dir_all(out).map_err(|e| {
            ConfigError::new("--out", format!("cannot create {}: {e}", out.display()))
        })?;
        let curves = self.curves();
        let mut unresolved = Vec::new();
        let exact = self.exact_curves();
        let fem = self.elastic_curves(&mut unresolved);
        let mut csv = String::from(
            "family,aspect_ratio,friction_angle_deg,cohesion,lower_limit_spin,upper_limit_spin,\
             elastic_lower_bound_spin,fem_lower_bound_spin\n",
        );
        let text = |w: &Option<f64>| w.map_or(String::new(), |w| w.to_string());
        for (c, (family, deg, curve)) in curves.iter().enumerate() {
            for (i, (q, (lo, hi))) in curve.iter().enumerate() {
                let elastic = exact.get(c).and_then(|e| e.2[i].1);
                let fem = fem.get(c).and_then(|e| e.2[i].1);
                let _ = writeln!(
                    csv,
                    "{},{q},{deg},{},{},{},{},{}",
                    family.name(),
                    self.cohesion,
                    text(lo),
                    text(hi),
                    text(&elastic),
                    text(&fem)
                );
            }
        }
        let csv_path = out.join("spin_limits.csv");
        write_atomic(&csv_path, csv.as_bytes())
            .map_err(|e| ConfigError::new("--out", format!("cannot write {e}")))?;
        let stem = out.join("spin_limits");
        write_figure(&stem, &self.panels(&curves, &exact, &fem)).map_err(|e| {
            ConfigError::new("--out", format!("cannot write {}: {e}", stem.display()))
        })?;
        let files = vec![
            csv_path,
            stem.with_extension("png"),
            stem.with_extension("svg"),
        ];
        Ok((files, unresolved))
    }

    fn panels(&self, curves: &[Curve], exact: &[ElasticCurve], fem: &[ElasticCurve]) -> Vec<Panel> {
        [Family::Oblate, Family::Prolate]
            .into_iter()
            .map(|family| Panel {
                title: format!(
                    "{}, {}, c = {} (upper bold, lower thin)",
                    family.name(),
                    self.criterion.label(),
                    self.cohesion
                ),
                x_label: match family {
                    Family::Oblate => "aspect ratio c/a (a = b)".into(),
                    Family::Prolate => "aspect ratio b/a (b = c)".into(),
                },
                y_label: "spin / sqrt(π G ρ)".into(),
                x_range: Some((SMALLEST_RATIO, 1.0)),
                y_range: None,
                series: curves
                    .iter()
                    .filter(|(f, _, _)| *f == family)
                    .enumerate()
                    .flat_map(|(k, (_, deg, curve))| {
                        // a lower limit of 0 (holds at rest) is not drawn
                        let lower = curve
                            .iter()
                            .map(|&(q, (lo, _))| (q, lo.filter(|&w| w > 0.0).unwrap_or(f64::NAN)));
                        let upper = curve
                            .iter()
                            .map(|&(q, (_, hi))| (q, hi.unwrap_or(f64::NAN)));
                        [
                            Series {
                                label: format!("φ = {deg}°"),
                                points: upper.collect(),
                                stroke: Stroke::Bold,
                                color: k,
                            },
                            Series {
                                label: String::new(),
                                points: lower.collect(),
                                stroke: Stroke::Thin,
                                color: k,
                            },
                        ]
                    })
                    .chain(elastic_series(
                        exact,
                        family,
                        Stroke::Dashed,
                        "elastic lower bound",
                    ))
                    .chain(elastic_series(
                        fem,
                        family,
                        Stroke::Markers,
                        "finite elements",
                    ))
                    .collect(),
            })
            .collect()
    }
}

/// The elastic lower-bound series of `family` drawn as `stroke`, coloured as its friction
/// angle's averaged-stress limits, the first labelled `label`.
fn elastic_series(
    elastic: &[ElasticCurve],
    family: Family,
    stroke: Stroke,
    label: &str,
) -> Vec<Series> {
    elastic
        .iter()
        .filter(|(f, _, _)| *f == family)
        .enumerate()
        .map(|(k, (_, _, curve))| Series {
            label: if k == 0 {
                label.to_string()
            } else {
                String::new()
            },
            // 0 (the elastic field already demands more than c at rest) is not drawn: a
            // line down to it would read as a limit that falls steeply with the ratio
            points: curve
                .iter()
                .map(|&(q, w)| (q, w.filter(|&w| w > 0.0).unwrap_or(f64::NAN)))
                .collect(),
            stroke,
            color: k,
        })
        .collect()
}

/// `talus analytic spin-limits`: build the criterion (`mohr-coulomb` by default, or a
/// registered name or inline table) and write the curves; the lines to print.
pub fn run_cli(
    criterion: Option<&str>,
    cohesion: f64,
    friction_angles_deg: &[f64],
    samples: usize,
    fem_resolution: Option<usize>,
    out: &Path,
) -> Result<String, ConfigError> {
    use talus_core::config::{build_plugin_by_name, build_plugin_from_option};
    use talus_core::registry::Category;
    let criterion: Box<dyn YieldCriterion> = match criterion {
        Some(text) => build_plugin_from_option(Category::YieldCriterion, text, "--criterion")?,
        None => build_plugin_by_name(
            Category::YieldCriterion,
            crate::analytic_cmd::DEFAULT_CRITERION,
            "--criterion",
        )?,
    };
    let files = SpinLimits {
        criterion: criterion.as_ref(),
        cohesion,
        friction_angles_deg: friction_angles_deg.to_vec(),
        samples,
        fem_resolution,
    }
    .write(out)?;
    let (files, unresolved) = files;
    let mut lines: Vec<String> = files
        .iter()
        .map(|p| format!("wrote {}", p.display()))
        .collect();
    if !unresolved.is_empty() {
        lines.push(format!(
            "no elastic lower bound (the finite-element mesh folds) for: {}",
            unresolved.join(", ")
        ));
    }
    Ok(lines.join("\n"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use talus_core::config::build_plugin_by_name;
    use talus_core::registry::Category;
    use talus_plugins as _;

    fn mohr_coulomb() -> Box<dyn YieldCriterion> {
        build_plugin_by_name(Category::YieldCriterion, "mohr-coulomb", "t").unwrap()
    }

    /// A cohesionless sphere: σ̄ = ((Ω² − 4/3)/5, same, −4/15), and Mohr-Coulomb's
    /// σ1 − σ3 + (σ1 + σ3) sin φ = 0 gives Ω² = 8 sin φ / (3 (1 + sin φ)) in closed form;
    /// both families end there at q = 1.
    #[test]
    fn the_cohesionless_sphere_limit_in_closed_form() {
        let mc = mohr_coulomb();
        for deg in [10.0f64, 30.0, 45.0] {
            let s = deg.to_radians().sin();
            let want = (8.0 * s / (3.0 * (1.0 + s))).sqrt();
            for family in [Family::Oblate, Family::Prolate] {
                let (lo, hi) = spin_limits(family.axes(1.0), 0.0, deg.to_radians(), mc.as_ref());
                assert_eq!(lo, Some(0.0));
                let w = hi.unwrap();
                assert!((w - want).abs() < 1e-9, "{deg}: {w} vs {want}");
            }
        }
    }

    /// Friction and cohesion both raise the limit; at fixed φ an elongated prolate body
    /// fails at a lower spin than the sphere (its long axis carries the centrifugal load).
    #[test]
    fn limits_grow_with_strength_and_fall_with_elongation() {
        let mc = mohr_coulomb();
        let spin = |family: Family, q, c, deg: f64| {
            spin_limits(family.axes(q), c, deg.to_radians(), mc.as_ref())
                .1
                .unwrap()
        };
        for family in [Family::Oblate, Family::Prolate] {
            for q in [0.4, 0.7] {
                assert!(spin(family, q, 0.0, 20.0) < spin(family, q, 0.0, 40.0));
                assert!(spin(family, q, 0.0, 30.0) < spin(family, q, 0.05, 30.0));
            }
        }
        assert!(spin(Family::Prolate, 0.5, 0.0, 30.0) < spin(Family::Prolate, 1.0, 0.0, 30.0));
    }

    /// A cohesionless oblate body flatter than its friction allows fails at rest and holds
    /// only from a lower limit up; at that limit and at the upper one the averaged stress sits
    /// exactly on the Mohr-Coulomb surface.
    #[test]
    fn a_flat_cohesionless_body_needs_spin_to_stand() {
        let mc = mohr_coulomb();
        let phi = 20f64.to_radians();
        let axes = Family::Oblate.axes(0.35);
        let (lo, hi) = spin_limits(axes, 0.0, phi, mc.as_ref());
        let (lo, hi) = (lo.unwrap(), hi.unwrap());
        assert!(lo > 0.1 && hi > lo + 0.1, "{lo} {hi}");
        for w in [lo, hi] {
            let d = averaged_demand(ellipsoid_averaged_stress(axes, w), mc.as_ref(), phi);
            assert!(d.abs() < 1e-9, "demand {d} at {w}");
        }
        let d = averaged_demand(
            ellipsoid_averaged_stress(axes, 0.5 * (lo + hi)),
            mc.as_ref(),
            phi,
        );
        assert!(d < 0.0);
    }

    #[test]
    fn bad_requests_name_the_flag() {
        let mc = mohr_coulomb();
        let base = || SpinLimits {
            criterion: mc.as_ref(),
            cohesion: 0.0,
            friction_angles_deg: vec![30.0],
            samples: 11,
            fem_resolution: None,
        };
        let mut s = base();
        s.friction_angles_deg = vec![30.0, 95.0];
        assert!(
            s.check()
                .unwrap_err()
                .to_string()
                .contains("--friction-angles")
        );
        let mut s = base();
        s.samples = 2;
        assert!(s.check().unwrap_err().to_string().contains("--samples"));
        let mut s = base();
        s.cohesion = -0.1;
        assert!(s.check().unwrap_err().to_string().contains("--cohesion"));
        let mut s = base();
        s.fem_resolution = Some(1);
        assert!(s.check().unwrap_err().to_string().contains("--fem"));
        assert!(base().check().is_ok());
    }

    /// The exact elastic lower bound of the q = 1 body is the sphere's closed-form one (to
    /// 1e-4), below the averaged-stress upper limit; the finite elements at 6 levels follow
    /// the exact bound within 3e-3 at every ratio, the flattest (q = 0.2, which folded a mesh
    /// stretched along the ball's own rays) included; the point bound lies below the
    /// average's wherever both exist.
    #[test]
    fn the_elastic_lower_bounds_are_the_spheres_and_agree_with_finite_elements() {
        use talus_core::analytic::critical_spin::region_critical_spins;
        let mc = mohr_coulomb();
        let s = SpinLimits {
            criterion: mc.as_ref(),
            cohesion: 0.1,
            friction_angles_deg: vec![35.0],
            samples: 3,
            fem_resolution: Some(6),
        };
        let mut unresolved = Vec::new();
        let fem = s.elastic_curves(&mut unresolved);
        let exact = s.exact_curves();
        assert!(unresolved.is_empty(), "{unresolved:?}");
        let body = Region {
            name: "body".into(),
            inner_radius: 0.0,
            outer_radius: 1.0,
            material: Material { cohesion: 0.1 },
        };
        let phi = 35f64.to_radians();
        let want = region_critical_spins(
            &body,
            0.1,
            mc.as_ref(),
            phi,
            crate::analytic_cmd::DEFAULT_POISSON,
        )
        .lower_bound_spin_global
        .unwrap();
        for ((family, _, curve), (_, _, fem_curve)) in exact.iter().zip(&fem) {
            let (q, got) = curve[2];
            let got = got.unwrap();
            assert!(
                q == 1.0 && (got - want).abs() < 1e-4,
                "{family:?}: {got} vs {want}"
            );
            for (&(q, e), &(_, f)) in curve.iter().zip(fem_curve) {
                let (e, f) = (e.unwrap(), f.unwrap());
                assert!((e - f).abs() < 3e-3, "{family:?} {q}: exact {e}, fem {f}");
                let (_, upper) = spin_limits(family.axes(q), 0.1, phi, mc.as_ref());
                if let Some(u) = upper {
                    assert!(e <= u + 1e-9, "{family:?} {q}: lower {e} above upper {u}");
                }
            }
        }
    }
}
