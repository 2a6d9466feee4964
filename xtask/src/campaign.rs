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
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    /// `summarize DIR...`: merge shard outputs into one summary.
    #[command(subcommand)]
    pub action: Option<Action>,
    /// `multirotor`, `cartpole`, `rover` or `rover-hw`.
    #[arg(long, required = true)]
    pub scenario: Option<String>,
    /// Episodes in the whole campaign.
    #[arg(long, default_value_t = 1000)]
    pub episodes: u64,
    /// Run only shard `K/N` (episodes `i` with `i % N == K - 1`); merge the
    /// shards' outputs with `campaign summarize DIR...`.
    #[arg(long)]
    pub shard: Option<String>,
    /// Output directory.
    #[arg(long, default_value = "target/campaign")]
    pub out: PathBuf,
    /// Base seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Episode horizon \[s\] (default: 60 for rover-hw, as long as its
    /// runs, where a moving robot meets what a 60 s run meets; 3 for the
    /// continuous-time families, whose episodes settle within it).
    #[arg(long)]
    pub horizon: Option<f64>,
    /// Switching interval `delta_t` \[s\].
    #[arg(long, default_value_t = 0.0)]
    pub delta_t: f64,
    /// rover-hw: every episode's timing `RATE_HZ,DELAY_MS,LAG_MS` instead of
    /// the draw (e.g. the worst corner `200,40,100`).
    #[arg(long)]
    pub timing: Option<String>,
    /// rover-hw: the obstacles' speed bound the filter is told \[m/s\]
    /// (default: their true bound, 0.1 m/s; 0 is untold, the paper's static
    /// assumption).
    #[arg(long)]
    pub obstacle_speed: Option<f64>,
}

/// `RATE_HZ,DELAY_MS,LAG_MS` as `[rate Hz, delay s, lag s]`.
fn parse_timing(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("--timing {s}: {e}"))?;
    match v[..] {
        [r, d, l] => Ok([r, 1e-3 * d, 1e-3 * l]),
        _ => Err(format!("--timing {s}: need RATE_HZ,DELAY_MS,LAG_MS")),
    }
}

