//! Running an experiment: the shared aggregate, then one spin-up run per case, with time
//! series, snapshots, checkpoints and a result per run.
//!
//! Output layout of an experiment directory:
//! `config.toml` (the validated config), `aggregate.json` and `packing.csv` (the shared
//! aggregate), and per case `run_K/`: `series.csv`, `result.json`, `checkpoint.json` (while
//! running), `start.vtu`, `peak.vtu`, `end.vtu`. Every file is written atomically except the
//! series, which is appended and flushed at every checkpoint; a resumed run truncates it to the
//! rows its checkpoint knows, so a crash loses nothing that a checkpoint vouched for.

use super::builder::{BuildReport, Derived, build_aggregate, derive};
use super::config::{CohesionMapping, ExperimentConfig};
use super::contact_spec::{AutoInputs, Strengths};
use super::judge::{
    RegionSpins, bounds_by_criterion, column_names, fem_bounds_by_criterion, keyed_demands,
};
use super::measure::{
    BodyState, body_state, escaped, love_weber_stress, love_weber_stress_of_region, main_body,
};
use super::scaling::{G_NORMALISED, cohesion_for_tensile_strength, tensile_strength_for_cohesion};
use super::timing::RunTiming;
use crate::dem::boundary::Boundary;
use crate::dem::config::PairTable;
use crate::dem::io::{PointData, csv_string, read_csv, vtu_string};
use crate::dem::particles::{Particles, Vec3};
use crate::dem::simulation::{Simulation, SimulationState};
use crate::io::write_atomic;
use crate::layout::{BodyLayout, Region};
use crate::stress::PrincipalStresses;
use crate::yield_criterion::YieldCriterion;
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The aggregate every case starts from.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Prepared {
    /// Derived parameters.
    pub derived: Derived,
    /// What the build produced.
    pub build: BuildReport,
    /// The packing (centred, at rest).
    #[serde(skip)]
    pub packing: Particles,
}

fn io_err(p: &Path, e: impl std::fmt::Display) -> String {
    format!("{}: {e}", p.display())
}

/// Build the aggregate, or load it from `dir` if an earlier (or interrupted) run built it, or
/// from `aggregate.packing` if the config names a packing.
pub fn prepare_aggregate(
    cfg: &ExperimentConfig,
    dir: &Path,
    progress: &dyn Fn(f64),
) -> Result<Prepared, String> {
    let derived = derive(&cfg.aggregate, &cfg.contact, &cfg.time);
    let (json, csv) = (dir.join("aggregate.json"), dir.join("packing.csv"));
    if json.exists() && csv.exists() {
        let text = std::fs::read_to_string(&json).map_err(|e| io_err(&json, e))?;
        let mut prep: Prepared = serde_json::from_str(&text).map_err(|e| io_err(&json, e))?;
        prep.packing = read_csv(&csv)?;
        return Ok(prep);
    }
    let (packing, build) = match &cfg.aggregate.packing {
        Some(path) => {
            let mut p = read_csv(path)?;
            p.material.iter_mut().for_each(|m| *m = 0);
            let members = vec![true; p.len()];
            let s = body_state(&p, &members);
            for x in p.position.iter_mut() {
                *x -= s.centre;
            }
            p.velocity.iter_mut().for_each(|v| *v = Vec3::zeros());
            p.spin.iter_mut().for_each(|v| *v = Vec3::zeros());
            // contacts of the packing as it lies, for the coordination number
            let probe: toml::Table = "[normal]\nmodel = \"hooke\"\nstiffness = 1.0"
                .parse()
                .expect("toml");
            let law = crate::dem::config::build_contact_law(&probe, "aggregate")
                .map_err(|e| e.to_string())?;
            let mut sim = Simulation::new(
                p.clone(),
                PairTable::single("grain", law),
                Vec::new(),
                Boundary::default(),
                1.0,
                0.0,
            );
            sim.compute_forces().map_err(|e| e.to_string())?;
            let build = BuildReport {
                grains: p.len(),
                porosity: s.porosity,
                interior_porosity: Some(super::measure::interior_porosity(
                    &p,
                    s.centre,
                    s.radius(),
                )),
                coordination: super::measure::coordination_number(&sim.contacts(), &members),
                radius: s.radius(),
                deeve_axes: s.deeve_axes,
                bulk_density: s.bulk_density,
                max_overlap_ratio: sim.stats.max_overlap_ratio,
                steps: 0,
            };
            (p, build)
        }
        None => build_aggregate(&cfg.aggregate, &derived, cfg.make_gravity(), progress)?,
    };
    // grains numbered along a space-filling curve: most contacts then join grains of one
    // block of the engine's pair order (see `dem::neighbor`)
    let packing = packing.permuted(&packing.spatial_order());
    write_atomic(&csv, csv_string(&packing).as_bytes()).map_err(|e| e.to_string())?;
    let prep = Prepared {
        derived,
        build,
        packing,
    };
    write_atomic(
        &json,
        serde_json::to_string_pretty(&prep)
            .expect("json")
            .as_bytes(),
    )
    .map_err(|e| e.to_string())?;
    Ok(prep)
}

/// Analytic bounds of a run's outermost region (`shell_*`) and innermost region (`core_*`,
/// with two regions or more) under the experiment's first criterion, its friction angle and ν.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct AnalyticSpins {
    /// Shell lower-bound spin (HSS15's point).
    pub shell_lower_bound_spin: Option<f64>,
    /// Shell lower-bound spin (maximum over the shell).
    pub shell_lower_bound_spin_global: Option<f64>,
    /// Shell upper-bound spin.
    pub shell_upper_bound_spin: Option<f64>,
    /// Core lower-bound spin.
    pub core_lower_bound_spin: Option<f64>,
    /// Core upper-bound spin.
    pub core_upper_bound_spin: Option<f64>,
    /// The same bounds with the strength the lab measured for each region's σ_yy
    /// (`[cohesion] calibration`); null without a calibration.
    #[serde(default)]
    pub measured: Option<MeasuredSpins>,
}

/// Analytic bounds of the shell and the core under the first criterion with the lab-measured
/// φ and c of each region at its σ_yy (bulk cohesions normalised; null where a region is absent
/// or its σ_yy lies outside the calibration).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MeasuredSpins {
    /// Measured friction angle of the shell's material, degrees.
    pub friction_angle_deg: Option<f64>,
    /// Measured friction angle of the core's material, degrees.
    pub core_friction_angle_deg: Option<f64>,
    /// Measured bulk cohesion of the shell, normalised.
    pub shell_cohesion: Option<f64>,
    /// Measured bulk cohesion of the core, normalised.
    pub core_cohesion: Option<f64>,
    /// Shell lower-bound spin.
    pub shell_lower_bound_spin: Option<f64>,
    /// Shell upper-bound spin.
    pub shell_upper_bound_spin: Option<f64>,
    /// Core lower-bound spin.
    pub core_lower_bound_spin: Option<f64>,
    /// Core upper-bound spin.
    pub core_upper_bound_spin: Option<f64>,
    /// The calibration file.
    pub calibration: PathBuf,
}

