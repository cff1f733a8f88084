//! The sub-policies of `dp-reps` (steps 2 and 3 of the iteration): each
//! sub-policy's REPS weights, the DP mixture fit of its particles, and the
//! children it splits into or the one Gaussian it is updated to.

use super::{DpReps, Events};
use crate::dpmm::gibbs::SplitMergeParams;
use crate::dpmm::gibbs::{Estimate, GibbsParams, GibbsSampler, Init, run_chain};
use crate::error::{Error, Result};
use crate::linalg::forward_solve_sq_norm;
use crate::niw::NiwPrior;
use crate::search::gaussian::GaussianSearch;
use crate::search::reps::{solve_reps, weighted_gaussian_fit};
use crate::search::resample::systematic;
use nalgebra::DMatrix;
use rand::rngs::ChaCha8Rng;

/// One live sub-policy.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct SubPolicy {
    pub(super) dist: GaussianSearch,
    pub(super) best_x: Vec<f64>,
    pub(super) best_reward: f64,
    pub(super) last_improved: usize,
    /// `max R - min R` over the last batch this sub-policy drew; `None` for a
    /// new sub-policy (split off or spawned), whose members were drawn by
    /// another distribution and may be a few close samples.
    pub(super) spread: Option<f64>,
    /// Set while the sub-policy is on probation (see [`Suspect`]).
    pub(super) suspect: Option<Suspect>,
}

/// A sub-policy on probation: it was spawned from a candidate that a
/// hill-valley test put in the basin of a found solution, the `reference`.
///
/// Far from the optima that test is weak: a sample whose reward is far below
/// the reference's sees the reward rise all along the segment to it whichever
/// basin it lies in (in 20 dimensions a uniform sample is never near an
/// optimum, and every candidate of an exploration after the first was rejected
/// so). So when an exploration round would otherwise spawn nothing, its best
/// candidate rejected by a found solution climbs on probation, and the test is
/// repeated when it has come halfway to the reference: a sub-policy in the
/// reference's basin is then near it, and no valley drops it; one in another
/// basin shows the valley and goes on untested.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Suspect {
    /// The found solution the candidate was put with, and its reward.
    pub(super) reference: Vec<f64>,
    pub(super) reference_reward: f64,
    /// The distance from the candidate's anchor to the reference.
    pub(super) start: f64,
    /// The anchor's novelty, when basins were modelled (see
    /// [`super::basins`]): what ranks the round's rejected candidates.
    pub(super) novelty: Option<f64>,
    /// The repeated test once scheduled: its reward floor (the lower of the
    /// sub-policy's best reward then and the reference's) and its probes.
    pub(super) retest: Option<(f64, Vec<Vec<f64>>)>,
    /// The repeated test found a valley: the sub-policy is in a basin of its
    /// own and is not tested again (it still counts as a new mode only if it
    /// retires as a new good solution).
    pub(super) cleared: bool,
}

