//! The short path from a model, its CLF and a world to a filter.

use lbcbf_dynamics::ControlAffine;
use lbcbf_geometry::World;
use lbcbf_grid::{MarginMap, MarginSettings};
use lbcbf_lyapunov::Clf;
use lbcbf_validate::Validate;

use crate::alpha::{ExtendedClassK, LinearAlpha};
use crate::error::FilterError;
use crate::model_error::ModelError;
use crate::settings::FilterSettings;
use crate::switching_filter::SwitchingFilter;
use crate::timing::TimingSettings;
use lbcbf_validate::InvalidSetting;

/// Builds a [`SwitchingFilter`] from a model, its CLF and a world: the
/// margin map is built from the filter's own CLF, so the map and the CLF
/// always match.
///
/// Required: the grid spacing `d` ([`FilterBuilder::spacing`]). Everything
/// else has the documented defaults of [`MarginSettings`] and
/// [`FilterSettings`]; [`FilterBuilder::b`] and [`FilterBuilder::gamma`]
/// set the two values one changes most (the CLF level `b` and the slope of
/// `alpha(h) = gamma h`).
///
/// The setters compose in any order: an explicit [`FilterBuilder::b`]
/// holds over the `b` of a [`FilterBuilder::margin`] given before or after
/// it, and [`FilterBuilder::gamma`] over the `alpha` of a
/// [`FilterBuilder::settings`] given before it. Replacing the class-K
/// function by `settings` after an explicit `gamma` would discard that
/// `gamma`: [`FilterBuilder::build`] refuses it with a typed error.
///
/// ```
/// use lbcbf_dynamics::{Rover, RoverParams};
/// use lbcbf_filter::FilterBuilder;
/// use lbcbf_geometry::{Obstacle, World};
/// use lbcbf_lyapunov::{RoverClf, RoverClfParams};
/// use nalgebra::{Vector2, Vector4};
///
/// let model = Rover::new(RoverParams::HARDWARE).unwrap();
/// let clf = RoverClf::new(RoverClfParams { a_m: RoverParams::HARDWARE.a_m, ..Default::default() }).unwrap();
/// let world = World::builder([0.0, 0.0], [3.0, 3.0])
///     .obstacle(Obstacle::ball([1.5, 1.5], 0.25))
///     .robot_radius(0.25)
///     .build()
///     .unwrap();
/// let mut filter = FilterBuilder::new(model, clf)
///     .spacing(0.05)
///     .b(0.1)
///     .gamma(1.0)
///     .build(&world)
///     .unwrap();
/// let out = filter.step(0.0, &Vector4::new(0.5, 0.5, 0.0, 0.0), &Vector2::new(0.18, 0.0)).unwrap();
/// assert!(out.h_active >= 0.0);
/// ```
#[derive(Debug, Clone)]
pub struct FilterBuilder<S, C, A: ExtendedClassK = LinearAlpha> {
    model: S,
    clf: C,
    spacing: Option<f64>,
    margin: MarginSettings,
    /// an explicit `b(..)`: applied over `margin.b` at build
    b: Option<f64>,
    settings: FilterSettings<A>,
    /// `gamma(..)` was set, then `settings(..)` replaced the class-K function
    gamma_discarded: Option<f64>,
    /// an explicit `gamma(..)` still in `settings.alpha`
    gamma: Option<f64>,
    timing: Option<TimingSettings>,
    model_error: Option<Vec<f64>>,
}

impl<S, C> FilterBuilder<S, C, LinearAlpha> {
    /// A builder for `model` and its CLF `clf`, with default settings.
    pub fn new(model: S, clf: C) -> Self {
        Self {
            model,
            clf,
            spacing: None,
            margin: MarginSettings::default(),
            b: None,
            settings: FilterSettings::default(),
            gamma_discarded: None,
            gamma: None,
            timing: None,
            model_error: None,
        }
    }

    /// `alpha(h) = gamma h` (7) with slope `gamma > 0` (kept by a later
    /// [`FilterBuilder::settings`] with a [`LinearAlpha`]).
    pub fn gamma(mut self, gamma: f64) -> Self {
        self.settings.alpha = LinearAlpha { gamma };
        self.gamma = Some(gamma);
        self.gamma_discarded = None;
        self
    }
}

impl<S, C, A: ExtendedClassK> FilterBuilder<S, C, A> {
    /// The grid spacing `d > 0` of `Q` \[m\] (required).
    pub fn spacing(mut self, d: f64) -> Self {
        self.spacing = Some(d);
        self
    }

    /// The CLF level `b` of `D = {V <= b}` (certify it first:
    /// `lbcbf_lyapunov::certify_quadratic`). Holds over the `b` of any
    /// [`FilterBuilder::margin`].
    pub fn b(mut self, b: f64) -> Self {
        self.b = Some(b);
        self
    }

