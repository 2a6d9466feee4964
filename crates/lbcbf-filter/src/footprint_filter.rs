//! The switching filter over the heading layers of a footprint cover.

use lbcbf_dynamics::ControlAffine;
use lbcbf_geometry::World;
use lbcbf_grid::{Footprint, HeadingLayer, MarginSettings, footprint_layers};
use lbcbf_lyapunov::RoverClf;
use nalgebra::{Vector2, Vector4};

use crate::alpha::{ExtendedClassK, LinearAlpha};
use crate::error::FilterError;
use crate::model_error::ModelError;
use crate::output::FilterOutput;
use crate::settings::{FilterSettings, Selection};
use crate::switching_filter::SwitchingFilter;
use lbcbf_validate::InvalidSetting;

/// One step of a [`FootprintFilter`]: the active layer's output and the layer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootprintOutput {
    /// The active layer's [`SwitchingFilter::step`] output (its `index` is
    /// a grid index of that layer's map).
    pub output: FilterOutput<2>,
    /// The active layer.
    pub layer: usize,
    /// Its target heading `psi` \[rad\].
    pub heading: f64,
    /// Whether the active layer changed at this step.
    pub layer_switched: bool,
}

/// The switching safety filter for a rover whose footprint is a union of
/// disks ([`Footprint`]): the CBFs are `h_{q,k}(x) = W_k(q) - V_k(x - E q)`
/// over the grid points `q` and the heading layers `k`, `V_k` the rover
/// CLF aimed at the heading `psi_k` and `W_k` the footprint's margin
/// ([`lbcbf_grid::footprint_layers`]). Each `h_{q,k}` is a CBF of the
/// same kind as the paper's, so the switching rule over the union of
/// the layers' families keeps Theorem 1 (docs/method.md, *A footprint
/// that is not a disk*).
///
/// Each layer is a [`SwitchingFilter`] with the same settings. At every
/// switching instant the layer whose `max_q h_{q,k}` at the effect state is
/// largest is selected (kept while its `h >= 0` and no layer beats it by
/// the hysteresis threshold, under [`Selection::Hysteresis`]); the
/// active layer steps and the others [`SwitchingFilter::follow`] with
/// the input it sent, so each layer's delay history is the plant's.
#[derive(Debug, Clone)]
pub struct FootprintFilter<S, A: ExtendedClassK = LinearAlpha> {
    layers: Vec<SwitchingFilter<S, RoverClf, 4, 2, A>>,
    headings: Vec<f64>,
    footprint: Footprint,
    active: Option<usize>,
    next_switch: f64,
    eta: f64,
    delta_t: f64,
}

