//! Running the lab: a random gas compressed isotropically to each confining pressure, then
//! sheared along a stress path by the servo, with the curves, peaks and critical states.

use super::cell::{AxisControl, Cell, CellState, Servo, periodic_box};
use super::config::{LabConfig, POROSITY_TOLERANCE, TestSpec};
use crate::dem::config::PairTable;
use crate::dem::particles::{Particles, Vec3};
use crate::dem::simulation::Simulation;
use crate::experiment::builder::SplitMix;
use crate::stress::PrincipalStresses;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Steps between two servo updates.
const SEGMENT: u64 = 20;
/// Solid fraction of the initial gas.
const GAS_SOLID_FRACTION: f64 = 0.2;
/// Relative stress tolerance of the preparation's equilibrium.
const PREP_TOLERANCE: f64 = 0.01;
/// Fraction of the stress error the servo corrects per segment while shearing (measured: 0.05
/// let the held stresses drift by 26-28 % of p in a 300-grain cell at I = 1e-3, 0.5 by 3 %,
/// 1.0 by 1.8 % at worst and 1.6 % rms, 2.0 by 1.8 % and 0.8 % rms, but 2.0 oscillates in the
/// stiffer cells of grains with rolling resistance; the gain is against the affine (Voigt)
/// estimate of the stiffness, which overestimates the real one, so 1.0 cannot overshoot).
const SERVO_GAIN: f64 = 1.0;
/// Fraction of the summed stress error corrected per segment while shearing.
const SERVO_INTEGRAL_GAIN: f64 = 0.05;
/// Largest drift of a held stress (over max(p, |s_axial − p|)) that a test may report; beyond,
/// it fails.
const MAX_SERVO_ERROR: f64 = 0.05;
/// Servo segments over which a held stress's error is averaged to tell a drift (the servo
/// losing the stress) from the cell's own fluctuation (200 steps, several contact periods: a
/// stiff bonded cell at low confinement rings by up to ±20 % of p from one segment to the
/// next at the start of shearing, with a mean that holds within 1-2 %).
const DRIFT_WINDOW: usize = 10;

/// One row of a test's curve. Stresses are compressive magnitudes s1 ≥ s2 ≥ s3 (stress).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurveRow {
    /// Axial compressive strain, engineering: (L0 − L)/L0 (negative in a tension test).
    pub axial_strain: f64,
    /// Volumetric strain, compression positive: (V0 − V)/V0.
    pub volumetric_strain: f64,
    /// Principal compressive stresses s1 ≥ s2 ≥ s3.
    pub s: [f64; 3],
    /// Porosity.
    pub porosity: f64,
    /// Mean contacts per grain.
    pub coordination: f64,
}

/// A principal state, reported tension positive as everywhere in talus (σ1 ≥ σ2 ≥ σ3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StatePoint {
    /// σ1 ≥ σ2 ≥ σ3, tension positive (stress).
    pub sigma: [f64; 3],
    /// Axial compressive strain at that state.
    pub axial_strain: f64,
}