/// What `cargo xtask campaign` can do besides running episodes.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum Action {
    /// Merge the `*-episodes.jsonl` of shard runs (every file found in the
    /// directories given) into one summary per scenario, written to
    /// `--out` (default: the first directory). Fails on duplicate seeds,
    /// and, like a campaign, on any unsafe episode.
    Summarize {
        /// Directories holding shard outputs.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Where to write `<scenario>-summary.json`.
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// The per-episode numbers a summary needs (from a run or a shard's JSON).
#[derive(Debug, Clone, PartialEq)]
struct Row {
    seed: u64,
    min_h: f64,
    collided: bool,
    input_violations: usize,
    median_us: f64,
    p99_us: f64,
    fallbacks: usize,
    forced_steps: usize,
    /// Input variation per second (`Metrics::input_variation_per_s`).
    input_variation: f64,
    /// The guarantee covers `h >= 0` (`EpisodeResult::covered`: no actuator
    /// lag, `docs/method.md`, *Sampled data, delay and lag*; obstacles
    /// static or their speed bound told); elsewhere `h < 0` is reported,
    /// not a failure.
    claims_h: bool,
    /// The filter refused the start (not run; the other fields are unset).
    refused: Option<String>,
}

impl Row {
    fn of(e: &EpisodeResult) -> Self {
        let Some(m) = &e.metrics else {
            return Self::refused(e.seed, e.refused.clone().unwrap_or_default());
        };
        Self {
            seed: e.seed,
            min_h: m.min_h,
            collided: m.collided,
            input_violations: m.input_violations,
            median_us: m.filter_time_us.median,
            p99_us: m.filter_time_us.p99,
            fallbacks: m.fallbacks,
            forced_steps: m.forced_steps,
            input_variation: m.input_variation_per_s,
            claims_h: e.covered,
            refused: None,
        }
    }

    /// A start the filter refused: counted apart, never unsafe.
    fn refused(seed: u64, why: String) -> Self {
        Self {
            seed,
            min_h: f64::NAN,
            collided: false,
            input_violations: 0,
            median_us: f64::NAN,
            p99_us: f64::NAN,
            fallbacks: 0,
            forced_steps: 0,
            input_variation: f64::NAN,
            claims_h: false,
            refused: Some(why),
        }
    }

    /// From one line of an `episodes.jsonl` (the serialised [`EpisodeResult`]).
    fn parse(line: &str) -> Result<Self, String> {
        let v: serde_json::Value = serde_json::from_str(line).map_err(|e| e.to_string())?;
        let seed = v["seed"].as_u64().ok_or("field `seed` missing")?;
        if let Some(why) = v["refused"].as_str() {
            return Ok(Self::refused(seed, why.to_string()));
        }
        let m = &v["metrics"];
        let f = |x: &serde_json::Value, what: &str| {
            x.as_f64()
                .ok_or_else(|| format!("field `{what}` missing or not a number"))
        };
        let u = |x: &serde_json::Value, what: &str| {
            x.as_u64()
                .map(|n| n as usize)
                .ok_or_else(|| format!("field `{what}` missing or not a count"))
        };
        Ok(Self {
            seed,
            // serde_json writes a non-finite min_h as null
            min_h: m["min_h"].as_f64().unwrap_or(f64::NAN),
            collided: m["collided"]
                .as_bool()
                .ok_or("field `metrics.collided` missing")?,
            input_violations: u(&m["input_violations"], "metrics.input_violations")?,
            median_us: f(
                &m["filter_time_us"]["median"],
                "metrics.filter_time_us.median",
            )?,
            p99_us: f(&m["filter_time_us"]["p99"], "metrics.filter_time_us.p99")?,
            fallbacks: u(&m["fallbacks"], "metrics.fallbacks")?,
            forced_steps: u(&m["forced_steps"], "metrics.forced_steps")?,
            input_variation: f(&m["input_variation_per_s"], "metrics.input_variation_per_s")?,
            claims_h: v["covered"].as_bool().ok_or("field `covered` missing")?,
            refused: None,
        })
    }

    fn is_unsafe(&self) -> bool {
        self.collided || self.input_violations > 0 || (self.claims_h && self.min_h < -1e-6)
    }
}

/// The summary of a set of episodes, with the run's own fields (`extra`).
fn summary(
    scenario: &str,
    all_rows: &[Row],
    errors: &[String],
    extra: serde_json::Value,
) -> serde_json::Value {
    // refused starts are counted apart; the statistics are of the runs
    let (refused, rows): (Vec<&Row>, Vec<&Row>) =
        all_rows.iter().partition(|r| r.refused.is_some());
    // each reason (the error's kind, before its values) and how many
    let mut counts = std::collections::BTreeMap::<&str, usize>::new();
    for why in refused.iter().filter_map(|r| r.refused.as_deref()) {
        *counts
            .entry(why.split(':').next().unwrap_or(why))
            .or_default() += 1;
    }
    let reasons: Vec<&str> = counts.keys().copied().collect();
    let sorted = |f: fn(&Row) -> f64| {
        let mut v: Vec<f64> = rows.iter().map(|r| f(r)).collect();
        v.sort_by(f64::total_cmp);
        v
    };
    let (min_h, times, p99, variation) = (
        sorted(|r| r.min_h),
        sorted(|r| r.median_us),
        sorted(|r| r.p99_us),
        sorted(|r| r.input_variation),
    );
    let mut s = serde_json::json!({
        "scenario": scenario,
        "episodes": rows.len(),
        "refused_starts": refused.len(),
        "refused_because": reasons,
        "refused_counts": counts,
        "errors": errors,
        "collisions": rows.iter().filter(|r| r.collided).count(),
        "input_violations": rows.iter().map(|r| r.input_violations).sum::<usize>(),
        "h_below_minus_1e-6": rows.iter().filter(|r| r.min_h < -1e-6).count(),
        "h_negative_episodes": rows.iter().filter(|r| r.min_h < 0.0).count(),
        "h_negative_fraction": rows.iter().filter(|r| r.min_h < 0.0).count() as f64 / rows.len().max(1) as f64,
        "min_h": { "min": quantile(&min_h, 0.0), "p01": quantile(&min_h, 0.01), "p50": quantile(&min_h, 0.5), "p99": quantile(&min_h, 0.99) },
        "filter_time_us": { "median_of_medians": quantile(&times, 0.5), "p99_of_p99": quantile(&p99, 0.99) },
        "input_variation_per_s": { "p50": quantile(&variation, 0.5), "p90": quantile(&variation, 0.9), "max": quantile(&variation, 1.0) },
        "fallbacks": rows.iter().map(|r| r.fallbacks).sum::<usize>(),
        "forced_steps": rows.iter().map(|r| r.forced_steps).sum::<usize>(),
    });
    if let (Some(o), serde_json::Value::Object(more)) = (s.as_object_mut(), extra) {
        o.extend(more);
    }
    s
}

/// Fails when an episode collided, left `U` or had `h < -1e-6`.
fn check_safe(rows: &[Row]) -> Result<(), String> {
    let unsafe_episodes = rows.iter().filter(|r| r.is_unsafe()).count();
    if unsafe_episodes > 0 {
        return Err(format!(
            "{unsafe_episodes} episodes collided, left U or had h < -1e-6 where the guarantee claims it"
        ));
    }
    Ok(())
}

/// `cargo xtask campaign summarize DIR...`.
fn summarize(dirs: &[PathBuf], out: Option<&PathBuf>) -> Result<(), String> {
    use std::collections::{BTreeMap, BTreeSet};
    let mut by_scenario: BTreeMap<String, (Vec<Row>, Vec<String>)> = BTreeMap::new();
    for dir in dirs {
        let entries = fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let mut files: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.to_string_lossy().ends_with("-episodes.jsonl"))
            .collect();
        files.sort();
        for file in files {
            let name = file
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let scenario = name
                .trim_end_matches("-episodes.jsonl")
                .split("-shard")
                .next()
                .unwrap_or_default()
                .to_string();
            let text = fs::read_to_string(&file).map_err(|e| format!("{}: {e}", file.display()))?;
            let entry = by_scenario.entry(scenario).or_default();
            for (i, line) in text
                .lines()
                .enumerate()
                .filter(|(_, l)| !l.trim().is_empty())
            {
                let row =
                    Row::parse(line).map_err(|e| format!("{}:{}: {e}", file.display(), i + 1))?;
                entry.0.push(row);
            }
            entry.1.push(file.display().to_string());
        }
    }
    if by_scenario.is_empty() {
        return Err("no *-episodes.jsonl in the directories given".into());
    }
    let out = out.cloned().unwrap_or_else(|| dirs[0].clone());
    fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut all = Vec::new();
    for (scenario, (rows, files)) in &by_scenario {
        let mut seen = BTreeSet::new();
        if let Some(dup) = rows.iter().find(|r| !seen.insert(r.seed)) {
            return Err(format!(
                "{scenario}: seed {} appears in more than one shard",
                dup.seed
            ));
        }
        let s = summary(
            scenario,
            rows,
            &[],
            serde_json::json!({ "merged_from": files }),
        );
        let text = serde_json::to_string_pretty(&s).map_err(|e| e.to_string())?;
        fs::write(out.join(format!("{scenario}-summary.json")), &text)
            .map_err(|e| e.to_string())?;
        println!("{text}");
        all.extend_from_slice(rows);
    }
    check_safe(&all)
}