/// The outcome of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// Case index.
    pub case: usize,
    /// The layout.
    pub layout: serde_json::Value,
    /// Whether the layout is concentric (null in results written before this was recorded).
    /// The `core_*` and `shell_*` keys are a concentric layout's innermost and outermost
    /// regions; for any other layout `core_*` are null and `shell_*` are the last region's
    /// (read `regions`, which holds every region under its own name).
    #[serde(default)]
    pub concentric: Option<bool>,
    /// Core radius of a concentric layout (0 without a core; null for a layout that is not
    /// concentric).
    pub core_radius: Option<f64>,
    /// Shell (outermost region) bulk cohesion, normalised.
    pub shell_cohesion: f64,
    /// Core bulk cohesion, normalised (null without a core).
    pub core_cohesion: Option<f64>,
    /// Interparticle tensile strengths σ_yy per region and for the interface (simulation units).
    pub tensile_strength: serde_json::Value,
    /// Grains.
    pub particles: usize,
    /// Porosity of the aggregate (DEEVE).
    pub porosity: f64,
    /// Coordination number of the aggregate.
    pub coordination: f64,
    /// Highest measured spin after the ramp, normalised by sqrt(π G ρ_bulk).
    pub peak_spin: f64,
    /// When it was reached (normalised time).
    pub peak_time: f64,
    /// Grains out of contact with the main body at the end.
    pub lofted: usize,
    /// Of those, grains with positive two-body energy.
    pub escaped: usize,
    /// Analytic bounds under the first criterion.
    pub analytic: AnalyticSpins,
    /// Every region of the layout, innermost first.
    #[serde(default)]
    pub regions: Vec<RegionSummary>,
    /// The label of the experiment's first criterion, the one `analytic`, `core_intact` and
    /// each region's `demand_at_peak` and `intact_at_peak` use (null in older results).
    #[serde(default)]
    pub headline_criterion: Option<String>,
    /// Analytic critical spins, per criterion label, per region name.
    #[serde(default)]
    pub bounds: BTreeMap<String, BTreeMap<String, RegionSpins>>,
    /// Cohesion demanded by each region's Love-Weber stress at the peak, per criterion label,
    /// per region name (normalised; negative: no cohesion needed).
    #[serde(default)]
    pub demand_at_peak: BTreeMap<String, BTreeMap<String, f64>>,
    /// Largest core-grain displacement at the end / body radius (rigid rotation removed).
    pub core_displacement_max: Option<f64>,
    /// Mean core-grain displacement at the end / body radius.
    pub core_displacement_mean: Option<f64>,
    /// Largest shell-grain displacement at the end / body radius.
    pub shell_displacement_max: f64,
    /// Mean shell-grain displacement at the end / body radius.
    pub shell_displacement_mean: f64,
    /// Whether the core's demand at the peak stayed below its cohesion (first criterion).
    pub core_intact: Option<bool>,
    /// The region whose grains moved most at the end (largest mean displacement, rigid motion
    /// removed): where the aggregate failed, measured (null in older results).
    #[serde(default)]
    pub most_displaced_region: Option<String>,
    /// Why the run stopped.
    pub stop_reason: String,
    /// Simulated time.
    pub end_time: f64,
    /// Steps.
    pub steps: u64,
    /// Time step.
    pub dt: f64,
    /// Wall-clock seconds of the spin-up (summed over resumes).
    pub wall_seconds: f64,
    /// Steps on which an overlap exceeded 3 % of a radius (`null` in results written before
    /// this was recorded).
    #[serde(default)]
    pub overlap_warning_steps: Option<u64>,
    /// Where the wall time went, by stage (`null` in results written before this was
    /// recorded).
    #[serde(default)]
    pub timing: Option<RunTiming>,
}

/// One region of a run's layout.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RegionSummary {
    /// Its name (the key of the per-region outputs).
    pub name: String,
    /// Inner radius / body radius.
    pub inner_radius: f64,
    /// Outer radius / body radius.
    pub outer_radius: f64,
    /// Bulk cohesion (normalised).
    pub cohesion: f64,
    /// Grains assigned to it.
    pub grains: usize,
    /// The fraction of the body's volume it fills (null in older results).
    #[serde(default)]
    pub volume_fraction: Option<f64>,
    /// Of its grains, those out of contact with the main body at the end.
    #[serde(default)]
    pub lofted: Option<usize>,
    /// Of those, the ones with positive two-body energy.
    #[serde(default)]
    pub escaped: Option<usize>,
    /// Largest displacement of its grains still in the main body at the end / body radius
    /// (rigid motion removed; null when none is left).
    #[serde(default)]
    pub displacement_max: Option<f64>,
    /// Mean displacement of those grains / body radius.
    #[serde(default)]
    pub displacement_mean: Option<f64>,
    /// Cohesion its Love-Weber stress demanded at the peak under the first criterion
    /// (normalised; negative: none needed).
    #[serde(default)]
    pub demand_at_peak: Option<f64>,
    /// Whether that demand stayed below the region's cohesion.
    #[serde(default)]
    pub intact_at_peak: Option<bool>,
}

/// Peak tracking and bookkeeping that a checkpoint must carry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Tracker {
    next_sample: f64,
    rows: u64,
    peak_spin: f64,
    peak_time: f64,
    peak_state: Option<Particles>,
    peak_demands: Vec<Vec<f64>>,
    initial: Vec<Vec3>,
    wall_seconds: f64,
    /// the stage timing of the sessions before this one
    #[serde(default)]
    timing: RunTiming,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Checkpoint {
    sim: SimulationState,
    tracker: Tracker,
}

/// The first line of a checkpoint file: what the body (the second line, the JSON of the
/// [`Checkpoint`]) must be checked against before it is trusted.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct CheckpointHeader {
    /// Grains of the run.
    grains: usize,
    /// Rows of `series.csv` it vouches for.
    rows: u64,
    /// FNV-1a (64 bit) of the body's bytes, hex.
    checksum: String,
    /// What the checkpoint is of: [`case_binding`] of the run that wrote it (empty in
    /// checkpoints written before it existed, which are refused).
    #[serde(default)]
    binding: String,
}

