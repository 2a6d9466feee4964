//! The rolling window of a navigate run: `W(q)` rebuilt around the robot,
//! from the whole map's distance field once a second thread has it.
//!
//! The field is computed once while the first (one-shot) window drives.
//! The first re-centre waits for it: the simulation runs faster than real
//! time, and a robot needs seconds to leave the first window's centre by a
//! quarter of its side, where the field takes a fraction of one (the wait
//! is not counted as the re-centre's time; if the field fails, one-shot
//! windows).

use std::thread::JoinHandle;
use std::time::Instant;

use lbcbf::grid::{MarginMap, MarginSettings};
use lbcbf::lyapunov::Clf;
use lbcbf::map::{MapError, MapSettings, OccupancyGrid, RollingWindow, window_map};
use nalgebra::Vector2;

/// The field's job: the rolling window and its build time \[ms\].
type FieldJob = JoinHandle<Result<(RollingWindow, f64), MapError>>;

/// The windows of one run and their re-centre times.
pub(super) struct Windows<'a, C> {
    grid: &'a OccupancyGrid,
    clf: &'a C,
    radius: f64,
    size: Option<f64>,
    settings: MapSettings,
    margin: MarginSettings,
    field_job: Option<FieldJob>,
    rolling: Option<RollingWindow>,
    field_ms: Option<f64>,
    /// Each re-centre's time \[ms\] and whether the whole map's field served
    /// it.
    recentres: Vec<(f64, bool)>,
}

impl<'a, C> Windows<'a, C>
where
    C: Clone + Send + 'static,
{
    /// Windows of side `size` (none: no window, no field job).
    pub(super) fn new<const N: usize>(
        grid: &'a OccupancyGrid,
        clf: &'a C,
        radius: f64,
        size: Option<f64>,
        settings: MapSettings,
        margin: MarginSettings,
    ) -> Self
    where
        C: Clf<N>,
    {
        let field_job = size.map(|size| {
            let (g, c) = (grid.clone(), clf.clone());
            std::thread::spawn(move || {
                let t = Instant::now();
                RollingWindow::new(g, &c, radius, size, settings, margin)
                    .map(|w| (w, t.elapsed().as_secs_f64() * 1e3))
            })
        });
        Self {
            grid,
            clf,
            radius,
            size,
            settings,
            margin,
            field_job,
            rolling: None,
            field_ms: None,
            recentres: Vec::new(),
        }
    }

    /// `W(q)` of the window centred at `p` (none when it cannot be built).
    pub(super) fn rebuild<const N: usize>(&mut self, p: &Vector2<f64>) -> Option<MarginMap>
    where
        C: Clf<N>,
    {
        if self.rolling.is_none()
            && let Some(Ok(Ok((w, ms)))) = self.field_job.take().map(|j| j.join())
        {
            self.rolling = Some(w);
            self.field_ms = Some(ms);
        }
        let t = Instant::now();
        let built = match &self.rolling {
            Some(w) => w.at(self.clf, p),
            None => window_map(
                self.grid,
                self.clf,
                self.radius,
                p,
                self.size.unwrap_or(f64::INFINITY),
                &self.settings,
                self.margin,
            ),
        };
        self.recentres
            .push((t.elapsed().as_secs_f64() * 1e3, self.rolling.is_some()));
        built.ok().map(|(_, m)| m)
    }

    /// The re-centres' count and times (the summary's `recentre`).
    pub(super) fn summary(&self) -> serde_json::Value {
        let mut rolled: Vec<f64> = self.recentres.iter().filter(|r| r.1).map(|r| r.0).collect();
        rolled.sort_by(f64::total_cmp);
        serde_json::json!({
            "count": self.recentres.len(),
            "from_the_whole_map_field": rolled.len(),
            "median_ms": rolled.get(rolled.len() / 2),
            "max_ms": rolled.last(),
            "one_shot_ms": self.recentres.iter().filter(|r| !r.1).map(|r| r.0).collect::<Vec<_>>(),
            "whole_map_field_ms": self.field_ms,
        })
    }
}
