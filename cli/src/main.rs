//! `quadcpg`: the command line of the quadcpg simulator (`simulate`, `cpg`, `model`, `terrain`,
//! `bench`, `experiment`, `optimize`, `evaluate`, `export`). Exit status 0 on success, 2 on bad
//! input (one line on stderr), 3 when a check the user asked for did not hold (`evaluate
//! --min-success`), 1 on an internal error.

mod args;
mod book_check;
mod commands;
mod docs_check;
mod error;
mod inputs;
mod output;
mod provenance;
mod section3;

use std::process::ExitCode;

use clap::Parser;
use clap::error::ErrorKind;

use crate::args::{Cli, Command};
use crate::error::{CliError, CliResult, clap_one_line};

/// Mesa's Vulkan device-select layer prints "XDG_RUNTIME_DIR is invalid" on stderr whenever a
/// Vulkan instance starts without a desktop session; quadcpg picks its device itself, so the layer
/// is switched off (unless the user set NODEVICE_SELECT), keeping bad-input errors to one line.
fn quiet_vulkan_layers() {
    if std::env::var_os("NODEVICE_SELECT").is_none() {
        // SAFETY: called first thing in `main`, before any other thread exists.
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
    }
}

fn run(cli: &Cli) -> CliResult<()> {
    match &cli.command {
        Command::Simulate(a) => commands::simulate::run(a),
        Command::Cpg(a) => commands::cpg::run(a),
        Command::Model(a) => commands::model::run(a),
        Command::Terrain(a) => commands::terrain::run(a),
        Command::Bench(a) => commands::bench::run(a),
        Command::Experiment(a) => commands::experiment::run(a),
        Command::Optimize(a) => commands::optimize::run(a),
        Command::Evaluate(a) => commands::evaluate::run(a),
        Command::Export(a) => commands::export::run(a),
        Command::Docs(a) => commands::docs::run(a),
    }
}

fn main() -> ExitCode {
    quiet_vulkan_layers();
    // A panic is an internal error: one line, exit 1, no backtrace.
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "panic".into());
        let at = info
            .location()
            .map_or(String::new(), |l| format!(" at {}:{}", l.file(), l.line()));
        eprintln!("quadcpg: internal error: {}{at}", error::one_line(&msg));
    }));
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => match e.kind() {
            ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => e.exit(),
            ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
                eprintln!(
                    "quadcpg: no command given; expected one of simulate, cpg, model, terrain, bench, experiment, optimize, evaluate, export (see quadcpg --help)"
                );
                return ExitCode::from(2);
            }
            _ => {
                eprintln!("quadcpg: {}", clap_one_line(&e));
                return ExitCode::from(2);
            }
        },
    };
    match std::panic::catch_unwind(|| run(&cli)) {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(e)) => {
            eprintln!("quadcpg: {e}");
            ExitCode::from(e.exit_code())
        }
        Err(_) => ExitCode::from(CliError::Internal(anyhow::anyhow!("panic")).exit_code()),
    }
}
