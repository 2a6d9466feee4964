//! `cargo xtask experiments`: the paper's Section V.

use std::fmt::Write as _;
use std::fs;
use std::path::PathBuf;
use std::time::Instant;

use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use lbcbf::lyapunov::{Certificate, RoaSettings, certify_quadratic};
use lbcbf::sim::scenario::{self, FamilySettings, RunOutput, ScenarioOptions};
use rayon::prelude::*;

use crate::{figures, output};

/// Options of `cargo xtask experiments`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Run only this scenario (`multirotor`, `cartpole`, `rover`, `rover-hw`).
    #[arg(long)]
    pub only: Option<String>,
    /// Output directory.
    #[arg(long, default_value = "target/experiments")]
    pub out: PathBuf,
    /// Seed of the worlds and operators.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Short horizons (CI).
    #[arg(long)]
    pub quick: bool,
    /// Skip the figures.
    #[arg(long)]
    pub no_figures: bool,
    /// Also write the results (`results.md` without its title) into this
    /// Markdown file, between its `<!-- results:begin -->` and `<!--
    /// results:end -->` lines (docs/experiments.md).
    #[arg(long)]
    pub docs: Option<PathBuf>,
    /// rover-hw: the controller rate in Hz (default 100).
    #[arg(long)]
    pub rate_hz: Option<f64>,
    /// rover-hw: the command delay in ms (default 20).
    #[arg(long)]
    pub delay_ms: Option<f64>,
    /// rover-hw: the actuator lag time constant in ms (default 50).
    #[arg(long)]
    pub lag_ms: Option<f64>,
    /// rover-hw: standard deviation of the position noise in m (default 0).
    #[arg(long)]
    pub noise_std: Option<f64>,
    /// rover-hw: the filter is not told the timing, nor, unless
    /// `--obstacle-speed`, the obstacles' speed bound (the continuous-time
    /// filter of the paper: no prediction, no hold tightening, obstacles
    /// static between updates).
    #[arg(long)]
    pub untold: bool,
    /// rover-hw: the obstacles' speed bound told to the filter in m/s
    /// (default: their true bound, 0.1 m/s; 0 is untold: static between the
    /// 10 Hz updates).
    #[arg(long)]
    pub obstacle_speed: Option<f64>,
    /// rover-hw: the command delay the filter is told, in ms (default: the
    /// true one, `--delay-ms`).
    #[arg(long)]
    pub told_delay_ms: Option<f64>,
    /// rover-hw: the actuator lag the filter is told, in ms (default: the
    /// true one, `--lag-ms`).
    #[arg(long)]
    pub told_lag_ms: Option<f64>,
    /// rover-hw, and the rover sampled (`--sampled-hz`): the filter's slew
    /// limit (`TimingSettings::slew`, default 0.5; 0: none).
    #[arg(long)]
    pub slew: Option<f64>,
    /// rover-hw, and the rover sampled (`--sampled-hz`): without the
    /// filter's braking look-ahead (`TimingSettings::lookahead`; by default
    /// five told lags and a period).
    #[arg(long)]
    pub no_lookahead: bool,
    /// Scales the integrator's rtol and atol of every run (0.001: 1000x tighter).
    #[arg(long, default_value_t = 1.0)]
    pub tolerance_scale: f64,
    /// multirotor, cartpole, rover: run as a sampled-data loop at this rate (Hz).
    #[arg(long)]
    pub sampled_hz: Option<f64>,
    /// rover, rover-hw: what the filter applies when no input meets the
    /// condition (`FilterSettings::fallback`).
    #[arg(long, value_enum, default_value_t = FallbackArg::Ascent)]
    pub fallback: FallbackArg,
}

/// `--fallback`: the filter's [`lbcbf::filter::Fallback`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FallbackArg {
    /// Maximise `hdot_j` (the paper's).
    Ascent,
    /// The rover's braking input.
    Brake,
}

impl From<FallbackArg> for lbcbf::filter::Fallback {
    fn from(f: FallbackArg) -> Self {
        match f {
            FallbackArg::Ascent => Self::Ascent,
            FallbackArg::Brake => Self::Brake,
        }
    }
}

