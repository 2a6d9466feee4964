//! `cargo xtask ablations`: the tables of docs/experiments.md beyond the
//! results table, and docs/method.md's certificates, each row one command line of `cargo xtask`, run and
//! measured here, so that no result in the docs is typed by hand.
//!
//! Every table is written to `--out` (`ablations.md`) and, with `--docs
//! DIR`, between the `<!-- ablation:NAME:begin -->` and `<!--
//! ablation:NAME:end -->` lines of its page there (docs/experiments.md, and
//! the certificates' table of docs/method.md). The navigate tables need the
//! map_server maps (`--maps DIR`, read where a row says `$MAPS`); without
//! them they are skipped and their sections left as they are.

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Parser as _;
use lbcbf::sim::scenario::RunOutput;
use serde::Deserialize;
use serde_json::Value;

use crate::output::{self, thousands};
use crate::{Cli, Command};

/// Options of `cargo xtask ablations`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Run only the tables with these names (comma-separated; default all).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// The folder of map_server maps the navigate rows read as `$MAPS`.
    #[arg(long)]
    pub maps: Option<PathBuf>,
    /// The docs folder: splice each table into its page there
    /// (`experiments.md`, `method.md`), between the page's `<!--
    /// ablation:NAME:begin -->` and `<!-- ablation:NAME:end -->` lines, and
    /// copy the navigate rows' figures into its `figures/`.
    #[arg(long)]
    pub docs: Option<PathBuf>,
    /// Output directory (`ablations.md`, the campaign's and navigate's
    /// outputs).
    #[arg(long, default_value = "target/ablations")]
    pub out: PathBuf,
}

/// What a table measures of each row.
#[derive(Debug, Clone, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Kind {
    /// `cargo xtask experiments ...`: the runs' metrics.
    Runs(Vec<Column>),
    /// Two `experiments` runs per row, the row's and the same at
    /// `--tolerance-scale 0.001`: their largest position gap per world.
    Gap,
    /// `cargo xtask campaign ...`: its summary.
    Campaign,
    /// `cargo xtask navigate ...`: its `navigate.json`.
    Navigate(Vec<NavColumn>),
    /// `cargo xtask certify ...` of a quadratic CLF: its table row.
    Certify,
}

/// A column of an `experiments` table (`lbcbf_sim::Metrics`).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Column {
    MinH,
    TimeNegative,
    Collided,
    Clearance,
    Goal,
    Variation,
    SignChanges,
    Intervention,
    Fallbacks,
    FilterMedian,
}

impl Column {
    fn title(self) -> &'static str {
        match self {
            Column::MinH => "min h (dense)",
            Column::TimeNegative => "time h<0 [s]",
            Column::Collided => "collided",
            Column::Clearance => "min clearance [m]",
            Column::Goal => "goal [s]",
            Column::Variation => "input variation [1/s]",
            Column::SignChanges => "sign changes",
            Column::Intervention => "intervention",
            Column::Fallbacks => "fallbacks",
            Column::FilterMedian => "filter median [µs]",
        }
    }

    fn cell(self, r: &RunOutput) -> String {
        let m = &r.metrics;
        match self {
            Column::MinH => sci(m.min_h),
            Column::TimeNegative => format!("{:.2}", m.time_h_negative),
            Column::Collided => yes_no(m.collided),
            Column::Clearance => format!("{:.3}", m.min_clearance),
            Column::Goal => m.goal_time.map_or("—".into(), |t| format!("{t:.1}")),
            Column::Variation => format!("{:.2}", m.input_variation_per_s),
            Column::SignChanges => m
                .sign_changes
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", "),
            Column::Intervention => format!("{:.1}", m.intervention),
            Column::Fallbacks => m.fallbacks.to_string(),
            Column::FilterMedian => format!("{:.2}", m.filter_time_us.median),
        }
    }
}

/// A column of a navigate table (its `navigate.json`).
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum NavColumn {
    Cells,
    Load,
    Margins,
    Points,
    Goal,
    Collided,
    MinH,
    Clearance,
    Scans,
    Filter,
}

