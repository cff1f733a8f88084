//! The uncollapsed sampler (the thesis's Algorithm 1 as written): labels drawn
//! given the component parameters theta_k, and theta_k drawn from its NIW
//! posterior after each label sweep.

use super::GibbsSampler;
use crate::dist::Multivariate;
use crate::dist::mvnormal::MvNormal;
use crate::dpmm::gibbs::params::{Variant, Weighting};
use crate::dpmm::mixture::Mixture;
use crate::error::{Error, Result};
use rand::Rng;

impl GibbsSampler {
    /// The uncollapsed sampler's labels (thesis Algorithm 1, step 2).
    pub(super) fn sweep_uncollapsed<R: Rng + ?Sized>(&mut self, rng: &mut R) -> Result<()> {
        for idx in 0..self.active_points.len() {
            let i = self.active_points[idx];
            self.remove_point(i);
            match self.draw_label_uncollapsed(i, rng)? {
                Some(k) => self.add_point(i, k),
                None => {
                    let k = self.open_slot();
                    self.add_point(i, k);
                    // Step 2.e: theta_{K+1} from the posterior given x_i.
                    self.theta[k] = Some(self.sample_theta(k, rng)?);
                }
            }
        }
        Ok(())
    }

    /// Draws a slot for point i from the uncollapsed conditional, given theta.
    fn draw_label_uncollapsed<R: Rng + ?Sized>(
        &mut self,
        i: usize,
        rng: &mut R,
    ) -> Result<Option<usize>> {
        let w = self.label_weight(i);
        let new_lp = self.alpha.ln() + self.new_table[i];
        self.draw_slot(new_lp, rng, |s, k| {
            let x = &s.data[i * s.d..(i + 1) * s.d];
            let lik = match &s.theta[k] {
                Some(t) => t.log_pdf_with(x, &mut s.work),
                None => {
                    return Err(Error::numerical(
                        "uncollapsed sampler lost a component's parameters",
                    ));
                }
            };
            Ok(s.ln_crp_join(k, w) + w * lik)
        })
    }

    fn sample_theta<R: Rng + ?Sized>(&self, k: usize, rng: &mut R) -> Result<MvNormal> {
        let post = self.slots[k].posterior();
        post.sample(rng)
    }

    /// Step 3 of the thesis's Algorithm 1: theta_k ~ NIW posterior of cluster k.
    pub(super) fn sample_thetas<R: Rng + ?Sized>(&mut self, rng: &mut R) -> Result<()> {
        for idx in 0..self.occupied.len() {
            let k = self.occupied[idx];
            self.theta[k] = Some(self.sample_theta(k, rng)?);
        }
        Ok(())
    }

    /// The uncollapsed sampler's current component parameters theta_k as a
    /// mixture, weighted by the clusters' label weights (counts under
    /// [`Weighting::StatisticsOnly`]), in the order of [`labels`](Self::labels),
    /// in the data's frame.
    /// Errors for the collapsed sampler, which keeps no theta.
    pub fn sampled_mixture(&self) -> Result<Mixture> {
        if self.params.variant != Variant::Uncollapsed {
            return Err(Error::param(
                "sampled_mixture needs the uncollapsed sampler; use mixture() instead",
            ));
        }
        let order = self.cluster_order();
        let mut weights = Vec::with_capacity(order.len());
        let mut means = Vec::with_capacity(order.len());
        let mut covs = Vec::with_capacity(order.len());
        for &k in &order {
            let theta = self.theta[k].as_ref().ok_or_else(|| {
                Error::numerical("uncollapsed sampler lost a component's parameters")
            })?;
            weights.push(match self.params.weighting {
                Weighting::Full => self.slots[k].weight,
                Weighting::StatisticsOnly => self.slots[k].count as f64,
            });
            means.push(theta.mean().to_vec());
            covs.push(theta.covariance());
        }
        self.shift.mixture(weights, means, covs)
    }
}