impl Args {
    /// The rover hardware timing the flags give (defaults elsewhere).
    pub fn hardware(&self) -> Result<scenario::HardwareTiming, String> {
        let mut t = scenario::HardwareTiming::default();
        for (name, v) in [
            ("--rate-hz", self.rate_hz),
            ("--delay-ms", self.delay_ms),
            ("--lag-ms", self.lag_ms),
            ("--noise-std", self.noise_std),
            ("--obstacle-speed", self.obstacle_speed),
            ("--told-delay-ms", self.told_delay_ms),
            ("--told-lag-ms", self.told_lag_ms),
            ("--slew", self.slew),
        ] {
            if let Some(v) = v
                && !(v >= 0.0 && v.is_finite())
            {
                return Err(format!("{name} {v}: expected a finite value >= 0"));
            }
        }
        if let Some(r) = self.rate_hz {
            if r <= 0.0 {
                return Err(format!("--rate-hz {r}: expected > 0"));
            }
            t.rate_hz = r;
        }
        if let Some(d) = self.delay_ms {
            t.truth.command_delay = d * 1e-3;
        }
        if let Some(l) = self.lag_ms {
            t.truth.actuator_lag = l * 1e-3;
        }
        t.noise_std = self.noise_std.unwrap_or(0.0);
        t.lookahead = !self.no_lookahead;
        if let Some(s) = self.slew {
            t.slew = s;
        }
        // the paper's filter: continuous time and static obstacles (unless
        // the bound is given)
        match self.obstacle_speed {
            Some(v) => t.obstacle_speed = v,
            None if self.untold => t.obstacle_speed = 0.0,
            None => {}
        }
        if self.untold && (self.told_delay_ms.is_some() || self.told_lag_ms.is_some()) {
            return Err("--untold excludes --told-delay-ms and --told-lag-ms".to_string());
        }
        let mut told = t.truth;
        if let Some(d) = self.told_delay_ms {
            told.command_delay = d * 1e-3;
        }
        if let Some(l) = self.told_lag_ms {
            told.actuator_lag = l * 1e-3;
        }
        t.told = (!self.untold).then_some(told);
        Ok(t)
    }
}

/// The CLF levels used, each certified by the region-of-attraction branch
/// and bound before the runs (the experiments stop if one is not): the
/// multirotor's Table I `b = 6` (LQR `Q = 10 I6`, `R = 10 I2`).
pub const MULTIROTOR_B: f64 = FamilySettings::MULTIROTOR.b;
/// The cart-pole's `b = 0.5` (Table I; LQR `Q = I4`, `R = 1`).
pub const CARTPOLE_B: f64 = FamilySettings::CARTPOLE.b;

/// A certified CLF level the runs use.
struct UsedLevel {
    model: &'static str,
    weights: &'static str,
    cert: Certificate,
}

/// Certifies the levels the selected families use (the rover's `b = ∞`
/// rests on the analytic argument of `cargo xtask certify --model rover`).
fn certify_levels(args: &Args) -> Result<Vec<UsedLevel>, String> {
    let wants = |f: &str| args.only.as_deref().is_none_or(|o| o == f);
    let settings = RoaSettings::default();
    let mut out = Vec::new();
    if wants("multirotor") {
        let (model, clf, care) = scenario::multirotor_model().map_err(|e| e.to_string())?;
        let cert = certify_quadratic(&model, &clf, &care, MULTIROTOR_B, &settings)
            .map_err(|e| e.to_string())?;
        out.push(UsedLevel {
            model: "multirotor",
            weights: "Q = 10 I6, R = 10 I2",
            cert,
        });
    }
    if wants("cartpole") {
        let (model, clf, care) = scenario::cartpole_model().map_err(|e| e.to_string())?;
        let cert = certify_quadratic(&model, &clf, &care, CARTPOLE_B, &settings)
            .map_err(|e| e.to_string())?;
        out.push(UsedLevel {
            model: "cartpole",
            weights: "Q = I4, R = 1",
            cert,
        });
    }
    for l in &out {
        if !matches!(l.cert, Certificate::Certified { .. }) {
            return Err(format!(
                "the {} level is not certified ({}): {:?}",
                l.model, l.weights, l.cert
            ));
        }
    }
    Ok(out)
}

