//! The `talus` command line. See `talus --help` and the README.

use clap::Parser;
use std::process::ExitCode;
use talus::cli::{AnalyticCommand, Cli, Command, ProbeCommand};
use talus::{analytic_cmd, experiment_cmd, figures, plugins_cmd, probe_cmd};
use talus_plugins as _; // link every shipped plugin into the registry

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Plugins { json } => Ok(if *json {
            plugins_cmd::plugins_json()
        } else {
            plugins_cmd::plugins_text()
        }),
        Command::Run { config, out, set } => {
            return finish(experiment_cmd::run(config, out.as_deref(), set));
        }
        Command::Resume { dir } => return finish(experiment_cmd::resume(dir)),
        Command::Check { config, set } => return finish(experiment_cmd::check(config, set)),
        Command::Probe { command } => match command {
            ProbeCommand::Collision {
                contact,
                radius,
                density,
                velocity,
                angle,
                dt,
                json,
            } => {
                probe_cmd::run_collision(contact, *radius, *density, *velocity, *angle, *dt, *json)
            }
        },
        Command::Analytic { command } => match command {
            AnalyticCommand::Bounds { spin, common } => analytic_cmd::run_bounds(*spin, common),
            AnalyticCommand::CriticalSpin {
                cohesion,
                core_cohesion,
                common,
            } => analytic_cmd::run_critical_spin(*cohesion, *core_cohesion, common),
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
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{}", text.trim_end()).and_then(|_| out.flush());
}