impl NavColumn {
    fn title(self) -> &'static str {
        match self {
            NavColumn::Cells => "cells",
            NavColumn::Load => "load [ms]",
            NavColumn::Margins => "W(q) [ms]",
            NavColumn::Points => "grid points (kept)",
            NavColumn::Goal => "goal [s]",
            NavColumn::Collided => "collided",
            NavColumn::MinH => "min h",
            NavColumn::Clearance => "min clearance [m]",
            NavColumn::Scans => "scan updates",
            NavColumn::Filter => "filter median / p99 / max [µs]",
        }
    }

    fn cell(self, v: &Value) -> String {
        let f = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
        let n = |k: &str| v[k].as_u64().map_or("—".into(), thousands);
        match self {
            NavColumn::Cells => format!(
                "{} x {}",
                v["map_cells"]["width"].as_u64().unwrap_or(0),
                v["map_cells"]["height"].as_u64().unwrap_or(0)
            ),
            NavColumn::Load => format!("{:.1}", f("load_ms")),
            NavColumn::Margins => format!("{:.1}", f("w_build_ms")),
            NavColumn::Points => format!("{} ({})", n("grid_points"), n("kept_points")),
            NavColumn::Goal => v["goal_time"]
                .as_f64()
                .map_or("— (not reached)".into(), |t| format!("{t:.1}")),
            NavColumn::Collided => yes_no(v["collided"].as_bool().unwrap_or(true)),
            NavColumn::MinH => sci(f("min_h")),
            NavColumn::Clearance => format!("{:.3}", f("min_clearance")),
            NavColumn::Scans => n("scans"),
            NavColumn::Filter => {
                let t = &v["metrics"]["filter_time_us"];
                let g = |k: &str| t[k].as_f64().unwrap_or(f64::NAN);
                format!("{:.2} / {:.2} / {:.0}", g("median"), g("p99"), g("max"))
            }
        }
    }
}

/// One row: what it is, and the `cargo xtask` command line that runs it.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Row {
    label: String,
    command: String,
    /// navigate rows: the figure copied into the docs' `figures/` folder.
    #[serde(default)]
    figure: Option<String>,
    /// Why the row is as it is (for the reader of the file).
    #[serde(default)]
    #[allow(dead_code)]
    note: Option<String>,
}

/// A table of docs/experiments.md (or docs/method.md).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Table {
    name: String,
    /// The page of the docs the table belongs to.
    page: String,
    kind: Kind,
    rows: Vec<Row>,
}

/// The tables' file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Tables {
    tables: Vec<Table>,
}

/// Every table, in the order of docs/experiments.md, then
/// docs/method.md's: `xtask/ablations.json`, built into the binary.
fn tables() -> Result<Vec<Table>, String> {
    serde_json::from_str::<Tables>(include_str!("../ablations.json"))
        .map(|t| t.tables)
        .map_err(|e| format!("xtask/ablations.json: {e}"))
}

fn sci(v: f64) -> String {
    format!("{v:.2e}")
}

fn yes_no(b: bool) -> String {
    if b { "yes" } else { "no" }.to_string()
}

/// The cells of several runs in one: one value when they agree, else each
/// run's, joined by ` / `.
fn joined(cells: Vec<String>) -> String {
    if cells.windows(2).all(|w| w[0] == w[1]) {
        cells.into_iter().next().unwrap_or_default()
    } else {
        cells.join(" / ")
    }
}

/// Parses `cargo xtask <command>` (the `$MAPS` of a row replaced).
fn parse(command: &str, maps: Option<&Path>) -> Result<Command, String> {
    let line = match maps {
        Some(m) => command.replace("$MAPS", &m.display().to_string()),
        None => command.to_string(),
    };
    Cli::try_parse_from(std::iter::once("xtask").chain(line.split_whitespace()))
        .map(|c| c.command)
        .map_err(|e| format!("`cargo xtask {command}`: {e}"))
}

fn experiments(command: &str) -> Result<Vec<RunOutput>, String> {
    match parse(command, None)? {
        Command::Experiments(a) => crate::experiments::simulate(&a),
        _ => Err(format!("`{command}`: not an experiments command")),
    }
}