fn quantile(v: &[f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v[((p * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)]
}

/// Runs the campaign.
pub fn run(args: &Args) -> Result<(), String> {
    if let Some(Action::Summarize { dirs, out }) = &args.action {
        return summarize(dirs, out.as_ref());
    }
    let scenario = args.scenario.as_deref().ok_or("--scenario is required")?;
    let family = Family::parse(scenario).ok_or_else(|| format!("unknown scenario `{scenario}`"))?;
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
    let horizon = args.horizon.unwrap_or(match family {
        Family::RoverHw => 60.0,
        _ => 3.0,
    });
    let defaults = EpisodeSettings::default();
    let settings = EpisodeSettings {
        horizon,
        delta_t: args.delta_t,
        selection: Selection::MaxH,
        timing: args.timing.as_deref().map(parse_timing).transpose()?,
        obstacle_speed: args.obstacle_speed.unwrap_or(defaults.obstacle_speed),
        ..defaults
    };
    let bar = ProgressBar::new(seeds.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:40}] {pos}/{len} {eta}")
            .map_err(|e| e.to_string())?,
    );
    bar.set_prefix(scenario.to_string());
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
    fs::write(out.join(format!("{scenario}{tag}-episodes.jsonl")), &lines)
        .map_err(|e| e.to_string())?;
    let rows: Vec<Row> = ok.iter().map(Row::of).collect();
    let summary = summary(
        scenario,
        &rows,
        &errors,
        serde_json::json!({
            "shard": args.shard, "seed": args.seed, "horizon": horizon,
            "delta_t": args.delta_t, "wall_seconds": wall,
            "timing": settings.timing, "told_obstacle_speed": (family == Family::RoverHw).then_some(settings.obstacle_speed),
        }),
    );
    let text = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
    fs::write(out.join(format!("{scenario}{tag}-summary.json")), &text)
        .map_err(|e| e.to_string())?;
    println!("{text}");
    if !errors.is_empty() {
        return Err(format!("{} episodes failed", errors.len()));
    }
    check_safe(&rows)
}