/// FNV-1a of everything a case's physics depends on: the validated config without its
/// `output` table (checkpoint and progress settings may change between sittings) and without
/// the other cases, the case's own layout, the region strengths it assembled (the
/// calibration's inversion included), its time step, and the packing it starts from. A
/// checkpoint is resumed only by a run with the same binding, so an edited `config.toml`, a
/// rebuilt packing or a checkpoint copied from another experiment is refused, not mixed in.
fn case_binding(
    cfg: &ExperimentConfig,
    layout: &dyn BodyLayout,
    asm: &Assembled,
    packing: &Particles,
) -> String {
    let mut table = cfg.table.clone();
    for other in ["output", "sweep", "case", "layout", "name"] {
        table.remove(other);
    }
    let mut bytes = serde_json::to_vec(&(
        &table,
        serde_json::to_value(layout).unwrap_or_default(),
        &asm.strengths,
        asm.dt.to_bits(),
    ))
    .expect("json");
    for (x, r) in packing.position.iter().zip(&packing.radius) {
        for v in [x.x, x.y, x.z, *r] {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    fnv1a(&bytes)
}

/// FNV-1a, 64 bit: enough to tell a damaged or edited checkpoint from the one written.
fn fnv1a(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// A checkpoint as written: its header line, then its body.
fn checkpoint_text(ck: &Checkpoint, binding: &str) -> String {
    let body = serde_json::to_string(ck).expect("json");
    let header = CheckpointHeader {
        grains: ck.sim.particles.len(),
        rows: ck.tracker.rows,
        checksum: fnv1a(body.as_bytes()),
        binding: binding.to_string(),
    };
    format!("{}\n{body}", serde_json::to_string(&header).expect("json"))
}

/// Read a checkpoint and check it against its checksum, against the run it must continue
/// (its [`case_binding`], the grain count, materials, consistency of its arrays, the packing
/// it started from) and against the physics of a run (times, counters and positions in
/// range, even under a valid checksum); every mismatch is an error that names the file.
fn read_checkpoint(
    path: &Path,
    sim: &Simulation,
    binding: &str,
    initial: &[Vec3],
    series_every: f64,
) -> Result<Checkpoint, String> {
    let bad = |why: String| {
        format!(
            "{}: {why}; it is not a checkpoint of this run (delete it, and the case's series, to \
             run the case again)",
            path.display()
        )
    };
    let text = std::fs::read_to_string(path).map_err(|e| io_err(path, e))?;
    let (head, body) = text
        .split_once('\n')
        .ok_or_else(|| bad("no header line".to_string()))?;
    let header: CheckpointHeader =
        serde_json::from_str(head).map_err(|e| bad(format!("unreadable header ({e})")))?;
    if fnv1a(body.as_bytes()) != header.checksum {
        return Err(bad("its checksum does not match its contents".to_string()));
    }
    if header.binding != binding {
        return Err(bad(if header.binding.is_empty() {
            "it was written by an older talus that did not record what run it is of".to_string()
        } else {
            "it was written for another config, case or packing (config.toml edited, or a \
             checkpoint of another experiment)"
                .to_string()
        }));
    }
    let ck: Checkpoint =
        serde_json::from_str(body).map_err(|e| bad(format!("unreadable body ({e})")))?;
    let grains = sim.particles.len();
    if header.grains != grains || header.rows != ck.tracker.rows {
        return Err(bad(format!(
            "it is of a run of {} grains, this one has {grains}",
            header.grains
        )));
    }
    ck.sim
        .check(grains, sim.table.materials.len())
        .map_err(bad)?;
    if ck.tracker.initial != initial {
        return Err(bad(
            "its initial positions are not this run's packing".to_string()
        ));
    }
    in_range(&ck, sim.dt, series_every).map_err(bad)?;
    Ok(ck)
}

/// The checks of a checkpoint's numbers against a run's physics: time ≥ 0 and equal to its
/// steps times the run's time step (to rounding), the series rows those of that time, the peak
/// no later than now, every grain within 10⁶ body radii.
fn in_range(ck: &Checkpoint, dt: f64, series_every: f64) -> Result<(), String> {
    let (sim, tr) = (&ck.sim, &ck.tracker);
    if sim.dt.to_bits() != dt.to_bits() {
        return Err(format!("its time step {} is not this run's {dt}", sim.dt));
    }
    let t = sim.time;
    if !(t >= 0.0 && (t - sim.step as f64 * dt).abs() <= 1e-6 * t.max(1.0)) {
        return Err(format!(
            "its time {t} is not its {} steps of {dt}",
            sim.step
        ));
    }
    // a row at every multiple of series_every up to the time (and one more may be due)
    let due = (t / series_every).floor() + 1.0;
    if !((tr.rows as f64 - due).abs() <= 1.0 && tr.rows >= 1) {
        return Err(format!(
            "it vouches for {} series rows where {due} are due by t = {t}",
            tr.rows
        ));
    }
    if !(tr.peak_time <= t && tr.peak_spin.is_finite() && tr.wall_seconds >= 0.0) {
        return Err(format!(
            "its peak (spin {} at t = {}) or wall time {} is out of range at t = {t}",
            tr.peak_spin, tr.peak_time, tr.wall_seconds
        ));
    }
    if sim
        .particles
        .position
        .iter()
        .any(|x| x.norm().is_nan() || x.norm() >= 1e6)
    {
        return Err("a grain lies beyond 10^6 body radii".to_string());
    }
    Ok(())
}

/// Progress of a run, for progress bars.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    /// Case index.
    pub case: usize,
    /// Step.
    pub step: u64,
    /// Simulated time.
    pub time: f64,
    /// Fraction of the maximum time.
    pub fraction: f64,
    /// Last measured spin (normalised).
    pub spin: f64,
}

/// The regions of a layout scaled to the body, the grain → region map, the law table and the
/// time step it needs.
struct Assembled {
    regions: Vec<Region>,
    /// Whether the layout's regions are concentric shells (measured over shells) or not
    /// (measured over each region's own grains).
    concentric: bool,
    /// Each region's volume (length³): its fraction of the body times the body's.
    volumes: Vec<f64>,
    region_of: Vec<u16>,
    strengths: serde_json::Value,
    region_strengths: Vec<f64>,
    dt: f64,
}

fn stress_unit(prep: &Prepared) -> f64 {
    // π ρ_b² G R² with G = 1/π
    prep.build.bulk_density.powi(2)
        * prep.build.radius.powi(2)
        * std::f64::consts::PI
        * G_NORMALISED
}

/// σ_yy of each region and of each pair of regions (the interface takes `interface_factor`
/// times the weaker of the two), by the configured mapping.
///
/// `unit` is the stress unit π ρ_b² G R², `(eps, z)` the porosity and coordination number the
/// Rumpf mapping uses.
pub(super) fn strengths(
    cfg: &ExperimentConfig,
    regions: &[Region],
    unit: f64,
    (eps, z): (f64, f64),
) -> Result<Strengths, String> {
    let phi = cfg.friction_angle_deg.to_radians();
    let sigma = |c: f64| match cfg.cohesion.mapping {
        CohesionMapping::Rumpf => Ok(tensile_strength_for_cohesion(c * unit, eps, z, phi)),
        CohesionMapping::Direct => Ok(c * unit),
        CohesionMapping::Calibrated => cfg
            .calibration
            .as_ref()
            .expect("a calibrated mapping has its calibration at load")
            .tensile_strength_for(c * unit)
            .map_err(|e| format!("[cohesion] mapping = \"calibrated\": {e}")),
    };
    let region: Vec<f64> = regions
        .iter()
        .map(|g| sigma(g.material.cohesion))
        .collect::<Result<_, _>>()?;
    let pair = (0..region.len())
        .map(|a| {
            (0..region.len())
                .map(|b| cfg.cohesion.interface_factor * region[a].min(region[b]))
                .collect()
        })
        .collect();
    Ok(Strengths { region, pair })
}

fn assemble(
    cfg: &ExperimentConfig,
    layout: &dyn BodyLayout,
    prep: &Prepared,
) -> Result<(Assembled, PairTable), String> {
    let regions = layout.regions();
    let r_body = prep.build.radius;
    let concentric = layout.concentric();
    let region_of: Vec<u16> = prep
        .packing
        .position
        .iter()
        .map(|x| {
            if concentric {
                layout.region_index(x.norm() / r_body) as u16
            } else {
                let y = x / r_body;
                layout.region_at([y.x, y.y, y.z]) as u16
            }
        })
        .collect();
    check_every_region_has_grains(&regions, &region_of)?;
    let body_volume = 4.0 / 3.0 * std::f64::consts::PI * r_body.powi(3);
    let volumes = crate::layout::volume_fractions(layout)
        .iter()
        .map(|f| f * body_volume)
        .collect();
    let build = &prep.build;
    let s = strengths(
        cfg,
        &regions,
        stress_unit(prep),
        (build.porosity, build.coordination),
    )?;
    let d = &prep.derived;
    let auto = AutoInputs {
        mean_radius: d.mean_radius,
        overlap_fraction: cfg.aggregate.overlap_target,
        porosity: cfg.aggregate.porosity_guess,
        coordination: cfg.aggregate.coordination_guess,
    };
    let names: Vec<String> = regions.iter().map(|g| g.name.clone()).collect();
    let table = cfg
        .contact
        .pair_table(&names, &s, &auto)
        .map_err(|e| e.to_string())?;
    let mut json = serde_json::Map::new();
    for (a, g) in regions.iter().enumerate() {
        json.insert(g.name.clone(), serde_json::json!(s.region[a]));
        for (b, h) in regions.iter().enumerate().skip(a + 1) {
            json.insert(
                format!("{}-{}", g.name, h.name),
                serde_json::json!(s.pair[a][b]),
            );
        }
    }
    let dt = super::builder::law_time_step(&table, d, &auto, &cfg.time);
    super::builder::check_time_step(&table, d, &auto, &cfg.time, dt)?;
    Ok((
        Assembled {
            regions,
            concentric,
            volumes,
            region_of,
            strengths: serde_json::Value::Object(json),
            region_strengths: s.region.clone(),
            dt,
        },
        table,
    ))
}

/// Every region of the layout must hold grains: a region without any would be judged on
/// nothing.
fn check_every_region_has_grains(regions: &[Region], region_of: &[u16]) -> Result<(), String> {
    let mut count = vec![0usize; regions.len()];
    for &k in region_of {
        if let Some(c) = count.get_mut(k as usize) {
            *c += 1;
        }
    }
    match count.iter().position(|&c| c == 0) {
        Some(k) => Err(format!(
            "layout: region \"{}\" holds no grain of the {}-grain aggregate; make it larger \
             than a grain or use more grains ([aggregate] particles)",
            regions[k].name,
            region_of.len()
        )),
        None => Ok(()),
    }
}

/// Best rigid motion (Kabsch) with R·(x0 − c0) ≈ x − c over the grains in `members`; returns
/// every grain's displacement Rᵀ(x − c) − (x0 − c0) with that rigid motion removed.
pub fn deformation(x0: &[Vec3], x: &[Vec3], members: &[bool]) -> Vec<Vec3> {
    let idx: Vec<usize> = (0..x.len()).filter(|&i| members[i]).collect();
    let n = idx.len().max(1) as f64;
    let c0 = idx.iter().map(|&i| x0[i]).sum::<Vec3>() / n;
    let c = idx.iter().map(|&i| x[i]).sum::<Vec3>() / n;
    let mut h = Matrix3::zeros();
    for &i in &idx {
        h += (x0[i] - c0) * (x[i] - c).transpose();
    }
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u.expect("u"), svd.v_t.expect("v"));
    let mut dm = Matrix3::identity();
    if (vt.transpose() * u.transpose()).determinant() < 0.0 {
        dm[(2, 2)] = -1.0;
    }
    let r = vt.transpose() * dm * u.transpose();
    (0..x.len())
        .map(|i| r.transpose() * (x[i] - c) - (x0[i] - c0))
        .collect()
}

/// One measurement of the running aggregate.
struct Sample {
    body: BodyState,
    spin: f64,
    lofted: usize,
    escaped: usize,
    demands: Vec<Vec<f64>>,
    stresses: Vec<[f64; 3]>,
    members: Vec<bool>,
}

/// Fraction of the main body that may leave it between two samples before the run stops as
/// a break-up (rotational shedding and fission leave far more behind); with the energy and
/// tunnelling guards passed, it is the body's physical disruption, not a numerical blow-up.
const MAX_LOSS_PER_SAMPLE: f64 = 0.8;

/// Largest displacement per step, in grain radii, before a step is taken to tunnel.
const MAX_STEP_DISPLACEMENT: f64 = 0.5;

/// How many times its energy budget ([`energy_budget`]) the grains' kinetic energy may reach
/// before the run is taken to have blown up.
const MAX_ENERGY_OVER_BUDGET: f64 = 20.0;

/// The most kinetic energy a spin-up can honestly hold (normalised units, G = 1/π): every
/// grain in rigid rotation at the protocol's highest spin twice the body's radius from the
/// axis, ½ M ω_max² (2R)², plus the body's gravitational binding energy scale G M² / R,
/// which bounds what collapse and shedding can release. Neither contacts nor cohesion add
/// energy, so a kinetic energy far above this is a numerical blow-up.
fn energy_budget(p: &Particles, max_spin: f64, body_radius: f64) -> f64 {
    let mass: f64 = p.mass.iter().sum();
    let reach = 2.0 * body_radius;
    0.5 * mass * (max_spin * reach).powi(2)
        + std::f64::consts::FRAC_1_PI * mass * mass / body_radius
}

/// The energy guard of [`check_sample`]: the grains' kinetic energy at `time` within
/// [`MAX_ENERGY_OVER_BUDGET`] times `budget`, and finite.
fn check_energy(p: &Particles, budget: f64, time: f64) -> Result<(), String> {
    let energy = kinetic_energy(p);
    if energy.is_nan() || energy > MAX_ENERGY_OVER_BUDGET * budget {
        return Err(format!(
            "the grains' kinetic energy {energy:.4e} at time {time:.4} is {:.0} times what the \
             spin-up and self-gravity can supply ({budget:.4e}): a blow-up, not a failure; \
             raise time.steps_per_contact",
            energy / budget
        ));
    }
    Ok(())
}

/// Kinetic energy of the grains, translation and spin (solid spheres).
fn kinetic_energy(p: &Particles) -> f64 {
    (0..p.len())
        .map(|i| {
            let inertia = 0.4 * p.mass[i] * p.radius[i] * p.radius[i];
            0.5 * p.mass[i] * p.velocity[i].norm_squared()
                + 0.5 * inertia * p.spin[i].norm_squared()
        })
        .sum()
}

/// The physics guards at every sample: no grain moves more than [`MAX_STEP_DISPLACEMENT`] of
/// its radius per step (contacts would be jumped over), the kinetic energy stays within
/// [`MAX_ENERGY_OVER_BUDGET`] times the run's energy budget (`budget`, see
/// [`energy_budget`]), the spin is finite. Errors are diagnoses with a step to try; they stop
/// the run rather than let it report a result. A main body that lost most of its grains
/// since the last sample (`previous`) while those guards hold is a physical break-up (the
/// energy came from the spin-up, no grain jumped a contact): `Some` of the stop reason.
fn check_sample(
    sim: &Simulation,
    s: &Sample,
    previous: Option<usize>,
    budget: f64,
) -> Result<Option<String>, String> {
    let p = &sim.particles;
    check_energy(p, budget, sim.time)?;
    let (worst, grain) = (0..p.len())
        .map(|i| (p.velocity[i].norm() * sim.dt / p.radius[i], i))
        .fold((0.0f64, 0), |a, b| if b.0 > a.0 { b } else { a });
    if worst > MAX_STEP_DISPLACEMENT {
        return Err(format!(
            "grain {grain} moves {worst:.2} radii per step at time {:.4}: contacts are jumped \
             over (tunnelling), the run is not resolved; raise time.steps_per_contact",
            sim.time
        ));
    }
    if !s.spin.is_finite() {
        return Err(format!("the spin is not finite at time {:.4}", sim.time));
    }
    if let Some(before) = previous
        && (s.body.grains as f64) < (1.0 - MAX_LOSS_PER_SAMPLE) * before as f64
    {
        return Ok(Some(format!(
            "the body broke up: its main body fell from {before} to {} grains within one sample \
             interval at time {:.4}, with the kinetic energy within what the spin-up supplies \
             and no contact jumped",
            s.body.grains, sim.time
        )));
    }
    Ok(None)
}

fn sample(
    sim: &Simulation,
    asm: &Assembled,
    r_body: f64,
    crit: &[Box<dyn YieldCriterion>],
    phi: f64,
    unit: f64,
) -> Sample {
    let p = &sim.particles;
    let contacts = sim.contacts();
    let members = main_body(p.len(), &contacts);
    let body = body_state(p, &members);
    let esc = escaped(p, &members, &body, G_NORMALISED).len();
    let mut demands = Vec::new();
    let mut stresses = Vec::new();
    for (k, g) in asm.regions.iter().enumerate() {
        let s = if asm.concentric {
            love_weber_stress(
                &contacts,
                p,
                &body.centre,
                g.inner_radius * r_body,
                g.outer_radius * r_body,
            )
        } else {
            love_weber_stress_of_region(&contacts, &asm.region_of, k as u16, asm.volumes[k])
        };
        let ps = PrincipalStresses::of(&s);
        stresses.push(ps.0.map(|x| x / unit));
        demands.push(super::judge::demands(&ps, crit, phi, unit));
    }
    Sample {
        spin: body.normalised_spin(G_NORMALISED),
        lofted: p.len() - body.grains,
        escaped: esc,
        body,
        demands,
        stresses,
        members,
    }
}

fn series_header(asm: &Assembled, criteria: &[Box<dyn YieldCriterion>]) -> String {
    let columns = column_names(criteria);
    let mut h = String::from(
        "time,spin,angular_momentum_x,angular_momentum_y,angular_momentum_z,moment_1,moment_2,moment_3,deeve_a,deeve_b,deeve_c,porosity,kinetic_energy,contacts,lofted,escaped",
    );
    for g in &asm.regions {
        for c in &columns {
            h += &format!(",{}_demand_{c}", g.name);
        }
        h += &format!(",{0}_sigma1,{0}_sigma2,{0}_sigma3", g.name);
    }
    h + "\n"
}

fn series_row(t: f64, s: &Sample, contacts: usize) -> String {
    let b = &s.body;
    let mut r = format!(
        "{t:.6},{:.8},{:e},{:e},{:e},{:e},{:e},{:e},{:.6},{:.6},{:.6},{:.6},{:e},{contacts},{},{}",
        s.spin,
        b.angular_momentum.x,
        b.angular_momentum.y,
        b.angular_momentum.z,
        b.principal_moments[0],
        b.principal_moments[1],
        b.principal_moments[2],
        b.deeve_axes[0],
        b.deeve_axes[1],
        b.deeve_axes[2],
        b.porosity,
        b.kinetic_energy,
        s.lofted,
        s.escaped
    );
    for (d, st) in s.demands.iter().zip(&s.stresses) {
        for x in d {
            r += &format!(",{x:.6}");
        }
        r += &format!(",{:.6},{:.6},{:.6}", st[0], st[1], st[2]);
    }
    r + "\n"
}

fn apply_increment(sim: &mut Simulation, dw: f64) {
    let p = &sim.particles;
    let members = main_body(p.len(), &sim.contacts());
    let body = body_state(p, &members);
    let axis = if body.spin.norm() > 1e-12 {
        body.spin.normalize()
    } else {
        Vec3::z()
    };
    // normalised spin → simulation units: sqrt(π G ρ_b)
    let dw = axis * (dw * (std::f64::consts::PI * G_NORMALISED * body.bulk_density).sqrt());
    let p = &mut sim.particles;
    for (i, _) in members.iter().enumerate().filter(|m| *m.1) {
        p.velocity[i] += dw.cross(&(p.position[i] - body.centre));
        p.spin[i] += dw;
    }
}

fn snapshot(
    path: &Path,
    p: &Particles,
    asm: &Assembled,
    centre: &Vec3,
    disp: Option<&[Vec3]>,
) -> Result<(), String> {
    let lat: Vec<f64> = p
        .position
        .iter()
        .map(|x| {
            let d = x - centre;
            (d.z / d.norm().max(1e-300)).asin().to_degrees()
        })
        .collect();
    let mut data = vec![
        PointData::Scalar(
            "region".into(),
            asm.region_of.iter().map(|&r| r as f64).collect(),
        ),
        PointData::Scalar("latitude".into(), lat),
        PointData::Vector("velocity".into(), p.velocity.clone()),
    ];
    if let Some(d) = disp {
        data.push(PointData::Vector("displacement".into(), d.to_vec()));
    }
    write_atomic(path, vtu_string(p, &data).as_bytes()).map_err(|e| e.to_string())
}

/// Run (or resume, or reload) case `case` into `dir`.
pub fn run_case(
    cfg: &ExperimentConfig,
    case: usize,
    prep: &Prepared,
    dir: &Path,
    progress: &dyn Fn(Progress),
) -> Result<RunResult, String> {
    std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    let result_path = dir.join("result.json");
    if result_path.exists() {
        let text = std::fs::read_to_string(&result_path).map_err(|e| io_err(&result_path, e))?;
        return serde_json::from_str(&text).map_err(|e| io_err(&result_path, e));
    }
    let layout = cfg.cases[case].as_ref();
    let (asm, table) = assemble(cfg, layout, prep)?;
    let r_body = prep.build.radius;
    let unit = stress_unit(prep);
    let phi = cfg.friction_angle_deg.to_radians();
    let crit = cfg.criteria.as_slice();
    let mut particles = prep.packing.clone();
    particles.material = asm.region_of.clone();
    let skin = 0.2 * prep.derived.mean_radius;
    let mut sim = Simulation::new(
        particles,
        table,
        vec![cfg.make_gravity()],
        Boundary::default(),
        asm.dt,
        skin,
    );
    let ckpt_path = dir.join("checkpoint.json");
    let series_path = dir.join("series.csv");
    let binding = case_binding(cfg, layout, &asm, &prep.packing);
    let mut tracker = if ckpt_path.exists() {
        let ck = read_checkpoint(
            &ckpt_path,
            &sim,
            &binding,
            &prep.packing.position,
            cfg.output.series_every,
        )?;
        sim.import_state(ck.sim);
        // keep the header and the rows the checkpoint vouches for
        let text = std::fs::read_to_string(&series_path).map_err(|e| io_err(&series_path, e))?;
        let lines = text.split_inclusive('\n').count();
        if lines < 1 + ck.tracker.rows as usize {
            return Err(format!(
                "{}: {} rows, but {} vouches for {}: rows were lost; delete {} to run the case again",
                series_path.display(),
                lines.saturating_sub(1),
                ckpt_path.display(),
                ck.tracker.rows,
                dir.display()
            ));
        }
        let keep: String = text
            .split_inclusive('\n')
            .take(1 + ck.tracker.rows as usize)
            .collect();
        write_atomic(&series_path, keep.as_bytes()).map_err(|e| e.to_string())?;
        ck.tracker
    } else {
        write_atomic(&series_path, series_header(&asm, crit).as_bytes())
            .map_err(|e| e.to_string())?;
        sim.compute_forces().map_err(|e| e.to_string())?;
        apply_increment(&mut sim, cfg.spinup.increment_between(-1.0, 0.0));
        if cfg.output.snapshots {
            snapshot(
                &dir.join("start.vtu"),
                &sim.particles,
                &asm,
                &Vec3::zeros(),
                None,
            )?;
        }
        Tracker {
            next_sample: 0.0,
            rows: 0,
            peak_spin: -1.0, // spins are >= 0; JSON cannot hold -inf
            peak_time: 0.0,
            peak_state: None,
            peak_demands: Vec::new(),
            initial: prep.packing.position.clone(),
            wall_seconds: 0.0,
            timing: RunTiming::default(),
        }
    };
    let mut series = std::fs::OpenOptions::new()
        .append(true)
        .open(&series_path)
        .map_err(|e| io_err(&series_path, e))?;
    let start = Instant::now();
    let wall0 = tracker.wall_seconds;
    let prior_timing = tracker.timing.clone();
    let (mut measure_s, mut output_s) = (0.0, 0.0);
    let mut last_ckpt = Instant::now();
    let proto = cfg.spinup.as_ref();
    let (ramp_end, max_time, stop_after) =
        (proto.ramp_end(), proto.max_time(), proto.stop_after_peak());
    let mut last_spin = 0.0;
    let mut last_grains = None;
    let max_spin = proto.increment_between(-1.0, 0.0) + proto.increment_between(0.0, max_time);
    let budget = energy_budget(&sim.particles, max_spin, r_body);
    let mut steps_this_session = 0u64;
    let checkpoint =
        |sim: &Simulation, tracker: &Tracker, series: &mut std::fs::File| -> Result<(), String> {
            series.flush().map_err(|e| io_err(&series_path, e))?;
            series.sync_data().map_err(|e| io_err(&series_path, e))?;
            let ck = Checkpoint {
                sim: sim.export_state(),
                tracker: tracker.clone(),
            };
            write_atomic(&ckpt_path, checkpoint_text(&ck, &binding).as_bytes())
                .map_err(|e| e.to_string())
        };
    let stop_reason = loop {
        if sim.time >= tracker.next_sample {
            let measuring = Instant::now();
            let s = sample(&sim, &asm, r_body, crit, phi, unit);
            let broke_up = check_sample(&sim, &s, last_grains, budget)?;
            last_grains = Some(s.body.grains);
            let writing = Instant::now();
            measure_s += (writing - measuring).as_secs_f64();
            series
                .write_all(series_row(sim.time, &s, sim.stats.contacts).as_bytes())
                .map_err(|e| io_err(&series_path, e))?;
            output_s += writing.elapsed().as_secs_f64();
            tracker.rows += 1;
            tracker.next_sample += cfg.output.series_every;
            last_spin = s.spin;
            if sim.time >= ramp_end && s.spin > tracker.peak_spin {
                tracker.peak_spin = s.spin;
                tracker.peak_time = sim.time;
                tracker.peak_state = Some(sim.particles.clone());
                tracker.peak_demands = s.demands.clone();
            }
            if let Some(reason) = broke_up {
                break reason;
            }
            if sim.time >= ramp_end && sim.time - tracker.peak_time > stop_after {
                break format!("spin not regained for {stop_after} time units after the peak");
            }
            if sim.time >= max_time {
                break "maximum time reached".to_string();
            }
        }
        // run as many steps at once as can go before anything else is due: a sample, a spin
        // increment, a progress report, a checkpoint by steps or the configured halt (the
        // engine fuses consecutive steps; the result is the same step by step)
        let (k, t_prev) = quiet_steps(
            &sim,
            tracker.next_sample,
            &|a, b| proto.increment_between(a, b) > 0.0,
            &|step| {
                step.is_multiple_of(2000)
                    || cfg
                        .output
                        .checkpoint_steps
                        .is_some_and(|n| step.is_multiple_of(n))
            },
            cfg.output
                .halt_after_steps
                .map(|n| n.saturating_sub(steps_this_session)),
        );
        sim.run(k).map_err(|e| format!("case {case}: {e}"))?;
        let dw = proto.increment_between(t_prev, sim.time);
        if dw > 0.0 {
            apply_increment(&mut sim, dw);
        }
        steps_this_session += k;
        if sim.step.is_multiple_of(2000) {
            progress(Progress {
                case,
                step: sim.step,
                time: sim.time,
                fraction: (sim.time / max_time).min(1.0),
                spin: last_spin,
            });
        }
        let by_steps = cfg
            .output
            .checkpoint_steps
            .is_some_and(|n| sim.step.is_multiple_of(n));
        if by_steps || last_ckpt.elapsed().as_secs_f64() > cfg.output.checkpoint_seconds {
            let writing = Instant::now();
            tracker.wall_seconds = wall0 + start.elapsed().as_secs_f64();
            let session = start.elapsed().as_secs_f64();
            tracker.timing = prior_timing.plus_session(&sim.timers, measure_s, output_s, session);
            checkpoint(&sim, &tracker, &mut series)?;
            output_s += writing.elapsed().as_secs_f64();
            last_ckpt = Instant::now();
        }
        if cfg
            .output
            .halt_after_steps
            .is_some_and(|n| steps_this_session >= n)
        {
            tracker.wall_seconds = wall0 + start.elapsed().as_secs_f64();
            let session = start.elapsed().as_secs_f64();
            tracker.timing = prior_timing.plus_session(&sim.timers, measure_s, output_s, session);
            checkpoint(&sim, &tracker, &mut series)?;
            return Err(format!(
                "case {case}: halted after {steps_this_session} steps as configured (output.halt_after_steps); resume to continue"
            ));
        }
    };
    series.flush().map_err(|e| io_err(&series_path, e))?;
    // final measurements
    let measuring = Instant::now();
    let s = sample(&sim, &asm, r_body, crit, phi, unit);
    let x: Vec<Vec3> = sim.particles.position.clone();
    // the rigid motion is fitted to the core of a concentric layout where there is one (the
    // part expected to stay rigid), else to the whole main body
    let nreg = asm.regions.len();
    let fit_core = asm.concentric && nreg >= 2;
    let fit: Vec<bool> = (0..x.len())
        .map(|i| s.members[i] && (!fit_core || asm.region_of[i] == 0))
        .collect();
    let disp = deformation(&tracker.initial, &x, &fit);
    let escaping = escaped(&sim.particles, &s.members, &s.body, G_NORMALISED);
    let judged = judge_run(cfg, &asm, layout, prep, &tracker.peak_demands)?;
    let outcome = RegionOutcome::measure(
        &asm,
        &s.members,
        &escaping,
        &disp,
        r_body,
        &judged,
        &crit[0].label(),
    );
    let writing = Instant::now();
    measure_s += (writing - measuring).as_secs_f64();
    if cfg.output.snapshots {
        if let Some(pk) = &tracker.peak_state {
            snapshot(&dir.join("peak.vtu"), pk, &asm, &Vec3::zeros(), None)?;
        }
        snapshot(
            &dir.join("end.vtu"),
            &sim.particles,
            &asm,
            &s.body.centre,
            Some(&disp),
        )?;
    }
    write_displacements(
        &dir.join("displacement.csv"),
        &tracker.initial,
        &disp,
        &asm.region_of,
        &s.members,
    )?;
    output_s += writing.elapsed().as_secs_f64();
    let session = start.elapsed().as_secs_f64();
    let timing = prior_timing.plus_session(&sim.timers, measure_s, output_s, session);
    let last = nreg - 1;
    let has_core = asm.concentric && nreg >= 2;
    let shell = outcome.regions[last]
        .displacement_max
        .zip(outcome.regions[last].displacement_mean);
    let result = RunResult {
        case,
        layout: serde_json::to_value(layout).unwrap_or_default(),
        concentric: Some(asm.concentric),
        core_radius: asm.concentric.then(|| {
            if has_core {
                asm.regions[0].outer_radius
            } else {
                0.0
            }
        }),
        shell_cohesion: judged.cohesion[last],
        core_cohesion: has_core.then(|| judged.cohesion[0]),
        tensile_strength: asm.strengths.clone(),
        particles: sim.particles.len(),
        porosity: prep.build.porosity,
        coordination: prep.build.coordination,
        peak_spin: tracker.peak_spin,
        peak_time: tracker.peak_time,
        lofted: s.lofted,
        escaped: s.escaped,
        analytic: judged.analytic,
        regions: outcome.regions,
        headline_criterion: Some(crit[0].label()),
        bounds: judged.bounds,
        demand_at_peak: judged.demand_at_peak,
        core_displacement_max: outcome.core.map(|c| c.0),
        core_displacement_mean: outcome.core.map(|c| c.1),
        shell_displacement_max: shell.map_or(f64::NAN, |c| c.0),
        shell_displacement_mean: shell.map_or(f64::NAN, |c| c.1),
        core_intact: judged.core_intact,
        most_displaced_region: outcome.most_displaced,
        stop_reason,
        end_time: sim.time,
        steps: sim.step,
        dt: sim.dt,
        wall_seconds: wall0 + start.elapsed().as_secs_f64(),
        overlap_warning_steps: Some(sim.stats.overlap_warnings),
        timing: Some(timing),
    };
    write_atomic(
        &result_path,
        serde_json::to_string_pretty(&result)
            .expect("json")
            .as_bytes(),
    )
    .map_err(|e| e.to_string())?;
    let _ = std::fs::remove_file(&ckpt_path);
    Ok(result)
}

/// The judgement of a run: bulk cohesions, analytic bounds under every criterion, demands.
struct Judged {
    cohesion: Vec<f64>,
    analytic: AnalyticSpins,
    bounds: BTreeMap<String, BTreeMap<String, RegionSpins>>,
    demand_at_peak: BTreeMap<String, BTreeMap<String, f64>>,
    core_intact: Option<bool>,
}

fn judge_run(
    cfg: &ExperimentConfig,
    asm: &Assembled,
    layout: &dyn BodyLayout,
    prep: &Prepared,
    peak_demands: &[Vec<f64>],
) -> Result<Judged, String> {
    let phi = cfg.friction_angle_deg.to_radians();
    let unit = stress_unit(prep);
    // bulk cohesion of a layout value, whichever way the mapping reads it
    let bulk = |c: f64| match cfg.cohesion.mapping {
        CohesionMapping::Rumpf | CohesionMapping::Calibrated => c,
        CohesionMapping::Direct => {
            cohesion_for_tensile_strength(
                c * unit,
                prep.build.porosity,
                prep.build.coordination,
                phi,
            ) / unit
        }
    };
    let regions = &asm.regions;
    let cohesion: Vec<f64> = regions.iter().map(|g| bulk(g.material.cohesion)).collect();
    let bounds = if asm.concentric {
        bounds_by_criterion(regions, &cohesion, &cfg.criteria, phi, cfg.poisson_ratio)
    } else {
        let field = sphere_field_by_element(layout, cfg.poisson_ratio)?;
        fem_bounds_by_criterion(&field, &cohesion, &cfg.criteria, phi)
    };
    let demand_at_peak = if peak_demands.len() == regions.len() {
        keyed_demands(regions, &cfg.criteria, peak_demands)
    } else {
        BTreeMap::new()
    };
    if !asm.concentric {
        // the headline keys name a concentric body's shell and core; this one has neither
        return Ok(Judged {
            cohesion,
            analytic: AnalyticSpins::default(),
            bounds,
            demand_at_peak,
            core_intact: None,
        });
    }
    let first = &bounds[&cfg.criteria[0].label()];
    let (shell, core) = (&regions[regions.len() - 1], &regions[0]);
    let shell_spins = &first[&shell.name];
    let mut analytic = AnalyticSpins {
        shell_lower_bound_spin: shell_spins.lower_bound_spin,
        shell_lower_bound_spin_global: shell_spins.lower_bound_spin_global,
        shell_upper_bound_spin: shell_spins.upper_bound_spin,
        ..Default::default()
    };
    let mut core_intact = None;
    if regions.len() >= 2 {
        let core_spins = &first[&core.name];
        analytic.core_lower_bound_spin = core_spins.lower_bound_spin;
        analytic.core_upper_bound_spin = core_spins.upper_bound_spin;
        core_intact = peak_demands.first().map(|d| d[0] < cohesion[0]);
    }
    analytic.measured = cfg
        .calibration
        .as_ref()
        .map(|cal| measured_spins(cfg, cal, asm, unit));
    Ok(Judged {
        cohesion,
        analytic,
        bounds,
        demand_at_peak,
        core_intact,
    })
}

/// The finite-element field of the DEM's spherical body with the regions of a layout that is
/// not concentric assigned element by element, at the default resolution.
fn sphere_field_by_element(
    layout: &dyn BodyLayout,
    poisson_ratio: f64,
) -> Result<crate::analytic::shape_field::ShapeField, String> {
    use crate::analytic::shape_field::{DEFAULT_RESOLUTION, ShapeField};
    // the aggregate is built as a sphere, so its bounds are the sphere's
    let sphere = crate::config::build_plugin_by_name::<dyn crate::shape::Shape>(
        crate::registry::Category::Shape,
        "sphere",
        "layout",
    )
    .map_err(|e| format!("the finite-element bounds of a layout that is not concentric: {e}"))?;
    ShapeField::solve_by_element(
        sphere.as_ref(),
        layout,
        poisson_ratio,
        DEFAULT_RESOLUTION,
        &|_, _| {},
    )
    .map_err(|m| format!("layout: finite-element bounds: {m}"))
}

/// Per region, what the run ended with: lofted and escaped grains, displacements, the demand
/// at the peak against the region's cohesion.
struct RegionOutcome {
    regions: Vec<RegionSummary>,
    /// Largest and mean displacement of a concentric layout's core.
    core: Option<(f64, f64)>,
    most_displaced: Option<String>,
}

impl RegionOutcome {
    fn measure(
        asm: &Assembled,
        members: &[bool],
        escaping: &[usize],
        disp: &[Vec3],
        r_body: f64,
        judged: &Judged,
        headline: &str,
    ) -> Self {
        let n = members.len();
        let first = judged.demand_at_peak.get(headline);
        let regions: Vec<RegionSummary> = asm
            .regions
            .iter()
            .enumerate()
            .map(|(k, g)| {
                let mine = |i: &usize| asm.region_of[*i] as usize == k;
                let moved: Vec<f64> = (0..n)
                    .filter(|i| mine(i) && members[*i])
                    .map(|i| disp[i].norm() / r_body)
                    .collect();
                let demand = first.and_then(|d| d.get(&g.name)).copied();
                RegionSummary {
                    name: g.name.clone(),
                    inner_radius: g.inner_radius,
                    outer_radius: g.outer_radius,
                    cohesion: judged.cohesion[k],
                    grains: (0..n).filter(mine).count(),
                    volume_fraction: Some(asm.volumes[k] / asm.volumes.iter().sum::<f64>()),
                    lofted: Some((0..n).filter(|i| mine(i) && !members[*i]).count()),
                    escaped: Some(escaping.iter().filter(|i| mine(i)).count()),
                    displacement_max: (!moved.is_empty())
                        .then(|| moved.iter().cloned().fold(0.0, f64::max)),
                    displacement_mean: (!moved.is_empty())
                        .then(|| moved.iter().sum::<f64>() / moved.len() as f64),
                    demand_at_peak: demand,
                    intact_at_peak: demand.map(|d| d < judged.cohesion[k]),
                }
            })
            .collect();
        let core = (asm.concentric && regions.len() >= 2)
            .then(|| {
                regions[0]
                    .displacement_max
                    .zip(regions[0].displacement_mean)
            })
            .flatten();
        let most_displaced = regions
            .iter()
            .filter_map(|g| g.displacement_mean.map(|d| (d, &g.name)))
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, name)| name.clone());
        Self {
            regions,
            core,
            most_displaced,
        }
    }
}