/// The table's Markdown: a header, one line per row, the commands.
fn table(t: &Table, args: &Args, out: &Path) -> Result<String, String> {
    let header: Vec<&str> = match &t.kind {
        Kind::Runs(cols) => cols.iter().map(|c| c.title()).collect(),
        Kind::Gap => vec![
            "largest position gap [m], world 1 / 2 / 3 / 4",
            "shared times",
        ],
        Kind::Campaign => vec![
            "episodes run",
            "refused starts",
            "inputs outside U",
            "with h < 0",
            "with h < -1e-6",
            "min h",
            "collided",
            "fallbacks",
            "input variation p50 / p90 [1/s]",
            "wall [s]",
        ],
        Kind::Navigate(cols) => cols.iter().map(|c| c.title()).collect(),
        Kind::Certify => vec![
            "certified b",
            "falsified b",
            "ratio",
            "boxes",
            "time of the last level [s]",
            "total [s]",
        ],
    };
    let mut s = String::new();
    let _ = writeln!(s, "| run | {} |", header.join(" | "));
    let _ = writeln!(s, "|---|{}", "---|".repeat(header.len()));
    let mut commands = String::new();
    let mut notes = String::new();
    for (i, r) in t.rows.iter().enumerate() {
        let cells: Vec<String> = match &t.kind {
            Kind::Runs(cols) => {
                let runs = experiments(&r.command)?;
                cols.iter()
                    .map(|c| joined(runs.iter().map(|run| c.cell(run)).collect()))
                    .collect()
            }
            Kind::Gap => {
                let coarse = experiments(&r.command)?;
                let fine = experiments(&format!("{} --tolerance-scale 0.001", r.command))?;
                let gaps: Vec<(f64, usize)> = coarse
                    .iter()
                    .zip(&fine)
                    .map(|(a, b)| {
                        let ix = (
                            a.position_indices.first().copied().unwrap_or(0),
                            a.position_indices.get(1).copied().unwrap_or(1),
                        );
                        a.filtered.largest_position_gap(&b.filtered, ix)
                    })
                    .collect();
                vec![
                    gaps.iter()
                        .map(|g| sci(g.0))
                        .collect::<Vec<_>>()
                        .join(" / "),
                    gaps.iter()
                        .map(|g| g.1.to_string())
                        .collect::<Vec<_>>()
                        .join(" / "),
                ]
            }
            Kind::Campaign => {
                let dir = out.join(format!("{}-{i}", t.name));
                let line = format!("{} --out {}", r.command, dir.display());
                let Command::Campaign(a) = parse(&line, None)? else {
                    return Err(format!("`{}`: not a campaign command", r.command));
                };
                // the campaign fails when an episode is unsafe; its summary
                // and episodes are written first and reported here
                let verdict = crate::campaign::run(&a);
                let scenario = a.scenario.clone().unwrap_or_default();
                let summary = read_json(&dir.join(format!("{scenario}-summary.json")))?;
                notes.push_str(&campaign_notes(
                    &r.label,
                    &dir.join(format!("{scenario}-episodes.jsonl")),
                    &verdict,
                )?);
                campaign_cells(&summary)
            }
            Kind::Navigate(cols) => {
                let Some(maps) = &args.maps else {
                    return Err("needs --maps".into());
                };
                let dir = out.join(format!("{}-{i}", t.name));
                let line = format!("{} --out {}", r.command, dir.display());
                let Command::Navigate(a) = parse(&line, Some(maps))? else {
                    return Err(format!("`{}`: not a navigate command", r.command));
                };
                crate::navigate::run(&a)?;
                let v = read_json(&dir.join("navigate.json"))?;
                if let (Some(fig), Some(doc)) = (&r.figure, &args.docs) {
                    let to = doc.join("figures").join(fig);
                    fs::copy(dir.join("navigate.png"), &to)
                        .map_err(|e| format!("{}: {e}", to.display()))?;
                }
                cols.iter().map(|c| c.cell(&v)).collect()
            }
            Kind::Certify => {
                let Command::Certify(a) = parse(&r.command, None)? else {
                    return Err(format!("`{}`: not a certify command", r.command));
                };
                crate::certify::quadratic(&a)?
            }
        };
        let _ = writeln!(s, "| {} | {} |", r.label, cells.join(" | "));
        let _ = writeln!(commands, "- {}: `cargo xtask {}`", r.label, r.command);
    }
    if !notes.is_empty() {
        let _ = write!(s, "\n{notes}");
    }
    Ok(format!("{}\n\nCommands:\n\n{commands}", s.trim_end()))
}

fn read_json(path: &Path) -> Result<Value, String> {
    let text = fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

fn campaign_cells(v: &Value) -> Vec<String> {
    let n = |k: &str| v[k].as_u64().map_or("—".into(), thousands);
    let why = v["refused_because"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(Value::as_str)
                .collect::<Vec<_>>()
                .join(", ")
        })
        .unwrap_or_default();
    vec![
        n("episodes"),
        if why.is_empty() {
            n("refused_starts")
        } else {
            format!("{} ({why})", n("refused_starts"))
        },
        n("input_violations"),
        n("h_negative_episodes"),
        n("h_below_minus_1e-6"),
        sci(v["min_h"]["min"].as_f64().unwrap_or(f64::NAN)),
        n("collisions"),
        n("fallbacks"),
        {
            let q = |k: &str| v["input_variation_per_s"][k].as_f64().unwrap_or(f64::NAN);
            format!("{:.2} / {:.2}", q("p50"), q("p90"))
        },
        format!("{:.0}", v["wall_seconds"].as_f64().unwrap_or(f64::NAN)),
    ]
}

