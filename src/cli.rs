//! The command line: clap definitions, value parsers and [`main`], the entry point that a
//! user's binary with its own plugins calls.

use crate::{analytic_cmd, experiment_cmd, figures, plugins_cmd, probe_cmd};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;
use talus_plugins as _; // every shipped plugin is linked wherever the CLI is

/// talus: granular physics of rubble-pile asteroids.
///
/// Built around Hirabayashi, Sánchez & Scheeres (2015, ApJ 808:63), "HSS15" in this help.
#[derive(Debug, Parser)]
#[command(name = "talus", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Top-level commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Limit analysis of a spinning self-gravitating core+shell sphere (HSS15 §2).
    Analytic {
        /// Which analysis.
        #[command(subcommand)]
        command: AnalyticCommand,
    },
    /// Probe a contact law through the engine.
    Probe {
        /// Which probe.
        #[command(subcommand)]
        command: ProbeCommand,
    },
    /// Run an experiment (a sweep of spin-up runs) from a config file.
    Run {
        /// The experiment config (TOML), e.g. examples/paper/quick.toml.
        config: PathBuf,
        /// Output directory [default: out/NAME].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a config key, e.g. --set aggregate.particles=800 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Virtual laboratory: element tests (triaxial compression, extension, true triaxial) on a
    /// periodic cell of a material; fits every criterion's φ and c to the peaks.
    Lab {
        /// The lab config (TOML), e.g. examples/lab/quick-shell.toml.
        config: PathBuf,
        /// Output directory [default: out/NAME].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a config key, e.g. --set sample.grains=500 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Print the summary as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Continue an interrupted experiment from its checkpoints.
    Resume {
        /// The experiment's output directory.
        dir: PathBuf,
    },
    /// Redraw the figures of an experiment's, a lab run's or a lab calibration's output
    /// directory from its results with the current plotting code (only the PNG/SVG figures
    /// are rewritten).
    Replot {
        /// The output directory (of `talus run` or `talus lab`).
        dir: PathBuf,
    },
    /// Validate an experiment config without running it, and print what it implies.
    Check {
        /// The experiment config (TOML).
        config: PathBuf,
        /// Override a config key (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// List every registered plugin with its parameters.
    Plugins {
        /// Print JSON instead of text.
        #[arg(long, conflicts_with = "markdown")]
        json: bool,
        /// Print the Markdown reference of docs/plugins.md.
        #[arg(long)]
        markdown: bool,
    },
}

/// Analytic sub-commands.
#[derive(Debug, Subcommand)]
pub enum AnalyticCommand {
    /// Lower and upper bounds of the cohesion at failure, at a given spin.
    Bounds {
        /// Normalised spin Ω = ω / sqrt(π G ρ).
        #[arg(long, value_parser = finite, allow_hyphen_values = true)]
        spin: Option<f64>,
        /// Write the finite-element mesh of the study's `[shape]` with its stress and
        /// demand (cohesion at yield) at the spin to this `.vtu` file (not overwritten).
        #[arg(long)]
        vtu: Option<PathBuf>,
        /// Write stress-demand maps of the study's `[shape]` at the spin (meridian and
        /// equatorial slices and the surface, PNG and SVG) into this directory (files not
        /// overwritten).
        #[arg(long)]
        maps: Option<PathBuf>,
        /// Shared options.
        #[command(flatten)]
        common: CommonArgs,
    },
    /// Smallest spin at which each bound is reached, for a given cohesion.
    CriticalSpin {
        /// Shell cohesion, normalised by π ρ² G R².
        #[arg(long, value_parser = finite, allow_hyphen_values = true)]
        cohesion: Option<f64>,
        /// Core cohesion, normalised (default: the config's core material, else --cohesion).
        #[arg(long, value_parser = finite, allow_hyphen_values = true)]
        core_cohesion: Option<f64>,
        /// Shared options.
        #[command(flatten)]
        common: CommonArgs,
    },
    /// Upper-bound critical spin of homogeneous oblate and prolate ellipsoids against their
    /// aspect ratio, per friction angle (CSV + PNG + SVG), as Holsapple's spin-limit curves.
    SpinLimits {
        /// Normalised cohesion, ≥ 0 (0: cohesionless).
        #[arg(long, default_value_t = 0.0, value_parser = finite, allow_hyphen_values = true)]
        cohesion: f64,
        /// Friction angles in degrees, comma-separated, each in (0, 90).
        #[arg(long, value_delimiter = ',', default_value = "10,20,30,40", value_parser = finite, allow_hyphen_values = true)]
        friction_angles: Vec<f64>,
        /// Aspect ratios sampled from 0.2 to 1 (at least 3).
        #[arg(long, default_value_t = 41)]
        samples: usize,
        /// Also the elastic lower-bound spin of each body from its finite-element field at
        /// this many levels (one solve per family and aspect ratio; 4-6 is quick).
        #[arg(long)]
        fem: Option<usize>,
        /// Yield criterion: a registered name, or an inline TOML table with its parameters
        /// [default: mohr-coulomb].
        #[arg(long)]
        criterion: Option<String>,
        /// Output directory (created if missing).
        #[arg(long)]
        out: PathBuf,
    },
    /// CSV data and PNG + SVG plots of HSS15's Figures 2a, 2b and 4 (analytic curves).
    Figures {
        /// A study file (TOML); see examples/paper/analytic.toml.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Output directory (created if missing).
        #[arg(long)]
        out: PathBuf,
    },
}

/// The contact law and the two equal spheres a probe runs.
#[derive(Debug, Args)]
pub struct ProbePair {
    /// TOML file with a `[contact]` table of slot tables (`[contact.normal]`, ...).
    #[arg(long)]
    pub contact: PathBuf,
    /// Sphere radius (length).
    #[arg(long, value_parser = finite, allow_hyphen_values = true)]
    pub radius: f64,
    /// Sphere density (mass / length^3).
    #[arg(long, value_parser = finite, allow_hyphen_values = true)]
    pub density: f64,
}

/// Contact probes.
#[derive(Debug, Subcommand)]
pub enum ProbeCommand {
    /// Two equal spheres collide with closing speed V; prints restitution, contact time and
    /// largest overlap (and tangential results for oblique impacts).
    Collision {
        /// The law and the spheres.
        #[command(flatten)]
        pair: ProbePair,
        /// Closing speed (length / time); each sphere moves at half of it.
        #[arg(long, value_parser = finite, allow_hyphen_values = true)]
        velocity: f64,
        /// Angle between the relative velocity and the line of centres, degrees, in [0, 90).
        #[arg(long, value_parser = finite, allow_hyphen_values = true, default_value_t = 0.0)]
        angle: f64,
        /// Time step [default: the contact time of an exact integration of the whole normal
        /// law, cohesion included, / 400].
        #[arg(long, value_parser = finite, allow_hyphen_values = true)]
        dt: Option<f64>,
        /// Initial spin of the first sphere about z (rad / time; the second gets the
        /// opposite): the spheres roll on each other, which a rolling slot resists.
        #[arg(long, value_parser = finite, allow_hyphen_values = true, default_value_t = 0.0)]
        spin: f64,
        /// Write the impact's time series (time, overlap, closing speed, spins) to this CSV.
        #[arg(long)]
        series: Option<PathBuf>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Two equal spheres pressed together and pulled apart at imposed separation (quasi-static,
    /// at rest); prints the largest pull, the force when the contact forms, the gap at which
    /// it breaks and the energy the cycle dissipates (adhesive laws: JKR, DMT, ...).
    Pull {
        /// The law and the spheres.
        #[command(flatten)]
        pair: ProbePair,
        /// Deepest overlap of the cycle (length), in (0, radius).
        #[arg(long, value_parser = finite, allow_hyphen_values = true)]
        depth: f64,
        /// Separation increments on each leg (at least 10).
        #[arg(long, default_value_t = 20_000)]
        steps: usize,
        /// Write the cycle (overlap, normal force, active, loading) to this CSV.
        #[arg(long)]
        series: Option<PathBuf>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
}

/// Options shared by `bounds` and `critical-spin`; each overrides the config file.
#[derive(Debug, Args)]
pub struct CommonArgs {
    /// Core radius as a fraction of the body radius, in [0, 1) (0: no core).
    #[arg(long, value_parser = finite, allow_hyphen_values = true)]
    pub core_radius: Option<f64>,
    /// Friction angle in degrees, in (0, 90) [default: 35].
    #[arg(long, value_parser = finite, allow_hyphen_values = true)]
    pub friction_angle: Option<f64>,
    /// Poisson's ratio, in (-1, 0.5) [default: 0.25].
    #[arg(long, value_parser = finite, allow_hyphen_values = true)]
    pub poisson: Option<f64>,
    /// Yield criterion: a registered name, or an inline TOML table with its parameters, e.g.
    /// '{ model = "drucker-prager", fit = "extension" }' [default: mohr-coulomb].
    #[arg(long)]
    pub criterion: Option<String>,
    /// A study file (TOML); flags override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Bulk density in kg/m^3, to add SI values (needs --radius).
    #[arg(long, value_parser = finite, allow_hyphen_values = true)]
    pub density: Option<f64>,
    /// Body radius in m, to add SI values (needs --density).
    #[arg(long, value_parser = finite, allow_hyphen_values = true)]
    pub radius: Option<f64>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Parse a finite f64 (rejects NaN and infinities with a clear message).
pub fn finite(s: &str) -> Result<f64, String> {
    let x: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number"))?;
    if x.is_finite() {
        Ok(x)
    } else {
        Err(format!("`{s}` is not finite; a finite number is required"))
    }
}

/// The `talus` command line, with every plugin linked into the calling binary.
///
/// A user's own binary with their plugins is three lines:
/// ```no_run
/// use talus_plugins as _; // or: use my_plugins as _;
/// fn main() -> std::process::ExitCode {
///     talus::cli::main()
/// }
/// ```
/// Before parsing, the registry checks itself ([`talus_core::registry_check::problems`]): a plugin
/// whose descriptor and serde form disagree stops the binary with exit code 3 and names it.
pub fn main() -> ExitCode {
    let problems = talus_core::registry_check::problems();
    if !problems.is_empty() {
        eprintln!("error: the plugin registry is inconsistent:");
        for p in &problems {
            eprintln!("  {p}");
        }
        return ExitCode::from(3);
    }
    let cli = Cli::parse();
    if let Err(e) = talus_core::simd::env_cap() {
        eprintln!("error: {e}");
        return ExitCode::from(2);
    }
    let result = match &cli.command {
        Command::Plugins { json, markdown } => Ok(if *json {
            plugins_cmd::plugins_json()
        } else if *markdown {
            plugins_cmd::plugins_markdown()
        } else {
            plugins_cmd::plugins_text()
        }),
        Command::Run { config, out, set } => {
            return finish(experiment_cmd::run(config, out.as_deref(), set));
        }
        Command::Resume { dir } => return finish(experiment_cmd::resume(dir)),
        Command::Replot { dir } => return finish(experiment_cmd::replot(dir)),
        Command::Lab {
            config,
            out,
            set,
            json,
        } => return finish(crate::lab_cmd::run(config, out.as_deref(), set, *json)),
        Command::Check { config, set } => return finish(experiment_cmd::check(config, set)),
        Command::Probe { command } => match command {
            ProbeCommand::Collision {
                pair:
                    ProbePair {
                        contact,
                        radius,
                        density,
                    },
                velocity,
                angle,
                dt,
                spin,
                series,
                json,
            } => {
                let options = probe_cmd::ProbeOptions {
                    spin: *spin,
                    series: series.clone(),
                };
                probe_cmd::run_collision(
                    contact, *radius, *density, *velocity, *angle, *dt, &options, *json,
                )
            }
            ProbeCommand::Pull {
                pair:
                    ProbePair {
                        contact,
                        radius,
                        density,
                    },
                depth,
                steps,
                series,
                json,
            } => {
                let setup = talus_core::dem::pull::PullSetup {
                    radius: *radius,
                    density: *density,
                    depth: *depth,
                    steps: *steps,
                };
                probe_cmd::run_pull(contact, &setup, series.as_deref(), *json)
            }
        },
        Command::Analytic { command } => match command {
            AnalyticCommand::Bounds {
                spin,
                vtu,
                maps,
                common,
            } => analytic_cmd::run_bounds(
                *spin,
                crate::shape_cmd::Outputs {
                    vtu: vtu.as_deref(),
                    maps: maps.as_deref(),
                },
                common,
            ),
            AnalyticCommand::CriticalSpin {
                cohesion,
                core_cohesion,
                common,
            } => analytic_cmd::run_critical_spin(*cohesion, *core_cohesion, common),
            AnalyticCommand::SpinLimits {
                cohesion,
                friction_angles,
                samples,
                fem,
                criterion,
                out,
            } => crate::spin_limits::run_cli(
                criterion.as_deref(),
                *cohesion,
                friction_angles,
                *samples,
                *fem,
                out,
            ),
            AnalyticCommand::Figures { config, out } => {
                figures::run(config.as_deref(), out).map(|f| {
                    f.files
                        .iter()
                        .map(|p| format!("wrote {}", p.display()))
                        .collect::<Vec<_>>()
                        .join("\n")
                })
            }
        },
    };
    match result {
        Ok(text) => {
            print_out(&text);
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn finish(r: Result<String, experiment_cmd::CmdError>) -> ExitCode {
    match r {
        Ok(text) => {
            print_out(&text);
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(match e {
                experiment_cmd::CmdError::Config(_) => 2,
                experiment_cmd::CmdError::Run(_) => 1,
            })
        }
    }
}

/// Print to stdout; a closed pipe (e.g. `talus plugins | head -1`) is not an error.
fn print_out(text: &str) {
    use std::io::Write;
    let text = text.trim_end();
    if text.is_empty() {
        // nothing to say (e.g. an MPI rank other than 0, whose cases rank 0 reports)
        return;
    }
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{text}").and_then(|_| out.flush());
}