fn levels_markdown(levels: &[UsedLevel]) -> String {
    let mut s = String::new();
    if levels.is_empty() {
        return s;
    }
    let _ = writeln!(
        s,
        "## CLF levels (region-of-attraction certificates)
"
    );
    let _ = writeln!(
        s,
        "Each level `b` used below is proven by the interval branch and bound of `lbcbf_lyapunov::certify_quadratic` before the runs (`cargo xtask certify` for the largest level and the falsified bound). The rover's `b = ∞` rests on the analytic bound `min_u Vdot <= -a_m mu_v |v|` (`cargo xtask certify --model rover`).\n"
    );
    let _ = writeln!(
        s,
        "| model | LQR weights | b | outcome | core rho | boxes | max upper bound | time [s] |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for l in levels {
        if let Certificate::Certified {
            b,
            rho,
            boxes,
            max_upper_bound,
            elapsed,
        } = l.cert
        {
            let _ = writeln!(
                s,
                "| {} | {} | {b} | CERTIFIED | {rho:.2e} | {boxes} | {max_upper_bound:.2e} | {elapsed:.1} |",
                l.model, l.weights
            );
        }
    }
    let _ = writeln!(s);
    s
}

#[derive(Debug, Clone, Copy)]
enum Job {
    Multirotor(u64),
    CartPole,
    Rover(u64),
    RoverHw,
}

impl Job {
    fn family(&self) -> &'static str {
        match self {
            Job::Multirotor(_) => "multirotor",
            Job::CartPole => "cartpole",
            Job::Rover(_) => "rover",
            Job::RoverHw => "rover-hw",
        }
    }
    fn label(&self) -> String {
        match self {
            Job::Multirotor(k) => format!("multirotor-{k}"),
            Job::Rover(k) => format!("rover-{k}"),
            j => j.family().to_string(),
        }
    }
    fn run(&self, opts: &ScenarioOptions) -> Result<RunOutput, String> {
        match *self {
            Job::Multirotor(k) => scenario::multirotor(k, MULTIROTOR_B, opts),
            Job::CartPole => scenario::cartpole(CARTPOLE_B, opts),
            Job::Rover(k) => scenario::rover(k, opts),
            Job::RoverHw => scenario::rover_hw(opts),
        }
        .map_err(|e| format!("{}: {e}", self.label()))
    }
}

/// The runs the options select, and the scenario options they give.
fn plan(args: &Args) -> Result<(Vec<Job>, ScenarioOptions), String> {
    let mut jobs: Vec<Job> = (1..=4).map(Job::Multirotor).collect();
    jobs.push(Job::CartPole);
    jobs.extend((1..=4).map(Job::Rover));
    jobs.push(Job::RoverHw);
    if let Some(only) = &args.only {
        jobs.retain(|j| j.family() == only);
        if jobs.is_empty() {
            return Err(format!(
                "unknown scenario `{only}` (multirotor, cartpole, rover, rover-hw)"
            ));
        }
    }
    if !(args.tolerance_scale > 0.0 && args.tolerance_scale.is_finite()) {
        return Err(format!(
            "--tolerance-scale {}: expected a finite value > 0",
            args.tolerance_scale
        ));
    }
    if let Some(r) = args.sampled_hz
        && !(r > 0.0 && r.is_finite())
    {
        return Err(format!("--sampled-hz {r}: expected a finite value > 0"));
    }
    let opts = ScenarioOptions {
        seed: args.seed,
        quick: args.quick,
        tolerance_scale: args.tolerance_scale,
        hardware: Some(args.hardware()?),
        sampled_rate_hz: args.sampled_hz,
        fallback: args.fallback.into(),
    };
    Ok((jobs, opts))
}

/// The runs the options select, simulated in parallel, in the order
/// multirotor 1-4, cart-pole, rover 1-4, rover-hw; nothing written (the
/// levels are the ones [`run`] certifies).
pub fn simulate(args: &Args) -> Result<Vec<RunOutput>, String> {
    let (jobs, opts) = plan(args)?;
    jobs.par_iter().map(|job| job.run(&opts)).collect()
}

