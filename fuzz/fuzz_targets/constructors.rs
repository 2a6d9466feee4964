//! Every public constructor of the library crates on hostile values (NaN,
//! infinities, zeros, negatives, huge and tiny numbers, empty and
//! mismatched lengths), and what it builds used at once (a filter step on a
//! hostile state, an obstacle update, a scan, a window): a value or a typed
//! error, never a panic, an abort or an unbounded allocation.
#![no_main]

use libfuzzer_sys::arbitrary::{Result, Unstructured};
use libfuzzer_sys::fuzz_target;

use lbcbf_dynamics::{
    CartPole, CartPoleParams, ControlAffine, Embedding, InputPolytope, MultirotorParams,
    PlanarMultirotor, Rover, RoverParams,
};
use lbcbf_filter::{
    FilterBuilder, FilterSettings, FootprintFilter, ModelError, Predictor, QpBackend,
    SwitchingFilter, TimingSettings,
};
use lbcbf_geometry::{Boundary, ClearanceIndex, Metric, Obstacle, World};
use lbcbf_grid::{CoverDisk, Footprint, MarginMap, MarginSettings, footprint_layers};
use lbcbf_lyapunov::{CareSettings, Clf, Interval, QuadraticClf, RoverClf, RoverClfParams};
use lbcbf_map::{
    Cell, Disk, DistanceField, Lidar, LidarSettings, MapSettings, OccupancyGrid, RollingWindow,
};
use nalgebra::{Matrix2, SMatrix, SVector, Vector2};

/// Grids stay small enough that one input runs in milliseconds: the cap is
/// itself a setting under test (a map over it is a typed error).
const MAX_CELLS: usize = 4096;

/// A value from the data: special (NaN, infinities, signed zero, extremes),
/// a sensible one in `[lo, hi]`, or any bit pattern.
fn value(u: &mut Unstructured, lo: f64, hi: f64) -> Result<f64> {
    const SPECIAL: [f64; 10] = [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        0.0,
        -0.0,
        f64::MIN_POSITIVE,
        f64::MAX,
        -1.0,
        1e-12,
        1e12,
    ];
    Ok(match u.int_in_range(0u8..=7)? {
        0 => SPECIAL[u.choose_index(SPECIAL.len())?],
        1 => f64::from_bits(u.arbitrary()?),
        _ => lo + (hi - lo) * (u.int_in_range(0u16..=1000)? as f64 / 1000.0),
    })
}

fn values<const K: usize>(u: &mut Unstructured, lo: f64, hi: f64) -> Result<[f64; K]> {
    let mut out = [0.0; K];
    for v in &mut out {
        *v = value(u, lo, hi)?;
    }
    Ok(out)
}

fn obstacle(u: &mut Unstructured) -> Result<Obstacle> {
    Ok(match u.int_in_range(0u8..=3)? {
        0 => Obstacle::square(values(u, 0.0, 4.0)?, value(u, 0.0, 1.0)?),
        1 => Obstacle::rectangle(values(u, 0.0, 4.0)?, values(u, 0.0, 1.0)?),
        2 => Obstacle::ball(values(u, 0.0, 4.0)?, value(u, 0.0, 1.0)?),
        _ => {
            let n = u.int_in_range(0usize..=6)?;
            let mut v = Vec::with_capacity(n);
            for _ in 0..n {
                v.push(values(u, 0.0, 4.0)?);
            }
            Obstacle::polygon(v)
        }
    })
}

fn world(u: &mut Unstructured) -> Result<Option<World>> {
    let lo = values::<2>(u, -1.0, 0.5)?;
    let hi = values::<2>(u, 1.0, 4.0)?;
    let n = u.int_in_range(0usize..=4)?;
    let mut obstacles = Vec::with_capacity(n);
    for _ in 0..n {
        obstacles.push(obstacle(u)?);
    }
    let start = if u.arbitrary()? {
        Some(values(u, 0.0, 4.0)?)
    } else {
        None
    };
    let goal = if u.arbitrary()? {
        Some(values(u, 0.0, 4.0)?)
    } else {
        None
    };
    let boundary = [Boundary::Walls, Boundary::WallsX, Boundary::Open][u.choose_index(3)?];
    Ok(World::new(
        lo,
        hi,
        obstacles,
        value(u, 0.0, 0.3)?,
        start,
        goal,
        boundary,
    )
    .ok())
}

fn margin(u: &mut Unstructured) -> Result<MarginSettings> {
    Ok(MarginSettings {
        b: value(u, 0.01, 0.5)?,
        epsilon: value(u, 0.0, 0.1)?,
        max_cells: MAX_CELLS,
        ..MarginSettings::default()
    })
}

