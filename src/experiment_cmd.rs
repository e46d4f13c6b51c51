//! `talus run`, `talus resume`, `talus check`: experiments from config files, their sweeps run
//! in parallel, progress bars, `summary.json` and the plots.

use crate::plot::{Panel, Series, Stroke, write_figure};
use crate::ranks::Ranks;
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde_json::json;
use std::path::{Path, PathBuf};
use talus_core::error::ConfigError;
use talus_core::experiment::builder::derive;
use talus_core::experiment::config::ExperimentConfig;
use talus_core::experiment::preflight::preflight;
use talus_core::experiment::run::{Prepared, RunResult, prepare_aggregate, run_case, run_dir};
use talus_core::io::{OutputLock, write_atomic};

/// A failed command: bad input (exit 2) or a run that could not finish (exit 1).
#[derive(Debug)]
pub enum CmdError {
    /// Bad config or options.
    Config(ConfigError),
    /// The run failed.
    Run(String),
}

impl std::fmt::Display for CmdError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CmdError::Config(e) => write!(f, "{e}"),
            CmdError::Run(e) => write!(f, "{e}"),
        }
    }
}

impl From<ConfigError> for CmdError {
    fn from(e: ConfigError) -> Self {
        CmdError::Config(e)
    }
}

/// `talus check`.
pub fn check(config: &Path, sets: &[String]) -> Result<String, CmdError> {
    let cfg = ExperimentConfig::load(config, sets)?;
    let pre = preflight(&cfg).map_err(|e| e.in_file(config))?;
    let d = derive(&cfg.aggregate, &cfg.contact, &cfg.time);
    let t = cfg.spinup.max_time();
    Ok(format!(
        "{}: valid. {} case(s); {} grains, radii {:.4}-{:.4}, grain density {:.4}\n\
         k_n {:.4e}, k_t {:.4e}, time step {:.4e}; at most {:.0} time units = {:.3e} steps per run; \
         about {:.0} MiB per run",
        config.display(),
        cfg.cases.len(),
        cfg.aggregate.particles,
        d.min_radius,
        d.max_radius,
        d.grain_density,
        d.k_n,
        d.k_t,
        pre.case_dt.iter().copied().fold(f64::INFINITY, f64::min),
        t,
        pre.max_steps,
        pre.memory_bytes / 2f64.powi(20)
    ))
}

/// The config of an experiment output directory (`DIR/config.toml`, with its calibration);
/// a directory without one is an error naming `DIR`.
fn stored_experiment(dir: &Path, command: &str) -> Result<ExperimentConfig, CmdError> {
    let not_ours = |what: String| CmdError::Config(ConfigError::new("DIR", what));
    let path = dir.join("config.toml");
    if !path.exists() {
        return Err(not_ours(format!(
            "{} has no config.toml; is it an experiment directory written by `talus run`?",
            dir.display()
        )));
    }
    if let Ok(t) = talus_core::config::read_toml_file(&path)
        && !t.contains_key("aggregate")
        && (t.contains_key("test") || t.contains_key("sample") || t.contains_key("material"))
    {
        let finished = dir.join("summary.json").exists();
        let what = if finished {
            "not of `talus run`"
        } else {
            "without a summary.json (the lab run did not finish)"
        };
        let advice = match (command, finished) {
            ("replot", true) => "`talus replot` redraws it only once its summary.json is there",
            (_, false) => "rerun it with `talus lab` (a lab run has no checkpoints)",
            (_, true) => {
                "`talus resume` continues spin-up experiments; `talus replot` redraws a finished lab run"
            }
        };
        return Err(not_ours(format!(
            "{} is the output of `talus lab` (its config.toml has lab tests), {what}: {advice}",
            dir.display()
        )));
    }
    Ok(ExperimentConfig::load_stored(dir)?)
}

