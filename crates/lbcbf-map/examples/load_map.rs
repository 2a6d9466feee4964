//! Loads map_server maps and builds `W(q)` for the TurtleBot-like rover,
//! printing the cell counts and the time of each phase:
//!
//! ```sh
//! cargo run --release -p lbcbf-map --example load_map -- path/to/maps/*.yaml
//! ```
//!
//! (any map_server YAML files; the times in `docs/experiments.md` are for
//! Nav2's example maps and the Willow Garage scan).

use std::time::Instant;

use lbcbf_grid::{ArgmaxIndex, MarginSettings};
use lbcbf_lyapunov::{RoverClf, RoverClfParams};
use lbcbf_map::{DistanceField, MapSettings, OccupancyGrid, margin_map};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let clf = RoverClf::new(RoverClfParams {
        a_m: 0.18,
        ..Default::default()
    })?;
    let margin = MarginSettings {
        b: 0.1,
        ..Default::default()
    };
    for path in std::env::args().skip(1) {
        let t0 = Instant::now();
        let grid = OccupancyGrid::load(path.as_ref())?;
        let load = t0.elapsed().as_secs_f64() * 1e3;
        // the distance field alone, over the reach W(q) needs (b = 0.1, r = 0.2)
        let t1 = Instant::now();
        let _ = DistanceField::within(&grid, true, 0.646 + 0.2 + grid.resolution())?;
        let field = t1.elapsed().as_secs_f64() * 1e3;
        let mut times = Vec::new();
        let mut kept = (0, 0);
        for index in [ArgmaxIndex::BranchAndBound, ArgmaxIndex::Hull] {
            let t2 = Instant::now();
            let margin = MarginSettings {
                argmax_index: index,
                ..margin
            };
            let (_, map) = margin_map(&grid, &clf, 0.2, &MapSettings::default(), margin)?;
            times.push(t2.elapsed().as_secs_f64() * 1e3);
            kept = (map.kept(), map.grid().len());
        }
        let (free, occupied, unknown) = grid.counts();
        println!(
            "{path}: {} x {} cells (free {free}, occupied {occupied}, unknown {unknown}); \
             load {load:.1} ms; distance field {field:.1} ms; W(q) with the branch-and-bound \
             index {:.1} ms, with the hull {:.1} ms; {} of {} grid points kept",
            grid.width(),
            grid.height(),
            times[0],
            times[1],
            kept.0,
            kept.1
        );
    }
    Ok(())
}