/// The outcome of one test at one confining pressure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TestResult {
    /// Test kind (`triaxial-compression`, ...).
    pub kind: String,
    /// Confining pressure (compressive magnitude).
    pub confining: f64,
    /// b = (s2 − s3)/(s1 − s3) asked for.
    pub b: f64,
    /// The law's interparticle tensile strength σ_yy (stress), if it has one.
    pub tensile_strength: Option<f64>,
    /// The state of largest deviator s1 − s3.
    pub peak: StatePoint,
    /// The mean state over the last fifth of the strain budget (null where the servo lost the
    /// held stresses there by more than 5 % of the stress scale).
    pub critical: Option<StatePoint>,
    /// Largest drift of the held stresses (as `servo_error`) over the last fifth of the strain
    /// budget; null where no servo update fell in it.
    pub critical_servo_error: Option<f64>,
    /// Porosity after the isotropic compression.
    pub porosity: f64,
    /// Coordination after the isotropic compression.
    pub coordination: f64,
    /// The preparation friction the cell was last compressed with (lowered from
    /// `sample.preparation_friction` to reach a `target_porosity`).
    #[serde(default)]
    pub preparation_friction: f64,
    /// I = ε̇ d sqrt(ρ/p) of the axial drive.
    pub inertial_number: f64,
    /// Largest drift of the held stresses from the start of shearing to the peak: the largest
    /// mean error of either over 10 consecutive servo segments (200 steps), over the stress
    /// scale max(p, |s_axial − p|); null where nothing was measured (a peak at the first
    /// state). A test fails beyond 0.05.
    pub servo_error: Option<f64>,
    /// Root mean square of the held stresses' segment-by-segment errors from the start of
    /// shearing to the peak (same scale; the cell's fluctuation included); null where nothing
    /// was measured.
    pub servo_error_rms: Option<f64>,
    /// The larger error of the two held stresses in the peak state itself (same scale); null
    /// where nothing was measured. A test fails beyond 0.05.
    #[serde(default)]
    pub peak_servo_error: Option<f64>,
    /// Steps taken (preparation and shearing).
    pub steps: u64,
    /// The curve.
    #[serde(skip)]
    pub curve: Vec<CurveRow>,
}

/// Radii and time step of the sample.
struct Grains {
    min_radius: f64,
    max_radius: f64,
    mean_diameter: f64,
    dt: f64,
}

fn grains_of(cfg: &LabConfig, p_max: f64) -> Grains {
    let s = &cfg.sample;
    let q = s.radius_ratio;
    let max_radius = 2.0 * s.radius / (1.0 + q);
    let min_radius = q * max_radius;
    let d = 2.0 * s.radius;
    let force = largest_contact_force(p_max, d);
    let m_eff = 0.5 * s.density * 4.0 / 3.0 * PI * min_radius.powi(3);
    let dt = cfg
        .pair_table(0, false)
        .laws
        .iter()
        .map(|law| {
            let w = crate::dem::contact::ContactWork::default();
            let k_lin = law.normal.elastic(pressed_overlap(cfg, law, force), &w).1;
            PI * (m_eff / k_lin).sqrt()
        })
        .fold(f64::INFINITY, f64::min)
        / cfg.steps_per_contact;
    Grains {
        min_radius,
        max_radius,
        mean_diameter: d,
        dt,
    }
}

/// The stiffest contact force expected: the Rumpf force at the largest pressure `p_max`
/// (porosity 0.4, six contacts) between grains of diameter `d`.
fn largest_contact_force(p_max: f64, d: f64) -> f64 {
    p_max * PI * d * d / (0.6 * 6.0)
}

/// The overlap at which the law's power-law spring carries `force`.
fn pressed_overlap(cfg: &LabConfig, law: &crate::dem::contact::ContactLaw, force: f64) -> f64 {
    let w = crate::dem::contact::ContactWork::default();
    (force / law.normal.elastic(1.0, &w).0).powf(1.0 / cfg.power)
}

/// The cell's step against the step limits of every law of the variant
/// ([`crate::dem::step_limit`]) for two of the smallest grains pressed as at the largest
/// pressure, meeting at the speed a grain reaches under that pressure's force over a radius.
fn check_step(cfg: &LabConfig, variant: usize, g: &Grains, p_max: f64) -> Result<(), String> {
    use crate::dem::step_limit::{PairScale, StepLimits};
    let force = largest_contact_force(p_max, g.mean_diameter);
    let pair = PairScale::equal_spheres(g.min_radius, cfg.sample.density, 1.0, 0.0);
    let speed = (force * g.min_radius / pair.mass).sqrt();
    let (prepare, shear) = (
        cfg.pair_table(variant, true),
        cfg.pair_table(variant, false),
    );
    for law in prepare.laws.iter().chain(&shear.laws) {
        let pair = PairScale {
            speed,
            overlap: pressed_overlap(cfg, law, force),
            ..pair
        };
        StepLimits::of(law, &pair)
            .check(g.dt)
            .map_err(|e| format!("time.steps_per_contact: {e}; raise it"))?;
    }
    Ok(())
}