/// `talus resume DIR`.
/// Under MPI (`mpirun -n K talus resume DIR`), rank 0 takes the lock and every rank resumes
/// its own share of the cases, each from its checkpoint.
pub fn resume(dir: &Path) -> Result<String, CmdError> {
    let ranks = Ranks::join("talus resume").map_err(CmdError::Run)?;
    let cfg = stored_experiment(dir, "talus resume")?;
    preflight(&cfg).map_err(|e| e.in_file(dir.join("config.toml")))?;
    let _lock = on_root(&ranks, || {
        let lock =
            OutputLock::acquire(dir).map_err(|e| CmdError::Config(ConfigError::new("DIR", e)))?;
        // a kill during an atomic write leaves its temporary: ours, now that we hold the lock
        talus_core::io::remove_stale_temporaries(dir)
            .map_err(|e| CmdError::Run(format!("{}: {e}", dir.display())))?;
        Ok(lock)
    })?;
    run_in(cfg, dir, &ranks)
}

/// Take a step that only rank 0 takes (the output lock, the stored config, the aggregate):
/// rank 0 gets its value, the other ranks `None` once rank 0 succeeded, and every rank an
/// error when it failed (rank 0 its own, the others one saying that rank 0 stopped).
fn on_root<T>(
    ranks: &Ranks,
    step: impl FnOnce() -> Result<T, CmdError>,
) -> Result<Option<T>, CmdError> {
    if ranks.is_root() {
        let r = step();
        // the other ranks learn the outcome; rank 0 reports its own error as it is
        let _ = ranks.after_root(r.as_ref().map(|_| ()).map_err(|e| e.to_string()));
        return r.map(Some);
    }
    ranks.after_root(Ok(())).map_err(|e| {
        CmdError::Run(format!(
            "rank {}: stopped, because rank 0 failed: {e}",
            ranks.rank()
        ))
    })?;
    Ok(None)
}

/// `talus replot DIR`: redraw an experiment directory's figures (`spin_vs_time`,
/// `peaks_vs_bounds`, PNG and SVG) from its `config.toml`, `run_K/result.json` and
/// `run_K/series.csv` with the current plotting code, so that figures written by an older
/// binary match today's; or a lab calibration's `calibration` figure from its summary; or a
/// lab run's stress-strain and π-plane figures from its summary and curves. Only the figures
/// are rewritten; a case without a result is left out and named.
pub fn replot(dir: &Path) -> Result<String, CmdError> {
    if let Some(text) = replot_lab_calibration(dir)? {
        return Ok(text);
    }
    if let Some(text) = crate::lab_cmd::replot_tests(dir)? {
        return Ok(text);
    }
    let cfg = stored_experiment(dir, "talus replot")?;
    let (mut runs, mut missing) = (Vec::new(), Vec::new());
    for k in 0..cfg.cases.len() {
        let path = run_dir(dir, k).join("result.json");
        match std::fs::read_to_string(&path) {
            Ok(text) => runs.push(
                serde_json::from_str::<RunResult>(&text)
                    .map_err(|e| CmdError::Run(format!("{}: {e}", path.display())))?,
            ),
            Err(_) => missing.push(k.to_string()),
        }
    }
    if runs.is_empty() {
        return Err(CmdError::Run(format!(
            "{}: no run_K/result.json to plot (the runs have not finished)",
            dir.display()
        )));
    }
    let kept = plots(&cfg, dir, &runs, Slices::WhereKept).map_err(CmdError::Run)?;
    let mut text = format!(
        "redrew {} and {} ({} runs)\n",
        dir.join("spin_vs_time.png").display(),
        dir.join("peaks_vs_bounds.png").display(),
        runs.len()
    );
    if !kept.is_empty() {
        let names: Vec<String> = kept.iter().map(|k| format!("run_{k}")).collect();
        text += &format!(
            "displacement slices not redrawn (no displacement.csv): {}\n",
            names.join(", ")
        );
    }
    if !missing.is_empty() {
        text += &format!(
            "left out (no result.json): run {}\n",
            missing.join(", run ")
        );
    }
    Ok(text)
}

