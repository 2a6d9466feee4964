//! The error type of this crate.

use lbcbf_dynamics::DynamicsError;
use lbcbf_grid::GridError;

/// Everything that can go wrong when building or stepping a filter.
///
/// Outcomes such as "the filter modified the input" or "the QP was
/// infeasible, the fallback was used" are **not** errors: they are
/// [`crate::FilterStatus`] values in the returned [`crate::FilterOutput`].
///
/// Panic policy: no public function of this crate panics on bad input; a
/// malformed argument is reported with one of these variants, carrying the
/// offending numbers. After an `Err` from `step` the filter's state is
/// unchanged.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FilterError {
    /// A state, reference or time has a non-finite entry.
    #[error(transparent)]
    NonFinite(#[from] lbcbf_validate::NonFinite),
    /// A slice has the wrong length.
    #[error("dimension mismatch for {what}: expected {expected}, got {got}")]
    DimensionMismatch {
        /// What was checked.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// `t` is earlier than the previous call's.
    #[error("time went backwards: {t} < previous {previous}")]
    TimeWentBackwards {
        /// The time given.
        t: f64,
        /// The previous call's time.
        previous: f64,
    },
    /// A time so large that the clock's rounding does not resolve the
    /// sampling period (`|t| eps > T / 1000`; for `T = 5 ms`, `|t|` beyond
    /// about 2e10 s): the delay and the hold cannot be timed.
    #[error("time {t} s: its rounding does not resolve the period (|t| must be at most {max} s)")]
    TimeOutOfRange {
        /// The time given.
        t: f64,
        /// The largest time that resolves the period.
        max: f64,
    },
    /// At the first call the state is outside the safe set `C`
    /// (`h(x) = max_q h_q(x) < 0`): Theorem 1's assumption 3 fails.
    #[error("start outside the safe set: h(x0) = {h}")]
    StartOutsideSafeSet {
        /// `h(x0)`.
        h: f64,
    },
    /// At the first call the state is inside `C`, but no input keeps it
    /// there: with a delay and a lag, the input already committed (applied
    /// until the first command acts, then lagging towards it) empties the
    /// margin before the new command can act, or no input in `U` meets
    /// even the loosest hold condition, or (with
    /// [`crate::TimingSettings::lookahead`]) braking after the hold does not
    /// keep `h >= 0` over the look-ahead. Refused rather than run with no
    /// guarantee; nothing is committed.
    #[error(
        "start not viable: h = {h} >= 0, but no input keeps h >= 0 over the hold (and the braking look-ahead, if on) once the delay and lag have acted"
    )]
    StartNotViable {
        /// `max_q h_q` at the effect instant.
        h: f64,
    },
    /// The active CBF or the input at the state is not finite (a finite
    /// state so far out, e.g. `|x| ~ 1e300`, that `V` or its gradient
    /// overflows): no input is returned and nothing is committed. A
    /// measurement fault for the caller to act on (the node stops).
    #[error("no finite input at this state: h = {h}, u = {u:?} (a state beyond the CLF's range)")]
    NonFiniteInput {
        /// The active CBF's value at the state.
        h: f64,
        /// The input the QP returned.
        u: Vec<f64>,
    },
    /// A settings field is out of its documented range.
    #[error(transparent)]
    InvalidSetting(#[from] lbcbf_validate::InvalidSetting),
    /// The exact solver handles at most three inputs.
    #[error("the exact QP solver handles m <= 3 inputs, got m = {m}")]
    TooManyInputs {
        /// The input dimension.
        m: usize,
    },
    /// [`crate::Fallback::Brake`] for a model without a braking input
    /// ([`lbcbf_dynamics::ControlAffine::braking_input`] is `None`).
    #[error("fallback = brake or timing.lookahead > 0, but the {model} model has no braking input")]
    NoBrakingInput {
        /// The model's name.
        model: &'static str,
    },
    /// The input set `U` is empty (no vertex).
    #[error("the input set U is empty")]
    EmptyInputSet,
    /// The margin map and the CLF do not fit together.
    #[error(transparent)]
    Grid(#[from] GridError),
    /// A model error.
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
}
