//! A margin map is valid only for the CLF it was built for: every other
//! CLF (another level of the same family, other LQR weights, another `V`
//! with the same position bound) is a typed error at filter construction
//! and at every query, never a silently wrong `h`.

use lbcbf_dynamics::{PlanarMultirotor, Rover, RoverParams};
use lbcbf_filter::{FilterBuilder, FilterError, FilterSettings, SwitchingFilter};
use lbcbf_geometry::{Obstacle, World};
use lbcbf_grid::{GridError, MarginMap, MarginSettings};
use lbcbf_lyapunov::{CareSettings, QuadraticClf, RoverClf, RoverClfParams};
use nalgebra::{SMatrix, Vector4};

use lbcbf_testkit::rover_hw_arena as arena;

fn rover_clf(a_m: f64, mu_theta: f64) -> RoverClf {
    RoverClf::new(RoverClfParams {
        a_m,
        mu_v: 1.0,
        mu_theta,
        heading: 0.0,
    })
    .unwrap()
}

fn margin() -> MarginSettings {
    MarginSettings {
        b: 0.1,
        ..Default::default()
    }
}

fn mismatch_field(e: FilterError) -> &'static str {
    match e {
        FilterError::Grid(GridError::ClfMismatch { field }) => field,
        other => panic!("expected a CLF mismatch, got {other:?}"),
    }
}

#[test]
fn the_matching_pair_is_accepted_and_a_rebuilt_clf_matches() {
    let clf = rover_clf(0.18, 1e-3);
    let map = MarginMap::build(&arena(), &clf, 0.05, margin()).unwrap();
    // the same parameters give the same CLF, bit for bit
    let again = rover_clf(0.18, 1e-3);
    assert!(map.check_clf(&again).is_ok());
    let model = Rover::new(RoverParams::HARDWARE).unwrap();
    assert!(SwitchingFilter::new(model, again, map, FilterSettings::default()).is_ok());
}

#[test]
fn another_rover_clf_is_rejected_at_construction_and_at_query() {
    let model = Rover::new(RoverParams::HARDWARE).unwrap();
    let map = MarginMap::build(&arena(), &rover_clf(0.18, 1e-3), 0.05, margin()).unwrap();
    // another a_m: another position bound (Huber knee mu_v a_m)
    let other = rover_clf(1.0, 1e-3);
    let e = SwitchingFilter::new(
        model.clone(),
        other.clone(),
        map.clone(),
        FilterSettings::default(),
    )
    .unwrap_err();
    assert_eq!(mismatch_field(e), "position bound (T, phi)");
    let x = Vector4::new(0.5, 0.5, 0.0, 0.0);
    assert!(matches!(
        map.argmax(&other, &x, None),
        Err(GridError::ClfMismatch { .. })
    ));
    assert!(matches!(
        map.argmax_branch_and_bound(&other, &x, None),
        Err(GridError::ClfMismatch { .. })
    ));
    assert!(matches!(
        map.argmax_brute(&other, &x),
        Err(GridError::ClfMismatch { .. })
    ));
    // another mu_theta: the same position bound and translation form, but
    // another V (the probes tell them apart)
    let e = SwitchingFilter::new(model, rover_clf(0.18, 0.5), map, FilterSettings::default())
        .unwrap_err();
    assert_eq!(mismatch_field(e), "V at the probe states");
}

#[test]
fn another_lqr_clf_of_the_same_size_is_rejected() {
    let model = PlanarMultirotor::new(Default::default()).unwrap();
    let lqr = |q: f64, r: f64| {
        QuadraticClf::from_lqr(
            &model,
            &(SMatrix::<f64, 6, 6>::identity() * q),
            &(SMatrix::<f64, 2, 2>::identity() * r),
            &CareSettings::default(),
        )
        .unwrap()
        .0
    };
    let world = World::builder([0.0, 0.0], [20.0, 20.0])
        .obstacle(Obstacle::square([10.0, 10.0], 2.5))
        .robot_radius(0.5)
        .build()
        .unwrap();
    let settings = MarginSettings {
        b: 0.6,
        ..Default::default()
    };
    let map = MarginMap::build(&world, &lqr(1.0, 1.0), 0.5, settings).unwrap();
    let e = SwitchingFilter::new(
        model.clone(),
        lqr(10.0, 10.0),
        map,
        FilterSettings::default(),
    )
    .unwrap_err();
    assert!(matches!(
        e,
        FilterError::Grid(GridError::ClfMismatch { .. })
    ));
    // the builder builds the map from the filter's own CLF: always a match
    let own = lqr(10.0, 10.0);
    let f = FilterBuilder::new(model, own)
        .spacing(0.5)
        .b(6.0)
        .build::<6, 2>(&world)
        .unwrap();
    assert!(f.map().check_clf(f.clf()).is_ok());
}

