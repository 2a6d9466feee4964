//! One filter step: the checks, the map swap, the switching instants, the QP.

use super::*;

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
        let t_map = self.map_time.unwrap_or(t);
        let t_eff = if sampled {
            t + self.settings.timing.delay
        } else {
            t
        };
        let age = (t_eff - t_map).max(0.0);
        self.w_drop = self.w_rate * age;
        // with a delay, the condition is imposed where the command takes
        // effect: the predicted state at t + delay (the actuator model
        // moves to t whatever the outcome of this call: time has passed)
        let (x_eff, u_applied) = if sampled {
            self.predictor.advance_to(t);
            // checked before anything is committed: the push below fits
            self.predictor.check_room()?;
            self.predictor.predict(&self.model, t, x)
        } else {
            (*x, SVector::zeros())
        };
        let x = &x_eff;
        if self.offered.is_some() {
            self.try_swap(x, &u_applied, age)?;
        }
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
            let (preferred, loosest, nu, certifiable) = self.held_rows(x, j, &u_applied);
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
                self.hold_fallback(&mut out, x, j, &u_applied);
            }
            if self.settings.timing.lookahead > 0.0 {
                let margin = nu * self.settings.timing.period;
                out.guaranteed &= self.braking_lookahead(&mut out, x, j, &u_applied, &row, margin);
            }
            out.nu = nu;
            out.guaranteed &= certifiable;
            out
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
        // a start outside C: refused, unless within `recovery_depth`, where
        // the step brings h back up (and guarantees nothing meanwhile)
        let recovering = self.active.is_none() && out.h_max.is_some_and(|h| h < 0.0);
        if recovering {
            let h = out.h_max.unwrap_or(f64::NAN);
            if !(h >= -self.settings.recovery_depth) {
                return Err(FilterError::StartOutsideSafeSet { h });
            }
            out.guaranteed = false;
        }
        // a start inside C that no input can keep there (the delay and the
        // lag have committed too much): refused, never run unguaranteed
        if self.active.is_none() && !recovering && !out.guaranteed {
            return Err(FilterError::StartNotViable { h: out.h_active });
        }
        if !(out.h_active.is_finite() && out.u.iter().all(|v| v.is_finite())) {
            return Err(FilterError::NonFiniteInput {
                h: out.h_active,
                u: out.u.iter().copied().collect(),
            });
        }
        let switched = self.active.is_some_and(|a| a != j);
        // commit
        self.map_time = Some(t_map);
        self.active = Some(j);
        self.last_t = Some(t);
        if reselect && self.settings.delta_t > 0.0 {
            let k = (t / self.settings.delta_t + 1e-9).floor();
            self.next_switch = (k + 1.0) * self.settings.delta_t;
        }
        out.switched = switched;
        if sampled {
            // room was checked above
            self.predictor.push(t, out.u)?;
        }
        Ok(out)
    }
}
