//! One filter step, in its phases: the checks, the effect state (and the
//! map swap), the selection at the switching instants, the sampled output,
//! the refusals and the commit.

use super::SwitchingFilter;
use super::rows::HeldRows;
use crate::ExtendedClassK;
use crate::Fallback;
use crate::FilterError;
use crate::FilterOutput;
use crate::FilterStatus;
use lbcbf_dynamics::ControlAffine;
use lbcbf_lyapunov::Clf;
use lbcbf_validate::finite_entries;
use nalgebra::SVector;

/// The effect phase's result ([`SwitchingFilter::effect`]).
struct Effect<const N: usize, const M: usize> {
    /// The current map's time (the step's `t` at the first step).
    t_map: f64,
    /// The effect state.
    x: SVector<f64, N>,
    /// The input applied at the effect instant.
    u_applied: SVector<f64, M>,
}

impl<S, C, A, const N: usize, const M: usize> SwitchingFilter<S, C, N, M, A>
where
    S: ControlAffine<N, M>,
    C: Clf<N>,
    A: ExtendedClassK,
{
    /// [`SwitchingFilter::step`] for state and reference given as slices
    /// (e.g. from a message): wrong lengths are a
    /// [`FilterError::DimensionMismatch`].
    pub fn step_slice(
        &mut self,
        t: f64,
        x: &[f64],
        u_ref: &[f64],
    ) -> Result<FilterOutput<M>, FilterError> {
        if x.len() != N {
            return Err(FilterError::DimensionMismatch {
                what: "state",
                expected: N,
                got: x.len(),
            });
        }
        if u_ref.len() != M {
            return Err(FilterError::DimensionMismatch {
                what: "reference",
                expected: M,
                got: u_ref.len(),
            });
        }
        self.step(
            t,
            &SVector::from_column_slice(x),
            &SVector::from_column_slice(u_ref),
        )
    }

    /// One filter step at time `t` for the state `x` and the reference
    /// `u_ref`. Errors (state unchanged): non-finite input, `t` earlier than
    /// the previous call, a first call outside `C`.
    ///
    /// ```
    /// use lbcbf_dynamics::{Rover, RoverParams};
    /// use lbcbf_filter::{FilterSettings, LinearAlpha, SwitchingFilter};
    /// use lbcbf_geometry::{Boundary, Obstacle, World};
    /// use lbcbf_grid::{MarginMap, MarginSettings};
    /// use lbcbf_lyapunov::{RoverClf, RoverClfParams};
    /// use nalgebra::{Vector2, Vector4};
    /// let world = World::new([0.0, 0.0], [3.0, 3.0], vec![Obstacle::ball([1.5, 1.5], 0.25)],
    ///                        0.25, None, None, Boundary::Walls).unwrap();
    /// let clf = RoverClf::new(RoverClfParams { a_m: 0.18, ..Default::default() }).unwrap();
    /// let map = MarginMap::build(&world, &clf, 0.05, MarginSettings { b: 0.1, ..Default::default() }).unwrap();
    /// let rover = Rover::new(RoverParams::HARDWARE).unwrap();
    /// let settings = FilterSettings { alpha: LinearAlpha { gamma: 1.0 }, delta_t: 0.01, ..Default::default() };
    /// let mut filter = SwitchingFilter::new(rover, clf, map, settings).unwrap();
    /// // heading straight at the obstacle at full speed: the filter brakes
    /// let x = Vector4::new(0.7, 1.5, 0.15, 0.0);
    /// let out = filter.step(0.0, &x, &Vector2::new(0.18, 0.0)).unwrap();
    /// assert!(out.u[0] < 0.18);
    /// assert!(out.h_active >= 0.0);
    /// ```
    pub fn step(
        &mut self,
        t: f64,
        x: &SVector<f64, N>,
        u_ref: &SVector<f64, M>,
    ) -> Result<FilterOutput<M>, FilterError> {
        let sampled = self.check_call(t, x, u_ref)?;
        let effect = self.effect(t, x, sampled)?;
        let x = &effect.x;
        // the clock: t = k delta_t up to rounding of k delta_t
        let reselect = self.active.is_none()
            || self.settings.delta_t == 0.0
            || t + 1e-9 * self.settings.delta_t >= self.next_switch;
        let (j, best) = if reselect {
            let best = self.pair.argmax_index(x, self.active)?;
            (self.select_from(x, u_ref, best), Some(best))
        } else {
            (self.active.unwrap_or_default(), None)
        };
        let mut out = if sampled {
            self.sampled_output(x, j, u_ref, &effect.u_applied)
        } else {
            self.solve_for(x, u_ref, j)
        };
        if out.status == FilterStatus::Fallback && self.settings.fallback == Fallback::Brake {
            // checked at construction: the model has a braking input
            let hold = if sampled {
                self.settings.timing.period
            } else {
                self.settings.delta_t
            };
            if let Some(u) = self.model.braking_input(x, hold) {
                out.u = u;
            }
        }
        out.h_max = best.map(|k| {
            if k == j {
                out.h_active
            } else {
                self.h_of(x, k)
            }
        });
        self.refuse(&mut out)?;
        self.commit(t, effect.t_map, j, reselect, sampled, &mut out)?;
        Ok(out)
    }

    /// The call's checks (finite values, time not going back, a sampled
    /// time within range); whether the timing is sampled.
    fn check_call(
        &self,
        t: f64,
        x: &SVector<f64, N>,
        u_ref: &SVector<f64, M>,
    ) -> Result<bool, FilterError> {
        finite_entries("time", &[t])?;
        finite_entries("state", x.as_slice())?;
        finite_entries("reference", u_ref.as_slice())?;
        if let Some(prev) = self.last_t
            && t < prev
        {
            return Err(FilterError::TimeWentBackwards { t, previous: prev });
        }
        let sampled = self.settings.timing.is_sampled();
        if sampled {
            let max = 1e-3 * self.settings.timing.period / f64::EPSILON;
            if t.abs() > max {
                return Err(FilterError::TimeOutOfRange { t, max });
            }
        }
        Ok(sampled)
    }

    /// The effect phase: the obstacles' drop since the map (`w_drop`), the
    /// effect state (with a delay, the state predicted at `t + delay`:
    /// the condition is imposed where the command takes effect; the
    /// actuator model moves to `t` whatever the outcome of this call, as
    /// time has passed) and the input applied there, and an offered map
    /// swapped in when the effect state lies in its `C`.
    fn effect(
        &mut self,
        t: f64,
        x: &SVector<f64, N>,
        sampled: bool,
    ) -> Result<Effect<N, M>, FilterError> {
        let t_map = self.map_time.unwrap_or(t);
        let t_eff = if sampled {
            t + self.settings.timing.delay
        } else {
            t
        };
        let age = (t_eff - t_map).max(0.0);
        self.w_drop = self.w_rate * age;
        let (x_eff, u_applied) = if sampled {
            self.predictor.advance_to(t);
            // checked before anything is committed: the push at the
            // commit fits
            self.predictor.check_room()?;
            self.predictor.predict(&self.model, t, x)
        } else {
            (*x, SVector::zeros())
        };
        if self.offered.is_some() {
            self.try_swap(&x_eff, &u_applied, age)?;
        }
        Ok(Effect {
            t_map,
            x: x_eff,
            u_applied,
        })
    }

    /// The sampled output at the effect state `x` for index `j`: the
    /// preferred held row, the loosest when the preferred is infeasible,
    /// the slew limit, then the fallbacks in order (the braking box, the
    /// ascent over the hold), and the braking look-ahead.
    fn sampled_output(
        &mut self,
        x: &SVector<f64, N>,
        j: usize,
        u_ref: &SVector<f64, M>,
        u_applied: &SVector<f64, M>,
    ) -> FilterOutput<M> {
        let HeldRows {
            preferred,
            loosest,
            nu,
            certifiable,
        } = self.held_rows(x, j, u_applied);
        let mut out = self.output_of(u_ref, j, &preferred);
        let mut row = preferred;
        if out.status == FilterStatus::Fallback && loosest.d < preferred.d {
            out = self.output_of(u_ref, j, &loosest);
            row = loosest;
        }
        self.slew_limit(&mut out, u_ref, &row);
        if out.status == FilterStatus::Fallback
            && let Some(braked) = self.braking_box(x, j, u_ref)
        {
            out = braked;
        }
        if out.status == FilterStatus::Fallback && self.settings.fallback == Fallback::Ascent {
            self.hold_fallback(&mut out, x, j, u_applied);
        }
        if self.settings.timing.lookahead > 0.0 {
            let margin = nu * self.settings.timing.period;
            out.guaranteed &= self.braking_lookahead(&mut out, x, j, u_applied, &row, margin);
        }
        out.nu = nu;
        out.guaranteed &= certifiable;
        out
    }

    /// The refusals: a start outside `C` deeper than `recovery_depth` (a
    /// shallower one is taken, unguaranteed, and the step brings `h` back
    /// up), a start inside `C` that no input can keep there (the delay and
    /// the lag have committed too much: never run unguaranteed), a
    /// non-finite output.
    fn refuse(&self, out: &mut FilterOutput<M>) -> Result<(), FilterError> {
        let recovering = self.active.is_none() && out.h_max.is_some_and(|h| h < 0.0);
        if recovering {
            let h = out.h_max.unwrap_or(f64::NAN);
            if !(h >= -self.settings.recovery_depth) {
                return Err(FilterError::StartOutsideSafeSet { h });
            }
            out.guaranteed = false;
        }
        if self.active.is_none() && !recovering && !out.guaranteed {
            return Err(FilterError::StartNotViable { h: out.h_active });
        }
        if !(out.h_active.is_finite() && out.u.iter().all(|v| v.is_finite())) {
            return Err(FilterError::NonFiniteInput {
                h: out.h_active,
                u: out.u.iter().copied().collect(),
            });
        }
        Ok(())
    }

    /// The commit: the map time, the active index, the clock and the next
    /// switching instant, and the input sent (the delay's history).
    fn commit(
        &mut self,
        t: f64,
        t_map: f64,
        j: usize,
        reselect: bool,
        sampled: bool,
        out: &mut FilterOutput<M>,
    ) -> Result<(), FilterError> {
        out.switched = self.active.is_some_and(|a| a != j);
        self.map_time = Some(t_map);
        self.active = Some(j);
        self.last_t = Some(t);
        if reselect && self.settings.delta_t > 0.0 {
            let k = (t / self.settings.delta_t + 1e-9).floor();
            self.next_switch = (k + 1.0) * self.settings.delta_t;
        }
        if sampled {
            // room was checked in the effect phase
            self.predictor.push(t, out.u)?;
        }
        Ok(())
    }
}
