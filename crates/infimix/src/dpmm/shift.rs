//! The reference point the fits subtract from data far from the origin.
//!
//! **Why.** Every fit is invariant under a translation of the data: with
//! y_i = x_i - r and the prior's mean moved with it (mu_0 - r), the weight W and
//! scatter S are unchanged, y_bar - (mu_0 - r) = x_bar - mu_0, so that every
//! marginal likelihood, predictive density, responsibility and label is exactly
//! that of the x_i, and the fitted means are mu_n(x) = mu_n(y) + r (Murphy 2012,
//! eqs. 4.210-4.213: kappa_n, nu_n and Psi_n involve the data only through
//! x_bar - mu_0 and S). In
//! floating point they are not: the sampler's caches update mu_n by
//! mu_n <- (kappa_n mu_n + w x) / (kappa_n + w), variational inference sums
//! sum_i w_i r_ik x_i, and each such step rounds at the scale of |x|, not of the
//! spread. Two clusters 10 standard deviations of 1 apart around 1e14 (Unix times
//! in microseconds) are then fitted with rounding errors of 0.01 per step, which
//! add up over a sweep to the size of a cluster: the sampler cut them into the
//! wrong partition, and from 1e15 its downdated Psi_n lost positive
//! definiteness ("covariance is not positive definite").
//!
//! **What.** A fit computes, once, the weighted mean m_j and standard deviation
//! s_j of every coordinate (two passes, [`crate::niw`]'s `data_moments`) and
//! takes the reference
//!
//! ```text
//! r_j = m_j   if |m_j| > FAR s_j   (FAR = 2^20, and always when s_j = 0 < |m_j|),
//! r_j = 0     otherwise,
//! ```
//!
//! then fits y_i = x_i - r under the prior with mean mu_0 - r and returns every
//! location (the mixture's means, the prior's mu_0, VI's posteriors) with r
//! added back. The subtraction x_ij - r_j is exact for every x_ij within a
//! factor 2 of r_j (Sterbenz), which is every point but outliers 2^19 standard
//! deviations out, so the fit sees the data centred, to the last bit the input
//! had.
//!
//! **Why a threshold.** Below it the shift would buy little: each step rounds
//! by at most about 2^-53 |m_j| < 2^-33 s_j there. And data near the origin
//! (|m_j| <= 2^20 s_j in every coordinate) are then fitted exactly as before,
//! bit for bit, with no subtraction and no extra rounding, so that results
//! measured before (the tests', the policy searches' figures) do not move.
//! Crossing the threshold changes a fit only by rounding.
//!
//! **Limits.** The shift removes the common offset, not the resolution the
//! input lost to it: around 4e15 an f64 resolves 0.5, and clusters of
//! standard deviation 1 there are a few distinct values each. The locations
//! returned, x_bar + r, are rounded at the scale of r.

use crate::dpmm::mixture::Mixture;
use crate::error::Result;
use crate::niw::{BaseMeasure, NiwPosterior, NiwPrior, data_moments};
use std::borrow::Cow;

/// A coordinate whose |mean| exceeds this many standard deviations is shifted.
pub(crate) const FAR: f64 = 1_048_576.0;

/// The reference point r of a fit: `None` when no coordinate is shifted (then
/// every conversion is the identity, without touching a bit).
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Shift(Option<Vec<f64>>);

impl Shift {
    /// No shift.
    pub(crate) fn none() -> Self {
        Shift(None)
    }

    /// The reference point of the data (flat, n x d) with these weights, by the
    /// rule of the [module docs](self); errors as [`data_moments`] does (data
    /// whose variance overflows, weights that sum to zero or overflow).
    pub(crate) fn of_data(data: &[f64], d: usize, weights: &[f64]) -> Result<Self> {
        let (mean, var) = data_moments(data, d, Some(weights))?;
        let r: Vec<f64> = mean
            .iter()
            .zip(&var)
            .map(|(&m, &v)| if m.abs() > FAR * v.sqrt() { m } else { 0.0 })
            .collect();
        Ok(Shift(r.iter().any(|&v| v != 0.0).then_some(r)))
    }