/// The shell's and the core's bounds under the first criterion with the strength the lab
/// measured at their σ_yy (outermost and innermost regions).
fn measured_spins(
    cfg: &ExperimentConfig,
    cal: &super::calibration::Calibration,
    asm: &Assembled,
    unit: f64,
) -> MeasuredSpins {
    let criterion = cfg.criteria[0].as_ref();
    let n = asm.regions.len();
    let region = |k: usize| {
        let (c, phi) = cal.strength_at(asm.region_strengths[k])?;
        let s = crate::analytic::critical_spin::region_critical_spins(
            &asm.regions[k],
            c.max(0.0) / unit,
            criterion,
            phi.to_radians(),
            cfg.poisson_ratio,
        );
        Some((phi, c / unit, s))
    };
    let mut m = MeasuredSpins {
        calibration: cal.source.clone(),
        ..Default::default()
    };
    if let Some((phi, c, s)) = region(n - 1) {
        m.friction_angle_deg = Some(phi);
        m.shell_cohesion = Some(c);
        m.shell_lower_bound_spin = s.lower_bound_spin;
        m.shell_upper_bound_spin = s.upper_bound_spin;
    }
    if n >= 2
        && let Some((phi, c, s)) = region(0)
    {
        m.core_friction_angle_deg = Some(phi);
        m.core_cohesion = Some(c);
        m.core_lower_bound_spin = s.lower_bound_spin;
        m.core_upper_bound_spin = s.upper_bound_spin;
    }
    m
}

