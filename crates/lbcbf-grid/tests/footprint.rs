//! The footprint cover: its disks hold the rectangle, and every state in a
//! heading layer's `C_q` places the whole footprint clear of the obstacles.

use lbcbf_geometry::{Boundary, Obstacle, World};
use lbcbf_grid::{CoverDisk, Footprint, GridError, MarginSettings, footprint_layers};
use lbcbf_lyapunov::{Clf, RoverClf, RoverClfParams};
use nalgebra::{Rotation2, Vector2, Vector4};

const SIZE: [f64; 2] = [0.508, 0.430];

/// The rectangle `SIZE` at pose `(p, theta)` against a ball: its signed
/// clearance (the exact oracle, independent of the cover).
fn rect_clearance(p: Vector2<f64>, theta: f64, c: Vector2<f64>, r: f64) -> f64 {
    let b = Rotation2::new(-theta) * (c - p);
    let q = Vector2::new(b.x.abs() - 0.5 * SIZE[0], b.y.abs() - 0.5 * SIZE[1]);
    q.sup(&Vector2::zeros()).norm() + q.x.max(q.y).min(0.0) - r
}

/// Points sampled on the rectangle lie in one of the cover's disks, for
/// 1 to 6 disks.
#[test]
fn the_rectangles_disks_hold_it() {
    for n in 1..=6 {
        let fp = Footprint::rectangle(SIZE[0], SIZE[1], n).unwrap();
        for i in 0..=50 {
            for j in 0..=50 {
                let p = Vector2::new(
                    SIZE[0] * (i as f64 / 50.0 - 0.5),
                    SIZE[1] * (j as f64 / 50.0 - 0.5),
                );
                assert!(
                    fp.disks()
                        .iter()
                        .any(|d| (p - Vector2::from(d.offset)).norm() <= d.radius + 1e-12),
                    "{n} disks miss {p:?}"
                );
            }
        }
        assert!(fp.circumradius() >= 0.5 * (SIZE[0].hypot(SIZE[1])) - 1e-12);
    }
}

#[test]
fn bad_covers_are_typed_errors() {
    assert!(matches!(
        Footprint::new(Vec::new()),
        Err(GridError::InvalidSetting(_))
    ));
    let bad = CoverDisk {
        offset: [0.0, f64::NAN],
        radius: 0.1,
    };
    assert!(matches!(
        Footprint::new(vec![bad]),
        Err(GridError::InvalidSetting(_))
    ));
    let bad = CoverDisk {
        offset: [0.0, 0.0],
        radius: -0.1,
    };
    assert!(matches!(
        Footprint::new(vec![bad]),
        Err(GridError::InvalidSetting(_))
    ));
    assert!(Footprint::rectangle(0.5, 0.4, 0).is_err());
    assert!(Footprint::rectangle(0.5, 0.4, 17).is_err());
    assert!(Footprint::rectangle(-0.5, 0.4, 2).is_err());
    let world = World::builder([0.0, 0.0], [2.0, 2.0]).build().unwrap();
    let clf = RoverClf::new(RoverClfParams::default()).unwrap();
    let fp = Footprint::rectangle(0.5, 0.4, 3).unwrap();
    for layers in [0, 65] {
        assert!(matches!(
            footprint_layers(&world, &clf, &fp, layers, 0.05, MarginSettings::default()),
            Err(GridError::InvalidSetting(_))
        ));
    }
}

/// Containment, the property the guarantee rests on: in seeded BARN-like
/// fields, states sampled in `C_q` of every layer (position within
/// `Vbar^{-1}(W)` of `q`, any speed, heading within the band, kept when
/// `V_k(x - E q) <= W_k(q)`) place the rectangle clear of every cylinder.
/// Also: the sampling reaches headings well away from the layer's target
/// (the band is used) and the cover beats the circumscribed disk (more
/// points kept).
#[test]
fn every_state_in_a_layers_set_keeps_the_rectangle_clear() {
    let mut r = lbcbf_testkit::rng(11);
    let (mut inside, mut wide) = (0usize, 0usize);
    for seed in 0..4u64 {
        let cylinders = lbcbf_testkit::barn_like_field(seed, 0.12);
        let world = World::builder([-0.5, -0.5], [3.5, 3.5])
            .obstacles(cylinders.iter().map(|c| Obstacle::ball(*c, 0.075)))
            .boundary(Boundary::Open)
            .build()
            .unwrap();
        let clf = RoverClf::new(RoverClfParams {
            a_m: 2.0,
            mu_v: 0.1,
            mu_theta: 0.05,
            ..Default::default()
        })
        .unwrap();
        let fp = Footprint::rectangle(SIZE[0], SIZE[1], 3).unwrap();
        let settings = MarginSettings {
            b: 10.0,
            ..Default::default()
        };
        let layers = footprint_layers(&world, &clf, &fp, 8, 0.05, settings).unwrap();
        let disk_world = World::builder([-0.5, -0.5], [3.5, 3.5])
            .obstacles(cylinders.iter().map(|c| Obstacle::ball(*c, 0.075)))
            .robot_radius(fp.circumradius())
            .boundary(Boundary::Open)
            .build()
            .unwrap();
        let disk = lbcbf_grid::MarginMap::build(&disk_world, &clf, 0.05, settings).unwrap();
        let kept: usize = layers.iter().map(|l| l.map.kept()).sum::<usize>() / layers.len();
        assert!(
            kept > disk.kept(),
            "footprint {kept} vs disk {} points",
            disk.kept()
        );
        for layer in &layers {
            let phi = layer.clf.position_bound().phi;
            for k in layer.map.kept_indices().into_iter().step_by(3) {
                let (q, w) = (layer.map.q(k), layer.map.w(k));
                for _ in 0..6 {
                    let u = |r: &mut _| lbcbf_testkit::uniform(r);
                    let rho = phi.inverse(w) * u(&mut r).sqrt();
                    let a = std::f64::consts::TAU * u(&mut r);
                    let dtheta = (2.0 * u(&mut r) - 1.0) * std::f64::consts::PI;
                    let v = (2.0 * u(&mut r) - 1.0) * (2.0 * w / 0.1).sqrt();
                    let p = q + rho * Vector2::new(a.cos(), a.sin());
                    let theta = layer.heading + dtheta;
                    let y = Vector4::new(p.x - q.x, p.y - q.y, v, theta);
                    if layer.clf.value(&y) > w {
                        continue;
                    }
                    inside += 1;
                    wide += usize::from(dtheta.abs() > 0.2);
                    for c in &cylinders {
                        let d = rect_clearance(p, theta, Vector2::from(*c), 0.075);
                        assert!(d > 0.0, "layer {}, q {q:?}, x {y:?}: {d}", layer.heading);
                    }
                }
            }
        }
    }
    assert!(inside > 5_000, "{inside} states in C");
    assert!(
        wide > 100,
        "{wide} states off the layer's heading by > 0.2 rad"
    );
}