/// A random gas of non-overlapping grains in a cube at solid fraction [`GAS_SOLID_FRACTION`].
fn gas(cfg: &LabConfig, g: &Grains) -> (Particles, f64) {
    let s = &cfg.sample;
    let mut rng = SplitMix(s.seed ^ 0x1AB_0001);
    let radii: Vec<f64> = (0..s.grains)
        .map(|_| g.min_radius + (g.max_radius - g.min_radius) * rng.uniform())
        .collect();
    let solid: f64 = radii.iter().map(|a| 4.0 / 3.0 * PI * a.powi(3)).sum();
    let side = (solid / GAS_SOLID_FRACTION).cbrt();
    let mut p = Particles::default();
    let cell = 2.0 * g.max_radius;
    let cells = (side / cell).floor().max(1.0) as i64;
    let mut grid: std::collections::HashMap<[i64; 3], Vec<usize>> = Default::default();
    let key = |x: &Vec3| {
        [0, 1, 2].map(|k| ((x[k] / side * cells as f64).floor() as i64).rem_euclid(cells))
    };
    let box_ = periodic_box([0.0; 3], [side; 3]);
    for &a in &radii {
        loop {
            let x = Vec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * side;
            let k = key(&x);
            let free = (-1..=1).all(|dx| {
                (-1..=1).all(|dy| {
                    (-1..=1).all(|dz| {
                        let c = [0, 1, 2].map(|m| (k[m] + [dx, dy, dz][m]).rem_euclid(cells));
                        grid.get(&c).is_none_or(|list| {
                            list.iter().all(|&j| {
                                box_.displacement(&x, &p.position[j]).norm() >= a + p.radius[j]
                            })
                        })
                    })
                })
            });
            if free {
                grid.entry(k).or_default().push(p.len());
                p.push(x, a, s.density, 0);
                break;
            }
        }
    }
    (p, side)
}

fn new_cell(cfg: &LabConfig, g: &Grains, table: PairTable) -> Cell {
    let (p, side) = gas(cfg, g);
    let sim = Simulation::new(
        p,
        table,
        Vec::new(),
        periodic_box([0.0; 3], [side; 3]),
        g.dt,
        0.2 * cfg.sample.radius,
    );
    Cell {
        sim,
        lo: [0.0; 3],
        len: [side; 3],
    }
}

/// Whether every axis holds its target within the tolerance.
fn at_rest(state: &CellState, target: f64) -> bool {
    (0..3).all(|a| (state.stress[(a, a)] - target).abs() <= PREP_TOLERANCE * target.abs())
}

/// What the preparation of one cell did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Preparation {
    /// Steps taken.
    pub steps: u64,
    /// The preparation friction the cell was last settled with (its start value unless a
    /// `target_porosity` lowered it).
    pub friction: f64,
}

/// Compress the gas isotropically to pressure p with the preparation law, densify it to the
/// `target_porosity` if there is one, then switch to the test law and settle again.
fn prepare(
    cell: &mut Cell,
    cfg: &LabConfig,
    variant: usize,
    g: &Grains,
    p: f64,
) -> Result<Preparation, String> {
    let rate = 1e-2 * (p / cfg.sample.density).sqrt() / g.mean_diameter;
    let mut servo = Servo::new(0.05, 0.0, rate);
    let duration = SEGMENT as f64 * cell.sim.dt;
    // the gas must shrink to about 0.6 solid fraction: ln(3)/3 per axis at the full rate
    let budget = (20.0 * (3f64.ln() / 3.0) / (rate * duration)) as u64 * SEGMENT + 200_000;
    let mut steps = settle_at(cell, &mut servo, p, budget)?;
    let mut friction = cfg.sample.preparation_friction;
    if let Some(target) = cfg.sample.target_porosity {
        let (more, lowered) = densify(cell, cfg, variant, target, p, (&mut servo, budget))?;
        steps += more;
        friction = lowered;
    }
    // the test law takes over from the state the preparation settled in, which drives one
    // servo segment before the settling counts again (the order of the steps before
    // target_porosity existed, so that earlier lab results are reproduced)
    let settled = cell.measure();
    cell.sim.table = cfg.pair_table(variant, false);
    steps += servo_segment(cell, &mut servo, p, &settled)?;
    steps += settle_at(cell, &mut servo, p, budget)?;
    cell.sim.boundary.strain_rate = None;
    Ok(Preparation { steps, friction })
}