fn write_displacements(
    path: &Path,
    x0: &[Vec3],
    d: &[Vec3],
    region: &[u16],
    members: &[bool],
) -> Result<(), String> {
    let mut s = String::from("x0,y0,z0,dx,dy,dz,region,in_body\n");
    for i in 0..x0.len() {
        s += &format!(
            "{:e},{:e},{:e},{:e},{:e},{:e},{},{}\n",
            x0[i].x, x0[i].y, x0[i].z, d[i].x, d[i].y, d[i].z, region[i], members[i] as u8
        );
    }
    write_atomic(path, s.as_bytes()).map_err(|e| e.to_string())
}

/// Where the runs of an experiment go.
pub fn run_dir(out: &Path, case: usize) -> PathBuf {
    out.join(format!("run_{case}"))
}

/// Most steps run between checks of the spin-up loop.
const MAX_QUIET_STEPS: u64 = 1000;

/// How many steps (1 to [`MAX_QUIET_STEPS`]) `sim` can take before the spin-up loop has to
/// act: the time reaches `next_sample`, the last step brings a spin increment
/// (`increment(t_prev, t)`), the step number is a reporting one (`report(step)`), or `left`
/// steps are used up. Also returns the time before the last of those steps. Times are
/// accumulated exactly as the engine does (t += dt), so the answer is exact.
fn quiet_steps(
    sim: &Simulation,
    next_sample: f64,
    increment: &dyn Fn(f64, f64) -> bool,
    report: &dyn Fn(u64) -> bool,
    left: Option<u64>,
) -> (u64, f64) {
    let limit = left.map_or(MAX_QUIET_STEPS, |l| l.clamp(1, MAX_QUIET_STEPS));
    let (mut t, mut k) = (sim.time, 0u64);
    loop {
        let t_prev = t;
        t += sim.dt;
        k += 1;
        if k >= limit || t >= next_sample || increment(t_prev, t) || report(sim.step + k) {
            return (k, t_prev);
        }
    }
}