#[test]
fn the_builder_rejects_a_missing_spacing_and_bad_settings() {
    let model = Rover::new(RoverParams::HARDWARE).unwrap();
    let clf = rover_clf(0.18, 1e-3);
    let missing = FilterBuilder::new(model.clone(), clf.clone())
        .b(0.1)
        .build::<4, 2>(&arena());
    assert!(matches!(
        missing,
        Err(FilterError::InvalidSetting(
            lbcbf_validate::InvalidSetting {
                name: "spacing",
                ..
            }
        ))
    ));
    let bad_gamma = FilterBuilder::new(model.clone(), clf.clone())
        .spacing(0.05)
        .b(0.1)
        .gamma(f64::NAN)
        .build::<4, 2>(&arena());
    assert!(bad_gamma.is_err());
    let bad_spacing = FilterBuilder::new(model, clf)
        .spacing(-1.0)
        .b(0.1)
        .build::<4, 2>(&arena());
    assert!(matches!(
        bad_spacing,
        Err(FilterError::Grid(GridError::InvalidSetting(
            lbcbf_grid::InvalidSetting {
                name: "spacing",
                ..
            }
        )))
    ));
}

#[test]
fn the_builder_setters_compose_in_any_order() {
    let model = Rover::new(RoverParams::HARDWARE).unwrap();
    let clf = rover_clf(0.18, 1e-3);
    let base = || FilterBuilder::new(model.clone(), clf.clone()).spacing(0.05);
    // b before and after margin(): the explicit b holds either way; the
    // documented alias `level` is the same setter
    #[allow(deprecated)]
    let alias = base().level(0.07);
    for f in [
        base().b(0.07).margin(MarginSettings::default()),
        base().margin(MarginSettings::default()).b(0.07),
        alias,
    ] {
        let f = f.build::<4, 2>(&arena()).unwrap();
        assert_eq!(f.map().settings().b, 0.07);
    }
    // gamma before and after settings() with a linear alpha: gamma holds
    for f in [
        base().b(0.1).gamma(3.0).settings(FilterSettings::default()),
        base().b(0.1).settings(FilterSettings::default()).gamma(3.0),
    ] {
        let f = f.build::<4, 2>(&arena()).unwrap();
        assert_eq!(f.settings().alpha.gamma, 3.0);
    }
    // gamma, then another class-K function: a typed error, not a silent loss
    let d = FilterSettings::default();
    let cubic = FilterSettings {
        alpha: lbcbf_filter::CubicAlpha { gamma: 1.0 },
        delta_t: d.delta_t,
        selection: d.selection,
        backend: d.backend,
        qp: d.qp,
        timing: d.timing,
        obstacle_speed: d.obstacle_speed,
        map_interval: d.map_interval,
        fallback: d.fallback,
        recovery_depth: d.recovery_depth,
    };
    let lost = base()
        .b(0.1)
        .gamma(3.0)
        .settings(cubic)
        .build::<4, 2>(&arena());
    assert!(matches!(
        lost,
        Err(FilterError::InvalidSetting(lbcbf_validate::InvalidSetting { name: "gamma", value, .. })) if value == 3.0
    ));
}

#[test]
fn the_builder_on_a_map_is_the_constructor_and_checks_the_pair() {
    let model = Rover::new(RoverParams::HARDWARE).unwrap();
    let clf = rover_clf(0.18, 1e-3);
    let map = MarginMap::build(&arena(), &clf, 0.05, margin()).unwrap();
    let timing = lbcbf_filter::TimingSettings::sampled(50.0, 0.02, 0.0);
    let settings = FilterSettings {
        timing,
        ..Default::default()
    };
    let mut by_hand =
        SwitchingFilter::new(model.clone(), clf.clone(), map.clone(), settings).unwrap();
    let mut built = FilterBuilder::new(model.clone(), clf.clone())
        .timing(timing)
        .build_on_map(map.clone())
        .unwrap();
    let u_ref = nalgebra::Vector2::new(0.3, 0.2);
    for k in 0..50 {
        let t = k as f64 * 0.02;
        let x = Vector4::new(0.5 + 0.004 * k as f64, 0.6, 0.1, 0.05);
        assert_eq!(
            built.step(t, &x, &u_ref).unwrap(),
            by_hand.step(t, &x, &u_ref).unwrap()
        );
    }
    // another CLF's map, and settings the map already fixed, are refused
    let other = MarginMap::build(&arena(), &rover_clf(1.0, 1e-3), 0.05, margin()).unwrap();
    let e = FilterBuilder::new(model.clone(), clf.clone())
        .build_on_map::<4, 2>(other)
        .unwrap_err();
    assert_eq!(mismatch_field(e), "position bound (T, phi)");
    for (builder, name) in [
        (
            FilterBuilder::new(model.clone(), clf.clone()).spacing(0.05),
            "spacing",
        ),
        (FilterBuilder::new(model.clone(), clf.clone()).b(0.1), "b"),
        (
            FilterBuilder::new(model.clone(), clf.clone()).margin(margin()),
            "margin",
        ),
    ] {
        assert!(
            matches!(
                builder.build_on_map::<4, 2>(map.clone()),
                Err(FilterError::InvalidSetting(lbcbf_validate::InvalidSetting { name: n, .. })) if n == name
            ),
            "{name}"
        );
    }
}
