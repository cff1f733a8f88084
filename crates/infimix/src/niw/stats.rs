//! Weighted sufficient statistics (W, x_bar, S) of a set of points.

use serde::{Deserialize, Serialize};

/// Weighted sufficient statistics of a set of points: total weight W, weighted mean
/// x_bar and weighted scatter S = sum_i w_i (x_i - x_bar)(x_i - x_bar)^T, kept by a
/// weighted Welford recursion (West 1979) so that data far from the origin loses
/// no precision.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WeightedStats {
    d: usize,
    w: f64,
    mean: Vec<f64>,
    /// Row-major d x d.
    scatter: Vec<f64>,
}

impl WeightedStats {
    /// Empty statistics in dimension d.
    pub fn new(d: usize) -> Self {
        WeightedStats {
            d,
            w: 0.0,
            mean: vec![0.0; d],
            scatter: vec![0.0; d * d],
        }
    }

    /// Empties the statistics (no points), keeping the buffers.
    pub fn clear(&mut self) {
        self.w = 0.0;
        self.mean.iter_mut().for_each(|v| *v = 0.0);
        self.scatter.iter_mut().for_each(|v| *v = 0.0);
    }

    /// Statistics of the points `data` (flat, n x d) with optional weights.
    pub fn from_points(data: &[f64], d: usize, weights: Option<&[f64]>) -> Self {
        let mut s = Self::new(d);
        for (i, x) in data.chunks_exact(d).enumerate() {
            s.observe(x, weights.map_or(1.0, |w| w[i]));
        }
        s
    }

    /// Statistics given by their parts: total weight `w` (finite, >= 0), mean and
    /// scatter (row-major d x d) of lengths d and d^2.
    pub fn from_parts(w: f64, mean: Vec<f64>, scatter: Vec<f64>) -> Self {
        let d = mean.len();
        debug_assert_eq!(scatter.len(), d * d);
        WeightedStats {
            d,
            w,
            mean,
            scatter,
        }
    }

    /// Total weight W.
    pub fn weight(&self) -> f64 {
        self.w
    }
    /// Weighted mean x_bar (zero when W = 0).
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }
    /// Weighted scatter S (row-major).
    pub fn scatter(&self) -> &[f64] {
        &self.scatter
    }
    /// Dimension.
    pub fn dim(&self) -> usize {
        self.d
    }

    /// Adds point x with weight w.
    pub fn observe(&mut self, x: &[f64], w: f64) {
        if w == 0.0 {
            return;
        }
        let d = self.d;
        let w_new = self.w + w;
        // delta = x - mean_old; mean += (w / W_new) delta;
        // S += w * delta (x - mean_new)^T = (w W_old / W_new) delta delta^T.
        let c = w * self.w / w_new;
        for i in 0..d {
            let di = x[i] - self.mean[i];
            for j in 0..d {
                self.scatter[i * d + j] += c * di * (x[j] - self.mean[j]);
            }
        }
        for i in 0..d {
            self.mean[i] += (w / w_new) * (x[i] - self.mean[i]);
        }
        self.w = w_new;
    }

    /// Removes point x with weight w (the inverse of [`observe`](Self::observe)).
    pub fn forget(&mut self, x: &[f64], w: f64) {
        if w == 0.0 {
            return;
        }
        let d = self.d;
        let w_new = self.w - w;
        if w_new <= 1e-12 * self.w.max(1.0) {
            *self = Self::new(d);
            return;
        }
        // mean_old = (W mean - w x) / W_new; S -= (w W_new / W) (x - mean_old)(x - mean_old)^T
        for i in 0..d {
            self.mean[i] = (self.w * self.mean[i] - w * x[i]) / w_new;
        }
        let c = w * w_new / self.w;
        for i in 0..d {
            let di = x[i] - self.mean[i];
            for j in 0..d {
                self.scatter[i * d + j] -= c * di * (x[j] - self.mean[j]);
            }
        }
        self.w = w_new;
    }

    /// Merges another set's statistics into this one (Chan et al. 1979).
    pub fn merge(&mut self, other: &WeightedStats) {
        if other.w == 0.0 {
            return;
        }
        if self.w == 0.0 {
            *self = other.clone();
            return;
        }
        let d = self.d;
        let w_new = self.w + other.w;
        let c = self.w * other.w / w_new;
        for i in 0..d {
            let di = other.mean[i] - self.mean[i];
            for j in 0..d {
                let dj = other.mean[j] - self.mean[j];
                self.scatter[i * d + j] += other.scatter[i * d + j] + c * di * dj;
            }
        }
        for i in 0..d {
            self.mean[i] += (other.w / w_new) * (other.mean[i] - self.mean[i]);
        }
        self.w = w_new;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::niw::fixtures::pts;
    use approx::assert_relative_eq;

    #[test]
    fn observe_then_forget_is_identity_and_merge_matches_batch() {
        let x = pts();
        let mut s = WeightedStats::from_points(&x[..6], 2, None);
        let before = s.clone();
        s.observe(&x[6..8], 1.7);
        s.forget(&x[6..8], 1.7);
        assert_relative_eq!(s.weight(), before.weight(), epsilon = 1e-12);
        for j in 0..4 {
            assert_relative_eq!(s.scatter()[j], before.scatter()[j], epsilon = 1e-12);
        }
        let mut a = WeightedStats::from_points(&x[..4], 2, None);
        let b = WeightedStats::from_points(&x[4..], 2, None);
        a.merge(&b);
        let all = WeightedStats::from_points(&x, 2, None);
        for j in 0..4 {
            assert_relative_eq!(a.scatter()[j], all.scatter()[j], epsilon = 1e-12);
        }
        assert_relative_eq!(a.mean()[0], all.mean()[0], epsilon = 1e-12);
    }
}