fn timing(u: &mut Unstructured) -> Result<TimingSettings> {
    Ok(if u.arbitrary()? {
        TimingSettings::sampled(
            value(u, 5.0, 400.0)?,
            value(u, 0.0, 0.1)?,
            value(u, 0.0, 0.2)?,
        )
    } else {
        TimingSettings {
            period: value(u, 0.0, 0.1)?,
            delay: value(u, 0.0, 0.1)?,
            lag: value(u, 0.0, 0.2)?,
            slew: value(u, 0.0, 2.0)?,
            bound_reuse: value(u, 0.0, 1.0)?,
            lookahead: value(u, 0.0, 0.3)?,
            predictor_step: value(u, 0.0, 0.01)?,
            ..TimingSettings::default()
        }
    })
}

/// A few steps of `filter` on hostile states and references: outputs are
/// finite inputs (or typed errors), however bad the state.
fn drive<S, C, const N: usize, const M: usize>(
    u: &mut Unstructured,
    filter: &mut SwitchingFilter<S, C, N, M>,
    lo: f64,
    hi: f64,
) -> Result<()>
where
    S: ControlAffine<N, M>,
    C: Clf<N>,
{
    let mut t = 0.0;
    for _ in 0..u.int_in_range(1u8..=4)? {
        t += value(u, 0.0, 0.05)?;
        let x = SVector::<f64, N>::from(values::<N>(u, lo, hi)?);
        let r = SVector::<f64, M>::from(values::<M>(u, -2.0, 2.0)?);
        if let Ok(out) = filter.step(t, &x, &r) {
            assert!(
                out.u.iter().all(|v| v.is_finite()),
                "a non-finite input: {out:?}"
            );
        }
        if u.arbitrary()? {
            let _ = filter.step_slice(t, x.as_slice().get(1..).unwrap_or(&[]), r.as_slice());
        }
    }
    if u.arbitrary()? {
        let _ = filter.set_map_time(value(u, 0.0, 1.0)?);
    }
    let index = u.int_in_range(0usize..=5)?;
    let edit = obstacle(u)?;
    let mut map = filter.map_mut();
    let _ = match u.int_in_range(0u8..=3)? {
        0 => map.set_obstacle(index, &edit),
        1 => map.add_obstacle(&edit),
        2 => map.remove_obstacle(index),
        _ => {
            let hits = (0..u.int_in_range(0usize..=8)?)
                .map(|_| Ok(Vector2::from(values::<2>(u, -1.0, 4.0)?)))
                .collect::<Result<Vec<_>>>()?;
            map.set_scan(&hits, value(u, 0.0, 0.5)?)
        }
    };
    drop(map);
    let x = SVector::<f64, N>::from(values::<N>(u, lo, hi)?);
    let _ = filter.h_max(&x);
    Ok(())
}

fn rover(u: &mut Unstructured) -> Result<()> {
    let params = RoverParams {
        a_m: value(u, 0.05, 2.0)?,
        omega_m: value(u, 0.1, 3.0)?,
    };
    let clf_params = RoverClfParams {
        a_m: params.a_m,
        mu_v: value(u, 0.1, 5.0)?,
        mu_theta: value(u, 0.1, 5.0)?,
        // the paper's target (the corpus's bytes keep their meaning)
        heading: 0.0,
    };
    let (Ok(model), Ok(clf)) = (Rover::new(params), RoverClf::new(clf_params)) else {
        return Ok(());
    };
    let Some(world) = world(u)? else {
        return Ok(());
    };
    let mut settings = FilterSettings::default();
    settings.obstacle_speed = value(u, 0.0, 0.5)?;
    settings.map_interval = value(u, 0.0, 1.0)?;
    settings.delta_t = value(u, 0.0, 0.1)?;
    if u.arbitrary()? {
        settings.backend = QpBackend::Clarabel;
    }
    let mut builder = FilterBuilder::new(model, clf)
        .gamma(value(u, 0.1, 20.0)?)
        .spacing(value(u, 0.02, 1.0)?)
        .margin(margin(u)?)
        .settings(settings);
    if u.arbitrary()? {
        builder = builder.b(value(u, 0.01, 0.5)?);
    }
    if u.arbitrary()? {
        builder = builder.timing(timing(u)?);
    }
    if u.arbitrary()? {
        let n = u.int_in_range(0usize..=5)?;
        let mut err = vec![0.0; n];
        for e in &mut err {
            *e = value(u, 0.0, 0.05)?;
        }
        builder = builder.model_error(&err);
    }
    if let Ok(mut filter) = builder.build::<4, 2>(&world) {
        drive(u, &mut filter, -1.0, 4.0)?;
    }
    Ok(())
}