/// Runs the experiments and writes everything under `args.out`.
pub fn run(args: &Args) -> Result<(), String> {
    let started = Instant::now();
    let (jobs, opts) = plan(args)?;
    let out = if args.out.is_absolute() {
        args.out.clone()
    } else {
        crate::workspace_root().join(&args.out)
    };
    fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let revision = output::git_revision();
    let t_cert = Instant::now();
    let levels = certify_levels(args)?;
    println!(
        "certified the CLF levels in {:.1} s",
        t_cert.elapsed().as_secs_f64()
    );
    let multi = MultiProgress::new();
    let style = ProgressStyle::with_template("{spinner} {prefix:>14} {msg} [{elapsed}]")
        .map_err(|e| e.to_string())?;
    let results: Vec<Result<(RunOutput, f64), String>> = jobs
        .par_iter()
        .map(|job| {
            let bar = multi.add(ProgressBar::new_spinner());
            bar.set_style(style.clone());
            bar.set_prefix(job.label());
            bar.set_message("running");
            bar.enable_steady_tick(std::time::Duration::from_millis(200));
            let t0 = Instant::now();
            let run = job.run(&opts)?;
            let secs = t0.elapsed().as_secs_f64();
            bar.set_message("writing");
            output::write_run(&out, &run, &revision)?;
            if !args.no_figures {
                figures::draw_all(&out, &run)?;
            }
            let m = &run.metrics;
            bar.finish_with_message(format!(
                "min h {:.2e}, collided {}, goal {}, {:.1}s",
                m.min_h, m.collided, m.goal_reached, secs
            ));
            Ok((run, secs))
        })
        .collect();
    let mut runs = Vec::new();
    for r in results {
        runs.push(r?);
    }
    let total = started.elapsed().as_secs_f64();
    let md = results_markdown(&runs, &levels, args, total, &revision);
    fs::write(out.join("results.md"), &md).map_err(|e| e.to_string())?;
    if let Some(doc) = &args.docs {
        splice_results(doc, &md)?;
    }
    println!("{md}");
    println!(
        "wrote {} runs to {} in {:.1} s",
        runs.len(),
        out.display(),
        total
    );
    Ok(())
}

/// Paper Table II (ms): offline, online.
fn paper_table(family: &str) -> (f64, f64) {
    match family {
        "multirotor" => (520.0, 2.3),
        "cartpole" => (10.0, 0.5),
        "rover" => (310.0, 7.0),
        _ => (820.0, 3.1),
    }
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or("—".to_string(), |t| format!("{t:.2}"))
}

/// The timing flags given, as on the command line.
fn timing_flags(args: &Args) -> String {
    let mut s = String::new();
    for (name, v) in [
        ("--rate-hz", args.rate_hz),
        ("--delay-ms", args.delay_ms),
        ("--lag-ms", args.lag_ms),
        ("--noise-std", args.noise_std),
        ("--obstacle-speed", args.obstacle_speed),
        ("--told-delay-ms", args.told_delay_ms),
        ("--told-lag-ms", args.told_lag_ms),
        ("--sampled-hz", args.sampled_hz),
        ("--slew", args.slew),
    ] {
        if let Some(v) = v {
            let _ = write!(s, " {name} {v}");
        }
    }
    if args.untold {
        s.push_str(" --untold");
    }
    if args.no_lookahead {
        s.push_str(" --no-lookahead");
    }
    if args.tolerance_scale != 1.0 {
        let _ = write!(s, " --tolerance-scale {}", args.tolerance_scale);
    }
    if args.fallback == FallbackArg::Brake {
        s.push_str(" --fallback brake");
    }
    s
}