/// A `talus lab` calibration directory (its `summary.json` has `calibration.points`): its
/// `calibration` figure redrawn from that summary alone. `None` for any other directory.
fn replot_lab_calibration(dir: &Path) -> Result<Option<String>, CmdError> {
    let path = dir.join("summary.json");
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(None);
    };
    let top: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| CmdError::Run(format!("{}: {e}", path.display())))?;
    if !top["calibration"]["points"].is_array() {
        return Ok(None);
    }
    let stem = dir.join("calibration");
    crate::lab_plots::calibration_plot(&stem, &top).map_err(CmdError::Run)?;
    Ok(Some(format!(
        "redrew {} (a lab calibration)\n",
        stem.with_extension("png").display()
    )))
}

/// Keep the run's calibration beside its config (`calibration.json`), so that a resumed run
/// uses exactly the calibration it started with; a calibration that changed since is refused.
fn keep_calibration(cfg: &ExperimentConfig, out: &Path) -> Result<(), CmdError> {
    let Some(cal) = &cfg.calibration else {
        return Ok(());
    };
    let copy = out.join(talus_core::experiment::config::CALIBRATION_COPY);
    if copy == cal.source {
        return Ok(());
    }
    let text = std::fs::read(&cal.source)
        .map_err(|e| CmdError::Run(format!("{}: {e}", cal.source.display())))?;
    if let Ok(previous) = std::fs::read(&copy)
        && previous != text
    {
        return Err(CmdError::Config(ConfigError::new(
            "cohesion.calibration",
            format!(
                "{} changed since this run started ({} holds the one it used); use a new --out",
                cal.source.display(),
                copy.display()
            ),
        )));
    }
    write_atomic(&copy, &text).map_err(|e| CmdError::Run(e.to_string()))
}

/// `talus run CONFIG`.
///
/// Under MPI (`mpirun -n K talus run CONFIG`, feature `mpi`) the ranks share the cases: see
/// [`crate::ranks`].
pub fn run(config: &Path, out: Option<&Path>, sets: &[String]) -> Result<String, CmdError> {
    let ranks = Ranks::join("talus run").map_err(CmdError::Run)?;
    let cfg = ExperimentConfig::load(config, sets)?;
    preflight(&cfg).map_err(|e| e.in_file(config))?;
    let claimed = on_root(&ranks, || {
        claim_output(out, &cfg.name, &cfg.table, |dir| {
            format!(
                "{dir} already holds an experiment with a different config; its results would be reused. \
                 Use a new --out, delete the directory, or `talus resume {dir}` to continue it"
            )
        })
    })?;
    let (out, _lock) = match claimed {
        Some((dir, lock)) => (dir, Some(lock)),
        None => (output_dir(out, &cfg.name), None),
    };
    run_in(cfg, &out, &ranks)
}

/// A command's output directory: `out`, else `out/NAME`.
fn output_dir(out: Option<&Path>, name: &str) -> PathBuf {
    out.map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("out").join(name))
}

/// The output directory of a command (`out`, else `out/NAME`), created, with the validated
/// config stored as `config.toml`. A directory that already holds another config is refused
/// (`refusal(dir)` says why and what to do): its results would otherwise be mixed or reused;
/// so is a directory holding files but no config, and one another run holds locked. The
/// lock lasts as long as the returned guard.
pub fn claim_output(
    out: Option<&Path>,
    name: &str,
    table: &toml::Table,
    refusal: impl Fn(&str) -> String,
) -> Result<(PathBuf, OutputLock), CmdError> {
    let out = output_dir(out, name);
    std::fs::create_dir_all(&out).map_err(|e| CmdError::Run(format!("{}: {e}", out.display())))?;
    let lock =
        OutputLock::acquire(&out).map_err(|e| CmdError::Config(ConfigError::new("--out", e)))?;
    let text = toml::to_string(table).map_err(|e| CmdError::Run(e.to_string()))?;
    let stored = out.join("config.toml");
    let dir = out.display().to_string();
    match std::fs::read_to_string(&stored) {
        Ok(previous) if previous != text => {
            return Err(CmdError::Config(ConfigError::new("--out", refusal(&dir))));
        }
        Ok(_) => {}
        Err(_) if holds_files(&out) => {
            return Err(CmdError::Config(ConfigError::new(
                "--out",
                format!(
                    "{dir} already holds files but no config.toml of a talus run: they would be \
                     mixed with this run's or overwritten; use a new or empty directory"
                ),
            )));
        }
        Err(_) => {}
    }
    write_atomic(&stored, text.as_bytes()).map_err(|e| CmdError::Run(e.to_string()))?;
    Ok((out, lock))
}

