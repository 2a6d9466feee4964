//! `cargo xtask`: the project's runnable jobs.
//!
//! - `experiments`: the paper's Section V reproduced (figures, CSV/JSON,
//!   `results.md` beside Table II);
//! - `certify`: the region-of-attraction certificate of a CLF;
//! - `campaign`: seeded Monte Carlo campaigns of closed-loop episodes;
//! - `navigate`: the rover on a ROS map_server map;
//! - `bench-report`: the medians of the last criterion run;
//! - `measurements`: every measurement the docs cite, in one file;
//! - `ablations`: the experiments' tables beyond the results table.

mod ablations;
mod barn;
mod bench_report;
mod campaign;
mod certify;
mod experiments;
mod figures;
mod map_figure;
mod measurements;
mod navigate;
mod output;
mod people;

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
    /// The BARN benchmark's worlds with a kinematic Jackal: per-world CSV,
    /// a summary JSON and the challenge's score in --out.
    Barn(barn::Args),
    /// Run a seeded Monte Carlo campaign of closed-loop episodes.
    Campaign(campaign::Args),
    /// Drive the rover on a ROS map_server map (A* path, the filter on the
    /// map's W(q)); CSV, JSON and a figure in --out.
    Navigate(navigate::Args),
    /// Print the medians of the last `cargo bench` run (Markdown).
    BenchReport(bench_report::Args),
    /// Every measurement the docs cite, into docs/measurements.md.
    Measurements(measurements::Args),
    /// The tables of docs/experiments.md beyond the results table, each
    /// row a command line run here.
    Ablations(ablations::Args),
}

/// The workspace root (the xtask's parent directory).
pub fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("."))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Experiments(args) => experiments::run(&args),
        Command::Certify(args) => certify::run(&args),
        Command::Campaign(args) => campaign::run(&args),
        Command::Barn(args) => barn::run(&args),
        Command::BenchReport(args) => bench_report::run(&args),
        Command::Navigate(args) => navigate::run(&args),
        Command::Measurements(args) => measurements::run(&args),
        Command::Ablations(args) => ablations::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