/// One servo update towards pressure p on every axis from the measured `state`, and the
/// segment it drives; the steps.
fn servo_segment(
    cell: &mut Cell,
    servo: &mut Servo,
    p: f64,
    state: &CellState,
) -> Result<u64, String> {
    let control = [AxisControl::Stress(-p); 3];
    let duration = SEGMENT as f64 * cell.sim.dt;
    let rates = servo.rates(&control, state, duration);
    cell.deform(rates, SEGMENT)
        .map_err(|e| format!("preparation at p = {p}: {e}"))?;
    Ok(SEGMENT)
}

/// Drive the cell by the servo until every axis has held pressure p for ten segments in a
/// row. Returns the steps taken; more than `budget` is an error.
fn settle_at(cell: &mut Cell, servo: &mut Servo, p: f64, budget: u64) -> Result<u64, String> {
    let (mut steps, mut calm) = (0u64, 0);
    while steps < budget {
        let state = cell.measure();
        calm = if at_rest(&state, -p) { calm + 1 } else { 0 };
        if calm >= 10 {
            return Ok(steps);
        }
        steps += servo_segment(cell, servo, p, &state)?;
    }
    Err(format!(
        "preparation at p = {p}: the cell did not settle at the pressure within {budget} steps (stress {:?})",
        [0, 1, 2].map(|a| cell.measure().stress[(a, a)])
    ))
}

/// Lower the preparation friction from its start value in steps of a tenth of it, settling
/// at pressure p after each, until the porosity lies within [`POROSITY_TOLERANCE`] of
/// `target` (as YADE's periodic triaxial scripts reach a porosity by lowering the compaction
/// friction). A step that packs the cell past the target is undone and halved. Returns the
/// steps taken and the friction reached; a target the schedule cannot reach is an error
/// naming `sample.target_porosity` and what the preparation did reach. Each settling is
/// [`settle_at`] with the preparation's servo and step budget.
fn densify(
    cell: &mut Cell,
    cfg: &LabConfig,
    variant: usize,
    target: f64,
    p: f64,
    (servo, budget): (&mut Servo, u64),
) -> Result<(u64, f64), String> {
    let start = cfg.sample.preparation_friction;
    let mut porosity = cell.measure().porosity;
    if porosity < target - POROSITY_TOLERANCE {
        return Err(format!(
            "sample.target_porosity = {target:.4}: at p = {p} the preparation at its starting friction {start} already packs the cell to porosity {porosity:.4}; start looser (raise sample.preparation_friction) or lower target_porosity"
        ));
    }
    let (mut friction, mut step, mut steps) = (start, 0.1 * start, 0u64);
    while porosity > target + POROSITY_TOLERANCE {
        if friction == 0.0 {
            return Err(format!(
                "sample.target_porosity = {target:.4}: at p = {p} the densest packing the preparation reaches (friction 0) has porosity {porosity:.4}; allowed: targets of at least {:.4} at this pressure",
                porosity - POROSITY_TOLERANCE
            ));
        }
        let saved = (cell.sim.export_state(), cell.len, cell.sim.boundary.clone());
        let next = (friction - step).max(0.0);
        cell.sim.table = cfg.preparation_table_at(variant, next);
        steps += settle_at(cell, servo, p, budget)?;
        let packed = cell.measure().porosity;
        if packed < target - POROSITY_TOLERANCE && step > 1e-3 * start {
            let (state, len, boundary) = saved;
            cell.sim.table = cfg.preparation_table_at(variant, friction);
            cell.sim.import_state(state);
            cell.len = len;
            cell.sim.boundary = boundary;
            step *= 0.5;
            continue;
        }
        (friction, porosity) = (next, packed);
    }
    if porosity < target - POROSITY_TOLERANCE {
        return Err(format!(
            "sample.target_porosity = {target:.4}: at p = {p} lowering the preparation friction by {step:.2e} still packs the cell past it (porosity {porosity:.4}); widen the target or change the seed"
        ));
    }
    Ok((steps, friction))
}

