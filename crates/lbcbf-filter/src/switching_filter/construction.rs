//! Building a switching filter, its accessors, and the hand-over of margin maps.

use super::SwitchingFilter;
use crate::ExactQp;
use crate::ExtendedClassK;
use crate::Fallback;
use crate::FilterError;
use crate::FilterSettings;
use crate::ModelError;
use crate::Predictor;
use crate::switching_filter::HoldMarginCache;
use crate::switching_filter::LagProfile;
use crate::switching_filter::PlanCbf;
use crate::switching_filter::input_box;
use crate::switching_filter::w_rate_of;
use lbcbf_dynamics::ControlAffine;
use lbcbf_grid::MapEdit;
use lbcbf_grid::MarginMap;
use lbcbf_grid::PairedMap;
use lbcbf_lyapunov::Clf;
use lbcbf_lyapunov::Interval;
use lbcbf_validate::InvalidSetting;
use lbcbf_validate::Validate;
use lbcbf_validate::finite_entries;
use nalgebra::SVector;

impl<S, C, A, const N: usize, const M: usize> SwitchingFilter<S, C, N, M, A>
where
    S: ControlAffine<N, M>,
    C: Clf<N>,
    A: ExtendedClassK,
{
    /// A filter for `model`, its CLF `clf` and the margin map `map` built for
    /// that CLF. Validates the settings; the exact backend needs `M <= 3`.
    ///
    /// A map built for another CLF is rejected with
    /// `FilterError::Grid(GridError::ClfMismatch { .. })`
    /// ([`MarginMap::check_clf`]); [`crate::FilterBuilder`] builds the map
    /// from the filter's own CLF, so the pair always matches.
    pub fn new(
        model: S,
        clf: C,
        map: MarginMap,
        settings: FilterSettings<A>,
    ) -> Result<Self, FilterError> {
        settings.validate()?;
        // the map must have been built for this very CLF (its W and argmax
        // index are wrong for any other): a typed error, never silent;
        // checked once here, the queries then skip the check
        let pair = PairedMap::new(map, clf)?;
        let qp = ExactQp::new(model.input_set(), settings.qp)?;
        let u_box = match model.input_set().bounds() {
            Some((lo, hi)) => input_box(lo, hi),
            None if settings.timing.is_sampled() => {
                return Err(InvalidSetting::new(
                    "timing.period",
                    settings.timing.period,
                    "0 (continuous) unless the input set is a box",
                )
                .into());
            }
            None => SVector::from_element(Interval::entire()),
        };
        if (settings.fallback == Fallback::Brake || settings.timing.lookahead > 0.0)
            && model
                .braking_input(&SVector::zeros(), settings.timing.period)
                .is_none()
        {
            return Err(FilterError::NoBrakingInput {
                model: model.name(),
            });
        }
        let predictor = Predictor::new(settings.timing, model.equilibrium_input())?;
        let timing = settings.timing;
        let lag = (timing.is_sampled() && timing.lag > 0.0)
            .then(|| LagProfile::new(timing.period, timing.lag));
        let w_rate = w_rate_of(pair.map(), settings.obstacle_speed)?;
        Ok(Self {
            predictor,
            lag,
            w_rate,
            map_time: None,
            w_drop: 0.0,
            map_interval_seen: 0.0,
            hold: HoldMarginCache::default(),
            offered: None,
            swaps: 0,
            model_error: ModelError::NONE,
            u_box,
            model,
            pair,
            settings,
            qp,
            active: None,
            last_t: None,
            next_switch: 0.0,
        })
    }

    /// The model.
    pub fn model(&self) -> &S {
        &self.model
    }

    /// The CLF.
    pub fn clf(&self) -> &C {
        self.pair.clf()
    }

    /// The margin map.
    pub fn map(&self) -> &MarginMap {
        self.pair.map()
    }

    /// The margin map, for obstacle and scan updates between steps. After
    /// an update the active `h_j` may have changed: the next step re-selects
    /// `j`. The map itself is replaced only through
    /// [`SwitchingFilter::offer_map`], which checks it against the CLF.
    pub fn map_mut(&mut self) -> MapEdit<'_> {
        self.next_switch = f64::NEG_INFINITY;
        self.pair.edit()
    }

    /// Offers a new margin map (a rolling window re-centred, a map rebuilt
    /// off the control loop) to replace the current one at the next
    /// [`SwitchingFilter::step`] whose state lies in the new map's `C`:
    /// that step selects `j` in the new map with `h_j(x) = max_q h_q(x) >=
    /// 0`, so a swap never moves to a CBF whose set does not contain the
    /// state; with [`crate::TimingSettings::lookahead`] `> 0`, braking from
    /// the state must also keep the new map's `h_j >= 0` over the
    /// look-ahead. Until then the filter keeps the current map (and the offer).
    /// A later offer replaces an earlier one. Errors: a map built for
    /// another CLF; with [`FilterSettings::obstacle_speed`] `> 0`, a map whose
    /// `W(q)` has no finite Lipschitz constant.
    ///
    /// The current map's scan layer ([`MarginMap::set_scan`]) goes with the
    /// offer: the offered map takes the current scan now and again at every
    /// step until the swap (a scan set on the current map in between
    /// included), so obstacles that only the range sensor sees stay in `C`
    /// across the swap. A map that comes with a scan of its own keeps it
    /// while the current map was never given one.
    pub fn offer_map(&mut self, mut map: MarginMap) -> Result<(), FilterError> {
        map.check_clf(self.pair.clf())?;
        let rate = w_rate_of(&map, self.settings.obstacle_speed)?;
        map.take_scan_of(self.pair.map())?;
        self.offered = Some((Box::new(map), rate));
        Ok(())
    }

    /// Whether an offered map waits for its swap.
    pub fn map_offered(&self) -> bool {
        self.offered.is_some()
    }

    /// Offered maps swapped in so far.
    pub fn map_swaps(&self) -> usize {
        self.swaps
    }

    /// Swaps the offered map in when the effect state `x` is in its `C`
    /// (see [`SwitchingFilter::offer_map`]) and, with the braking
    /// look-ahead, when braking from `x` (the applied input `u_applied`
    /// lagging) keeps the new map's `h_j` nonnegative over the look-ahead;
    /// `age` is `t_eff - t_map`. Returns whether it swapped.
    pub(super) fn try_swap(
        &mut self,
        x: &SVector<f64, N>,
        u_applied: &SVector<f64, M>,
        age: f64,
    ) -> Result<bool, FilterError> {
        let Some((map, _)) = self.offered.as_mut() else {
            return Ok(false);
        };
        // the scan set on the current map since the offer
        map.take_scan_of(self.pair.map())?;
        let Some((map, rate)) = self.offered.as_ref() else {
            return Ok(false);
        };
        let best = map.argmax(self.pair.clf(), x, None)?;
        let drop = rate * age;
        if !(best.h - drop >= 0.0) {
            return Ok(false);
        }
        let timing = &self.settings.timing;
        if timing.lookahead > 0.0 {
            // checked at construction: the model has a braking input
            let Some(u_b) = self.model.braking_input(x, timing.period) else {
                return Ok(false);
            };
            let cbf = PlanCbf {
                map,
                j: best.index,
                rate: *rate,
                drop,
            };
            if !(self.lookahead_min(cbf, x, u_applied, &u_b, 0.0, Some(0.0)) >= 0.0) {
                return Ok(false);
            }
        }
        if let Some((map, rate)) = self.offered.take() {
            self.pair.replace_map(*map)?;
            self.w_rate = rate;
            self.w_drop = drop;
        }
        self.active = Some(best.index);
        // re-select at this very step (the index is re-chosen in the new map)
        self.next_switch = f64::NEG_INFINITY;
        self.hold.clear();
        self.swaps += 1;
        Ok(true)
    }

    /// Sets the bound on the plant's model error ([`ModelError`]): from the
    /// next step on, every CBF row is tightened so that `h_j` stays
    /// nonnegative for every plant within the bound.
    pub fn set_model_error(&mut self, err: ModelError<N>) {
        self.model_error = err;
        self.hold.clear();
    }

    /// The bound on the plant's model error ([`ModelError::NONE`] unless set).
    pub fn model_error(&self) -> &ModelError<N> {
        &self.model_error
    }

    /// The settings.
    pub fn settings(&self) -> &FilterSettings<A> {
        &self.settings
    }

    /// The active grid index `j` (none before the first step).
    pub fn active(&self) -> Option<usize> {
        self.active
    }

    /// Sets the time `t_map` at which the current map's obstacles were
    /// observed (after an update through [`SwitchingFilter::map_mut`], or a
    /// sensor tick that saw them unmoved). With
    /// [`FilterSettings::obstacle_speed`] `v_o > 0` the filter's margins
    /// are `W(q) - L v_o (t - t_map)`: without new observations they shrink.
    /// Before any call, `t_map` is the time of the first step. Non-finite
    /// `t` is [`FilterError::NonFinite`].
    pub fn set_map_time(&mut self, t: f64) -> Result<(), FilterError> {
        finite_entries("map time", &[t])?;
        if let Some(prev) = self.map_time
            && t > prev
        {
            self.map_interval_seen = self.map_interval_seen.max(t - prev);
        }
        self.map_time = Some(t);
        Ok(())
    }

    /// `T_m`: the longest interval between two map times, the larger of the
    /// promised one ([`FilterSettings::map_interval`]) and the longest seen
    /// between [`SwitchingFilter::set_map_time`] calls (`0`: none promised,
    /// fewer than two calls).
    pub fn map_interval(&self) -> f64 {
        self.settings.map_interval.max(self.map_interval_seen)
    }

    /// `L v_o`: the rate at which the filter lets `W(q)` drop between map
    /// updates ([`FilterSettings::obstacle_speed`]).
    pub fn w_rate(&self) -> f64 {
        self.w_rate
    }

    /// `h_k(x)` at the current step: `W(q_k) - L v_o (t - t_map) - V(x - E q_k)`.
    #[inline]
    pub(super) fn h_of(&self, x: &SVector<f64, N>, k: usize) -> f64 {
        self.pair.h(x, k) - self.w_drop
    }

    /// Forgets the active index and the clock (the next step is a first call).
    pub fn reset(&mut self) {
        self.map_time = None;
        self.map_interval_seen = 0.0;
        self.w_drop = 0.0;
        self.active = None;
        self.last_t = None;
        self.next_switch = 0.0;
        self.predictor.reset(self.model.equilibrium_input());
        self.hold.clear();
    }

    /// The delay predictor (the commands sent and not yet in effect).
    pub fn predictor(&self) -> &Predictor<M> {
        &self.predictor
    }

    /// `h(x) = max_q h_q(x)` and its maximiser (exact).
    pub fn h_max(&self, x: &SVector<f64, N>) -> Result<lbcbf_grid::Argmax, FilterError> {
        Ok(self.pair.argmax(x, self.active)?)
    }
}
