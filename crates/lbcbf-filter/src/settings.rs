//! Settings of the switching filter, with documented and validated defaults.

use crate::alpha::{ExtendedClassK, LinearAlpha};
use crate::error::FilterError;
use crate::qp_exact::ExactQpSettings;
use crate::timing::TimingSettings;
use lbcbf_validate::{Validate, non_negative};

/// How the active CBF index `j` is chosen at a switching instant.
///
/// Safety (Theorem 1) needs only that the *active* `h_j` stays `>= 0`
/// between switches and that a switch moves to an index whose
/// `h_i(x) >= 0`: then `h(x) = max_q h_q(x) >= h_j(x) >= 0` throughout. Every
/// rule here switches only to such an index (the best index has
/// `h_best = h(x) >= h_j(x) >= 0`), so each keeps `x` in `C`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Selection {
    /// The paper's (10): `j = S(argmax_q h_q(x))` (ties: smallest grid index).
    MaxH,
    /// Keep the active `j` while `h_j(x) >= 0` and the best index beats it by
    /// less than `eta >= 0`; otherwise switch to the best. Fewer switches
    /// (less chattering), same guarantee.
    Hysteresis {
        /// The switching threshold `eta >= 0`.
        eta: f64,
    },
    /// Among the indices with `h_i(x) >= 0` in a `(2 window + 1)^2` block of
    /// grid points around the best one (and the active one), the one whose
    /// QP solution is closest to `u_ref`.
    LeastIntervention {
        /// Half-width of the candidate block, in grid points. Default `2`.
        window: usize,
    },
}

/// Which QP solver the filter uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QpBackend {
    /// The exact allocation-free solver ([`crate::ExactQp`], `m <= 3`).
    Exact,
    /// clarabel (any `m`; allocates every step).
    Clarabel,
}

/// What the filter applies when no input meets the CBF condition (the QP
/// is infeasible: numerically at the boundary of `C`, or `h_j < 0` after
/// a map or scan update put the state outside `C`). The output's status
/// is [`crate::FilterStatus::Fallback`] and it carries no guarantee either
/// way.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Fallback {
    /// Maximise `hdot_j` over `U`, closest to `u_ref` among ties; in
    /// sampled data, the input among that one and the vertices of `U`
    /// whose held trajectory keeps `min h_j` largest. The paper's: it
    /// steers back into the active set, which outside `C` may cross what
    /// lies between the state and `q_j`.
    #[default]
    Ascent,
    /// The model's braking input
    /// ([`lbcbf_dynamics::ControlAffine::braking_input`]; a model without
    /// one is refused at construction). For the rover under its CLF with
    /// the model's `a_m`, braking at `a_m` without turning keeps the braking
    /// point and the heading fixed while `v^2` falls, so no `h_q` decreases
    /// (in continuous time; the last period's `|a| = |v| / T < a_m` moves
    /// the braking point by less than `a_m T^2 / 2`): a state that an
    /// update put outside `C` gets no farther out, and the robot comes to
    /// rest (passive safety: around obstacles that move, any contact is
    /// theirs, with the robot at rest).
    Brake,
}

/// Settings of [`crate::SwitchingFilter`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterSettings<A: ExtendedClassK = LinearAlpha> {
    /// The class-`K_inf` function of `hdot + alpha(h) >= 0` (7). Default
    /// `LinearAlpha { gamma: 1 }`; the paper's `gamma` per scenario is 10
    /// (multirotor), 2 (cart-pole), 1.5 (rover), 1 (rover hardware).
    pub alpha: A,
    /// The CBF switching interval `delta_t >= 0` \[s\] (10): `j` is re-chosen
    /// at `t = k delta_t`; `0` re-chooses at every call (the naive (14)).
    /// Default `0`.
    pub delta_t: f64,
    /// The selection rule. Default [`Selection::MaxH`].
    pub selection: Selection,
    /// The QP solver. Default [`QpBackend::Exact`].
    pub backend: QpBackend,
    /// Tolerances of the exact solver.
    pub qp: ExactQpSettings,
    /// The controller's timing (hold period, command delay, actuator lag).
    /// Default [`TimingSettings::CONTINUOUS`]: the paper's continuous-time
    /// filter.
    pub timing: TimingSettings,
    /// A bound `v_o >= 0` \[m/s\] on how fast the obstacles move between
    /// map updates (`0`: static between updates, the paper's setting).
    /// With `v_o > 0` the filter keeps the time-varying CBFs
    /// `h_q(x, t) = W(q) - L v_o (t - t_map) - V(x - E q)` nonnegative, with
    /// `L` = [`lbcbf_grid::MarginMap::w_lipschitz`] and `t_map` the time the
    /// map's obstacles were observed
    /// ([`crate::SwitchingFilter::set_map_time`]): each is a lower bound of
    /// the true margin, so the true `h_q` stays `>= 0` between updates and a
    /// new map never lowers `h` below them. Default `0`.
    pub obstacle_speed: f64,
    /// The longest interval `T_m` \[s\] the caller promises between two map
    /// times ([`crate::SwitchingFilter::set_map_time`]; `0`: none promised).
    /// With [`FilterSettings::obstacle_speed`] `> 0` the filter uses the
    /// larger of it and the longest interval seen for the standing row
    /// (`h_s = W(q) - L v_o (T_m + tau + H) - V(x - E q)`); before the
    /// second map time only a promise gives it. A preference only: neither
    /// the certified row nor the braking look-ahead (whose margins fall at
    /// `L v_o` over its whole horizon) relies on it. Default `0`.
    pub map_interval: f64,
    /// What the filter applies when no input meets the condition. Default
    /// [`Fallback::Ascent`] (the paper's).
    pub fallback: Fallback,
    /// How far outside `C` a first step (after construction or
    /// [`crate::SwitchingFilter::reset`]) may start, `>= 0`, in units of
    /// `h`: a start with `-recovery_depth <= h(x) < 0` is stepped, not
    /// refused, with `guaranteed: false` on that step. Outside `C` the
    /// condition `hdot >= -alpha(h)` asks `h` to rise (`alpha(h) < 0`), so
    /// a state that a stop left just outside `C` is brought back rather
    /// than held there for good. Default `0`: a first step outside `C` is
    /// [`crate::FilterError::StartOutsideSafeSet`].
    pub recovery_depth: f64,
}

impl Default for FilterSettings<LinearAlpha> {
    fn default() -> Self {
        Self {
            alpha: LinearAlpha { gamma: 1.0 },
            delta_t: 0.0,
            selection: Selection::MaxH,
            backend: QpBackend::Exact,
            qp: ExactQpSettings::default(),
            timing: TimingSettings::CONTINUOUS,
            obstacle_speed: 0.0,
            map_interval: 0.0,
            fallback: Fallback::Ascent,
            recovery_depth: 0.0,
        }
    }
}

impl<A: ExtendedClassK> Validate for FilterSettings<A> {
    type Error = FilterError;

    /// Checks every field against its documented range.
    fn validate(&self) -> Result<(), FilterError> {
        self.alpha.validate()?;
        self.qp.validate()?;
        self.timing.validate()?;
        non_negative("delta_t", self.delta_t)?;
        non_negative("obstacle_speed", self.obstacle_speed)?;
        non_negative("map_interval", self.map_interval)?;
        non_negative("recovery_depth", self.recovery_depth)?;
        if let Selection::Hysteresis { eta } = self.selection {
            non_negative("eta", eta)?;
        }
        Ok(())
    }
}