/// The collided episodes of a campaign, each with its timing, start and
/// first contact, and the campaign's verdict.
fn campaign_notes(
    label: &str,
    episodes: &Path,
    verdict: &Result<(), String>,
) -> Result<String, String> {
    let text = fs::read_to_string(episodes).map_err(|e| format!("{}: {e}", episodes.display()))?;
    let mut s = String::new();
    for line in text.lines() {
        let v: Value =
            serde_json::from_str(line).map_err(|e| format!("{}: {e}", episodes.display()))?;
        let m = &v["metrics"];
        if m["collided"].as_bool() != Some(true) {
            continue;
        }
        let t = |i: usize| v["timing"][i].as_f64().unwrap_or(f64::NAN);
        let _ = writeln!(
            s,
            "- {label}, collided: seed {} ({:.0} Hz, {:.1} ms delay, {:.0} ms lag, h0 = {}): contact after {:.1} s, {} fallbacks, min h {}.",
            v["seed"],
            t(0),
            t(1) * 1e3,
            t(2) * 1e3,
            sci(v["h0"].as_f64().unwrap_or(f64::NAN)),
            m["collision_time"].as_f64().unwrap_or(f64::NAN),
            m["fallbacks"],
            sci(m["min_h"].as_f64().unwrap_or(f64::NAN)),
        );
    }
    let _ = writeln!(
        s,
        "- {label}, the campaign's verdict: {}",
        match verdict {
            Ok(()) => "every episode safe where the guarantee claims it".to_string(),
            Err(e) => e.clone(),
        }
    );
    Ok(s)
}

/// Runs the tables and writes them.
pub fn run(args: &Args) -> Result<(), String> {
    let out = if args.out.is_absolute() {
        args.out.clone()
    } else {
        crate::workspace_root().join(&args.out)
    };
    fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let tables = tables()?;
    for name in &args.only {
        if !tables.iter().any(|t| &t.name == name) {
            return Err(format!(
                "--only {name}: no such table ({})",
                tables
                    .iter()
                    .map(|t| t.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
    }
    let revision = output::git_revision();
    let mut all = format!(
        "# Ablations\n\nGit `{revision}`; machine: {}.\n\n",
        output::machine()
    );
    for t in &tables {
        if !args.only.is_empty() && !args.only.iter().any(|n| n == &t.name) {
            continue;
        }
        if matches!(t.kind, Kind::Navigate(_)) && args.maps.is_none() {
            println!("{}: skipped (no --maps)", t.name);
            continue;
        }
        let t0 = Instant::now();
        let body = format!(
            "{}\nGit `{revision}`, {}.\n",
            table(t, args, &out)?,
            output::machine()
        );
        println!("{}: {:.1} s", t.name, t0.elapsed().as_secs_f64());
        let _ = writeln!(all, "## {}\n\n{body}", t.name);
        if let Some(docs) = &args.docs {
            output::splice(
                &docs.join(&t.page),
                &format!("ablation:{}", t.name),
                &format!("cargo xtask ablations --docs {}", docs.display()),
                &body,
            )?;
        }
    }
    fs::write(out.join("ablations.md"), &all).map_err(|e| format!("{}: {e}", out.display()))?;
    println!("{all}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every row's command line is one `cargo xtask` accepts, of the kind
    /// its table measures.
    #[test]
    fn every_row_parses_as_its_kind() {
        let tables = tables().unwrap();
        assert!(tables.len() >= 10);
        let mut names: Vec<&str> = tables.iter().map(|t| t.name.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), tables.len(), "table names are unique");
        for t in &tables {
            assert!(!t.rows.is_empty(), "{}", t.name);
            for r in &t.rows {
                let c = parse(&r.command, Some(Path::new("/maps"))).unwrap();
                let ok = match t.kind {
                    Kind::Runs(_) | Kind::Gap => matches!(c, Command::Experiments(_)),
                    Kind::Campaign => matches!(c, Command::Campaign(_)),
                    Kind::Navigate(_) => matches!(c, Command::Navigate(_)),
                    Kind::Certify => matches!(c, Command::Certify(_)),
                };
                assert!(ok, "{}: `{}`", t.name, r.command);
            }
        }
    }

    #[test]
    fn joined_cells_collapse_when_equal() {
        assert_eq!(joined(vec!["0".into(), "0".into()]), "0");
        assert_eq!(joined(vec!["1".into(), "2".into()]), "1 / 2");
        assert_eq!(thousands(185428), "185,428");
        assert_eq!(thousands(999), "999");
    }
}
