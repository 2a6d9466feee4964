//! `cargo xtask measurements`: every measurement the docs cite, written into
//! one file (`docs/measurements.md`) with the date, the revision and the
//! machine, so that no figure is typed by hand.
//!
//! It runs the criterion benchmarks (or reuses the last run with
//! `--no-bench`), times loading each map_server map of `--maps` and building
//! `W(q)` over it, and takes in the tables that the harnesses write
//! themselves under `docs/generated/` (the node, the DDS chain, the soak,
//! the codec, the fuzzers, the MuJoCo campaigns, the Python peers), each
//! with the command that wrote it.

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use clap::Args as ClapArgs;
use lbcbf::grid::{ArgmaxIndex, MarginSettings};
use lbcbf::lyapunov::{RoverClf, RoverClfParams};
use lbcbf::map::{DistanceField, MapSettings, OccupancyGrid, margin_map};

use crate::bench_report::{self, Row, human, load_average};
use crate::output::{self, thousands};

/// Options of `cargo xtask measurements`.
#[derive(Debug, ClapArgs)]
pub struct Args {
    /// A folder of map_server maps: every `*.yaml` in it is loaded and
    /// `W(q)` built over it (the Nav2 example maps in the docs).
    #[arg(long)]
    pub maps: Option<PathBuf>,
    /// Reuse the last criterion run (`target/criterion`) instead of running
    /// the benchmarks.
    #[arg(long)]
    pub no_bench: bool,
    /// Criterion's measurement time per benchmark, in seconds.
    #[arg(long, default_value_t = 3.0)]
    pub measurement_time: f64,
    /// Repetitions of each map's load and builds; the median is reported.
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// The file written.
    #[arg(long, default_value = "docs/measurements.md")]
    pub out: PathBuf,
}

/// The benchmarks run, in the order their sections appear.
const BENCHES: [&str; 4] = ["filter_step", "margin_map", "window", "scan"];

/// The families of the filter-step benchmark (criterion's folder
/// `filter_step_<family>`: it writes a group's `/` as `_`), and their names.
const FAMILIES: [(&str, &str); 4] = [
    ("multirotor", "multirotor"),
    ("cartpole", "cart-pole"),
    ("rover", "rover"),
    ("rover_hw", "rover-hw"),
];

/// Tables written by other commands, taken in as they are.
const GENERATED: [(&str, &str); 8] = [
    (
        "The node over Zenoh (latency, CPU, stop)",
        "docs/generated/node-harness.md",
    ),
    (
        "The node over the DDS wire",
        "docs/generated/node-dds-chain.md",
    ),
    ("The node's CDR codec", "docs/generated/node-codec.md"),
    (
        "The node for half an hour, and under floods",
        "docs/generated/node-soak.md",
    ),
    ("Coverage-guided fuzzing", "docs/generated/fuzz.md"),
    (
        "MuJoCo plants: the Python filter",
        "docs/generated/mujoco/campaign.md",
    ),
    (
        "MuJoCo plants: the node in the loop",
        "docs/generated/mujoco-node/campaign.md",
    ),
    (
        "The Python package beside cvxpy and CBFpy",
        "docs/generated/python-peer.md",
    ),
];