/// Whether a directory holds anything besides the output lock.
fn holds_files(dir: &Path) -> bool {
    std::fs::read_dir(dir).is_ok_and(|entries| {
        entries
            .flatten()
            .any(|e| e.file_name() != std::ffi::OsStr::new(OutputLock::FILE))
    })
}

fn style() -> ProgressStyle {
    ProgressStyle::with_template("{prefix:>10} [{bar:30}] {percent:>3}% {msg} (eta {eta})")
        .expect("template")
        .progress_chars("=> ")
}

fn run_in(cfg: ExperimentConfig, out: &Path, ranks: &Ranks) -> Result<String, CmdError> {
    on_root(ranks, || keep_calibration(&cfg, out))?;
    let bars = if ranks.is_root() {
        MultiProgress::new()
    } else {
        MultiProgress::with_draw_target(ProgressDrawTarget::hidden())
    };
    let prep = prepare_on_ranks(&cfg, out, ranks, &bars)?;
    let Some(results) = run_cases(&cfg, out, ranks, &bars, &prep)? else {
        // another rank's: rank 0 reports the cases and writes the summary
        return Ok(String::new());
    };
    let (mut ok, mut failed) = (Vec::new(), Vec::new());
    for (k, r) in results.into_iter().enumerate() {
        match r {
            Ok(v) => ok.push(v),
            Err(e) => failed.push((k, e)),
        }
    }
    let mut errors: Vec<String> = failed
        .iter()
        .map(|(k, e)| format!("run {k} failed: {e}"))
        .collect();
    let sp = out.join("summary.json");
    if let Err(e) = write_summary(&cfg, out, &prep, ranks.size(), &ok, &failed) {
        // the cases' own errors are reported beside the output's
        errors.push(e);
        return Err(CmdError::Run(errors.join("\n")));
    }
    let text = format!("wrote {}\n{}", sp.display(), report(&ok));
    if errors.is_empty() {
        Ok(text)
    } else {
        Err(CmdError::Run(format!("{text}{}", errors.join("\n"))))
    }
}

/// `summary.json` (the aggregate, the machine, every finished case with its cohesion
/// bracket, every failed case with its error) and the experiment's plots.
fn write_summary(
    cfg: &ExperimentConfig,
    out: &Path,
    prep: &Prepared,
    ranks: usize,
    ok: &[RunResult],
    failed: &[(usize, String)],
) -> Result<(), String> {
    let runs_json: Vec<serde_json::Value> =
        ok.iter().map(|r| with_cohesion_bracket(cfg, r)).collect();
    let failed: Vec<serde_json::Value> = failed
        .iter()
        .map(|(k, e)| json!({ "case": k, "error": e }))
        .collect();
    let summary = json!({
        "name": cfg.name,
        "aggregate": prep.build,
        "derived": prep.derived,
        "machine": machine(),
        "ranks": ranks,
        "normalisation": "spin / sqrt(pi G rho_bulk); cohesion / (pi rho_bulk^2 G R^2); time / (1/sqrt(pi G rho_bulk))",
        "runs": runs_json,
        "failed": failed,
    });
    write_atomic(
        &out.join("summary.json"),
        serde_json::to_string_pretty(&summary)
            .expect("json")
            .as_bytes(),
    )
    .map_err(|e| e.to_string())?;
    plots(cfg, out, ok, Slices::Required).map(|_| ())
}

