//! Command-line definitions (clap) and value parsers.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

/// talus: granular physics of rubble-pile asteroids.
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
    /// Limit analysis of a spinning self-gravitating core+shell sphere (seed §2).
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
    /// Continue an interrupted experiment from its checkpoints.
    Resume {
        /// The experiment's output directory.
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
        #[arg(long)]
        json: bool,
    },
}

/// Analytic sub-commands.
#[derive(Debug, Subcommand)]
pub enum AnalyticCommand {
    /// Lower and upper bounds of the cohesion at failure, at a given spin.
    Bounds {
        /// Normalised spin Ω = ω / sqrt(π G ρ).
        #[arg(long, value_parser = finite, allow_negative_numbers = true)]
        spin: Option<f64>,
        /// Shared options.
        #[command(flatten)]
        common: CommonArgs,
    },
    /// Smallest spin at which each bound is reached, for a given cohesion.
    CriticalSpin {
        /// Shell cohesion, normalised by π ρ² G R².
        #[arg(long, value_parser = finite, allow_negative_numbers = true)]
        cohesion: Option<f64>,
        /// Core cohesion, normalised (default: the config's core material, else --cohesion).
        #[arg(long, value_parser = finite, allow_negative_numbers = true)]
        core_cohesion: Option<f64>,
        /// Shared options.
        #[command(flatten)]
        common: CommonArgs,
    },
    /// CSV data and PNG + SVG plots of the seed's Figures 2a, 2b and 4 (analytic curves).
    Figures {
        /// A study file (TOML); see examples/paper/analytic.toml.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Output directory (created if missing).
        #[arg(long)]
        out: PathBuf,
    },
}

/// Contact probes.
#[derive(Debug, Subcommand)]
pub enum ProbeCommand {
    /// Two equal spheres collide with closing speed V; prints restitution, contact time and
    /// largest overlap (and tangential results for oblique impacts).
    Collision {
        /// TOML file with a `[contact]` table of slot tables (`[contact.normal]`, ...).
        #[arg(long)]
        contact: PathBuf,
        /// Sphere radius (length).
        #[arg(long, value_parser = finite, allow_negative_numbers = true)]
        radius: f64,
        /// Sphere density (mass / length^3).
        #[arg(long, value_parser = finite, allow_negative_numbers = true)]
        density: f64,
        /// Closing speed (length / time); each sphere moves at half of it.
        #[arg(long, value_parser = finite, allow_negative_numbers = true)]
        velocity: f64,
        /// Angle between the relative velocity and the line of centres, degrees, in [0, 90).
        #[arg(long, value_parser = finite, allow_negative_numbers = true, default_value_t = 0.0)]
        angle: f64,
        /// Time step [default: estimated contact time / 400].
        #[arg(long, value_parser = finite, allow_negative_numbers = true)]
        dt: Option<f64>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
}

/// Options shared by `bounds` and `critical-spin`; each overrides the config file.
#[derive(Debug, Args)]
pub struct CommonArgs {
    /// Core radius as a fraction of the body radius, in [0, 1) (0: no core).
    #[arg(long, value_parser = finite, allow_negative_numbers = true)]
    pub core_radius: Option<f64>,
    /// Friction angle in degrees, in (0, 90) [default: 35].
    #[arg(long, value_parser = finite, allow_negative_numbers = true)]
    pub friction_angle: Option<f64>,
    /// Poisson's ratio, in (-1, 0.5) [default: 0.25].
    #[arg(long, value_parser = finite, allow_negative_numbers = true)]
    pub poisson: Option<f64>,
    /// Yield criterion, by registered name [default: mohr-coulomb].
    #[arg(long)]
    pub criterion: Option<String>,
    /// A study file (TOML); flags override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Bulk density in kg/m^3, to add SI values (needs --radius).
    #[arg(long, value_parser = finite, allow_negative_numbers = true)]
    pub density: Option<f64>,
    /// Body radius in m, to add SI values (needs --density).
    #[arg(long, value_parser = finite, allow_negative_numbers = true)]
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
