//! The general CBF-QP path with `clarabel` (any `m`, any polytope `U`).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use lbcbf_dynamics::InputPolytope;
use nalgebra::SVector;

use crate::qp_exact::QpSolution;

/// Solves `min ||u - u_ref||^2` (or the LP `max c . u` with `linear`) over
/// `U` plus an optional row `a . u <= b` with clarabel; `None` unless
/// clarabel reports solved.
fn clarabel_solve<const M: usize>(
    u_set: &InputPolytope<M>,
    u_ref: &SVector<f64, M>,
    extra: Option<(SVector<f64, M>, f64)>,
    linear: Option<&SVector<f64, M>>,
) -> Option<(SVector<f64, M>, f64)> {
    let mut rows: Vec<Vec<f64>> = u_set
        .normals()
        .iter()
        .map(|a| a.iter().copied().collect())
        .collect();
    let mut b: Vec<f64> = u_set.offsets().to_vec();
    if let Some((a, off)) = extra {
        rows.push(a.iter().copied().collect());
        b.push(off);
    }
    let a = CscMatrix::from(&rows);
    let (p, q): (CscMatrix<f64>, Vec<f64>) = match linear {
        Some(c) => (CscMatrix::zeros((M, M)), c.iter().map(|v| -v).collect()),
        None => (CscMatrix::identity(M), u_ref.iter().map(|v| -v).collect()),
    };
    let settings = DefaultSettings {
        verbose: false,
        tol_gap_abs: 1e-13,
        tol_gap_rel: 1e-13,
        tol_feas: 1e-13,
        tol_ktratio: 1e-10,
        ..DefaultSettings::default()
    };
    let cones = [NonnegativeConeT(b.len())];
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).ok()?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Some((
            SVector::from_iterator(solver.solution.x.iter().copied()),
            solver.solution.obj_val,
        )),
        _ => None,
    }
}

/// The CBF-QP `min ||u - u_ref||^2` s.t. `c . u >= d`, `u in U` by clarabel,
/// with the same fallback as [`crate::ExactQp::solve_cbf`]: when infeasible,
/// the input maximising `c . u`, closest to `u_ref`. Allocates (it builds
/// clarabel's matrices): the general path and the exact solver's test
/// oracle, not the hot path.
pub fn solve_cbf_clarabel<const M: usize>(
    u_set: &InputPolytope<M>,
    u_ref: &SVector<f64, M>,
    c: &SVector<f64, M>,
    d: f64,
) -> QpSolution<M> {
    if let Some((u, _)) = clarabel_solve(u_set, u_ref, Some((-c, -d)), None) {
        return QpSolution { u, feasible: true };
    }
    let cmax = clarabel_solve(u_set, u_ref, None, Some(c))
        .map(|(_, obj)| -obj)
        .unwrap_or(f64::NEG_INFINITY);
    let cmin = clarabel_solve(u_set, u_ref, None, Some(&-c))
        .map(|(_, obj)| obj)
        .unwrap_or(f64::INFINITY);
    // the same near-maximiser face as the exact solver (a relative width of
    // 1e-9 of the spread), widened by clarabel's accuracy
    let relax = cmax - 1e-9 * (cmax - cmin) - 1e-10 * (1.0 + cmax.abs());
    let u = clarabel_solve(u_set, u_ref, Some((-c, -relax)), None)
        .or_else(|| clarabel_solve(u_set, u_ref, None, None))
        .map(|(u, _)| u)
        .unwrap_or(*u_ref);
    QpSolution { u, feasible: false }
}