/// What `talus run` prints of each finished case: peak, bounds, losses, wall time, where the
/// time went and the measured material's bounds.
fn report(ok: &[RunResult]) -> String {
    let mut text = String::new();
    for r in ok {
        let Some(core_radius) = r.core_radius else {
            text += &report_by_region(r);
            continue;
        };
        text += &format!(
            "run {}: core {:.2}, shell cohesion {}, peak spin {:.4} at t {:.1} (bounds {:.4}-{:.4}), lofted {}, escaped {}, {:.0} s\n",
            r.case,
            core_radius,
            r.shell_cohesion,
            r.peak_spin,
            r.peak_time,
            r.analytic.shell_lower_bound_spin.unwrap_or(f64::NAN),
            r.analytic.shell_upper_bound_spin.unwrap_or(f64::NAN),
            r.lofted,
            r.escaped,
            r.wall_seconds
        );
        if let Some(t) = &r.timing {
            text += &format!("       time by stage: {}\n", t.shares());
        }
        if let Some(m) = &r.analytic.measured {
            text += &format!(
                "       measured shell (phi {:.1}, c {:.4}) bounds {:.4}-{:.4}\n",
                m.friction_angle_deg.unwrap_or(f64::NAN),
                m.shell_cohesion.unwrap_or(f64::NAN),
                m.shell_lower_bound_spin.unwrap_or(f64::NAN),
                m.shell_upper_bound_spin.unwrap_or(f64::NAN),
            );
        }
    }
    text
}

/// The aggregate, built (or loaded from the output directory) by rank 0 first, then loaded
/// from what it wrote by the other ranks.
fn prepare_on_ranks(
    cfg: &ExperimentConfig,
    out: &Path,
    ranks: &Ranks,
    bars: &MultiProgress,
) -> Result<Prepared, CmdError> {
    let build_bar = bars.add(
        ProgressBar::new(1000)
            .with_style(style())
            .with_prefix("aggregate"),
    );
    let built = on_root(ranks, || {
        prepare_aggregate(cfg, out, &|f| build_bar.set_position((f * 1000.0) as u64))
            .map_err(CmdError::Run)
    })?;
    let prep = match built {
        Some(prep) => prep,
        None => prepare_aggregate(cfg, out, &|_| {}).map_err(CmdError::Run)?,
    };
    build_bar.finish_with_message(format!(
        "porosity {:.3}, coordination {:.2}",
        prep.build.porosity, prep.build.coordination
    ));
    Ok(prep)
}

/// This rank's share of the cases, side by side on its cores, with a progress bar each;
/// every case's result (or error) at rank 0 in case order, `None` at the other ranks.
fn run_cases(
    cfg: &ExperimentConfig,
    out: &Path,
    ranks: &Ranks,
    bars: &MultiProgress,
    prep: &Prepared,
) -> Result<Option<Vec<Result<RunResult, String>>>, CmdError> {
    let n = cfg.cases.len();
    let mine = ranks.share(n);
    let (rank, size) = (ranks.rank(), ranks.size());
    let case_bars: Vec<ProgressBar> = mine
        .iter()
        .map(|k| {
            bars.add(
                ProgressBar::new(1000)
                    .with_style(style())
                    .with_prefix(format!("run {k}")),
            )
        })
        .collect();
    let results = crate::jobs::run_side_by_side_on(ranks.cores(), mine.len(), |j| {
        let (k, bar) = (mine[j], &case_bars[j]);
        let r = run_case(cfg, k, prep, &run_dir(out, k), &|p| {
            bar.set_position((p.fraction * 1000.0) as u64);
            bar.set_message(format!(
                "step {} t {:.1} spin {:.4}",
                p.step, p.time, p.spin
            ));
        });
        match &r {
            Ok(res) => bar.finish_with_message(format!(
                "peak {:.4} at t {:.1}",
                res.peak_spin, res.peak_time
            )),
            Err(e) => bar.abandon_with_message(e.clone()),
        }
        r.map_err(|e| match size {
            1 => e,
            _ => format!("(on rank {rank}) {e}"),
        })
    });
    ranks
        .gather_at_root(n, &mine, results)
        .map_err(CmdError::Run)
}

fn machine() -> serde_json::Value {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_default();
    json!({ "cores": std::thread::available_parallelism().map(|c| c.get()).unwrap_or(1), "cpu": cpu, "os": std::env::consts::OS })
}