impl<S, A> FootprintFilter<S, A>
where
    S: ControlAffine<4, 2> + Clone,
    A: ExtendedClassK,
{
    /// The filter over `layers` (built for `footprint` by
    /// [`lbcbf_grid::footprint_layers`]) with `settings` for every layer.
    /// No layers is [`FilterError::InvalidSetting`].
    pub fn new(
        model: S,
        footprint: Footprint,
        layers: Vec<HeadingLayer>,
        settings: FilterSettings<A>,
    ) -> Result<Self, FilterError> {
        if layers.is_empty() {
            return Err(InvalidSetting::new("heading layers", 0.0, "at least one").into());
        }
        let eta = match settings.selection {
            Selection::Hysteresis { eta } => eta,
            _ => 0.0,
        };
        let delta_t = settings.delta_t;
        let mut headings = Vec::with_capacity(layers.len());
        let mut filters = Vec::with_capacity(layers.len());
        for layer in layers {
            headings.push(layer.heading);
            filters.push(SwitchingFilter::new(
                model.clone(),
                layer.clf,
                layer.map,
                settings,
            )?);
        }
        Ok(Self {
            layers: filters,
            headings,
            footprint,
            active: None,
            next_switch: 0.0,
            eta,
            delta_t,
        })
    }

    /// Builds the `layers` heading layers of `footprint` in `world` for
    /// `clf` on a grid of spacing `d` ([`lbcbf_grid::footprint_layers`]),
    /// then the filter.
    #[allow(clippy::too_many_arguments)]
    pub fn build(
        model: S,
        clf: &RoverClf,
        world: &World,
        footprint: Footprint,
        layers: usize,
        d: f64,
        margin: MarginSettings,
        settings: FilterSettings<A>,
    ) -> Result<Self, FilterError> {
        let built = footprint_layers(world, clf, &footprint, layers, d, margin)?;
        Self::new(model, footprint, built, settings)
    }

    /// Sets the bound on the plant's departure from the model for every
    /// layer ([`SwitchingFilter::set_model_error`]).
    pub fn set_model_error(&mut self, err: ModelError<4>) {
        for f in &mut self.layers {
            f.set_model_error(err);
        }
    }

    /// Forgets the active layer, and each layer's active index and clock.
    pub fn reset(&mut self) {
        self.active = None;
        self.next_switch = 0.0;
        for f in &mut self.layers {
            f.reset();
        }
    }

    /// Replaces every layer's scan layer ([`lbcbf_grid::MapEdit::set_scan`]):
    /// the layers' maps meet scan points with the footprint's
    /// circumscribed disk. Returns the points recomputed over the layers.
    pub fn set_scan(&mut self, hits: &[Vector2<f64>], rho: f64) -> Result<usize, FilterError> {
        let mut touched = 0;
        for f in &mut self.layers {
            touched += f.map_mut().set_scan(hits, rho)?;
        }
        Ok(touched)
    }

    /// The footprint.
    pub fn footprint(&self) -> &Footprint {
        &self.footprint
    }

    /// The layers' filters.
    pub fn layers(&self) -> &[SwitchingFilter<S, RoverClf, 4, 2, A>] {
        &self.layers
    }

    /// The active layer (none before the first step).
    pub fn active_layer(&self) -> Option<usize> {
        self.active
    }

    /// `h(x) = max_{q,k} h_{q,k}(x)`: the best layer and its argmax.
    pub fn h_max(&self, x: &Vector4<f64>) -> Result<(usize, lbcbf_grid::Argmax), FilterError> {
        Ok(self.best_layer(x, 0)?.0)
    }

    /// The best layer at `x` and its argmax, with `max_q h_{q,k}(x)` of
    /// the layer `k = current`.
    fn best_layer(
        &self,
        x: &Vector4<f64>,
        current: usize,
    ) -> Result<((usize, lbcbf_grid::Argmax), f64), FilterError> {
        let mut best: Option<(usize, lbcbf_grid::Argmax)> = None;
        let mut h_current = f64::NEG_INFINITY;
        for (k, f) in self.layers.iter().enumerate() {
            let a = f.h_max(x)?;
            if k == current {
                h_current = a.h;
            }
            if best.as_ref().is_none_or(|(_, b)| a.h > b.h) {
                best = Some((k, a));
            }
        }
        // at least one layer (checked at construction)
        let best =
            best.ok_or_else(|| InvalidSetting::new("heading layers", 0.0, "at least one"))?;
        Ok((best, h_current))
    }

    /// One step at time `t` for the state `x` and the reference `u_ref`
    /// (as [`SwitchingFilter::step`]).
    pub fn step(
        &mut self,
        t: f64,
        x: &Vector4<f64>,
        u_ref: &Vector2<f64>,
    ) -> Result<FootprintOutput, FilterError> {
        let reselect = self.active.is_none()
            || self.delta_t == 0.0
            || t + 1e-9 * self.delta_t >= self.next_switch;
        let current = self.active.unwrap_or_default();
        let mut layer = current;
        if reselect {
            let x_eff = self.layers[current].effect_state(t, x)?;
            let ((k, best), h_current) = self.best_layer(&x_eff, current)?;
            let keep = self.active.is_some() && h_current >= 0.0 && best.h - h_current < self.eta;
            if !keep && (self.active.is_none() || k != current) {
                layer = k;
                self.layers[k].set_active(Some(best.index));
            }
        }
        let output = self.layers[layer].step(t, x, u_ref)?;
        for (k, f) in self.layers.iter_mut().enumerate() {
            if k != layer {
                f.follow(t, &output.u)?;
            }
        }
        let layer_switched = self.active.is_some_and(|a| a != layer);
        self.active = Some(layer);
        if reselect && self.delta_t > 0.0 {
            let k = (t / self.delta_t + 1e-9).floor();
            self.next_switch = (k + 1.0) * self.delta_t;
        }
        Ok(FootprintOutput {
            output,
            layer,
            heading: self.headings[layer],
            layer_switched,
        })
    }
}