#[cfg(test)]
mod energy_guard_tests {
    use super::*;

    /// A body in rigid rotation at the highest spin passes; the same grains ten times faster
    /// (a hundred times the energy) or with a NaN velocity are refused with a diagnosis.
    #[test]
    fn kinetic_energy_beyond_the_budget_is_a_blow_up() {
        let mut p = Particles::default();
        for k in 0..200 {
            let f = k as f64;
            let x = Vec3::new((1.3 * f).sin(), (0.7 * f).cos(), (2.1 * f).sin()) * 0.9;
            p.push(x, 0.05, 1.0, 0);
        }
        let spin = 1.7;
        let budget = energy_budget(&p, spin, 1.0);
        for k in 0..p.len() {
            let x = p.position[k];
            p.velocity[k] = Vec3::new(-x.y, x.x, 0.0) * spin;
        }
        assert!(check_energy(&p, budget, 1.0).is_ok());
        p.velocity.iter_mut().for_each(|v| *v *= 10.0);
        let err = check_energy(&p, budget, 1.0).unwrap_err();
        assert!(
            err.contains("blow-up") && err.contains("steps_per_contact"),
            "{err}"
        );
        p.velocity[3].x = f64::NAN;
        assert!(check_energy(&p, budget, 1.0).is_err());
    }
}
