//! The bucketed clearance against measuring every obstacle (parry).

use lbcbf_geometry::{Boundary, ClearanceIndex, Obstacle, World};
use nalgebra::Vector2;
use rand::{RngExt, SeedableRng};

/// Seeded worlds of balls, boxes and polygons, under
/// every boundary kind: at points inside and outside the
/// bounds, the index's clearance is the brute-force one for any bucket size.
#[test]
fn bucketed_clearance_equals_measuring_every_obstacle() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut checked = 0;
    for (case, boundary) in [Boundary::Open, Boundary::Walls, Boundary::WallsX]
        .into_iter()
        .cycle()
        .take(9)
        .enumerate()
    {
        let mut obstacles = Vec::new();
        for k in 0..(5 + 10 * case) {
            let c = [rng.random_range(0.5..3.5), rng.random_range(0.5..2.5)];
            obstacles.push(match k % 3 {
                0 => Obstacle::ball(c, rng.random_range(0.02..0.4)),
                1 => Obstacle::rectangle(
                    c,
                    [rng.random_range(0.05..0.8), rng.random_range(0.05..0.8)],
                ),
                _ => Obstacle::polygon(vec![
                    [c[0], c[1]],
                    [c[0] + 0.3, c[1] + 0.05],
                    [c[0] + 0.1, c[1] + 0.4],
                ]),
            });
        }
        let world = World::builder([0.0, 0.0], [4.0, 3.0])
            .obstacles(obstacles)
            .robot_radius(0.0)
            .boundary(boundary)
            .build()
            .unwrap();
        let index = ClearanceIndex::new(&world, [0.05, 0.3, 2.0][case % 3]);
        for _ in 0..400 {
            let p = Vector2::new(rng.random_range(-2.0..6.0), rng.random_range(-2.0..5.0));
            let (fast, full) = (index.clearance(&p), world.clearance(&p));
            assert!(
                (fast - full).abs() <= 1e-12 * (1.0 + full.abs()) || fast == full,
                "case {case}, {p:?}: {fast} vs {full}"
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 3600);
}