/// One map's times (ms, medians) and sizes.
#[derive(Debug, Clone, PartialEq)]
pub struct MapTimes {
    /// The map's file name without `.yaml`.
    pub name: String,
    /// Cells across and up.
    pub size: (usize, usize),
    /// Loading the YAML and the image.
    pub load_ms: f64,
    /// The whole map's exact distance field.
    pub field_ms: f64,
    /// `W(q)` with the branch-and-bound index, and with the hull.
    pub build_ms: (f64, f64),
    /// Grid points, and those the index keeps.
    pub points: (usize, usize),
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Times one map as the rover uses it: a TurtleBot-like disk of 0.2 m,
/// `a_m = 0.18`, `b = 0.1`, one grid point per cell.
pub fn time_map(path: &Path, repeats: usize) -> Result<MapTimes, String> {
    let err = |e: &dyn std::fmt::Display| format!("{}: {e}", path.display());
    let clf = RoverClf::new(RoverClfParams {
        a_m: 0.18,
        ..Default::default()
    })
    .map_err(|e| err(&e))?;
    let (mut load, mut field, mut bnb, mut hull) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut size, mut points) = ((0, 0), (0, 0));
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        let g = OccupancyGrid::load(path).map_err(|e| err(&e))?;
        load.push(ms_since(t));
        let t = Instant::now();
        DistanceField::new(&g, true).map_err(|e| err(&e))?;
        field.push(ms_since(t));
        for (index, times) in [
            (ArgmaxIndex::BranchAndBound, &mut bnb),
            (ArgmaxIndex::Hull, &mut hull),
        ] {
            let margin = MarginSettings {
                b: 0.1,
                argmax_index: index,
                ..Default::default()
            };
            let t = Instant::now();
            let (_, map) =
                margin_map(&g, &clf, 0.2, &MapSettings::default(), margin).map_err(|e| err(&e))?;
            times.push(ms_since(t));
            points = (map.grid().len(), map.kept());
        }
        size = (g.width(), g.height());
    }
    Ok(MapTimes {
        name: path
            .file_stem()
            .map_or_else(String::new, |s| s.to_string_lossy().into_owned()),
        size,
        load_ms: median(load),
        field_ms: median(field),
        build_ms: (median(bnb), median(hull)),
        points,
    })
}

/// The maps' table.
pub fn maps_table(maps: &[MapTimes]) -> String {
    let mut s = String::from(
        "| map | cells | load | distance field (whole map) | W(q), branch and bound | W(q), hull | grid points (kept) |\n|---|---|---:|---:|---:|---:|---:|\n",
    );
    for m in maps {
        let _ = writeln!(
            s,
            "| {} | {} x {} | {:.1} ms | {:.1} ms | {:.1} ms | {:.1} ms | {} ({}) |",
            m.name,
            m.size.0,
            m.size.1,
            m.load_ms,
            m.field_ms,
            m.build_ms.0,
            m.build_ms.1,
            thousands(m.points.0 as u64),
            thousands(m.points.1 as u64)
        );
    }
    s
}

fn find<'a>(rows: &'a [Row], name: &str) -> Option<&'a Row> {
    rows.iter().find(|r| r.name == name)
}

/// The exact step against the clarabel path, per family.
pub fn step_table(rows: &[Row]) -> String {
    let mut s = String::from(
        "| family | exact step | clarabel path | ratio of medians |\n|---|---:|---:|---:|\n",
    );
    for (bench, family) in FAMILIES {
        let exact = find(rows, &format!("filter_step_{bench}/exact"));
        let clarabel = find(rows, &format!("filter_step_{bench}/clarabel"));
        if let (Some(e), Some(c)) = (exact, clarabel) {
            let _ = writeln!(
                s,
                "| {family} | {} | {} | 1/{:.0} |",
                human(e.median_ns),
                human(c.median_ns),
                c.median_ns / e.median_ns
            );
        }
    }
    s
}

/// Every benchmark under `prefix`, with its ratio to the baseline of its
/// group (a benchmark whose name ends in `(baseline)`, or `baseline` given).
pub fn group_table(rows: &[Row], prefix: &str, baseline: Option<&str>) -> String {
    let mut s = String::from("| benchmark | median | MAD | x baseline |\n|---|---:|---:|---:|\n");
    for r in rows.iter().filter(|r| r.name.starts_with(prefix)) {
        let group = r.name.rsplit_once('/').map_or("", |(g, _)| g);
        let base = match baseline {
            Some(b) => find(rows, &format!("{group}/{b}")),
            None => rows.iter().find(|b| {
                b.name.rsplit_once('/').map(|(g, _)| g) == Some(group)
                    && b.name.ends_with("(baseline)")
            }),
        };
        let ratio = base
            .filter(|b| b.median_ns > 0.0)
            .map_or_else(String::new, |b| ratio(r.median_ns / b.median_ns));
        let _ = writeln!(
            s,
            "| {} | {} | {} | {ratio} |",
            r.name,
            human(r.median_ns),
            human(r.mad_ns)
        );
    }
    s
}

/// A ratio with two decimals, or two significant digits below 0.01.
fn ratio(r: f64) -> String {
    if r >= 0.01 {
        format!("{r:.2}")
    } else {
        format!("{r:.1e}")
    }
}