/// A cell of the config's sample prepared at confining pressure `p` with law `variant`, as a
/// test starts from (the gas compressed, densified to a `target_porosity` if one is given,
/// then settled with the test law), with its measured state and what the preparation did.
pub fn prepare_cell(
    cfg: &LabConfig,
    variant: usize,
    p: f64,
) -> Result<(Cell, CellState, Preparation), String> {
    let (cell, _, preparation) = prepared(cfg, variant, p)?;
    let state = cell.measure();
    Ok((cell, state, preparation))
}

/// Most steps one test may shear for: 200 times the calibration presets' 5e5 (a 500-grain
/// test that long takes about a day); beyond it a budget is a typo or an endless run.
pub const MAX_SHEAR_STEPS: f64 = 1.0e8;

/// Refuse a campaign whose tests would shear for more than [`MAX_SHEAR_STEPS`] steps (a
/// tiny `inertial_number`, a huge `axial_strain` or `time.steps_per_contact`), naming the key
/// to change, before any cell is prepared.
pub fn check_budget(cfg: &LabConfig) -> Result<(), crate::error::ConfigError> {
    let p_max = cfg
        .tests
        .iter()
        .flat_map(|t| t.confining.iter().copied())
        .fold(0.0, f64::max);
    let g = grains_of(cfg, p_max);
    for (k, test) in cfg.tests.iter().enumerate() {
        for &p in &test.confining {
            let rate = test.inertial_number * (p / cfg.sample.density).sqrt() / g.mean_diameter;
            let steps = test.axial_strain / (rate * g.dt);
            if steps <= MAX_SHEAR_STEPS {
                continue;
            }
            // the share of the time step: at the default 25 steps per contact, is it fine?
            let key = if steps * 25.0 / cfg.steps_per_contact <= MAX_SHEAR_STEPS {
                "time.steps_per_contact".to_string()
            } else {
                format!("test[{k}].inertial_number")
            };
            return Err(crate::error::ConfigError::new(
                key,
                format!(
                    "test[{k}] at p = {p} would shear for {steps:.3e} steps (axial_strain {} at \
                     I = {:e}, dt = {:.3e}): more than the {MAX_SHEAR_STEPS:e} a test may take; \
                     raise inertial_number or lower axial_strain or time.steps_per_contact",
                    test.axial_strain, test.inertial_number, g.dt
                ),
            ));
        }
    }
    Ok(())
}

/// The grains and time step of the whole campaign (set by its largest confining pressure),
/// checked against the variant's laws, and a cell of them prepared at pressure `p`.
fn prepared(
    cfg: &LabConfig,
    variant: usize,
    p: f64,
) -> Result<(Cell, Grains, Preparation), String> {
    let p_max = cfg
        .tests
        .iter()
        .flat_map(|t| t.confining.iter().copied())
        .fold(p, f64::max);
    let g = grains_of(cfg, p_max);
    check_step(cfg, variant, &g, p_max)?;
    let mut cell = new_cell(cfg, &g, cfg.pair_table(variant, true));
    let preparation = prepare(&mut cell, cfg, variant, &g, p)?;
    Ok((cell, g, preparation))
}

/// Compressive principal magnitudes s1 ≥ s2 ≥ s3 of a tension-positive stress.
fn compressive(state: &CellState) -> [f64; 3] {
    let p = PrincipalStresses::of(&state.stress).0; // σ1 ≥ σ2 ≥ σ3
    [-p[2], -p[1], -p[0]]
}

fn tension_positive(s: [f64; 3]) -> [f64; 3] {
    [-s[2], -s[1], -s[0]]
}

