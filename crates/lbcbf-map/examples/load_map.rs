//! Loads map_server maps and builds `W(q)` for the TurtleBot-like rover,
//! printing the cell counts and the time of each phase:
//!
//! ```sh
//! cargo run --release -p lbcbf-map --example load_map -- ../shared/maps/*.yaml
//! ```

use std::time::Instant;

use lbcbf_grid::MarginSettings;
use lbcbf_lyapunov::{RoverClf, RoverClfParams};
use lbcbf_map::{MapSettings, OccupancyGrid, margin_map};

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
        let t1 = Instant::now();
        let (_, map) = margin_map(&grid, &clf, 0.2, &MapSettings::default(), margin)?;
        let t2 = Instant::now();
        let (free, occupied, unknown) = grid.counts();
        println!(
            "{path}: {} x {} cells (free {free}, occupied {occupied}, unknown {unknown}); \
             load {:.1} ms, W(q) {:.1} ms; {} of {} grid points kept",
            grid.width(),
            grid.height(),
            (t1 - t0).as_secs_f64() * 1e3,
            (t2 - t1).as_secs_f64() * 1e3,
            map.kept(),
            map.grid().len()
        );
    }
    Ok(())
}
