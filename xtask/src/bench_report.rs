//! `cargo xtask bench-report`: the medians of the last criterion run, as a
//! Markdown table, with the machine's load average.
//!
//! Criterion prints the slope of its linear regression (a mean, pulled up by
//! outliers such as a scheduler hiccup); the issues' targets are medians, so
//! this reads `target/criterion/<group>/<bench>/new/estimates.json`.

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
    let load = fs::read_to_string("/proc/loadavg")
        .map(|l| l.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into());
    print!("{}", table(&rows, &load));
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
        assert_eq!(human(1.96e6), "1.960 ms");
    }
}
