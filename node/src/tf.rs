//! A planar transform tree from `/tf` and `/tf_static`, as tf2 keeps it:
//! every child frame has one parent and the latest transform to it; a
//! lookup composes the links between two frames through their common
//! ancestor. Transforms are projected on the plane (the translation's `x`,
//! `y` and the rotation's yaw).

use std::collections::HashMap;

use crate::msgs::{TfMessage, yaw_of};

/// A planar pose `(x, y, theta)`: a frame's origin and heading in its
/// parent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose2 {
    /// Position `x` \[m\].
    pub x: f64,
    /// Position `y` \[m\].
    pub y: f64,
    /// Heading \[rad\].
    pub theta: f64,
}

impl Pose2 {
    /// The identity.
    pub const IDENTITY: Pose2 = Pose2 {
        x: 0.0,
        y: 0.0,
        theta: 0.0,
    };

    /// `self ∘ other`: `other` (a pose in `self`'s frame) in `self`'s parent.
    pub fn then(&self, other: &Pose2) -> Pose2 {
        let (s, c) = self.theta.sin_cos();
        Pose2 {
            x: self.x + c * other.x - s * other.y,
            y: self.y + s * other.x + c * other.y,
            theta: wrap(self.theta + other.theta),
        }
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Pose2 {
        let (s, c) = self.theta.sin_cos();
        Pose2 {
            x: -(c * self.x + s * self.y),
            y: s * self.x - c * self.y,
            theta: wrap(-self.theta),
        }
    }
}

fn wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
}

/// Why a lookup failed.
#[derive(Debug, Clone, PartialEq)]
pub enum TfError {
    /// The two frames are not connected by the transforms received.
    Missing,
    /// A dynamic link on the path is older than the timeout.
    Stale {
        /// Its age \[s\].
        age: f64,
    },
}

#[derive(Debug, Clone)]
struct Link {
    parent: String,
    pose: Pose2,
    /// When it came (node time \[s\]); `None` for a static transform.
    at: Option<f64>,
}

/// The transforms received so far: at most `max_frames` child frames, each
/// either dynamic (`/tf`) or static (`/tf_static`) for good, as the first
/// transform that named it said.
#[derive(Debug, Clone)]
pub struct TfBuffer {
    links: HashMap<String, Link>,
    max_frames: usize,
    refused: TfRefused,
}

/// Transforms a [`TfBuffer`] refused, by reason (counts since it was made).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TfRefused {
    /// A new child frame past the buffer's `max_frames`.
    pub full: u64,
    /// A child frame's transform on the other topic than its first one (a
    /// dynamic edge such as `map -> odom` sent on `/tf_static`, which would
    /// never age, or a static one overridden from `/tf`).
    pub wrong_topic: u64,
}

impl Default for TfBuffer {
    /// A buffer of at most [`TfBuffer::DEFAULT_MAX_FRAMES`] frames.
    fn default() -> Self {
        Self::with_max_frames(Self::DEFAULT_MAX_FRAMES)
    }
}

/// The longest parent chain followed (a cycle in the received transforms
/// ends there).
const MAX_DEPTH: usize = 64;

fn frame(name: &str) -> &str {
    name.trim_start_matches('/')
}

impl TfBuffer {
    /// The default cap on child frames: 256 (a mobile robot's URDF has a
    /// few dozen).
    pub const DEFAULT_MAX_FRAMES: usize = 256;

    /// An empty buffer that keeps at most `max_frames` child frames.
    pub fn with_max_frames(max_frames: usize) -> Self {
        Self {
            links: HashMap::new(),
            max_frames,
            refused: TfRefused::default(),
        }
    }

    /// The transforms refused so far ([`TfRefused`]).
    pub fn refused(&self) -> TfRefused {
        self.refused
    }

    /// Child frames held.
    pub fn frames(&self) -> usize {
        self.links.len()
    }

