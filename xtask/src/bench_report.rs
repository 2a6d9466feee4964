//! `cargo xtask bench-report`: the medians of the last criterion run, as a
//! Markdown table, with the machine's load average.
//!
//! Criterion prints the slope of its linear regression (a mean, pulled up by
//! outliers such as a scheduler hiccup); the targets in the docs are medians, so
//! this reads `target/criterion/<group>/<bench>/new/estimates.json`.
//!
//! `--check FILE` compares benchmarks with a baseline measured in the same
//! run: for each pair in the file (`bench/ratios.json`), the step's median
//! over the baseline's must stay at or below the stored ratio. Ratios, not
//! times: a slower or busier machine slows both sides alike.

use std::fs;
use std::path::{Path, PathBuf};

use clap::Args as ClapArgs;
use serde::Deserialize;

/// Options of `cargo xtask bench-report`.
#[derive(Debug, ClapArgs)]
pub struct Args {
    /// Criterion's output directory.
    #[arg(long, default_value = "target/criterion")]
    pub dir: PathBuf,
    /// A file of ratio bounds (`benches/ratios.json`): fail when a
    /// benchmark's median over its baseline's exceeds its bound.
    #[arg(long)]
    pub check: Option<PathBuf>,
}

/// One bound of `--check`: `median(bench) / median(baseline) <= max_ratio`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RatioBound {
    /// The benchmark bounded (`group/bench`).
    pub bench: String,
    /// The baseline measured in the same run (`group/bench`).
    pub baseline: String,
    /// The largest accepted ratio of the medians.
    pub max_ratio: f64,
    /// Why the bound is what it is (the measurement it came from).
    pub why: String,
}

/// The file of `--check`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RatioBounds {
    /// The bounds.
    pub bounds: Vec<RatioBound>,
}

/// Each bound's measured ratio, as a Markdown table; `Err` names every
/// bound exceeded or not measured.
pub fn check(rows: &[Row], bounds: &RatioBounds) -> Result<String, String> {
    let median = |name: &str| rows.iter().find(|r| r.name == name).map(|r| r.median_ns);
    let mut table =
        String::from("| benchmark | baseline | ratio of medians | bound |\n|---|---|---:|---:|\n");
    let mut failures = Vec::new();
    for b in &bounds.bounds {
        match (median(&b.bench), median(&b.baseline)) {
            (Some(step), Some(base)) if base > 0.0 => {
                let ratio = step / base;
                table.push_str(&format!(
                    "| {} | {} | {:.5} (1/{:.0}) | {:.5} |\n",
                    b.bench,
                    b.baseline,
                    ratio,
                    1.0 / ratio,
                    b.max_ratio
                ));
                if !(ratio <= b.max_ratio) {
                    failures.push(format!(
                        "{}: {} / {} = {ratio:.5} exceeds {:.5} ({})",
                        b.bench,
                        human(step),
                        human(base),
                        b.max_ratio,
                        b.why
                    ));
                }
            }
            _ => failures.push(format!(
                "{} or {}: not in this criterion run",
                b.bench, b.baseline
            )),
        }
    }
    if failures.is_empty() {
        Ok(table)
    } else {
        Err(format!("{table}\n{}", failures.join("\n")))
    }
}

#[derive(Debug, Deserialize)]
struct Estimate {
    point_estimate: f64,
}

#[derive(Debug, Deserialize)]
struct Estimates {
    median: Estimate,
    median_abs_dev: Estimate,
}

/// One benchmark's median and median absolute deviation (ns).
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// `group/bench`.
    pub name: String,
    /// Median of criterion's samples (ns per iteration).
    pub median_ns: f64,
    /// Median absolute deviation (ns).
    pub mad_ns: f64,
}

/// Every `new/estimates.json` below `dir`, sorted by name.
pub fn collect(dir: &Path) -> Result<Vec<Row>, String> {
    let mut rows = Vec::new();
    walk(dir, dir, &mut rows)?;
    rows.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(rows)
}

