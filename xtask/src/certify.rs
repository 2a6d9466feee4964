//! `cargo xtask certify`: the region-of-attraction certificate of a CLF.

use std::time::Instant;

use lbcbf::dynamics::{CartPole, ControlAffine, PlanarMultirotor};
use lbcbf::lyapunov::{
    CareSettings, Certificate, QuadraticClf, RoaSettings, certify_quadratic, falsify_quadratic,
    largest_certified_b,
};
use nalgebra::SMatrix;

/// Options of `cargo xtask certify`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// `multirotor`, `cartpole` or `rover`.
    #[arg(long)]
    pub model: String,
    /// LQR state weight `Q = K I`.
    #[arg(long, default_value_t = 1.0)]
    pub q_scale: f64,
    /// LQR input weight `R = K I`.
    #[arg(long, default_value_t = 1.0)]
    pub r_scale: f64,
    /// Certify this level only (default: bisection up to the falsified level).
    #[arg(long)]
    pub b: Option<f64>,
    /// Time budget per branch-and-bound run \[s\].
    #[arg(long, default_value_t = 300.0)]
    pub budget: f64,
}

fn report(c: &Certificate) -> String {
    match c {
        Certificate::Certified {
            b,
            rho,
            boxes,
            max_upper_bound,
            elapsed,
        } => format!(
            "CERTIFIED b = {b:.6} (core rho = {rho:.3e}, {boxes} boxes, max upper bound {max_upper_bound:.3e}, {elapsed:.2} s)"
        ),
        Certificate::Counterexample { x, value, v } => {
            format!("COUNTEREXAMPLE at V = {v:.6}: min_u Vdot = {value:.3e} > 0 at x = {x:?}")
        }
        Certificate::Inconclusive {
            b,
            unresolved,
            boxes,
            elapsed,
        } => {
            format!(
                "INCONCLUSIVE at b = {b:.6}: {unresolved} boxes unresolved after {boxes} boxes, {elapsed:.2} s"
            )
        }
    }
}

fn run_model<S, const N: usize, const M: usize>(model: &S, args: &Args) -> Result<(), String>
where
    S: ControlAffine<N, M> + Sync,
{
    let t0 = Instant::now();
    let (clf, care) = QuadraticClf::from_lqr(
        model,
        &(SMatrix::<f64, N, N>::identity() * args.q_scale),
        &(SMatrix::<f64, M, M>::identity() * args.r_scale),
        &CareSettings::default(),
    )
    .map_err(|e| e.to_string())?;
    println!(
        "model {}: LQR Q = {} I, R = {} I, CARE residual {:.2e}",
        model.name(),
        args.q_scale,
        args.r_scale,
        care.residual
    );
    let falsified = falsify_quadratic(model, &clf, 1e4, 20000, 1).map(|(_, v)| v);
    match falsified {
        Some(v) => {
            println!("falsifier: min_u Vdot > 0 at V = {v:.6} (no certificate can exceed this)")
        }
        None => println!("falsifier: no violation found below V = 1e4"),
    }
    let settings = RoaSettings {
        time_budget: args.budget,
        ..Default::default()
    };
    let bar = indicatif::ProgressBar::new_spinner();
    bar.set_message("branch and bound");
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    let cert = match args.b {
        Some(b) => {
            Some(certify_quadratic(model, &clf, &care, b, &settings).map_err(|e| e.to_string())?)
        }
        None => {
            let hi = falsified.unwrap_or(1e4);
            largest_certified_b(model, &clf, &care, 0.05 * hi, hi, 0.02, &settings)
                .map_err(|e| e.to_string())?
        }
    };
    bar.finish_and_clear();
    match &cert {
        Some(c) => println!("{}", report(c)),
        None => println!("no level certified (the lowest level tried was inconclusive)"),
    }
    if let (Some(Certificate::Certified { b, .. }), Some(f)) = (&cert, falsified) {
        println!("ratio certified / falsified = {:.3}", b / f);
    }
    println!("total {:.2} s", t0.elapsed().as_secs_f64());
    Ok(())
}

/// Runs the certificate for `args.model`.
pub fn run(args: &Args) -> Result<(), String> {
    match args.model.as_str() {
        "multirotor" => run_model(&PlanarMultirotor::new(Default::default()).map_err(|e| e.to_string())?, args),
        "cartpole" => run_model(&CartPole::new(Default::default()).map_err(|e| e.to_string())?, args),
        "rover" => Err("rover: the hand-crafted CLF (26) is not quadratic (|v| makes it non-smooth at v = 0); \
                        its certificate over a bounded state box is not implemented yet"
            .to_string()),
        other => Err(format!("unknown model `{other}` (multirotor, cartpole, rover)")),
    }
}