/// Writes the results (their title dropped, headings one level down)
/// between the `<!-- results:begin -->` and `<!-- results:end -->` lines
/// of the Markdown file `doc`.
fn splice_results(doc: &std::path::Path, md: &str) -> Result<(), String> {
    let body: String = md
        .lines()
        .skip_while(|l| l.starts_with("# ") || l.is_empty())
        .map(|l| {
            if l.starts_with('#') {
                format!("#{l}\n")
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    output::splice(
        doc,
        "results",
        &format!("cargo xtask experiments --docs {}", doc.display()),
        &body,
    )
}

fn results_markdown(
    runs: &[(RunOutput, f64)],
    levels: &[UsedLevel],
    args: &Args,
    total: f64,
    revision: &str,
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Results: the paper's Section V reproduced\n");
    let _ = writeln!(
        s,
        "Command: `cargo xtask experiments{}{}{}` (seed {}), git `{revision}`, total {total:.1} s.  \nMachine: {}.\n",
        if args.quick { " --quick" } else { "" },
        args.only
            .as_ref()
            .map_or(String::new(), |o| format!(" --only {o}")),
        timing_flags(args),
        args.seed,
        output::machine()
    );
    let _ = writeln!(
        s,
        "The columns are defined in docs/experiments.md, *The results table*.\n"
    );
    s.push_str(&levels_markdown(levels));
    for family in ["multirotor", "cartpole", "rover", "rover-hw"] {
        let rs: Vec<&(RunOutput, f64)> =
            runs.iter().filter(|(r, _)| r.scenario == family).collect();
        if rs.is_empty() {
            continue;
        }
        let _ = writeln!(s, "## {family}\n");
        let _ = writeln!(
            s,
            "| run | min h | time h<0 [s] | collided | min clearance [m] | inputs outside U | goal [s] | intervention | input variation [1/s] | sign changes | switches | fallbacks | filter median / p99 / max [µs] | unfiltered: collided at [s] | wall [s] |"
        );
        let _ = writeln!(
            s,
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
        );
        for (r, secs) in &rs {
            let m = &r.metrics;
            let unf = r.unfiltered_metrics.as_ref().map_or("—".to_string(), |u| {
                if u.collided {
                    fmt_opt(u.collision_time)
                } else {
                    "no collision".to_string()
                }
            });
            let _ = writeln!(
                s,
                "| {} | {:.3e} | {:.3} | {} | {:.3} | {} | {} | {:.2} | {:.2} | {:?} | {} | {} | {:.2} / {:.2} / {:.2} | {} | {:.1} |",
                r.name,
                m.min_h,
                m.time_h_negative,
                m.collided,
                m.min_clearance,
                m.input_violations,
                fmt_opt(m.goal_time),
                m.intervention,
                m.input_variation_per_s,
                m.sign_changes,
                m.switches,
                m.fallbacks,
                m.filter_time_us.median,
                m.filter_time_us.p99,
                m.filter_time_us.max,
                unf,
                secs
            );
        }
        if let Some(u) = rs.iter().find_map(|(r, _)| {
            (r.metrics.map_update_ms.count > 0).then_some(r.metrics.map_update_ms)
        }) {
            let _ = writeln!(
                s,
                "\nW(q) incremental updates (moving obstacles, 10 Hz): {} updates, median {:.3} ms, p99 {:.3} ms, max {:.3} ms (paper: within 1 s).",
                u.count, u.median, u.p99, u.max
            );
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(s, "## Table II side by side\n");
    let _ = writeln!(
        s,
        "Paper: MATLAB on a 4 GHz desktop (rover-hw: 1.7 GHz onboard CPU). Ours: the machine named above, release build; offline = `MarginMap::build`, online = one filter evaluation (argmax + QP), mean over the runs.\n"
    );
    let _ = writeln!(
        s,
        "| scenario | paper offline [ms] | ours offline [ms] | ratio | paper online [ms] | ours online mean [ms] | ours online median [ms] | ratio (paper / ours mean) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for family in ["multirotor", "cartpole", "rover", "rover-hw"] {
        let rs: Vec<&RunOutput> = runs
            .iter()
            .filter(|(r, _)| r.scenario == family)
            .map(|(r, _)| r)
            .collect();
        if rs.is_empty() {
            continue;
        }
        let n = rs.len() as f64;
        let off = rs.iter().map(|r| r.metrics.offline_ms).sum::<f64>() / n;
        let on_mean = rs
            .iter()
            .map(|r| r.metrics.filter_time_us.mean)
            .sum::<f64>()
            / n
            * 1e-3;
        let on_med = rs
            .iter()
            .map(|r| r.metrics.filter_time_us.median)
            .sum::<f64>()
            / n
            * 1e-3;
        let (po, pn) = paper_table(family);
        let _ = writeln!(
            s,
            "| {family} | {po} | {off:.3} | {:.0}x | {pn} | {on_mean:.4} | {on_med:.4} | {:.0}x |",
            po / off.max(1e-9),
            pn / on_mean.max(1e-9)
        );
    }
    s
}