    /// The CLF level under its descriptive name: the same as
    /// [`FilterBuilder::b`].
    #[deprecated(
        since = "0.1.0",
        note = "the level is `b`, as in the paper: use `FilterBuilder::b`"
    )]
    pub fn level(self, b: f64) -> Self {
        self.b(b)
    }

    /// All margin-map settings (an explicit [`FilterBuilder::b`], before
    /// or after, keeps its `b`).
    pub fn margin(mut self, margin: MarginSettings) -> Self {
        self.margin = margin;
        self
    }

    /// All filter settings. With an explicit [`FilterBuilder::gamma`] before
    /// it, a [`LinearAlpha`] keeps that `gamma`; another class-K function
    /// would discard it, which [`FilterBuilder::build`] refuses.
    pub fn settings<B: ExtendedClassK>(
        self,
        mut settings: FilterSettings<B>,
    ) -> FilterBuilder<S, C, B> {
        let mut gamma = None;
        let mut gamma_discarded = self.gamma_discarded;
        if let Some(g) = self.gamma {
            match settings.alpha.as_linear_mut() {
                Some(alpha) => {
                    alpha.gamma = g;
                    gamma = Some(g);
                }
                None => gamma_discarded = Some(g),
            }
        }
        FilterBuilder {
            model: self.model,
            clf: self.clf,
            spacing: self.spacing,
            margin: self.margin,
            b: self.b,
            settings,
            gamma_discarded,
            gamma,
            timing: self.timing,
            model_error: self.model_error,
        }
    }

    /// The timing the filter is told (period, delay, lag, slew); holds over
    /// the timing of any [`FilterBuilder::settings`], before or after.
    pub fn timing(mut self, timing: TimingSettings) -> Self {
        self.timing = Some(timing);
        self
    }

    /// A bound on the plant's model error, one value per state component
    /// ([`crate::ModelError`]; checked by [`FilterBuilder::build`]).
    pub fn model_error(mut self, err: &[f64]) -> Self {
        self.model_error = Some(err.to_vec());
        self
    }

    /// Builds the margin map of `world` for the CLF (the offline phase) and
    /// the filter. Every setting is validated: a bad one, a missing spacing,
    /// an empty free space are typed errors.
    pub fn build<const N: usize, const M: usize>(
        mut self,
        world: &World,
    ) -> Result<SwitchingFilter<S, C, N, M, A>, FilterError>
    where
        S: ControlAffine<N, M>,
        C: Clf<N>,
    {
        let d = self.spacing.ok_or(InvalidSetting::new(
            "spacing",
            f64::NAN,
            "set with FilterBuilder::spacing, positive and finite",
        ))?;
        let mut margin = self.margin;
        if let Some(b) = self.b {
            margin.b = b;
        }
        let model_error = self.checked()?;
        let map = MarginMap::build(world, &self.clf, d, margin)?;
        self.finish(map, model_error)
    }

    /// The filter on a margin map built elsewhere (from an occupancy map,
    /// off the control loop, by `lbcbf_map`): checked against the CLF as
    /// [`SwitchingFilter::new`] does. The map carries its own spacing and
    /// level: a [`FilterBuilder::spacing`], [`FilterBuilder::b`] or
    /// [`FilterBuilder::margin`] given as well is refused.
    pub fn build_on_map<const N: usize, const M: usize>(
        mut self,
        map: MarginMap,
    ) -> Result<SwitchingFilter<S, C, N, M, A>, FilterError>
    where
        S: ControlAffine<N, M>,
        C: Clf<N>,
    {
        if let Some(d) = self.spacing {
            return Err(InvalidSetting::new("spacing", d, "not set: the map has its own").into());
        }
        if let Some(b) = self.b {
            return Err(InvalidSetting::new("b", b, "not set: the map has its own").into());
        }
        if self.margin != MarginSettings::default() {
            return Err(InvalidSetting::new(
                "margin",
                self.margin.b,
                "not set: the map has its own margin settings",
            )
            .into());
        }
        let model_error = self.checked()?;
        self.finish(map, model_error)
    }

    /// The checks both builds share, before any map is built: a discarded
    /// gamma, the settings (with the timing of [`FilterBuilder::timing`]),
    /// the model-error bound (returned).
    fn checked<const N: usize>(&mut self) -> Result<ModelError<N>, FilterError> {
        if let Some(gamma) = self.gamma_discarded {
            return Err(InvalidSetting::new(
                "gamma",
                gamma,
                "set inside FilterBuilder::settings: a later settings() with another class-K function replaced it",
            )
            .into());
        }
        if let Some(timing) = self.timing {
            self.settings.timing = timing;
        }
        self.settings.validate()?;
        match &self.model_error {
            Some(err) => ModelError::new(err),
            None => Ok(ModelError::NONE),
        }
    }

    fn finish<const N: usize, const M: usize>(
        self,
        map: MarginMap,
        model_error: ModelError<N>,
    ) -> Result<SwitchingFilter<S, C, N, M, A>, FilterError>
    where
        S: ControlAffine<N, M>,
        C: Clf<N>,
    {
        let mut filter = SwitchingFilter::new(self.model, self.clf, map, self.settings)?;
        filter.set_model_error(model_error);
        Ok(filter)
    }
}