/// A numeric CSV file written by a run: its header must begin with `columns` (the leading
/// column names this reader needs), and every row must hold as many finite numbers as the
/// header has names (NaN included: a demand can be undefined); an empty file, a row short of
/// numbers or text that is not a number is an error naming the file and the line.
fn read_numeric_csv(path: &Path, columns: &str) -> Result<Vec<Vec<f64>>, String> {
    let err = |what: String| format!("{}: {what}", path.display());
    let bytes = std::fs::read(path).map_err(|e| err(e.to_string()))?;
    let text = String::from_utf8(bytes)
        .map_err(|_| err("not text (not a CSV written by talus)".into()))?;
    let mut lines = text.lines();
    let header = lines.next().unwrap_or("");
    if !header.starts_with(columns) {
        return Err(err(format!(
            "the header does not begin with `{columns}`: not a file written by talus run"
        )));
    }
    let width = header.split(',').count();
    let rows: Vec<Vec<f64>> = lines
        .enumerate()
        .map(|(k, line)| {
            let v: Vec<f64> = line
                .split(',')
                .map(|x| x.parse::<f64>().ok())
                .collect::<Option<_>>()
                .ok_or_else(|| err(format!("line {}: not {width} numbers", k + 2)))?;
            if v.len() != width {
                return Err(err(format!(
                    "line {}: {} columns where the header has {width}",
                    k + 2,
                    v.len()
                )));
            }
            Ok(v)
        })
        .collect::<Result<_, _>>()?;
    if rows.is_empty() {
        return Err(err("no rows after the header".into()));
    }
    Ok(rows)
}

/// The report of a run whose layout is not concentric: the peak, then each region under its
/// own name with its finite-element bounds (first criterion), demand at the peak and losses.
fn report_by_region(r: &RunResult) -> String {
    let model = r
        .layout
        .get("model")
        .and_then(|m| m.as_str())
        .unwrap_or("?");
    let mut text = format!(
        "run {}: layout {model} (not concentric), peak spin {:.4} at t {:.1}, lofted {}, escaped {}, most displaced: {}, {:.0} s\n",
        r.case,
        r.peak_spin,
        r.peak_time,
        r.lofted,
        r.escaped,
        r.most_displaced_region.as_deref().unwrap_or("-"),
        r.wall_seconds
    );
    let first = r.headline_criterion.as_ref().and_then(|c| r.bounds.get(c));
    let show = |x: Option<f64>| x.map_or("-".to_string(), |w| format!("{w:.4}"));
    for g in &r.regions {
        let b = first.and_then(|b| b.get(&g.name));
        text += &format!(
            "       {}: cohesion {}, bounds {}-{} (finite elements, {}), demand at peak {}, {}, lofted {}\n",
            g.name,
            g.cohesion,
            show(b.and_then(|b| b.lower_bound_spin_global)),
            show(b.and_then(|b| b.upper_bound_spin)),
            r.headline_criterion.as_deref().unwrap_or("-"),
            show(g.demand_at_peak),
            match g.intact_at_peak {
                Some(true) => "intact",
                Some(false) => "yielded",
                None => "not judged",
            },
            g.lofted.unwrap_or(0)
        );
    }
    if let Some(t) = &r.timing {
        text += &format!("       time by stage: {}\n", t.shares());
    }
    text
}

/// A run's spin against time from its `series.csv`.
fn read_series(path: &Path) -> Result<Vec<(f64, f64)>, String> {
    Ok(read_numeric_csv(path, "time,spin,")?
        .into_iter()
        .map(|r| (r[0], r[1]))
        .collect())
}

/// A legend label: the core radius and the cohesions of a core-shell run, or the cohesion of a
/// homogeneous one.
fn run_label(r: &RunResult) -> String {
    match (r.core_radius, r.core_cohesion) {
        (Some(radius), Some(cc)) => {
            format!("core {radius:.1} (c {} / {cc})", r.shell_cohesion)
        }
        (Some(_), None) => format!("homogeneous (c {})", r.shell_cohesion),
        (None, _) => {
            let names: Vec<String> = r
                .regions
                .iter()
                .map(|g| format!("{} {}", g.name, g.cohesion))
                .collect();
            format!("case {} (c {})", r.case, names.join(" / "))
        }
    }
}