impl DpReps {
    /// Fits a DP mixture to the REPS particles of `points` (whitened by `whiten`)
    /// and returns the clusters with at least `min_particles` particles and `d + 1`
    /// distinct samples, as lists of sample indices.
    pub(super) fn dp_clusters(
        &self,
        points: &[Vec<f64>],
        weights: &[f64],
        ess: f64,
        whiten: &dyn Fn(&[f64], &mut [f64]),
        sweeps: usize,
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<Vec<usize>>> {
        let d = self.bounds.dim();
        let m = (ess.ceil() as usize).max(1);
        let mult = systematic(weights, m, rng);
        let kept: Vec<usize> = (0..points.len()).filter(|&i| mult[i] > 0).collect();
        if kept.len() < 2 {
            return Ok(vec![kept]);
        }
        let mut y = vec![0.0; kept.len() * d];
        for (r, &i) in kept.iter().enumerate() {
            whiten(&points[i], &mut y[r * d..(r + 1) * d]);
        }
        let w: Vec<f64> = kept.iter().map(|&i| mult[i] as f64).collect();
        let prior = NiwPrior::from_data(&y, d, Some(&w))?;
        let params = GibbsParams {
            concentration: self.params.mixture.concentration,
            split_merge: SplitMergeParams::default(),
            ..GibbsParams::default()
        };
        // Only the labels of the chosen state are used: no mixture is built.
        let mut sampler = GibbsSampler::new(prior, &y, Some(&w), params, &Init::OneCluster, rng)?;
        let keep = |s: &GibbsSampler| Ok(s.labels());
        let labels = run_chain(
            &mut sampler,
            sweeps,
            Estimate::MaxJoint,
            rng,
            keep,
            |_, _| std::ops::ControlFlow::Continue(()),
        )?
        .kept;
        let k = labels.iter().copied().max().unwrap_or(0) + 1;
        let mut clusters: Vec<Vec<usize>> = vec![Vec::new(); k];
        let mut mass = vec![0usize; k];
        for (r, &i) in kept.iter().enumerate() {
            clusters[labels[r]].push(i);
            mass[labels[r]] += mult[i];
        }
        // A cluster also needs d + 1 distinct samples: resampling repeats the
        // heaviest samples, and the fit of fewer distinct points is singular (held
        // up only by the ridge), a sub-policy collapsed where it stands.
        let min = self.params.min_particles(d);
        Ok(clusters
            .into_iter()
            .zip(mass)
            .filter(|(c, m)| *m >= min && c.len() > d)
            .map(|(c, _)| c)
            .collect())
    }

    /// The weighted Gaussian of the members (weights renormalised) as a new
    /// sub-policy, with its best member.
    ///
    /// With `old_mean`, the covariance is taken about the old mean instead of the
    /// new one: Sigma = sum_i d_i (x_i - mu_old)(x_i - mu_old)^T / Z
    /// = Sigma_fit + (sum d / Z) delta delta^T with delta = mu_new - mu_old, so that a
    /// sub-policy moving along a slope keeps its spread in the direction it moves.
    pub(super) fn child(
        &self,
        points: &[Vec<f64>],
        rewards: &[f64],
        weights: &[f64],
        members: &[usize],
        old_mean: Option<&[f64]>,
    ) -> Result<SubPolicy> {
        let d = self.bounds.dim();
        let flat: Vec<f64> = members
            .iter()
            .flat_map(|&i| points[i].iter().copied())
            .collect();
        let w: Vec<f64> = members.iter().map(|&i| weights[i]).collect();
        let fit = weighted_gaussian_fit(&flat, d, &w, &self.ridge())?;
        let mut cov = fit.cov.clone();
        if let Some(m0) = old_mean {
            let sw: f64 = w.iter().sum();
            let sw2: f64 = w.iter().map(|v| v * v).sum();
            let z = (sw * sw - sw2) / sw;
            if z > 0.0 {
                let delta: Vec<f64> = fit.mean.iter().zip(m0).map(|(a, b)| a - b).collect();
                for i in 0..d {
                    for j in 0..d {
                        cov[i * d + j] += sw / z * delta[i] * delta[j];
                    }
                }
            }
        }
        // The augmented covariance is positive definite in exact arithmetic; when
        // rounding makes it numerically singular (a collapsed fit plus a large
        // shift), fall back to the plain fit, whose factorisation succeeded.
        let dist = match GaussianSearch::new(
            fit.mean.clone(),
            cov,
            self.bounds.clone(),
            self.params.max_resamples,
        ) {
            Ok(g) => g,
            Err(_) => GaussianSearch::new(
                fit.mean,
                fit.cov,
                self.bounds.clone(),
                self.params.max_resamples,
            )?,
        };
        let best = members
            .iter()
            .copied()
            .max_by(|&a, &b| {
                rewards[a]
                    .partial_cmp(&rewards[b])
                    .unwrap_or(std::cmp::Ordering::Equal)
            })
            .ok_or_else(|| Error::numerical("dp-reps: empty cluster"))?;
        let worst = members
            .iter()
            .map(|&i| rewards[i])
            .fold(f64::INFINITY, f64::min);
        Ok(SubPolicy {
            dist,
            best_x: points[best].clone(),
            best_reward: rewards[best],
            last_improved: self.iteration,
            spread: Some(rewards[best] - worst),
            suspect: None,
        })
    }

    /// Step 2 and 3 for one sub-policy: its REPS weights, DP refit, and children.
    pub(super) fn update_component(
        &self,
        c: &SubPolicy,
        points: &[Vec<f64>],
        rewards: &[f64],
        rng: &mut ChaCha8Rng,
        ev: &mut Events,
    ) -> Result<Vec<SubPolicy>> {
        let d = self.bounds.dim();
        let sol = solve_reps(rewards, self.params.epsilon)?;
        let chol = c.dist.chol().clone();
        let mean = c.dist.mean().to_vec();
        let whiten = move |x: &[f64], out: &mut [f64]| {
            let diff: Vec<f64> = x.iter().zip(&mean).map(|(a, b)| a - b).collect();
            forward_solve_sq_norm(chol.as_slice(), d, &diff, out);
        };
        let clusters = self.dp_clusters(
            points,
            &sol.weights,
            sol.ess,
            &whiten,
            self.params.mixture.sweeps,
            rng,
        )?;
        if clusters.len() >= 2 {
            ev.splits += 1;
            return clusters
                .iter()
                .map(|m| {
                    let mut child = self.child(points, rewards, &sol.weights, m, None)?;
                    child.spread = None;
                    Ok(child)
                })
                .collect();
        }
        let all: Vec<usize> = (0..points.len()).collect();
        let mut next = self.child(points, rewards, &sol.weights, &all, Some(c.dist.mean()))?;
        let rate = self.params.shape_rate(d);
        if rate < 1.0 {
            let cov = learn_shape(&c.dist, next.dist.cov(), rate);
            // Rounding can leave the blend of two positive definite matrices
            // numerically singular: the plain fit is kept then.
            if let Ok(g) = GaussianSearch::new(
                next.dist.mean().to_vec(),
                cov,
                self.bounds.clone(),
                self.params.max_resamples,
            ) {
                next.dist = g;
            }
        }
        if c.best_reward >= next.best_reward {
            next.best_x = c.best_x.clone();
            next.best_reward = c.best_reward;
            next.last_improved = c.last_improved;
        }
        Ok(vec![next])
    }
}

/// The covariance of a sub-policy's next Gaussian when its batch is too small
/// to estimate a full covariance alone: the scale of the weighted fit
/// `Sigma_fit`, the shape learned at `rate`,
///
/// ```text
/// Sigma' = rate Sigma_fit + (1 - rate) tau Sigma_old,   tau = tr(Sigma_old^{-1} Sigma_fit) / d,
/// ```
///
/// so that the KL-bounded contraction (the trace) is taken whole and the shape
/// averages over about 1 / rate batches (the rank-mu update of CMA-ES learns
/// the covariance at a rate of about mu_eff / d^2 for the same reason; Hansen
/// 2016, "The CMA evolution strategy: a tutorial", section 3.3).
fn learn_shape(old: &GaussianSearch, fit: &[f64], rate: f64) -> Vec<f64> {
    let d = old.dim();
    let l = old.chol().l_matrix();
    let s = DMatrix::from_row_slice(d, d, fit);
    // tr(L^{-1} Sigma_fit L^{-T}); L is a Cholesky factor (positive diagonal),
    // so the solves succeed.
    let tau = l
        .solve_lower_triangular(&s)
        .and_then(|m| l.solve_lower_triangular(&m.transpose()))
        .map_or(1.0, |w| w.trace() / d as f64);
    old.cov()
        .iter()
        .zip(fit)
        .map(|(a, b)| rate * b + (1.0 - rate) * tau * a)
        .collect()
}

/// (x - mu)^T Sigma^{-1} (x - mu) under a sub-policy's Gaussian; `scratch` has
/// length d (the callers' loops run it for every pair of sub-policies and every
/// archived solution, so it allocates nothing).
pub(super) fn mahalanobis2(g: &GaussianSearch, x: &[f64], scratch: &mut [f64]) -> f64 {
    for ((r, a), b) in scratch.iter_mut().zip(x).zip(g.mean()) {
        *r = a - b;
    }
    g.chol().inv_quad_form_in_place(scratch)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problems::Bounds;

    /// The learned shape keeps the fit's scale, tr(Sigma_old^{-1} Sigma'), and
    /// moves the shape a `rate` of the way: rate 1 is the fit itself.
    #[test]
    fn shape_learning_keeps_the_scale_and_moves_the_shape_at_its_rate() {
        let d = 3;
        let bounds = Bounds::cube(d, -10.0, 10.0).unwrap();
        let old_cov = vec![4.0, 1.0, 0.0, 1.0, 2.0, 0.5, 0.0, 0.5, 1.0];
        let old = GaussianSearch::new(vec![0.0; d], old_cov.clone(), bounds, 0).unwrap();
        let fit = vec![0.5, 0.0, 0.1, 0.0, 0.2, 0.0, 0.1, 0.0, 0.9];
        let inv = DMatrix::from_row_slice(d, d, &old_cov)
            .try_inverse()
            .unwrap();
        let scale = |c: &[f64]| (&inv * DMatrix::from_row_slice(d, d, c)).trace();
        for rate in [0.25, 0.5, 1.0] {
            let new = learn_shape(&old, &fit, rate);
            assert!((scale(&new) - scale(&fit)).abs() < 1e-12, "rate {rate}");
            let tau = scale(&fit) / d as f64;
            for ((n, f), o) in new.iter().zip(&fit).zip(&old_cov) {
                assert!((n - (rate * f + (1.0 - rate) * tau * o)).abs() < 1e-12);
            }
        }
        assert_eq!(learn_shape(&old, &fit, 1.0), fit);
    }
}
