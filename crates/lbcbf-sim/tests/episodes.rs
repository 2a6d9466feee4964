//! The campaign's random episodes: rover-hw's obstacles move as in the
//! scenario, a fixed timing replaces the draw, and `covered` says where the
//! guarantee claims `h >= 0`.

use lbcbf_sim::episode::{EpisodeSettings, Family, random_episode};
use lbcbf_sim::scenario::ObstacleMotion;

fn episode(seed: u64, timing: [f64; 3], obstacle_speed: f64) -> lbcbf_sim::episode::EpisodeResult {
    let settings = EpisodeSettings {
        horizon: 5.0,
        timing: Some(timing),
        obstacle_speed,
        ..Default::default()
    };
    random_episode(Family::RoverHw, seed, &settings).unwrap()
}

#[test]
fn rover_hw_episodes_move_their_obstacles_and_say_what_is_covered() {
    let speed = ObstacleMotion::default().max_speed;
    let lag_free = [100.0, 0.02, 0.0];
    let mut moved = 0;
    for seed in 0..6 {
        let told = episode(seed, lag_free, speed);
        assert_eq!(told.timing, Some(lag_free));
        if let Some(m) = &told.metrics {
            // obstacles moved: the filter's map was updated
            moved += usize::from(m.map_update_ms.count > 0);
            assert!(told.covered, "seed {seed}: lag-free and told the bound");
            assert!(m.min_h >= -1e-6, "seed {seed}: min h {}", m.min_h);
            assert!(!m.collided);
        }
        // untold, or told less than the truth: moving obstacles break the
        // static assumption, no claim on h
        assert!(!episode(seed, lag_free, 0.0).covered);
        assert!(!episode(seed, lag_free, 0.5 * speed).covered);
        // a lag: no claim on h either
        assert!(!episode(seed, [100.0, 0.02, 0.05], speed).covered);
    }
    assert!(moved >= 5, "obstacles moved in {moved} of 6 episodes");
}

#[test]
fn the_other_families_stay_static_and_covered() {
    let settings = EpisodeSettings {
        horizon: 0.5,
        ..Default::default()
    };
    for family in [Family::Multirotor, Family::CartPole, Family::Rover] {
        let r = random_episode(family, 3, &settings).unwrap();
        assert!(r.covered, "{family:?}");
        assert_eq!(r.timing, None);
        let m = r.metrics.unwrap();
        assert_eq!(m.map_update_ms.count, 0, "{family:?}");
    }
}