/// Whether a run's displacement slices need its `displacement.csv` (a finished run writes
/// it; a results directory kept lean may have dropped it, and `replot` then keeps the slices
/// it has).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Slices {
    Required,
    WhereKept,
}

/// Every figure of an experiment directory: Fig. 3, Fig. 4 and each run's slices; returns
/// the cases whose slices were left as they were (no `displacement.csv`, with
/// [`Slices::WhereKept`]).
fn plots(
    cfg: &ExperimentConfig,
    out: &Path,
    runs: &[RunResult],
    slices: Slices,
) -> Result<Vec<usize>, String> {
    spin_figure(out, runs)?;
    peaks_figure(cfg, out, runs)?;
    let mut kept = Vec::new();
    for r in runs {
        let dir = run_dir(out, r.case);
        if slices == Slices::WhereKept && !dir.join("displacement.csv").exists() {
            kept.push(r.case);
            continue;
        }
        slice_figure(&dir, r)?;
    }
    Ok(kept)
}

/// Spin against time (HSS15 Fig. 3), from each run's `series.csv`.
fn spin_figure(out: &Path, runs: &[RunResult]) -> Result<(), String> {
    let series: Vec<Series> = runs
        .iter()
        .map(|r| {
            Ok(Series {
                label: run_label(r),
                points: read_series(&run_dir(out, r.case).join("series.csv"))?,
                stroke: Stroke::Thin,
                color: r.case,
            })
        })
        .collect::<Result<_, String>>()?;
    write_figure(
        &out.join("spin_vs_time"),
        &[Panel {
            title: "Spin-up (HSS15 Fig. 3)".into(),
            x_label: "time × sqrt(π G ρ)".into(),
            y_label: "spin / sqrt(π G ρ)".into(),
            x_range: None,
            y_range: None,
            series,
        }],
    )
}

/// Peaks over the analytic bounds (HSS15 Fig. 4), one panel per criterion.
fn peaks_figure(cfg: &ExperimentConfig, out: &Path, runs: &[RunResult]) -> Result<(), String> {
    let phi = cfg.friction_angle_deg.to_radians();
    let y = runs.first().map(|r| r.shell_cohesion).unwrap_or(0.1);
    let radii: Vec<f64> = (0..=98).map(|k| k as f64 / 100.0).collect();
    let ours = Series {
        label: "talus SSDEM".into(),
        // only the runs whose shell cohesion the curves are drawn for
        points: runs
            .iter()
            .filter(|r| (r.shell_cohesion - y).abs() <= 1e-12 * y.abs().max(1.0))
            .filter_map(|r| r.core_radius.map(|radius| (radius, r.peak_spin)))
            .collect(),
        stroke: Stroke::Markers,
        color: 5,
    };
    let measured = measured_shell_curves(cfg, runs, &radii);
    let panels: Vec<Panel> = cfg
        .criteria
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let curves =
                crate::figures::shell_spin_curves(c.as_ref(), y, phi, cfg.poisson_ratio, &radii);
            let mut extra = vec![ours.clone()];
            if k == 0 {
                extra.extend(measured.iter().cloned());
            }
            crate::figures::critical_spin_panel(
                format!("{}: peaks vs bounds, shell c {y:.3}", c.label()),
                &curves,
                extra,
            )
        })
        .collect();
    write_figure(&out.join("peaks_vs_bounds"), &panels)
}

