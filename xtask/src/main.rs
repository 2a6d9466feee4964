//! `cargo xtask`: the project's runnable jobs (experiments, certificates,
//! Monte Carlo campaigns).

use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(name = "xtask", about = "lbcbf project tasks", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Reproduce the paper's Section V: multirotor, cart-pole, rover, rover-hw
    /// (figures, CSV/JSON and a results table beside the paper's Table II).
    Experiments,
    /// Certify the region of attraction `{V <= b}` of a CLF by branch and bound.
    Certify,
    /// Run a seeded Monte Carlo campaign of closed-loop episodes.
    Campaign,
}

fn main() {
    let cli = Cli::parse();
    match cli.command {
        Command::Experiments | Command::Certify | Command::Campaign => {
            eprintln!(
                "{:?}: not implemented yet (see the open issues)",
                cli.command
            );
            std::process::exit(2);
        }
    }
}
