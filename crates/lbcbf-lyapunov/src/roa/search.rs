//! The best-first branch and bound driver shared by the certificates:
//! boxes ordered by their parent's upper bound, evaluated in parallel
//! (rayon) in rounds.

use std::collections::BinaryHeap;
use std::time::Instant;

use nalgebra::SVector;
use rayon::prelude::*;

use super::settings::{Certificate, RoaSettings};

/// Boxes evaluated in parallel per round.
const BATCH: usize = 512;

/// A box of `y`.
pub(crate) struct Node<const N: usize> {
    pub(crate) ub: f64,
    pub(crate) lo: [f64; N],
    pub(crate) hi: [f64; N],
}

impl<const N: usize> PartialEq for Node<N> {
    fn eq(&self, o: &Self) -> bool {
        self.ub == o.ub
    }
}
impl<const N: usize> Eq for Node<N> {}
impl<const N: usize> PartialOrd for Node<N> {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl<const N: usize> Ord for Node<N> {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.ub.total_cmp(&o.ub)
    }
}

/// What one box turned out to be.
pub(crate) enum Outcome<const N: usize> {
    /// Outside `{V <= b}` or inside the core.
    Pruned,
    /// `min_u Vdot <= ub <= 0` on the box.
    Certified(f64),
    /// A centre with `min_u Vdot > 0`.
    Counterexample(SVector<f64, N>, f64, f64),
    /// Too small to split further.
    Unresolved,
    /// Split into two halves (with the parent's bound).
    Split(Node<N>, Node<N>),
}

impl<const N: usize> Node<N> {
    /// The two halves along side `k` (with this node's bound `ub`).
    pub(crate) fn split(lo: [f64; N], hi: [f64; N], k: usize, ub: f64) -> Outcome<N> {
        let mid = 0.5 * (lo[k] + hi[k]);
        let mut left = Node { ub, lo, hi };
        left.hi[k] = mid;
        let mut right = Node { ub, lo, hi };
        right.lo[k] = mid;
        Outcome::Split(left, right)
    }
}

/// Runs the search from `root` until every box is certified or pruned (or a
/// counterexample, or the budget); `b`, `rho` label the outcome.
pub(crate) fn best_first<const N: usize>(
    root: Node<N>,
    settings: &RoaSettings,
    start: Instant,
    (b, rho): (f64, f64),
    process: impl Fn(Node<N>) -> Outcome<N> + Sync,
) -> Certificate {
    let mut heap = BinaryHeap::new();
    heap.push(root);
    let (mut boxes, mut max_ub, mut unresolved) = (0usize, f64::NEG_INFINITY, 0usize);
    let mut batch = Vec::with_capacity(BATCH);
    while !heap.is_empty() {
        if boxes >= settings.max_boxes || start.elapsed().as_secs_f64() > settings.time_budget {
            return Certificate::Inconclusive {
                b,
                unresolved: heap.len() + unresolved,
                boxes,
                elapsed: start.elapsed().as_secs_f64(),
            };
        }
        batch.clear();
        while batch.len() < BATCH
            && let Some(n) = heap.pop()
        {
            batch.push(n);
        }
        boxes += batch.len();
        let outcomes: Vec<Outcome<N>> = if batch.len() >= 64 {
            batch.par_drain(..).map(&process).collect()
        } else {
            batch.drain(..).map(&process).collect()
        };
        for o in outcomes {
            match o {
                Outcome::Pruned => {}
                Outcome::Certified(ub) => max_ub = max_ub.max(ub),
                Outcome::Counterexample(x, value, v) => {
                    return Certificate::Counterexample {
                        x: x.iter().copied().collect(),
                        value,
                        v,
                    };
                }
                Outcome::Unresolved => unresolved += 1,
                Outcome::Split(a, c) => {
                    heap.push(a);
                    heap.push(c);
                }
            }
        }
    }
    let elapsed = start.elapsed().as_secs_f64();
    if unresolved > 0 {
        return Certificate::Inconclusive {
            b,
            unresolved,
            boxes,
            elapsed,
        };
    }
    Certificate::Certified {
        b,
        rho,
        boxes,
        max_upper_bound: max_ub.min(0.0),
        elapsed,
    }
}
