//! `cargo xtask certify`: the region-of-attraction certificate of a CLF.

use std::time::Instant;

use lbcbf::dynamics::{CartPole, ControlAffine, PlanarMultirotor, Rover, RoverParams};
use lbcbf::lyapunov::{
    CareSettings, Certificate, QuadraticClf, RoaSettings, RoverClf, RoverClfParams, certify_box,
    certify_quadratic, falsify_quadratic,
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
            boxes,
            max_upper_bound,
            elapsed,
            ..
        } if b.is_infinite() => format!(
            "CERTIFIED on the box ({boxes} boxes, max upper bound {max_upper_bound:.3e}, {elapsed:.2} s)"
        ),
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

/// Certifies the largest level it can; returns the row of the table it
/// prints (certified b, falsified b, ratio, boxes, time of the last level,
/// total time), an error when no level certifies.
fn run_model<S, const N: usize, const M: usize>(
    model: &S,
    args: &Args,
) -> Result<Vec<String>, String>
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
    // the falsifier from three seeds: the smallest violating level found
    let falsified = (1..=3)
        .filter_map(|seed| falsify_quadratic(model, &clf, 1e4, 20000, seed).map(|(_, v)| v))
        .min_by(f64::total_cmp);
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
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    let certify = |b: f64| {
        bar.set_message(format!("branch and bound at b = {b:.4}"));
        let c = certify_quadratic(model, &clf, &care, b, &settings).map_err(|e| e.to_string());
        if let Ok(c) = &c {
            bar.suspend(|| println!("{}", report(c)));
        }
        c
    };
    let cert = match (args.b, falsified) {
        (Some(b), _) => Some(certify(b)?),
        (None, None) => None,
        // the largest of 0.8, 0.9, 0.95, 0.98 x the falsified level that
        // certifies, in increasing order, within about 5 minutes in total
        (None, Some(f)) => {
            let mut best = None;
            let mut last = 0.0;
            for frac in [0.8, 0.9, 0.95, 0.98] {
                if t0.elapsed().as_secs_f64() + 2.0 * last > 300.0 {
                    break;
                }
                let t = Instant::now();
                let c = certify(frac * f)?;
                last = t.elapsed().as_secs_f64();
                if !matches!(c, Certificate::Certified { .. }) {
                    break;
                }
                best = Some(c);
            }
            best
        }
    };
    bar.finish_and_clear();
    println!();
    println!(
        "| model | weights | certified b | falsified b | ratio | boxes | time of the last level [s] | total [s] |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let weights = format!("Q = {} I, R = {} I", args.q_scale, args.r_scale);
    let fals = falsified.map_or("none below 1e4".to_string(), |f| format!("{f:.4}"));
    let total = t0.elapsed().as_secs_f64();
    let row = match &cert {
        Some(Certificate::Certified {
            b, boxes, elapsed, ..
        }) => vec![
            format!("{b:.4}"),
            fals,
            falsified.map_or("-".to_string(), |f| format!("{:.3}", b / f)),
            boxes.to_string(),
            format!("{elapsed:.1}"),
            format!("{total:.1}"),
        ],
        _ => vec![
            "none".into(),
            fals,
            "-".into(),
            "-".into(),
            "-".into(),
            format!("{total:.1}"),
        ],
    };
    println!("| {} | {weights} | {} |", model.name(), row.join(" | "));
    println!("total {total:.2} s");
    match cert {
        Some(Certificate::Certified { .. }) => Ok(row),
        other => Err(format!("no level certified: {other:?}")),
    }
}

/// The rover's CLF (26): an analytic argument for all states, and the
/// interval certificate on bounded boxes away from `v = 0`.
fn run_rover(args: &Args) -> Result<(), String> {
    let t0 = Instant::now();
    println!(
        "rover CLF (26): analytically, with w = z . e_theta, for v != 0\n  \
         min_u Vdot = v w - a_m |(|v|/a_m) w + mu_v v| - omega_m |beta|\n  \
         <= |v| (sgn(v) w - sgn(v) (w + a_m mu_v sgn(v))) = -a_m mu_v |v| <= 0,\n  \
         and at v = 0 it is -omega_m mu_theta |sin theta| <= 0: every state is in D (b = inf).\n  \
         The interval branch and bound checks it on bounded boxes with |v| >= v_min \
         (at v = 0, sin theta = 0 min_u Vdot = 0 and no interval bound can prove <= 0)."
    );
    let settings = RoaSettings {
        time_budget: args.budget,
        ..Default::default()
    };
    let cases = [
        (
            "simulation (a_m = 1, omega_m = 1)",
            RoverParams::SIMULATION,
            5.0,
            0.05,
            2.0,
        ),
        (
            "hardware (a_m = 0.18, omega_m = 1.4), V <= 0.1",
            RoverParams::HARDWARE,
            0.45,
            0.02,
            0.45,
        ),
    ];
    for (label, params, p_max, v_min, v_max) in cases {
        let model = Rover::new(params).map_err(|e| e.to_string())?;
        let clf = RoverClf::new(RoverClfParams {
            a_m: params.a_m,
            ..Default::default()
        })
        .map_err(|e| e.to_string())?;
        let pi = std::f64::consts::PI;
        for (v_lo, v_hi) in [(v_min, v_max), (-v_max, -v_min)] {
            let cert = certify_box(
                &model,
                &clf,
                [-p_max, -p_max, v_lo, -pi],
                [p_max, p_max, v_hi, pi],
                &settings,
            )
            .map_err(|e| e.to_string())?;
            println!(
                "{label}: |px|, |py| <= {p_max}, v in [{v_lo}, {v_hi}], theta in [-pi, pi]: {}",
                report(&cert)
            );
            if !matches!(cert, Certificate::Certified { .. }) {
                return Err(format!("{label}: the box is not certified"));
            }
        }
    }
    println!("total {:.2} s", t0.elapsed().as_secs_f64());
    Ok(())
}

/// Runs the certificate for `args.model`.
pub fn run(args: &Args) -> Result<(), String> {
    match args.model.as_str() {
        "rover" => run_rover(args),
        _ => quadratic(args).map(|_| ()),
    }
}

/// A quadratic CLF's certificate: its table row ([`run_model`]).
pub fn quadratic(args: &Args) -> Result<Vec<String>, String> {
    match args.model.as_str() {
        "multirotor" => run_model(
            &PlanarMultirotor::new(Default::default()).map_err(|e| e.to_string())?,
            args,
        ),
        "cartpole" => run_model(
            &CartPole::new(Default::default()).map_err(|e| e.to_string())?,
            args,
        ),
        other => Err(format!(
            "unknown model `{other}` (multirotor, cartpole, rover)"
        )),
    }
}
