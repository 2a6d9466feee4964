//! `cargo xtask`: the project's runnable jobs.
//!
//! - `experiments`: the paper's Section V reproduced (figures, CSV/JSON,
//!   `results.md` beside Table II);
//! - `certify`: the region-of-attraction certificate of a CLF;
//! - `campaign`: seeded Monte Carlo campaigns of closed-loop episodes.

mod bench_report;
mod campaign;
mod certify;
mod experiments;
mod figures;
mod output;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(name = "xtask", about = "lbcbf project tasks", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Reproduce the paper's Section V: multirotor (4 worlds), cart-pole,
    /// rover (4 worlds), rover-hw; figures, CSV/JSON and results.md.
    Experiments(experiments::Args),
    /// Certify the region of attraction `{V <= b}` of a CLF (branch and bound).
    Certify(certify::Args),
    /// Run a seeded Monte Carlo campaign of closed-loop episodes.
    Campaign(campaign::Args),
    /// Print the medians of the last `cargo bench` run (Markdown).
    BenchReport(bench_report::Args),
}

/// The workspace root (the xtask's parent directory).
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// A debug build of the xtask re-runs itself in release (timings and the
/// two-minute budget are for optimised code). `LBCBF_XTASK_DEBUG=1` keeps
/// the debug build.
fn reexec_in_release() -> Option<ExitCode> {
    if !cfg!(debug_assertions) || std::env::var_os("LBCBF_XTASK_DEBUG").is_some() {
        return None;
    }
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let status = std::process::Command::new(cargo)
        .args(["run", "--quiet", "--release", "--package", "xtask", "--"])
        .args(std::env::args_os().skip(1))
        .current_dir(workspace_root())
        .status();
    Some(match status {
        Ok(s) if s.success() => ExitCode::SUCCESS,
        Ok(s) => ExitCode::from(s.code().unwrap_or(1).clamp(1, 255) as u8),
        Err(e) => {
            eprintln!("error: could not re-run in release: {e}");
            ExitCode::FAILURE
        }
    })
}

fn main() -> ExitCode {
    if let Some(code) = reexec_in_release() {
        return code;
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Experiments(args) => experiments::run(&args),
        Command::Certify(args) => certify::run(&args),
        Command::Campaign(args) => campaign::run(&args),
        Command::BenchReport(args) => bench_report::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
