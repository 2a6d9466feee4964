//! The experiments' outputs: with `LBCBF_EXPERIMENTS_DIR` set (as `.ci/run`
//! does after `cargo xtask experiments --quick`), the files written there are
//! checked; otherwise the quick scenarios are run in-process. Either way:
//! every filtered run is collision-free with no input outside `U` and keeps
//! `min h >= -1e-6` (the paper's `epsilon`) on the dense trajectory (continuous time, and sampled
//! data with the filter told the timing).

use std::path::PathBuf;

use lbcbf::sim::scenario::{self, RunOutput, ScenarioOptions};

const RUNS: [&str; 10] = [
    "multirotor-1",
    "multirotor-2",
    "multirotor-3",
    "multirotor-4",
    "cartpole",
    "rover-1",
    "rover-2",
    "rover-3",
    "rover-4",
    "rover-hw",
];

fn check_metrics(name: &str, m: &serde_json::Value) {
    assert_eq!(m["collided"], false, "{name}: collision");
    assert_eq!(m["input_violations"], 0, "{name}: inputs outside U");
    let min_h = m["min_h"].as_f64().unwrap_or(f64::NAN);
    assert!(min_h.is_finite(), "{name}: min h not finite");
    // continuous time and sampled data alike (the filter is told the
    // timing): h >= -epsilon on the dense trajectory (continuous-time
    // runs sliding along the boundary show dips of a few 1e-7 there)
    assert!(min_h >= -1e-6, "{name}: min h = {min_h}");
    assert!(
        m["samples"].as_u64().unwrap_or(0) > 10,
        "{name}: too few samples"
    );
}

#[test]
fn experiment_outputs_are_safe_and_complete() {
    if let Some(dir) = std::env::var_os("LBCBF_EXPERIMENTS_DIR").map(PathBuf::from) {
        for name in RUNS {
            for ext in ["csv", "json"] {
                let f = dir.join(format!("{name}.{ext}"));
                assert!(f.is_file(), "missing {}", f.display());
            }
            let json: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(dir.join(format!("{name}.json"))).unwrap(),
            )
            .unwrap();
            check_metrics(name, &json["metrics"]);
            let csv = std::fs::read_to_string(dir.join(format!("{name}.csv"))).unwrap();
            let header = csv.lines().next().unwrap();
            assert!(
                header.starts_with("t,") && header.contains("h_active,h_max,q_active_x"),
                "{name}: {header}"
            );
            assert!(csv.lines().count() > 10);
            assert!(
                dir.join(format!("{name}-timeseries.png")).is_file()
                    || dir.join(format!("{name}-timeseries.svg")).is_file()
            );
        }
        let results = std::fs::read_to_string(dir.join("results.md")).unwrap();
        assert!(results.contains("Table II side by side"));
        // the CLF levels the runs use are certified
        for model in ["multirotor", "cartpole"] {
            assert!(
                results
                    .lines()
                    .any(|l| l.starts_with(&format!("| {model} |")) && l.contains("CERTIFIED")),
                "{model}: no certified level in results.md"
            );
        }
        return;
    }
    let opts = ScenarioOptions {
        seed: 0,
        quick: true,
        ..Default::default()
    };
    let mut runs: Vec<RunOutput> = (1..=4)
        .map(|k| scenario::multirotor(k, scenario::FamilySettings::MULTIROTOR.b, &opts).unwrap())
        .collect();
    runs.push(scenario::cartpole(scenario::FamilySettings::CARTPOLE.b, &opts).unwrap());
    runs.extend((1..=4).map(|k| scenario::rover(k, &opts).unwrap()));
    runs.push(scenario::rover_hw(&opts).unwrap());
    for r in &runs {
        let m = serde_json::to_value(&r.metrics).unwrap();
        check_metrics(&r.name, &m);
    }
}