fn multirotor(u: &mut Unstructured) -> Result<()> {
    let params = MultirotorParams {
        gravity: value(u, 1.0, 20.0)?,
        torque_gain: value(u, 0.1, 5.0)?,
        thrust_max: value(u, 5.0, 30.0)?,
    };
    let Ok(model) = PlanarMultirotor::new(params) else {
        return Ok(());
    };
    let q = SMatrix::<f64, 6, 6>::from_diagonal(&SVector::from(values::<6>(u, 0.1, 10.0)?));
    let r = SMatrix::<f64, 2, 2>::from_diagonal(&SVector::from(values::<2>(u, 0.1, 10.0)?));
    let Ok((clf, _)) = QuadraticClf::from_lqr(&model, &q, &r, &CareSettings::default()) else {
        return Ok(());
    };
    // the CLF's own constructor on a hostile matrix and embedding
    let s = SMatrix::<f64, 6, 6>::from_iterator(values::<36>(u, -2.0, 2.0)?);
    let idx = [u.int_in_range(0usize..=7)?, u.int_in_range(0usize..=7)?];
    if let Ok(e) = Embedding::new(6, &idx) {
        let _ = QuadraticClf::new(s, e);
    }
    let Some(world) = world(u)? else {
        return Ok(());
    };
    let mut builder = FilterBuilder::new(model, clf)
        .gamma(value(u, 0.1, 20.0)?)
        .spacing(value(u, 0.02, 1.0)?)
        .margin(margin(u)?);
    if u.arbitrary()? {
        builder = builder.timing(timing(u)?);
    }
    if let Ok(mut filter) = builder.build::<6, 2>(&world) {
        drive(u, &mut filter, -1.0, 4.0)?;
    }
    Ok(())
}

fn small_pieces(u: &mut Unstructured) -> Result<()> {
    let _ = CartPole::new(CartPoleParams {
        m1: value(u, 0.1, 5.0)?,
        m2: value(u, 0.1, 5.0)?,
        l: value(u, 0.1, 2.0)?,
        g: value(u, 1.0, 20.0)?,
        f_m: value(u, 1.0, 50.0)?,
    });
    let lo = SVector::<f64, 2>::from(values::<2>(u, -2.0, 0.0)?);
    let hi = SVector::<f64, 2>::from(values::<2>(u, 0.0, 2.0)?);
    if let Ok(set) = InputPolytope::new_box(lo, hi) {
        let _ = lbcbf_filter::ExactQp::new(&set, Default::default());
    }
    let n = u.int_in_range(0usize..=5)?;
    let mut normals = Vec::with_capacity(n);
    for _ in 0..n {
        normals.push(SVector::<f64, 2>::from(values::<2>(u, -1.0, 1.0)?));
    }
    let offsets = (0..u.int_in_range(0usize..=5)?)
        .map(|_| value(u, 0.0, 2.0))
        .collect::<Result<Vec<_>>>()?;
    if let Ok(set) = InputPolytope::new(normals, offsets) {
        let _ = lbcbf_filter::ExactQp::new(&set, Default::default());
    }
    let n = u.int_in_range(0usize..=8)?;
    let idx: Vec<usize> = (0..n)
        .map(|_| u.int_in_range(0usize..=9))
        .collect::<Result<_>>()?;
    let _ = Embedding::new(u.int_in_range(0usize..=8)?, &idx);
    let _ = Metric::new(Matrix2::from_iterator(values::<4>(u, -2.0, 2.0)?));
    let _ = obstacle(u)?.validated();
    let _ = ModelError::<4>::new(&values::<4>(u, 0.0, 0.1)?);
    let _ = Predictor::<2>::new(timing(u)?, SVector::from(values::<2>(u, -1.0, 1.0)?));
    let [a, b] = values::<2>(u, -2.0, 2.0)?;
    let i = Interval::new(a, b);
    let _ = (i * i, i.min(Interval::point(a)), i.max(Interval::entire()));
    footprint_pieces(u)
}