    /// Takes the transforms of a `/tf` (`is_static` false) or `/tf_static`
    /// message received at `now` \[s\]. A transform whose child is its own
    /// parent is skipped; one for a new child past `max_frames`, or for a
    /// child first seen on the other topic, is refused and counted
    /// ([`TfBuffer::refused`]).
    pub fn insert(&mut self, msg: &TfMessage, is_static: bool, now: f64) {
        for t in &msg.transforms {
            let (parent, child) = (frame(&t.header.frame_id), frame(&t.child_frame_id));
            if parent == child || child.is_empty() {
                continue;
            }
            let pose = Pose2 {
                x: t.translation[0],
                y: t.translation[1],
                theta: yaw_of(&t.rotation),
            };
            let at = (!is_static).then_some(now);
            let full = self.links.len() >= self.max_frames;
            match self.links.get_mut(child) {
                Some(l) if l.at.is_none() != is_static => self.refused.wrong_topic += 1,
                Some(l) => {
                    if l.parent != parent {
                        l.parent = parent.to_string();
                    }
                    l.pose = pose;
                    l.at = at;
                }
                None if full => self.refused.full += 1,
                None => {
                    self.links.insert(
                        child.to_string(),
                        Link {
                            parent: parent.to_string(),
                            pose,
                            at,
                        },
                    );
                }
            }
        }
    }

    /// Forgets every dynamic link (those of `/tf`), keeping the static ones:
    /// after the clock went back, their times are in its future.
    pub fn clear_dynamic(&mut self) {
        self.links.retain(|_, l| l.at.is_none());
    }

