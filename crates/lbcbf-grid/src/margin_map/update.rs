//! Obstacle updates: a slot replaced, added or removed, and the points it affects recomputed.

use super::*;

impl MarginMap {
    /// Replaces obstacle slot `k` (or clears it with `None`) and recomputes
    /// only the affected points: those whose nearest obstacle was the old
    /// one, and those within the pruning distance of the new one. Returns the
    /// number of points recomputed.
    pub(super) fn replace_slot(&mut self, k: usize, new: Option<Slot>) -> usize {
        let aabbs = [
            self.slots[k].as_ref().map(|s| (s.lo, s.hi)),
            new.as_ref().map(|s| (s.lo, s.hi)),
        ];
        let old_box = self.slots[k]
            .as_ref()
            .map(|s| self.influence_box(&s.lo, &s.hi));
        let new_box = new.as_ref().map(|s| self.influence_box(&s.lo, &s.hi));
        self.slots[k] = new;
        let bx = match (old_box, new_box) {
            (Some(a), Some(b)) => a.union(&b),
            (Some(a), None) | (None, Some(a)) => a,
            (None, None) => return 0,
        };
        let change = Change {
            slot: k as u32,
            new: new_box,
            aabbs,
            pad: self.s_b / self.metric.sigma_min(),
        };
        let touched = self.compute_box(bx, Some(&change), Fresh::default());
        self.repair_hull(bx);
        touched
    }

    /// Repairs the hull (if any) over the box `bx` of changed points, or
    /// rebuilds it when the repair cannot.
    pub(crate) fn repair_hull(&mut self, bx: IndexBox) {
        let repaired = match &mut self.hull {
            Some(h) => h.update(&self.lift, &self.w, bx),
            None => true,
        };
        if !repaired {
            self.hull_rebuilds += 1;
            self.refresh_hull();
        }
    }

    pub(super) fn inflate_validated(&self, obstacle: &Obstacle) -> Result<Slot, GridError> {
        let o = obstacle.validated()?;
        let shape = inflate(&o, self.robot_radius, self.settings.inflation);
        Ok(slot(&shape, &self.metric))
    }

    /// Moves (replaces) obstacle `index` (an index into the world's
    /// obstacles, in order) and updates only the affected points. Returns the
    /// number of points recomputed.
    pub fn set_obstacle(&mut self, index: usize, obstacle: &Obstacle) -> Result<usize, GridError> {
        // a removed index may be set again (its slot stays reserved); an
        // index past usize::MAX - walls is out of range, never a wall's slot
        let Some(k) = index
            .checked_add(self.n_walls)
            .filter(|&k| k < self.slots.len())
        else {
            return Err(GridError::NoSuchObstacle {
                index,
                len: self.slots.len() - self.n_walls,
            });
        };
        let s = self.inflate_validated(obstacle)?;
        Ok(self.replace_slot(k, Some(s)))
    }

    /// Adds an obstacle; returns its index (for later updates).
    pub fn add_obstacle(&mut self, obstacle: &Obstacle) -> Result<usize, GridError> {
        let s = self.inflate_validated(obstacle)?;
        self.slots.push(None);
        let k = self.slots.len() - 1;
        self.replace_slot(k, Some(s));
        Ok(k - self.n_walls)
    }

    /// Removes obstacle `index` (its index stays reserved; later indices do
    /// not shift). Returns the number of points recomputed.
    pub fn remove_obstacle(&mut self, index: usize) -> Result<usize, GridError> {
        let k = self.slot_index(index)?;
        Ok(self.replace_slot(k, None))
    }

    pub(super) fn slot_index(&self, index: usize) -> Result<usize, GridError> {
        let k = index.checked_add(self.n_walls);
        if let Some(k) = k.filter(|&k| k < self.slots.len() && self.slots[k].is_some()) {
            Ok(k)
        } else {
            Err(GridError::NoSuchObstacle {
                index,
                len: self.slots.len() - self.n_walls,
            })
        }
    }
}