/// The footprint cover: its disks, the rectangle, the point clearances, the
/// heading layers and their filter (after the other small pieces, so that
/// the corpus's bytes keep their meaning for those).
fn footprint_pieces(u: &mut Unstructured) -> Result<()> {
    let disks = (0..u.int_in_range(0usize..=18)?)
        .map(|_| {
            Ok(CoverDisk {
                offset: values(u, -1.0, 1.0)?,
                radius: value(u, 0.0, 0.5)?,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let _ = Footprint::new(disks);
    let rect = Footprint::rectangle(
        value(u, 0.0, 1.0)?,
        value(u, 0.0, 1.0)?,
        u.int_in_range(0usize..=20)?,
    );
    let Some(world) = world(u)? else {
        return Ok(());
    };
    let index = ClearanceIndex::new(&world, value(u, 0.0, 2.0)?);
    let _ = index.clearance(&Vector2::from(values::<2>(u, -2.0, 5.0)?));
    let (Ok(fp), Ok(clf)) = (
        rect,
        RoverClf::new(RoverClfParams {
            a_m: value(u, 0.05, 2.0)?,
            mu_v: value(u, 0.1, 5.0)?,
            mu_theta: value(u, 0.01, 1.0)?,
            heading: value(u, -4.0, 4.0)?,
        }),
    ) else {
        return Ok(());
    };
    let settings = MarginSettings {
        b: value(u, 0.01, 2.0)?,
        max_cells: MAX_CELLS,
        ..Default::default()
    };
    let layers = u.int_in_range(0usize..=6)?;
    let Ok(built) = footprint_layers(&world, &clf, &fp, layers, value(u, 0.02, 0.5)?, settings)
    else {
        return Ok(());
    };
    let model = Rover::new(RoverParams {
        a_m: clf.params().a_m,
        omega_m: value(u, 0.1, 3.0)?,
    });
    let Ok(model) = model else {
        return Ok(());
    };
    let mut settings = FilterSettings::default();
    settings.timing = timing(u)?;
    if let Ok(mut f) = FootprintFilter::new(model, fp, built, settings) {
        let x = SVector::<f64, 4>::from(values::<4>(u, -1.0, 4.0)?);
        let _ = f.step(0.0, &x, &SVector::from(values::<2>(u, -1.0, 1.0)?));
        let _ = f.h_max(&x);
    }
    Ok(())
}

fn map_pieces(u: &mut Unstructured) -> Result<()> {
    let (w, h) = (u.int_in_range(0usize..=48)?, u.int_in_range(0usize..=48)?);
    let len = if u.arbitrary()? {
        w * h
    } else {
        u.int_in_range(0usize..=64)?
    };
    let cells = (0..len)
        .map(|_| Ok([Cell::Free, Cell::Occupied, Cell::Unknown][u.choose_index(3)?]))
        .collect::<Result<Vec<_>>>()?;
    let Ok(grid) = OccupancyGrid::new(w, h, value(u, 0.01, 0.2)?, values(u, -2.0, 2.0)?, cells)
    else {
        return Ok(());
    };
    let unknown = u.arbitrary()?;
    let p = Vector2::from(values::<2>(u, -2.0, 4.0)?);
    let _ = grid.clearance(&p, value(u, 0.0, 2.0)?, unknown);
    if let Ok(field) = DistanceField::new(&grid, unknown) {
        let _ = field.at(&p);
    }
    let lidar = LidarSettings {
        beams: u.int_in_range(0usize..=64)?,
        fov: value(u, 0.0, 7.0)?,
        max_range: value(u, 0.0, 5.0)?,
        range_std: value(u, 0.0, 0.05)?,
        rate_hz: value(u, 1.0, 40.0)?,
    };
    if let Ok(mut lidar) = Lidar::new(lidar) {
        let people = [Disk {
            centre: p,
            radius: value(u, 0.0, 0.5)?,
        }];
        let mut noise = || 0.5;
        let ranges = lidar.scan(
            &grid,
            unknown,
            &p,
            value(u, -4.0, 4.0)?,
            &people,
            &mut noise,
        );
        assert!(ranges.iter().all(|r| !r.is_nan()), "a NaN range");
    }
    let Ok(clf) = RoverClf::new(RoverClfParams::default()) else {
        return Ok(());
    };
    let settings = MapSettings {
        unknown_is_obstacle: unknown,
        spacing_cells: u.int_in_range(0usize..=6)?,
        ..MapSettings::default()
    };
    let radius = value(u, 0.0, 0.3)?;
    let _ = lbcbf_map::margin_map(&grid, &clf, radius, &settings, margin(u)?);
    let _ = lbcbf_map::free_world(&grid, radius, unknown);
    if let Ok(window) = RollingWindow::new(
        grid,
        &clf,
        radius,
        value(u, 0.0, 3.0)?,
        settings,
        margin(u)?,
    ) {
        let _ = window.at(&clf, &Vector2::from(values::<2>(u, -2.0, 4.0)?));
    }
    Ok(())
}

fn margin_map_alone(u: &mut Unstructured) -> Result<()> {
    let Ok(clf) = RoverClf::new(RoverClfParams::default()) else {
        return Ok(());
    };
    if let Some(world) = world(u)? {
        let _ = MarginMap::build(&world, &clf, value(u, 0.02, 1.0)?, margin(u)?);
    }
    Ok(())
}

fuzz_target!(|data: &[u8]| {
    let mut u = Unstructured::new(data);
    let _ = match u.int_in_range(0u8..=4) {
        Ok(0) => rover(&mut u),
        Ok(1) => multirotor(&mut u),
        Ok(2) => small_pieces(&mut u),
        Ok(3) => map_pieces(&mut u),
        Ok(_) => margin_map_alone(&mut u),
        Err(_) => Ok(()),
    };
});