    /// The pose of `child` in `parent` at `now`, and fails if a dynamic
    /// link on the path is older than `timeout` \[s\]. No allocation.
    pub fn lookup(
        &self,
        parent: &str,
        child: &str,
        now: f64,
        timeout: f64,
    ) -> Result<Pose2, TfError> {
        let (parent, child) = (frame(parent), frame(child));
        // walk up from the child: `a` an ancestor, `t_ac` the child in `a`
        let mut a = child;
        let mut t_ac = Pose2::IDENTITY;
        let mut oldest = 0.0f64;
        for _ in 0..MAX_DEPTH {
            // is `a` the parent, or an ancestor of it?
            let mut b = parent;
            let mut t_ab = Pose2::IDENTITY;
            let mut oldest_b = 0.0f64;
            for _ in 0..MAX_DEPTH {
                if b == a {
                    let age = oldest.max(oldest_b);
                    if age > timeout {
                        return Err(TfError::Stale { age });
                    }
                    return Ok(t_ab.inverse().then(&t_ac));
                }
                let Some(l) = self.links.get(b) else { break };
                t_ab = l.pose.then(&t_ab);
                oldest_b = oldest_b.max(l.at.map_or(0.0, |at| now - at));
                b = &l.parent;
            }
            let Some(l) = self.links.get(a) else { break };
            t_ac = l.pose.then(&t_ac);
            oldest = oldest.max(l.at.map_or(0.0, |at| now - at));
            a = &l.parent;
        }
        Err(TfError::Missing)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{Time, TransformStamped};

    fn tf(parent: &str, child: &str, p: [f64; 2], yaw: f64) -> TransformStamped {
        TransformStamped::planar(parent, child, Time::default(), p, yaw)
    }

    #[test]
    fn chains_compose_through_the_common_ancestor() {
        let mut b = TfBuffer::default();
        let msg = TfMessage {
            transforms: vec![
                tf("map", "odom", [1.0, 2.0], 0.5),
                tf("odom", "base_footprint", [0.3, -0.1], -0.2),
                tf("base_footprint", "base_link", [0.0, 0.0], 0.0),
                tf("base_link", "base_scan", [-0.032, 0.0], 0.1),
            ],
        };
        b.insert(&msg, false, 0.0);
        let p = b.lookup("map", "base_scan", 0.1, 1.0).unwrap();
        // by hand: compose the four
        let chain = [
            Pose2 {
                x: 1.0,
                y: 2.0,
                theta: 0.5,
            },
            Pose2 {
                x: 0.3,
                y: -0.1,
                theta: -0.2,
            },
            Pose2::IDENTITY,
            Pose2 {
                x: -0.032,
                y: 0.0,
                theta: 0.1,
            },
        ];
        let want = chain.iter().fold(Pose2::IDENTITY, |acc, t| acc.then(t));
        assert!((p.x - want.x).abs() < 1e-12 && (p.y - want.y).abs() < 1e-12);
        assert!((p.theta - want.theta).abs() < 1e-12);
        // between two siblings' descendants, and the inverse direction
        let q = b.lookup("base_scan", "odom", 0.1, 1.0).unwrap();
        let back = b.lookup("odom", "base_scan", 0.1, 1.0).unwrap().then(&q);
        assert!(back.x.abs() < 1e-12 && back.y.abs() < 1e-12 && back.theta.abs() < 1e-12);
        // a frame with itself
        assert_eq!(
            b.lookup("odom", "/odom", 0.1, 1.0).unwrap(),
            Pose2::IDENTITY
        );
    }

    #[test]
    fn missing_stale_and_cyclic_links_are_errors_and_static_ones_never_age() {
        let mut b = TfBuffer::default();
        assert_eq!(b.lookup("map", "odom", 0.0, 1.0), Err(TfError::Missing));
        b.insert(
            &TfMessage {
                transforms: vec![tf("map", "odom", [0.0, 0.0], 0.0)],
            },
            false,
            0.0,
        );
        assert!(
            matches!(b.lookup("map", "odom", 2.0, 0.5), Err(TfError::Stale { age }) if age == 2.0)
        );
        b.insert(
            &TfMessage {
                transforms: vec![tf("base_footprint", "base_scan", [0.1, 0.0], 0.0)],
            },
            true,
            0.0,
        );
        assert!(b.lookup("base_footprint", "base_scan", 1e6, 0.5).is_ok());
        assert_eq!(
            b.lookup("map", "base_scan", 0.0, 1.0),
            Err(TfError::Missing)
        );
        // a cycle ends at the depth limit, not in a loop
        b.insert(
            &TfMessage {
                transforms: vec![tf("a", "b", [0.0, 0.0], 0.0), tf("b", "a", [0.0, 0.0], 0.0)],
            },
            true,
            0.0,
        );
        assert_eq!(b.lookup("map", "a", 0.0, 1.0), Err(TfError::Missing));
    }

    #[test]
    fn a_dynamic_edge_on_tf_static_is_refused_and_the_reverse() {
        let one = |parent, child| TfMessage {
            transforms: vec![tf(parent, child, [0.0, 0.0], 0.0)],
        };
        let mut b = TfBuffer::default();
        b.insert(&one("map", "odom"), false, 0.0);
        // `map -> odom` once on /tf_static would never age: refused
        b.insert(&one("map", "odom"), true, 0.1);
        assert_eq!(b.refused().wrong_topic, 1);
        assert!(
            matches!(
                b.lookup("map", "odom", 2.0, 0.5),
                Err(TfError::Stale { .. })
            ),
            "the dynamic edge still ages"
        );
        // and a static edge is not overridden from /tf
        b.insert(&one("base_footprint", "base_scan"), true, 0.0);
        b.insert(&one("elsewhere", "base_scan"), false, 0.0);
        assert_eq!(b.refused().wrong_topic, 2);
        assert!(b.lookup("base_footprint", "base_scan", 1e6, 0.5).is_ok());
    }

    #[test]
    fn the_buffer_holds_at_most_its_frames_and_counts_the_rest() {
        let mut b = TfBuffer::with_max_frames(3);
        let many = TfMessage {
            transforms: (0..10)
                .map(|k| tf("map", &format!("f{k}"), [0.0, 0.0], 0.0))
                .collect(),
        };
        b.insert(&many, false, 0.0);
        assert_eq!((b.frames(), b.refused().full), (3, 7));
        // frames held still update
        b.insert(&many, false, 1.0);
        assert_eq!((b.frames(), b.refused().full), (3, 14));
        assert!(b.lookup("map", "f2", 1.2, 0.5).is_ok());
        assert_eq!(b.lookup("map", "f3", 1.2, 0.5), Err(TfError::Missing));
    }
}