    /// The points (flat, n x d) in the fit's frame: x - r.
    pub(crate) fn centre<'a>(&self, data: &'a [f64]) -> Cow<'a, [f64]> {
        match &self.0 {
            None => Cow::Borrowed(data),
            Some(r) => {
                let d = r.len();
                let mut y = data.to_vec();
                for p in y.chunks_exact_mut(d) {
                    for (v, &rj) in p.iter_mut().zip(r) {
                        if rj != 0.0 {
                            *v -= rj;
                        }
                    }
                }
                Cow::Owned(y)
            }
        }
    }

    /// A location of the fit's frame back in the data's: v + r.
    pub(crate) fn restore(&self, mut v: Vec<f64>) -> Vec<f64> {
        if let Some(r) = &self.0 {
            for (x, &rj) in v.iter_mut().zip(r) {
                if rj != 0.0 {
                    *x += rj;
                }
            }
        }
        v
    }

    /// The base measure in the fit's frame: its mean mu_0 - r.
    pub(crate) fn centre_base(&self, base: BaseMeasure) -> Result<BaseMeasure> {
        match &self.0 {
            None => Ok(base),
            Some(r) => base.translated(r, -1.0),
        }
    }

    /// A prior of the fit's frame in the data's: its mean mu_0 + r.
    pub(crate) fn restore_prior<'a>(&self, p: &'a NiwPrior) -> Cow<'a, NiwPrior> {
        match &self.0 {
            None => Cow::Borrowed(p),
            // mu_0 + r is finite: it is (to rounding) the mean the caller gave.
            Some(r) => Cow::Owned(p.translated(r, 1.0).unwrap_or_else(|_| p.clone())),
        }
    }

    /// Posteriors of the fit's frame in the data's: each mu_n + r.
    pub(crate) fn restore_posteriors<'a>(&self, ps: &'a [NiwPosterior]) -> Cow<'a, [NiwPosterior]> {
        match &self.0 {
            None => Cow::Borrowed(ps),
            Some(_) => Cow::Owned(
                ps.iter()
                    .map(|p| NiwPosterior {
                        mu_n: self.restore(p.mu_n.clone()),
                        ..p.clone()
                    })
                    .collect(),
            ),
        }
    }

    /// A mixture from weights, means of the fit's frame (restored here) and
    /// covariances.
    pub(crate) fn mixture(
        &self,
        weights: Vec<f64>,
        means: Vec<Vec<f64>>,
        covs: Vec<nalgebra::DMatrix<f64>>,
    ) -> Result<Mixture> {
        let means = means.into_iter().map(|m| self.restore(m)).collect();
        Mixture::new(weights, means, covs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_far_coordinates_are_shifted_and_restoring_undoes_it() {
        // Coordinate 0 near the origin, coordinate 1 around 1e15 with spread 3,
        // coordinate 2 constant far from 0.
        let data = [
            0.5,
            1e15 + 1.0,
            7.0,
            -1.5,
            1e15 - 2.0,
            7.0,
            2.0,
            1e15 + 4.0,
            7.0,
        ];
        let s = Shift::of_data(&data, 3, &[1.0; 3]).unwrap();
        let r = s.0.clone().unwrap();
        assert_eq!(r[0], 0.0);
        assert_eq!(r[2], 7.0);
        assert!((r[1] - 1e15).abs() < 2.0);
        let y = s.centre(&data);
        assert_eq!(y[0], 0.5);
        assert_eq!(y[2], 0.0);
        assert_eq!(y[1], 1e15 + 1.0 - r[1]);
        assert_eq!(s.restore(y[3..6].to_vec()), data[3..6].to_vec());
        // Data near the origin: no shift, and the identity.
        let near = [0.5, 1.0, -1.5, 2.0];
        let s = Shift::of_data(&near, 2, &[1.0; 2]).unwrap();
        assert!(s.0.is_none());
        assert!(matches!(s.centre(&near), Cow::Borrowed(_)));
    }
}