fn utc_now() -> String {
    Command::new("date")
        .args(["-u", "+%Y-%m-%d %H:%M UTC"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map_or_else(
            || "unknown".into(),
            |o| String::from_utf8_lossy(&o.stdout).trim().to_string(),
        )
}

fn run_benches(root: &Path, seconds: f64) -> Result<(), String> {
    let criterion = root.join("target").join("criterion");
    if criterion.exists() {
        fs::remove_dir_all(&criterion).map_err(|e| format!("{}: {e}", criterion.display()))?;
    }
    let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    cmd.current_dir(root).args(["bench", "--locked"]);
    for b in BENCHES {
        cmd.args(["--bench", b]);
    }
    cmd.args([
        "--",
        "--warm-up-time",
        "1",
        "--measurement-time",
        &format!("{seconds}"),
    ]);
    let status = cmd.status().map_err(|e| format!("cargo bench: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("cargo bench failed ({status})"))
    }
}

fn command_line(args: &Args) -> String {
    let mut s = String::from("cargo xtask measurements");
    if args.maps.is_some() {
        s.push_str(" --maps $MAPS");
    }
    if args.no_bench {
        s.push_str(" --no-bench");
    }
    if args.measurement_time != 3.0 {
        let _ = write!(s, " --measurement-time {}", args.measurement_time);
    }
    if args.repeats != 3 {
        let _ = write!(s, " --repeats {}", args.repeats);
    }
    s
}

/// The included file without a title line of its own.
fn included(root: &Path, rel: &str) -> String {
    match fs::read_to_string(root.join(rel)) {
        Ok(text) => text
            .lines()
            .skip_while(|l| l.starts_with("# ") || l.trim().is_empty())
            .map(|l| format!("{l}\n"))
            .collect(),
        Err(_) => format!("(`{rel}` is not there: its command has not been run.)\n"),
    }
}

/// Runs what is measured and writes the file.
pub fn run(args: &Args) -> Result<(), String> {
    let root = crate::workspace_root();
    let load_before = load_average();
    if !args.no_bench {
        run_benches(&root, args.measurement_time)?;
    }
    let rows = bench_report::collect(&root.join("target").join("criterion"))?;
    if rows.is_empty() {
        return Err("no criterion estimates under target/criterion: run without --no-bench".into());
    }
    let mut maps = Vec::new();
    if let Some(dir) = &args.maps {
        let mut files: Vec<PathBuf> = fs::read_dir(dir)
            .map_err(|e| format!("{}: {e}", dir.display()))?
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "yaml"))
            .collect();
        files.sort();
        for f in files {
            eprintln!("timing {}", f.display());
            maps.push(time_map(&f, args.repeats)?);
        }
    }
    let mut s = String::new();
    let _ = writeln!(s, "# Measurements\n");
    let _ = writeln!(
        s,
        "<!-- written by `{}`; do not edit -->\n",
        command_line(args)
    );
    let benches = if args.no_bench {
        "the benchmarks from the last criterion run (`target/criterion`)"
    } else {
        "before the benchmarks"
    };
    let _ = writeln!(
        s,
        "Every time the README and the docs cite comes from this file. Written by \
         `{}` on {}, git `{}`.  \nMachine: {}; load average {load_before} at the start \
         ({benches}), {} at the end. Times are medians; criterion's own report prints a \
         regression slope, a mean. The machine is a shared VM: compare ratios measured \
         in one run, not times across runs.\n",
        command_line(args),
        utc_now(),
        output::git_revision(),
        output::machine(),
        load_average()
    );
    let _ = writeln!(
        s,
        "## The filter step\n\nOne `step` (argmax over the map, then the QP) on states \
         along closed-loop trajectories, the exact two-input QP against the general \
         clarabel path on the same states (`cargo bench --bench filter_step`):\n"
    );
    s.push_str(&step_table(&rows));
    let _ = writeln!(
        s,
        "\nrover-hw at 100 Hz, told its hardware timing (prediction over the delay, the \
         lag-aware sampled-data bound, the slew box; `lookahead`: with the braking \
         look-ahead too, against `predicted` without it) and a model-error bound, against \
         the continuous-time step:\n"
    );
    s.push_str(&group_table(
        &rows,
        "filter_step_rover_hw_100hz/",
        Some("continuous"),
    ));
    let _ = writeln!(
        s,
        "\n## The margin map\n\nBuilding `W(q)` with its index, moving one obstacle \
         (incremental update), and the argmax (hull walk, branch and bound, brute force; \
         `cargo bench --bench margin_map`):\n"
    );
    s.push_str(&group_table(&rows, "margin_build/", None));
    s.push('\n');
    s.push_str(&group_table(&rows, "margin_update/", None));
    s.push('\n');
    s.push_str(&group_table(&rows, "argmax_", Some("brute_force")));
    let _ = writeln!(
        s,
        "\n## The rolling window and scans\n\nRe-centring an 8 m window on a 30 m x 50 m \
         map at 0.03 m (`cargo bench --bench window`), and one 360-beam scan into a 6 m \
         window at 0.05 m (`cargo bench --bench scan`), each against a rebuild from \
         scratch in the same run:\n"
    );
    s.push_str(&group_table(&rows, "window_recentre/", None));
    s.push('\n');
    s.push_str(&group_table(&rows, "scan_", None));
    if !maps.is_empty() {
        let _ = writeln!(
            s,
            "\n## Maps\n\nLoading each map_server map and building `W(q)` over all its \
             cells for the TurtleBot-like rover (disk 0.2 m, `a_m = 0.18`, `b = 0.1`), \
             median of {} repetitions:\n",
            args.repeats.max(1)
        );
        s.push_str(&maps_table(&maps));
    }
    for (title, rel) in GENERATED {
        let _ = writeln!(
            s,
            "\n## {title}\n\nFrom [`{rel}`]({}):\n",
            rel.trim_start_matches("docs/")
        );
        s.push_str(&included(&root, rel));
    }
    let out = if args.out.is_absolute() {
        args.out.clone()
    } else {
        root.join(&args.out)
    };
    fs::write(&out, s).map_err(|e| format!("{}: {e}", out.display()))?;
    println!("wrote {}", out.display());
    let readme = root.join("README.md");
    let summary = mujoco_summary(&[
        read_campaign(&root, MUJOCO_CAMPAIGNS[0])?,
        read_campaign(&root, MUJOCO_CAMPAIGNS[1])?,
    ]);
    crate::output::splice(&readme, "mujoco-summary", &command_line(args), &summary)?;
    println!("wrote the MuJoCo summary into {}", readme.display());
    Ok(())
}

/// The MuJoCo campaigns' summaries (the Python filter's, the node's).
const MUJOCO_CAMPAIGNS: [&str; 2] = [
    "docs/generated/mujoco/campaign.json",
    "docs/generated/mujoco-node/campaign.json",
];

/// A MuJoCo campaign's summary (Python's JSON: a non-finite number is a
/// bare `NaN`, read as null).
fn read_campaign(root: &Path, rel: &str) -> Result<serde_json::Value, String> {
    let path = root.join(rel);
    let text = fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text.replace("NaN", "null"))
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// The README's table of the MuJoCo campaigns: every family with the
/// filter told the identified timing and the model-error margin (and the
/// walkers' speed where it has walkers), beside the same episodes
/// unfiltered.
fn mujoco_summary(campaigns: &[serde_json::Value]) -> String {
    let mut s = String::from(
        "| MuJoCo family | filter | episodes | contacts (robot moving; walker seen too late) | unfiltered: episodes with contact |\n|---|---|---|---|---|\n",
    );
    let n = |v: &serde_json::Value| v.as_u64().map_or("—".to_string(), thousands);
    for campaign in campaigns {
        let Some(families) = campaign["families"].as_object() else {
            continue;
        };
        for (family, runs) in families {
            let Some(runs) = runs.as_object() else {
                continue;
            };
            let unfiltered = &runs.get("unfiltered");
            let bare = unfiltered.map_or("—".to_string(), |u| {
                format!("{} of {}", n(&u["contacts"]), n(&u["episodes"]))
            });
            for (filter, r) in runs.iter().filter(|(k, _)| k.starts_with("timing+margin")) {
                let unseen = r.get("contacts_moving_unseen").map_or("—".to_string(), n);
                let _ = writeln!(
                    s,
                    "| {family} | {filter} | {} | {} ({}; {unseen}) | {bare} |",
                    n(&r["episodes"]),
                    n(&r["contacts"]),
                    n(&r["contacts_moving"]),
                );
            }
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(name: &str, ns: f64) -> Row {
        Row {
            name: name.into(),
            median_ns: ns,
            mad_ns: 1.0,
        }
    }

    #[test]
    fn the_step_table_divides_the_clarabel_median_by_the_exact_one() {
        let rows = [
            row("filter_step_rover/exact", 200.0),
            row("filter_step_rover/clarabel", 50_000.0),
        ];
        let t = step_table(&rows);
        assert!(t.contains("| rover | 200.0 ns | 50.0 µs | 1/250 |"), "{t}");
        assert!(
            !t.contains("multirotor"),
            "a family without both sides is left out: {t}"
        );
    }

    #[test]
    fn a_group_is_compared_with_its_own_baseline() {
        let rows = [
            row("scan_bnb/argmax_after_scan", 500.0),
            row("scan_bnb/window_build (baseline)", 2_000.0),
            row("scan_hull/window_build (baseline)", 1_000.0),
            row("scan_hull/scan_update", 3_000.0),
        ];
        let t = group_table(&rows, "scan_", None);
        assert!(
            t.contains("| scan_bnb/argmax_after_scan | 500.0 ns | 1.0 ns | 0.25 |"),
            "{t}"
        );
        assert!(
            t.contains("| scan_hull/scan_update | 3.0 µs | 1.0 ns | 3.00 |"),
            "{t}"
        );
    }

    #[test]
    fn the_mujoco_summary_keeps_the_claimed_filters_beside_unfiltered() {
        let campaign: serde_json::Value = serde_json::from_str(
            r#"{"families": {
                "rooms/astar+2 people": {
                    "unfiltered": {"episodes": 200, "contacts": 140, "contacts_moving": 140},
                    "timing": {"episodes": 20, "contacts": 3, "contacts_moving": 1},
                    "timing+margin+walkers": {"episodes": 200, "contacts": 1, "contacts_moving": 1,
                                              "contacts_moving_unseen": 1}
                },
                "rooms/straight, lbcbf-node over Zenoh": {
                    "timing+margin": {"episodes": 30, "contacts": 0, "contacts_moving": 0,
                                      "input_variation_median": null}
                }
            }}"#,
        )
        .unwrap();
        let t = mujoco_summary(&[campaign]);
        assert!(
            t.contains(
                "| rooms/astar+2 people | timing+margin+walkers | 200 | 1 (1; 1) | 140 of 200 |"
            ),
            "{t}"
        );
        assert!(
            t.contains(
                "| rooms/straight, lbcbf-node over Zenoh | timing+margin | 30 | 0 (0; —) | — |"
            ),
            "{t}"
        );
        // the unclaimed filters stay in docs/measurements.md
        assert!(!t.contains("| timing |"), "{t}");
        assert_eq!(t.lines().count(), 4, "{t}");
    }

    #[test]
    fn a_map_is_timed_from_its_files() {
        let dir = std::env::temp_dir().join(format!("lbcbf-measure-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        // a 40 x 30 room at 5 cm: a wall all round
        let (w, h) = (40usize, 30usize);
        let mut pgm = format!("P5\n{w} {h}\n255\n").into_bytes();
        for j in 0..h {
            for i in 0..w {
                let wall = i == 0 || j == 0 || i == w - 1 || j == h - 1;
                pgm.push(if wall { 0 } else { 254 });
            }
        }
        fs::write(dir.join("room.pgm"), pgm).unwrap();
        fs::write(
            dir.join("room.yaml"),
            "image: room.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
        )
        .unwrap();
        let m = time_map(&dir.join("room.yaml"), 1).unwrap();
        fs::remove_dir_all(&dir).unwrap();
        assert_eq!((m.name.as_str(), m.size), ("room", (40, 30)));
        assert!(m.points.0 > 0 && m.points.1 <= m.points.0, "{m:?}");
        assert!(m.load_ms >= 0.0 && m.build_ms.0 > 0.0 && m.build_ms.1 > 0.0);
        assert!(maps_table(&[m]).contains("| room | 40 x 30 |"));
        assert_eq!(thousands(1_682_370), "1,682,370");
    }
}
