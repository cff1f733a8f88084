//! Quadratic models of the basins `dp-reps` has found, and the novelty of an
//! exploration sample under them: how much better its reward is than any found
//! basin explains.
//!
//! A sub-policy converged on a top y of reward R(y) leaves its covariance
//! Sigma_y: under REPS on a quadratic top R(x) = R(y) - (x - y)^T A (x - y) the
//! precision of the search distribution accumulates multiples of A (the
//! reweighted Gaussian of N(mu, Sigma) has precision Sigma^{-1} + 2 A / eta), so
//! the shape of Sigma_y is that of A^{-1}. With the shape normalised to
//! determinant 1, S_y = Sigma_y / |Sigma_y|^{1/d}, and
//! m_y(x)^2 = (x - y)^T S_y^{-1} (x - y), the basin's model is
//!
//! ```text
//! R_y(x) = R(y) - a_y m_y(x)^2,
//! ```
//!
//! whose scale a_y is estimated from the exploration batch itself: among the
//! samples whose nearest model (in m_y) is y, the 0.9 quantile of
//! (R(y) - R(x)) / m_y(x)^2. (In y's own basin that ratio is a_y for every
//! sample of an exact quadratic; a sample of another basin lies above y's
//! slope, at a smaller ratio, so a high quantile is y's own.) The novelty of a
//! sample is
//!
//! ```text
//! nu(x) = R(x) - max_y R_y(x),
//! ```
//!
//! about 0 in a found basin and positive where the reward is better than every
//! found basin explains: in an unfound one. In `exploration.novelty_from_dim`
//! (default 6) dimensions or more, once a basin is modelled, one exploration
//! round in `exploration.novelty_period` (default 2) uses it in place of the
//! reward for its weights, anchors and probation. Why: in 10
//! to 20 dimensions a uniform sample is never near an optimum, and the best
//! samples of a batch lie in the flattest, widest funnels; on 20-D funnels the
//! 500 best of 20 000 uniform samples held 0 or 1 of a funnel whose basin is
//! 0.4% or 3.5% of the box, so that no anchor ever lay in it (docs/algorithm.md).

use crate::search::gaussian::GaussianSearch;

/// The quantile of the ratios (R(y) - R(x)) / m_y(x)^2 taken as a basin's
/// curvature a_y (module docs).
const CURVATURE_QUANTILE: f64 = 0.9;

/// A found basin: the good solution a sub-policy converged on, and that
/// sub-policy's last distribution (whose covariance gives the basin's shape).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct BasinModel {
    /// The top y: the sub-policy's best sample.
    pub(super) top: Vec<f64>,
    /// R(y).
    pub(super) reward: f64,
    /// The converged sub-policy's Gaussian; only its covariance is used.
    pub(super) shape: GaussianSearch,
}

impl BasinModel {
    /// m_y(x)^2 = |Sigma_y|^{1/d} (x - y)^T Sigma_y^{-1} (x - y) under the
    /// determinant-1 shape, given `det_scale` = |Sigma_y|^{1/d} (computed once
    /// per model by [`Self::det_scale`]) and `scratch` of length d.
    fn shape_distance2(&self, x: &[f64], det_scale: f64, scratch: &mut [f64]) -> f64 {
        for ((s, a), b) in scratch.iter_mut().zip(x).zip(&self.top) {
            *s = a - b;
        }
        self.shape.chol().inv_quad_form_in_place(scratch) * det_scale
    }

    /// |Sigma_y|^{1/d} = exp(ln |Sigma_y| / d).
    fn det_scale(&self) -> f64 {
        (self.shape.chol().log_det() / self.top.len() as f64).exp()
    }
}

