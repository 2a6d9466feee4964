//! `cargo xtask campaign`: seeded Monte Carlo campaigns of random closed-loop
//! episodes (random worlds, random starts in `C`, aggressive references).

use std::fmt::Write as _;
use std::fs;
use std::path::PathBuf;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use lbcbf::filter::Selection;
use lbcbf::sim::episode::{EpisodeResult, EpisodeSettings, Family, random_episode};
use rayon::prelude::*;

/// Options of `cargo xtask campaign`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// `multirotor`, `cartpole`, `rover` or `rover-hw`.
    #[arg(long)]
    pub scenario: String,
    /// Episodes in the whole campaign.
    #[arg(long, default_value_t = 1000)]
    pub episodes: u64,
    /// Run only shard `K/N` (episodes `i` with `i % N == K - 1`); shards
    /// merge by concatenating their `episodes.jsonl`.
    #[arg(long)]
    pub shard: Option<String>,
    /// Output directory.
    #[arg(long, default_value = "target/campaign")]
    pub out: PathBuf,
    /// Base seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Episode horizon \[s\].
    #[arg(long, default_value_t = 3.0)]
    pub horizon: f64,
    /// Switching interval `delta_t` \[s\].
    #[arg(long, default_value_t = 0.0)]
    pub delta_t: f64,
}

fn quantile(v: &[f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v[((p * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)]
}

/// Runs the campaign.
pub fn run(args: &Args) -> Result<(), String> {
    let family = Family::parse(&args.scenario)
        .ok_or_else(|| format!("unknown scenario `{}`", args.scenario))?;
    let (k, n) = match &args.shard {
        Some(s) => {
            let (a, b) = s.split_once('/').ok_or("--shard takes K/N")?;
            let (a, b): (u64, u64) = (
                a.parse().map_err(|_| "bad K")?,
                b.parse().map_err(|_| "bad N")?,
            );
            if a == 0 || a > b {
                return Err(format!("--shard {s}: need 1 <= K <= N"));
            }
            (a - 1, b)
        }
        None => (0, 1),
    };
    let seeds: Vec<u64> = (0..args.episodes)
        .filter(|i| i % n == k)
        .map(|i| args.seed + i)
        .collect();
    let out = if args.out.is_absolute() {
        args.out.clone()
    } else {
        crate::workspace_root().join(&args.out)
    };
    fs::create_dir_all(&out).map_err(|e| e.to_string())?;
    let settings = EpisodeSettings {
        horizon: args.horizon,
        delta_t: args.delta_t,
        selection: Selection::MaxH,
        ..Default::default()
    };
    let bar = ProgressBar::new(seeds.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} {eta}")
            .map_err(|e| e.to_string())?,
    );
    bar.set_prefix(args.scenario.clone());
    let t0 = Instant::now();
    let results: Vec<Result<EpisodeResult, String>> = seeds
        .par_iter()
        .map(|&s| {
            let r = random_episode(family, s, &settings).map_err(|e| format!("seed {s}: {e}"));
            bar.inc(1);
            r
        })
        .collect();
    bar.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    let mut lines = String::new();
    let mut ok = Vec::new();
    let mut errors = Vec::new();
    for r in results {
        match r {
            Ok(e) => {
                let _ = writeln!(
                    lines,
                    "{}",
                    serde_json::to_string(&e).map_err(|e| e.to_string())?
                );
                ok.push(e);
            }
            Err(e) => errors.push(e),
        }
    }
    let tag = args
        .shard
        .as_ref()
        .map_or(String::new(), |s| format!("-shard{}", s.replace('/', "of")));
    fs::write(
        out.join(format!("{}{tag}-episodes.jsonl", args.scenario)),
        &lines,
    )
    .map_err(|e| e.to_string())?;
    let mut min_h: Vec<f64> = ok.iter().map(|e| e.metrics.min_h).collect();
    min_h.sort_by(f64::total_cmp);
    let mut times: Vec<f64> = ok.iter().map(|e| e.metrics.filter_time_us.median).collect();
    times.sort_by(f64::total_cmp);
    let mut p99: Vec<f64> = ok.iter().map(|e| e.metrics.filter_time_us.p99).collect();
    p99.sort_by(f64::total_cmp);
    let summary = serde_json::json!({
        "scenario": args.scenario,
        "episodes": ok.len(),
        "errors": errors,
        "shard": args.shard,
        "seed": args.seed,
        "horizon": args.horizon,
        "delta_t": args.delta_t,
        "collisions": ok.iter().filter(|e| e.metrics.collided).count(),
        "input_violations": ok.iter().map(|e| e.metrics.input_violations).sum::<usize>(),
        "h_below_minus_1e-6": ok.iter().filter(|e| e.metrics.min_h < -1e-6).count(),
        "min_h": { "min": quantile(&min_h, 0.0), "p01": quantile(&min_h, 0.01), "p50": quantile(&min_h, 0.5), "p99": quantile(&min_h, 0.99) },
        "filter_time_us": { "median_of_medians": quantile(&times, 0.5), "p99_of_p99": quantile(&p99, 0.99) },
        "fallbacks": ok.iter().map(|e| e.metrics.fallbacks).sum::<usize>(),
        "forced_steps": ok.iter().map(|e| e.metrics.forced_steps).sum::<usize>(),
        "wall_seconds": wall,
    });
    let text = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
    fs::write(
        out.join(format!("{}{tag}-summary.json", args.scenario)),
        &text,
    )
    .map_err(|e| e.to_string())?;
    println!("{text}");
    if !errors.is_empty() {
        return Err(format!("{} episodes failed", errors.len()));
    }
    let unsafe_episodes = ok
        .iter()
        .filter(|e| e.metrics.collided || e.metrics.input_violations > 0 || e.metrics.min_h < -1e-6)
        .count();
    if unsafe_episodes > 0 {
        return Err(format!(
            "{unsafe_episodes} episodes collided, left U or had h < -1e-6"
        ));
    }
    Ok(())
}
