//! The archive of `dp-reps`: the best samples of retired sub-policies, merged
//! within `duplicate_radius`, from which the solutions are reported.

use super::DpReps;
use crate::linalg::euclidean as dist;
use crate::search::ask_tell::Solution;

impl DpReps {
    /// The archived solutions within `report_tolerance` of the best archived one.
    pub(super) fn good_archived(&self) -> Vec<&Solution> {
        let best = self
            .archive
            .iter()
            .map(|s| s.reward)
            .fold(f64::NEG_INFINITY, f64::max);
        self.archive
            .iter()
            .filter(|s| s.reward >= best - self.params.report_tolerance)
            .collect()
    }

    /// Adds `(x, reward)` to `archive`, or keeps the better of it and an
    /// archived solution within `radius`; returns whether it was new.
    pub(super) fn archive_insert(
        archive: &mut Vec<Solution>,
        x: Vec<f64>,
        reward: f64,
        radius: f64,
    ) -> bool {
        if let Some(s) = archive.iter_mut().find(|s| dist(&s.x, &x) <= radius) {
            if reward > s.reward {
                s.x = x;
                s.reward = reward;
            }
            return false;
        }
        archive.push(Solution {
            x,
            reward,
            weight: 0.0,
        });
        true
    }
}
