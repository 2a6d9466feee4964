//! A user's own model, defined outside the workspace crates, taken end to end
//! through the public API: model -> LQR CLF -> world -> FilterBuilder (which
//! builds the margin map from the filter's own CLF) -> a short closed loop
//! that prints min h.
//!
//! Run: `cargo run --example custom_model`

use lbcbf::dynamics::matrix_from_rows;
use lbcbf::prelude::*;
use nalgebra::{SMatrix, SVector, Vector2, Vector4};

/// A planar double integrator: x = [px, py, vx, vy], u = [ax, ay] in [-1, 1]^2.
struct DoubleIntegrator {
    u: InputPolytope<2>,
    e: Embedding,
}

impl ControlAffine<4, 2> for DoubleIntegrator {
    fn name(&self) -> &'static str {
        "double-integrator"
    }
    fn drift<T: Real>(&self, x: &SVector<T, 4>) -> SVector<T, 4> {
        let z = T::from_f64(0.0);
        Vector4::new(x[2], x[3], z, z)
    }
    fn input_matrix<T: Real>(&self, _x: &SVector<T, 4>) -> SMatrix<T, 4, 2> {
        let (z, o) = (T::from_f64(0.0), T::from_f64(1.0));
        matrix_from_rows([[z, z], [z, z], [o, z], [z, o]])
    }
    fn input_set(&self) -> &InputPolytope<2> {
        &self.u
    }
    fn equilibrium_input(&self) -> SVector<f64, 2> {
        Vector2::zeros()
    }
    fn embedding(&self) -> &Embedding {
        &self.e
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = DoubleIntegrator {
        u: InputPolytope::new_box(Vector2::repeat(-1.0), Vector2::repeat(1.0))?,
        e: Embedding::new(4, &[0, 1])?,
    };
    let (clf, _) = QuadraticClf::from_lqr(
        &model,
        &SMatrix::identity(),
        &SMatrix::identity(),
        &Default::default(),
    )?;
    let world = World::builder([0.0, 0.0], [6.0, 6.0])
        .obstacle(Obstacle::ball([3.0, 3.0], 0.7))
        .robot_radius(0.2)
        .build()?;
    let mut filter = FilterBuilder::new(model, clf)
        .spacing(0.1)
        .b(2.0)
        .gamma(2.0)
        .build(&world)?;

    // full thrust straight at the obstacle; explicit Euler at 1 kHz
    let (mut x, dt) = (Vector4::new(0.8, 0.8, 0.0, 0.0), 1e-3);
    let (mut min_h, mut min_clearance) = (f64::INFINITY, f64::INFINITY);
    for k in 0..8000 {
        let out = filter.step(k as f64 * dt, &x, &Vector2::new(1.0, 1.0))?;
        min_h = min_h.min(out.h_max.unwrap_or(out.h_active));
        min_clearance = min_clearance.min(world.clearance(&Vector2::new(x[0], x[1])));
        x += filter.model().dynamics(&x, &out.u) * dt;
    }
    println!(
        "min h = {min_h:.3e}, min clearance = {min_clearance:.3} m, final position ({:.2}, {:.2})",
        x[0], x[1]
    );
    assert!(min_clearance > 0.0, "collision");
    Ok(())
}