/// Run one test at one confining pressure with law `variant` of the config: prepare, then
/// shear. `progress(fraction)`.
pub fn run_test(
    cfg: &LabConfig,
    variant: usize,
    test: &TestSpec,
    p: f64,
    progress: &dyn Fn(f64),
) -> Result<TestResult, String> {
    let (mut cell, g, preparation) = prepared(cfg, variant, p)?;
    let start = cell.measure();
    let rate = test.inertial_number * (p / cfg.sample.density).sqrt() / g.mean_diameter;
    let mut servo = Servo::new(SERVO_GAIN, SERVO_INTEGRAL_GAIN, 10.0 * rate);
    let duration = SEGMENT as f64 * cell.sim.dt;
    let (l0, v0) = (cell.len, cell.volume());
    let total = (test.axial_strain / (rate * duration)).ceil() as u64;
    let stretch = test.kind.stretches();
    let record_every = (total / 400).max(1);
    let mut curve = Vec::new();
    // the held stresses' error (over the stress scale) of every segment from the start of
    // shearing, by strain (a brittle peak can come well before 1 % strain: it is checked too)
    let mut errors: Vec<(f64, [f64; 2])> = Vec::new();
    for k in 0..=total {
        let state = cell.measure();
        let axial = (l0[2] - cell.len[2]) / l0[2];
        let s_z = -state.stress[(2, 2)];
        let s2_target = if stretch {
            p
        } else {
            p + test.kind.b * (s_z - p)
        };
        // over the state's stress scale: p, or the deviator once it is larger (a cohesive
        // cell at low confinement reaches deviators many times p)
        let scale = p.max((s_z - p).abs());
        let e_y = (-state.stress[(1, 1)] - p) / scale;
        let e_x = (-state.stress[(0, 0)] - s2_target) / scale;
        errors.push((axial, [e_x, e_y]));
        if k % record_every == 0 || k == total {
            curve.push(CurveRow {
                axial_strain: axial,
                volumetric_strain: (v0 - cell.volume()) / v0,
                s: compressive(&state),
                porosity: state.porosity,
                coordination: state.coordination,
            });
            progress(k as f64 / total as f64);
        }
        if k == total {
            break;
        }
        let control = [
            AxisControl::Stress(-s2_target),
            AxisControl::Stress(-p),
            AxisControl::Rate(if stretch { rate } else { -rate }),
        ];
        let rates = servo.rates(&control, &state, duration);
        cell.deform(rates, SEGMENT)
            .map_err(|e| format!("{} at p = {p}: {e}", test.kind.name))?;
    }
    let mut result = judge_curve(
        test,
        p,
        curve,
        &start,
        rate * g.mean_diameter * (cfg.sample.density / p).sqrt(),
        &errors,
        preparation.steps + total * SEGMENT,
    )?;
    result.tensile_strength = cfg.laws[variant].tensile_strength;
    result.preparation_friction = preparation.friction;
    Ok(result)
}

/// The signed errors of the two held stresses at one servo segment, by its axial strain
/// (over the stress scale max(p, |s_axial − p|)).
type SegmentErrors = (f64, [f64; 2]);

/// Over the segments whose strain magnitude lies in `range`: the largest drift (the largest
/// |mean| of either held stress's error over [`DRIFT_WINDOW`] consecutive segments, or over
/// all of them where the range holds fewer) and the rms of the segments' own errors; `None` where no segment
/// lies in it.
fn servo_errors(
    errors: &[SegmentErrors],
    range: std::ops::RangeInclusive<f64>,
) -> Option<(f64, f64)> {
    let within: Vec<[f64; 2]> = errors
        .iter()
        .filter(|(a, _)| range.contains(&a.abs()))
        .map(|e| e.1)
        .collect();
    if within.is_empty() {
        return None;
    }
    let drift = within
        .windows(DRIFT_WINDOW.min(within.len()))
        .flat_map(|window| {
            let n = window.len() as f64;
            [0, 1].map(|axis| (window.iter().map(|e| e[axis]).sum::<f64>() / n).abs())
        })
        .fold(0.0, f64::max);
    let squares = within.iter().flat_map(|e| e.map(|x| x * x)).sum::<f64>();
    let rms = (squares / (2 * within.len()) as f64).sqrt();
    Some((drift, rms))
}

