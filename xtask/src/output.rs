//! Per-run data files: trajectory CSV and summary JSON.

use std::fmt::Write as _;
use std::fs;
use std::path::Path;

use lbcbf::sim::Trajectory;
use lbcbf::sim::scenario::RunOutput;

/// The trajectory as CSV: `t, x..., u_ref..., u..., h_active, h_max, q_active_x, q_active_y, clearance`.
pub fn trajectory_csv(run: &RunOutput, traj: &Trajectory) -> String {
    let mut s = String::from("t");
    for n in &run.state_names {
        let _ = write!(s, ",{n}");
    }
    for n in &run.input_names {
        let _ = write!(s, ",{n}_ref");
    }
    for n in &run.input_names {
        let _ = write!(s, ",{n}");
    }
    s.push_str(",h_active,h_max,q_active_x,q_active_y,clearance\n");
    for smp in &traj.samples {
        let _ = write!(s, "{}", smp.t);
        for v in smp.x.iter().chain(&smp.u_ref).chain(&smp.u) {
            let _ = write!(s, ",{v}");
        }
        let _ = writeln!(
            s,
            ",{},{},{},{},{}",
            smp.h_active, smp.h_max, smp.q_active[0], smp.q_active[1], smp.clearance
        );
    }
    s
}

/// `n` with a comma between groups of three digits (`185,428`).
pub fn thousands(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// The machine: CPU model, cores, OS and architecture.
pub fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!(
        "{cpu}, {cores} cores, {} {}",
        std::env::consts::OS,
        std::env::consts::ARCH
    )
}

/// The git revision of the workspace, if git can tell.
pub fn git_revision() -> String {
    std::process::Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .current_dir(crate::workspace_root())
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".to_string())
}

/// Writes `name.csv`, `name-unfiltered.csv` and `name.json` into `dir`.
pub fn write_run(dir: &Path, run: &RunOutput, revision: &str) -> Result<(), String> {
    let io = |e: std::io::Error| e.to_string();
    fs::write(
        dir.join(format!("{}.csv", run.name)),
        trajectory_csv(run, &run.filtered),
    )
    .map_err(io)?;
    if let Some(u) = &run.unfiltered {
        fs::write(
            dir.join(format!("{}-unfiltered.csv", run.name)),
            trajectory_csv(run, u),
        )
        .map_err(io)?;
    }
    let summary = serde_json::json!({
        "name": run.name,
        "scenario": run.scenario,
        "git_revision": revision,
        "settings": run.settings,
        "metrics": run.metrics,
        "unfiltered_metrics": run.unfiltered_metrics,
        "kept_cells": run.kept_cells,
        "grid_cells": run.grid_cells,
        "world": run.world,
        "final_world": run.final_world,
    });
    let text = serde_json::to_string_pretty(&summary).map_err(|e| e.to_string())?;
    fs::write(dir.join(format!("{}.json", run.name)), text).map_err(io)
}

/// Replaces the lines between `<!-- NAME:begin -->` and `<!-- NAME:end -->`
/// in the Markdown file `doc` with `body`, keeping the markers and saying
/// which command wrote it.
pub fn splice(doc: &Path, name: &str, command: &str, body: &str) -> Result<(), String> {
    let begin = format!("<!-- {name}:begin -->");
    let end = format!("<!-- {name}:end -->");
    let text = fs::read_to_string(doc).map_err(|e| format!("{}: {e}", doc.display()))?;
    let (Some(b), Some(e)) = (text.find(&begin), text.find(&end)) else {
        return Err(format!("{}: no {begin} ... {end} lines", doc.display()));
    };
    if e < b {
        return Err(format!("{}: {end} before {begin}", doc.display()));
    }
    let spliced = format!(
        "{}{begin}\n<!-- written by `{command}`; do not edit -->\n\n{}\n{}",
        &text[..b],
        body.trim_end(),
        &text[e..]
    );
    fs::write(doc, spliced).map_err(|e| format!("{}: {e}", doc.display()))
}