fn walk(root: &Path, dir: &Path, rows: &mut Vec<Row>) -> Result<(), String> {
    let entries = fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for entry in entries.flatten() {
        let path = entry.path();
        if !path.is_dir() || path.file_name().is_some_and(|n| n == "report") {
            continue;
        }
        let file = path.join("new").join("estimates.json");
        if file.is_file() {
            let text = fs::read_to_string(&file).map_err(|e| format!("{}: {e}", file.display()))?;
            let e: Estimates =
                serde_json::from_str(&text).map_err(|e| format!("{}: {e}", file.display()))?;
            let name = path
                .strip_prefix(root)
                .unwrap_or(&path)
                .to_string_lossy()
                .replace('\\', "/");
            rows.push(Row {
                name,
                median_ns: e.median.point_estimate,
                mad_ns: e.median_abs_dev.point_estimate,
            });
        } else {
            walk(root, &path, rows)?;
        }
    }
    Ok(())
}

/// A time in ns with a readable unit.
pub fn human(ns: f64) -> String {
    if ns >= 1e6 {
        format!("{:.3} ms", ns / 1e6)
    } else if ns >= 1e3 {
        format!("{:.1} µs", ns / 1e3)
    } else {
        format!("{ns:.1} ns")
    }
}

/// The machine's load averages over 1, 5 and 15 minutes, as
/// `/proc/loadavg` gives them ("unknown" where it does not).
pub fn load_average() -> String {
    fs::read_to_string("/proc/loadavg")
        .map(|l| l.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

/// The Markdown table.
pub fn table(rows: &[Row], load: &str) -> String {
    let mut s = format!("Criterion medians (load average at report time: {load})\n\n");
    s.push_str("| benchmark | median | MAD |\n|---|---:|---:|\n");
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} |\n",
            r.name,
            human(r.median_ns),
            human(r.mad_ns)
        ));
    }
    s
}

/// Prints the table of the last criterion run.
pub fn run(args: &Args) -> Result<(), String> {
    let dir = if args.dir.is_absolute() {
        args.dir.clone()
    } else {
        crate::workspace_root().join(&args.dir)
    };
    let rows = collect(&dir)?;
    if rows.is_empty() {
        return Err(format!(
            "no criterion estimates under {} (run `cargo bench` first)",
            dir.display()
        ));
    }
    print!("{}", table(&rows, &load_average()));
    if let Some(file) = &args.check {
        let file = if file.is_absolute() {
            file.clone()
        } else {
            crate::workspace_root().join(file)
        };
        let text = fs::read_to_string(&file).map_err(|e| format!("{}: {e}", file.display()))?;
        let bounds: RatioBounds =
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", file.display()))?;
        let report = check(&rows, &bounds)?;
        print!("\n{report}");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_medians_from_a_criterion_tree() {
        let dir = std::env::temp_dir().join(format!("lbcbf-bench-report-{}", std::process::id()));
        let bench = dir.join("margin_build").join("rover").join("new");
        fs::create_dir_all(&bench).unwrap();
        fs::create_dir_all(dir.join("report")).unwrap();
        fs::write(
            bench.join("estimates.json"),
            r#"{"mean":{"point_estimate":300.0},"median":{"point_estimate":210000.0},
               "median_abs_dev":{"point_estimate":1500.0},"slope":null,"std_dev":{"point_estimate":9.0}}"#,
        )
        .unwrap();
        let rows = collect(&dir).unwrap();
        fs::remove_dir_all(&dir).unwrap();
        assert_eq!(
            rows,
            vec![Row {
                name: "margin_build/rover".into(),
                median_ns: 210000.0,
                mad_ns: 1500.0
            }]
        );
        let t = table(&rows, "1.00 0.90 0.80");
        assert!(
            t.contains("| margin_build/rover | 210.0 µs | 1.5 µs |"),
            "{t}"
        );
        assert_eq!(human(42.0), "42.0 ns");
        let row = |name: &str, median_ns| Row {
            name: name.into(),
            median_ns,
            mad_ns: 0.0,
        };
        let rows = [row("g/exact", 100.0), row("g/clarabel", 30_000.0)];
        let bound = |max_ratio| RatioBounds {
            bounds: vec![RatioBound {
                bench: "g/exact".into(),
                baseline: "g/clarabel".into(),
                max_ratio,
                why: "test".into(),
            }],
        };
        assert!(check(&rows, &bound(1.0 / 250.0)).is_ok());
        let e = check(&rows, &bound(1.0 / 350.0)).unwrap_err();
        assert!(e.contains("g/exact: 100.0 ns / 30.0 µs"), "{e}");
        let missing = check(&rows[..1], &bound(1.0)).unwrap_err();
        assert!(missing.contains("not in this criterion run"), "{missing}");
        assert_eq!(human(1.96e6), "1.960 ms");
    }
}