/// The novelty nu(x_i) of every sample under `models` (module docs); `None`
/// when there is no model, or none that a sample is nearest to.
pub(super) fn novelty(
    models: &[BasinModel],
    points: &[Vec<f64>],
    rewards: &[f64],
) -> Option<Vec<f64>> {
    if models.is_empty() || points.is_empty() {
        return None;
    }
    let n = points.len();
    let d = points[0].len();
    let mut scratch = vec![0.0; d];
    // m2[b * n + i] = m_b(x_i)^2.
    let mut m2 = vec![0.0; models.len() * n];
    for (b, model) in models.iter().enumerate() {
        let det_scale = model.det_scale();
        for (i, x) in points.iter().enumerate() {
            m2[b * n + i] = model.shape_distance2(x, det_scale, &mut scratch);
        }
    }
    let mut ratios: Vec<Vec<f64>> = vec![Vec::new(); models.len()];
    for i in 0..n {
        let nearest = (0..models.len())
            .min_by(|&p, &q| m2[p * n + i].total_cmp(&m2[q * n + i]))
            .unwrap_or(0);
        let gap = models[nearest].reward - rewards[i];
        let m = m2[nearest * n + i];
        if m > 0.0 && gap > 0.0 {
            ratios[nearest].push(gap / m);
        }
    }
    // a_b, or None for a model that no sample is nearest to (it explains nothing).
    let curvature: Vec<Option<f64>> = ratios
        .into_iter()
        .map(|mut r| {
            if r.is_empty() {
                return None;
            }
            r.sort_by(f64::total_cmp);
            Some(r[((r.len() - 1) as f64 * CURVATURE_QUANTILE).round() as usize])
        })
        .collect();
    if curvature.iter().all(Option::is_none) {
        return None;
    }
    Some(
        (0..n)
            .map(|i| {
                let explained = models
                    .iter()
                    .zip(&curvature)
                    .enumerate()
                    .filter_map(|(b, (model, a))| a.map(|a| model.reward - a * m2[b * n + i]))
                    .fold(f64::NEG_INFINITY, f64::max);
                rewards[i] - explained
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problems::Bounds;
    use rand::rngs::ChaCha8Rng;
    use rand::{RngExt, SeedableRng};

    /// Two quadratic basins in 6-D, R(x) = -min_k a_k (x - c_k)^T A_k (x - c_k),
    /// the first found and modelled with the shape of A_1^{-1} at an arbitrary
    /// scale: its own samples are explained (novelty 0 to rounding), the
    /// samples of the second basin are not (novelty > 0), although many of
    /// them have worse rewards than samples of the first.
    #[test]
    fn samples_of_an_unfound_quadratic_basin_are_novel() {
        let d = 6;
        let bounds = Bounds::cube(d, -5.0, 5.0).unwrap();
        let c1 = vec![-2.0; d];
        let c2 = vec![2.5; d];
        // A_1 = diag(1, 2, ..., 6) / 2, a steep A_2 = 8 I.
        let q1 = |x: &[f64]| -> f64 {
            x.iter()
                .zip(&c1)
                .enumerate()
                .map(|(j, (a, b))| (j + 1) as f64 / 2.0 * (a - b) * (a - b))
                .sum()
        };
        let q2 = |x: &[f64]| -> f64 { 8.0 * crate::linalg::euclidean(x, &c2).powi(2) };
        let mut cov = vec![0.0; d * d];
        for j in 0..d {
            // Sigma = 1e-6 A_1^{-1}: the scale of a converged sub-policy.
            cov[j * d + j] = 1e-6 * 2.0 / (j + 1) as f64;
        }
        let model = BasinModel {
            top: c1.clone(),
            reward: 0.0,
            shape: GaussianSearch::new(c1.clone(), cov, bounds, 0).unwrap(),
        };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let points: Vec<Vec<f64>> = (0..4000)
            .map(|_| (0..d).map(|_| 10.0 * rng.random::<f64>() - 5.0).collect())
            .collect();
        let rewards: Vec<f64> = points.iter().map(|x| -q1(x).min(q2(x))).collect();
        let nu = novelty(std::slice::from_ref(&model), &points, &rewards).unwrap();
        let (mut own, mut other) = (0, 0);
        for (x, v) in points.iter().zip(&nu) {
            if q1(x) <= q2(x) {
                own += 1;
                assert!(v.abs() < 1e-9 * q1(x).max(1.0), "own basin: {v}");
            } else {
                other += 1;
                assert!(*v > 0.0, "other basin: {v}");
            }
        }
        assert!(own > 100 && other > 100, "{own} {other}");
        // Without a model there is nothing to be novel against.
        assert!(novelty(&[], &points, &rewards).is_none());
    }
}
