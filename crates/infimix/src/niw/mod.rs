//! The Normal-inverse-Wishart prior NIW(mu_0, kappa_0, Psi_0, nu_0), conjugate to a
//! Gaussian with unknown mean and covariance (thesis 4.1.1; Murphy 2012, 4.6.3).
//!
//! Generative form: Sigma ~ IW(Psi_0, nu_0), mu | Sigma ~ N(mu_0, Sigma / kappa_0).
//!
//! **Weights.** A sample weight w_i >= 0 is a real multiplicity: the likelihood of
//! point i is N(x_i | mu, Sigma)^{w_i}. Integer weight m gives exactly the sufficient
//! statistics and marginal likelihood of m copies of the point. With W = sum_i w_i,
//! x_bar the weighted mean and S = sum_i w_i (x_i - x_bar)(x_i - x_bar)^T the weighted
//! scatter, the posterior is NIW(mu_n, kappa_n, Psi_n, nu_n) with (Murphy 2012,
//! eqs. 4.210-4.213, n replaced by W)
//!
//! ```text
//! kappa_n = kappa_0 + W            nu_n = nu_0 + W
//! mu_n    = (kappa_0 mu_0 + W x_bar) / kappa_n
//! Psi_n   = Psi_0 + S + (kappa_0 W / kappa_n) (x_bar - mu_0)(x_bar - mu_0)^T
//! ```
//!
//! and the log marginal likelihood (thesis 4.1.1; Murphy 2012, eq. 4.214) is
//!
//! ```text
//! ln m(X) = -(d W / 2) ln pi + ln Gamma_d(nu_n / 2) - ln Gamma_d(nu_0 / 2)
//!           + (nu_0 / 2) ln|Psi_0| - (nu_n / 2) ln|Psi_n| + (d / 2) ln(kappa_0 / kappa_n).
//! ```
//!
//! The posterior predictive of one new point (weight 1) is a multivariate Student-t
//! with nu_n - d + 1 degrees of freedom, location mu_n and scale
//! Psi_n (kappa_n + 1) / (kappa_n (nu_n - d + 1)) (Murphy 2012, eq. 4.215).
//!
//! [`ClusterCache`] keeps one cluster's posterior with a Cholesky factor of Psi_n that
//! is updated by rank-one changes when a point joins or leaves, so that the Gibbs
//! sampler's predictive densities cost one triangular solve each.
//!
//! The code follows the maths: [`NiwPrior`] (and [`check_data`], which every fit
//! uses on its input) in `prior`, [`NiwPosterior`] in `posterior`,
//! [`WeightedStats`] in `stats` and [`ClusterCache`] with its cached terms in
//! `cache`.

mod cache;
mod hyper;
mod posterior;
mod prior;
mod resolution;
mod stats;

pub use cache::ClusterCache;
pub(crate) use cache::LAZY_INVERSE_FROM_D;
pub use hyper::{BaseMeasure, HyperPoint, NiwHyperprior};
pub use posterior::NiwPosterior;
pub(crate) use prior::data_moments;
pub use prior::{NiwParams, NiwPrior, check_data};
pub(crate) use resolution::dequantised;
pub use resolution::resolution;
pub use stats::WeightedStats;

/// The prior and points the tests of every part of this module share.
#[cfg(test)]
mod fixtures {
    use super::{ClusterCache, NiwPrior};

    pub(super) fn prior2() -> NiwPrior {
        NiwPrior::new(vec![0.5, -1.0], 0.7, vec![2.0, 0.3, 0.3, 1.5], 4.2).unwrap()
    }

    pub(super) fn pts() -> Vec<f64> {
        vec![0.1, 0.2, 1.5, -0.7, -2.0, 0.4, 3.0, 3.1, 0.9, -1.2]
    }

    /// Adds the first `w.len()` points of [`pts`] to `c`, in order, with the
    /// weights `w`.
    pub(super) fn add_pts(c: &mut ClusterCache, w: &[f64]) {
        let x = pts();
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        for (i, &wi) in w.iter().enumerate() {
            c.add(&x[i * 2..i * 2 + 2], wi, &mut a, &mut b);
        }
    }

    /// The cluster of the first `w.len()` points of [`pts`] with the weights `w`.
    pub(super) fn cluster_of(p: &NiwPrior, w: &[f64]) -> ClusterCache {
        let mut c = ClusterCache::empty(p);
        add_pts(&mut c, w);
        c
    }
}