/// The larger held-stress error of the segment at strain `strain` (the peak's own state).
fn error_at(errors: &[SegmentErrors], strain: f64) -> Option<f64> {
    errors
        .iter()
        .min_by(|a, b| (a.0 - strain).abs().total_cmp(&(b.0 - strain).abs()))
        .map(|e| e.1[0].abs().max(e.1[1].abs()))
}

/// Peak, critical state and the diagnosis of a curve. The servo must hold the lateral
/// stresses up to the peak (else no peak is reported); the critical state is reported only
/// where it held them over the last fifth of the strain too (a brittle cell that breaks
/// faster than the servo can follow has a peak but no critical state).
fn judge_curve(
    test: &TestSpec,
    p: f64,
    curve: Vec<CurveRow>,
    start: &CellState,
    inertial_number: f64,
    errors: &[SegmentErrors],
    steps: u64,
) -> Result<TestResult, String> {
    let deviator = |r: &CurveRow| r.s[0] - r.s[2];
    let (_, peak) = curve
        .iter()
        .enumerate()
        .max_by(|a, b| deviator(a.1).total_cmp(&deviator(b.1)))
        .ok_or("an empty curve")?;
    // strains as magnitudes: a tension test stretches (negative compressive strain)
    let end = curve.last().expect("not empty").axial_strain;
    if peak.axial_strain.abs() > 0.95 * end.abs() {
        return Err(format!(
            "{} at p = {p}: the deviator still rises at the end of the strain budget ({:.3}); no peak to report: raise axial_strain",
            test.kind.name, end
        ));
    }
    let tail: Vec<&CurveRow> = curve
        .iter()
        .filter(|r| r.axial_strain.abs() >= 0.8 * end.abs())
        .collect();
    let n = tail.len().max(1) as f64;
    let mean = [0, 1, 2].map(|a| tail.iter().map(|r| r.s[a]).sum::<f64>() / n);
    let to_peak = servo_errors(errors, 0.0..=peak.axial_strain.abs());
    let at_peak = error_at(errors, peak.axial_strain);
    for (error, where_) in [
        (
            to_peak.map(|e| e.0),
            "drifted before the peak (mean over 200 steps)",
        ),
        (at_peak, "were off at the peak state"),
    ] {
        if let Some(worst) = error
            && (worst.is_nan() || worst > MAX_SERVO_ERROR)
        {
            return Err(format!(
                "{} at p = {p}: the held stresses {where_} by {:.1} % of the stress scale max(p, |s_axial - p|) (at most {:.0} % allowed): the peak is not of the stress path asked for (a lower inertial_number helps a drift from a fast drive; in stiff bonded cells at low confinement a five-fold lower one did not lower the error)",
                test.kind.name,
                100.0 * worst,
                100.0 * MAX_SERVO_ERROR
            ));
        }
    }
    let tail_error = servo_errors(errors, 0.8 * end.abs()..=f64::INFINITY).map(|e| e.0);
    Ok(TestResult {
        kind: test.kind.name.into(),
        confining: p,
        b: test.kind.b,
        tensile_strength: None,
        peak: StatePoint {
            sigma: tension_positive(peak.s),
            axial_strain: peak.axial_strain,
        },
        critical: tail_error
            .is_some_and(|e| e <= MAX_SERVO_ERROR)
            .then_some(StatePoint {
                sigma: tension_positive(mean),
                axial_strain: end,
            }),
        critical_servo_error: tail_error,
        porosity: start.porosity,
        coordination: start.coordination,
        preparation_friction: 0.0,
        inertial_number,
        servo_error: to_peak.map(|e| e.0),
        servo_error_rms: to_peak.map(|e| e.1),
        peak_servo_error: at_peak,
        steps,
        curve,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lab::config::TestKind;

    fn tension() -> TestSpec {
        TestSpec {
            kind: TestKind {
                name: "tension",
                b: 1.0,
            },
            confining: vec![0.05],
            axial_strain: 0.15,
            inertial_number: 1e-3,
        }
    }

    /// A tension curve of 301 segments of 0.05 % strain that peaks at 0.45 % (segment 9: a
    /// brittle bond breaking), then softens.
    fn brittle_curve() -> Vec<CurveRow> {
        (0..=300)
            .map(|k| {
                let e = -0.0005 * k as f64;
                let q = if k <= 9 { 0.01 * k as f64 } else { 0.05 };
                CurveRow {
                    axial_strain: e,
                    volumetric_strain: 0.0,
                    s: [0.05, 0.05, 0.05 - q],
                    porosity: 0.4,
                    coordination: 5.0,
                }
            })
            .collect()
    }

    fn state() -> CellState {
        CellState {
            stress: nalgebra::Matrix3::zeros(),
            stiffness: [1.0; 3],
            porosity: 0.4,
            coordination: 5.0,
        }
    }

    /// Segment errors at every curve row's strain: `x(strain, k)` on the first held stress,
    /// 0.01 on the second.
    fn errors_of(curve: &[CurveRow], x: impl Fn(f64, usize) -> f64) -> Vec<SegmentErrors> {
        curve
            .iter()
            .enumerate()
            .map(|(k, r)| (r.axial_strain, [x(r.axial_strain, k), 0.01]))
            .collect()
    }

    #[test]
    fn a_drift_before_one_percent_strain_fails_the_test() {
        let curve = brittle_curve();
        // the held stress lost by 8 % from the start to the peak at 0.45 % strain
        let errors = errors_of(&curve, |_, k| if k <= 9 { 0.08 } else { 0.01 });
        let err = judge_curve(&tension(), 0.05, curve, &state(), 1e-3, &errors, 1)
            .expect_err("an 8 % drift before the peak");
        assert!(
            err.contains("drifted before the peak") && err.contains("8.0 %"),
            "{err}"
        );
    }

    #[test]
    fn a_held_stress_off_in_the_peak_state_fails_the_test() {
        let curve = brittle_curve();
        let errors = errors_of(&curve, |_, k| if k == 9 { -0.06 } else { 0.0 });
        let err = judge_curve(&tension(), 0.05, curve, &state(), 1e-3, &errors, 1)
            .expect_err("6 % off at the peak");
        assert!(
            err.contains("at the peak state") && err.contains("6.0 %"),
            "{err}"
        );
    }

    #[test]
    fn the_cells_ringing_is_not_a_drift() {
        // ±8 % from one segment to the next before the peak: in the rms, not a failure
        let curve = brittle_curve();
        let errors = errors_of(&curve, |_, k| match k {
            9.. => 0.0,
            _ if k % 2 == 0 => 0.08,
            _ => -0.08,
        });
        let r = judge_curve(&tension(), 0.05, curve, &state(), 1e-3, &errors, 1).unwrap();
        assert!(
            (r.servo_error.unwrap() - 0.01).abs() < 1e-12,
            "{:?}",
            r.servo_error
        );
        assert!(r.servo_error_rms.unwrap() > 0.05, "{:?}", r.servo_error_rms);
        assert_eq!(r.peak_servo_error, Some(0.01));
    }

    #[test]
    fn the_servo_error_is_measured_from_the_start_of_shearing() {
        // a 4 % drift over the first ten segments, all before 1 % strain
        let curve = brittle_curve();
        let errors = errors_of(&curve, |_, k| if k <= 9 { 0.04 } else { 0.01 });
        let r = judge_curve(&tension(), 0.05, curve, &state(), 1e-3, &errors, 1).unwrap();
        assert!((r.peak.axial_strain + 0.0045).abs() < 1e-12, "{:?}", r.peak);
        assert!(
            (r.servo_error.unwrap() - 0.04).abs() < 1e-12,
            "{:?}",
            r.servo_error
        );
        assert!((r.critical_servo_error.unwrap() - 0.01).abs() < 1e-12);
    }

    #[test]
    fn nothing_measured_is_reported_as_null_not_zero() {
        let r = judge_curve(&tension(), 0.05, brittle_curve(), &state(), 1e-3, &[], 1).unwrap();
        assert_eq!(r.servo_error, None);
        assert_eq!(r.servo_error_rms, None);
        assert_eq!(r.peak_servo_error, None);
        assert!(r.critical.is_none());
        let json = serde_json::to_value(&r).unwrap();
        assert!(json["servo_error"].is_null(), "{json}");
    }
}