/// A run's displacement slices (HSS15 Fig. 5-7), from its `displacement.csv`.
fn slice_figure(dir: &Path, r: &RunResult) -> Result<(), String> {
    let path = dir.join("displacement.csv");
    if !path.exists() {
        return Err(format!(
            "{}: missing; the run's displacement slices are drawn from it (delete {} to run the case again and write it)",
            path.display(),
            dir.join("result.json").display()
        ));
    }
    let rows = read_numeric_csv(&path, "x0,y0,z0,dx,dy,dz,region,in_body")?;
    let slab = 0.1;
    let mut panels = Vec::new();
    for (axis, (a, b), name) in [
        (0usize, (1usize, 2usize), "x"),
        (1, (0, 2), "y"),
        (2, (0, 1), "z"),
    ] {
        let (mut seg_core, mut seg_shell) = (Vec::new(), Vec::new());
        for row in rows
            .iter()
            .filter(|row| row.len() >= 8 && row[axis].abs() < slab)
        {
            let s = [(row[a], row[b]), (row[a] + row[3 + a], row[b] + row[3 + b])];
            if row[6] == 0.0 && r.core_cohesion.is_some() {
                seg_core.extend(s)
            } else {
                seg_shell.extend(s)
            }
        }
        let labels = ["yz", "xz", "xy"];
        panels.push(Panel {
            title: format!("slice |{name}| < {slab}, view from +{name}"),
            x_label: labels[axis][0..1].into(),
            y_label: labels[axis][1..2].into(),
            x_range: Some((-1.6, 1.6)),
            y_range: Some((-1.6, 1.6)),
            series: vec![
                Series {
                    label: "shell".into(),
                    points: seg_shell,
                    stroke: Stroke::Segments,
                    color: 1,
                },
                Series {
                    label: "core".into(),
                    points: seg_core,
                    stroke: Stroke::Segments,
                    color: 0,
                },
            ],
        });
    }
    write_figure(&dir.join("displacement_slices"), &panels)
}

/// The shell's bounds with the lab-measured φ and c of the first run (dashed), for the first
/// criterion's panel of Fig. 4; none without a calibration.
fn measured_shell_curves(cfg: &ExperimentConfig, runs: &[RunResult], radii: &[f64]) -> Vec<Series> {
    let Some(m) = runs.first().and_then(|r| r.analytic.measured.as_ref()) else {
        return Vec::new();
    };
    let (Some(phi), Some(c)) = (m.friction_angle_deg, m.shell_cohesion) else {
        return Vec::new();
    };
    let curves = crate::figures::shell_spin_curves(
        cfg.criteria[0].as_ref(),
        c.max(0.0),
        phi.to_radians(),
        cfg.poisson_ratio,
        radii,
    );
    let pick =
        |f: &dyn Fn(&talus_core::analytic::critical_spin::RegionCriticalSpins) -> Option<f64>| {
            crate::figures::curve_of(&curves, f)
        };
    vec![
        Series {
            label: format!("measured upper bound (phi {phi:.1}, c {c:.3})"),
            points: pick(&|s| s.upper_bound_spin),
            stroke: Stroke::Dashed,
            color: 0,
        },
        Series {
            label: "measured lower bound (HSS15's point)".into(),
            points: pick(&|s| s.lower_bound_spin),
            stroke: Stroke::Dashed,
            color: 1,
        },
    ]
}

/// A run's summary entry, plus `shell_cohesion_at_peak`: the range of bulk shell cohesion that
/// would make the shell fail at the measured peak spin, [averaged-stress cohesion, elastic
/// lower-bound cohesion at HSS15's point] (the first criterion, the run's layout). A nominal
/// cohesion outside it means the aggregate's bulk cohesion is not the nominal one.
fn with_cohesion_bracket(cfg: &ExperimentConfig, r: &RunResult) -> serde_json::Value {
    let mut v = serde_json::to_value(r).expect("serialise");
    let phi = cfg.friction_angle_deg.to_radians();
    // the bracket is the sphere's closed form, for a concentric layout's shell
    if let (Some(mc), Some(core_radius)) = (cfg.criteria.first(), r.core_radius) {
        let field =
            talus_core::analytic::elastic::ElasticField::new(r.peak_spin, cfg.poisson_ratio);
        let shell = talus_core::layout::Region {
            name: "shell".into(),
            inner_radius: core_radius,
            outer_radius: 1.0,
            material: talus_core::layout::Material {
                cohesion: r.shell_cohesion,
            },
        };
        let lo = talus_core::analytic::bounds::averaged_demand(&field, &shell, mc.as_ref(), phi);
        let hi = talus_core::analytic::bounds::point_demand(
            &field,
            talus_core::analytic::bounds::seed_point(&shell),
            mc.as_ref(),
            phi,
        );
        v["shell_cohesion_at_peak"] = json!([lo, hi]);
    }
    v
}
