//! A Gaussian search distribution `N(mu, Sigma)` on a box (thesis section
//! 3.1.3: the parametric `pi_omega(theta)` of REPS).
//!
//! # Sampling inside the bounds
//!
//! A draw is `x = mu + L z` with `z ~ N(0, I)` and `Sigma = L L^T`
//! ([`Cholesky::mul_lower`]). A draw outside the box is rejected and redrawn
//! (the whole vector), up to `max_resamples` times; the accepted draws then
//! follow the Gaussian truncated to the box. If every redraw falls outside, the
//! last one is clamped coordinate-wise onto the box, which puts mass on the
//! box's faces (useful when an optimum lies on a bound). Every returned sample
//! is inside the box (inclusive). [`GaussianSearch::log_density`] is the
//! density of the untruncated Gaussian.

use crate::error::{Error, Result, check_finite};
use crate::linalg::Cholesky;
use crate::problems::Bounds;
use crate::special::LN_2PI;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// A Gaussian search distribution with a box to sample in.
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianSearch {
    mean: Vec<f64>,
    /// Row-major `d x d`.
    cov: Vec<f64>,
    chol: Cholesky,
    bounds: Bounds,
    max_resamples: usize,
}

impl GaussianSearch {
    /// A Gaussian with the given mean and covariance (row-major `d x d`,
    /// symmetric positive definite), sampled inside `bounds`, with at most
    /// `max_resamples` redraws of a point outside the box before it is clamped.
    pub fn new(
        mean: Vec<f64>,
        cov: Vec<f64>,
        bounds: Bounds,
        max_resamples: usize,
    ) -> Result<Self> {
        let d = bounds.dim();
        check_vector("mean values", &mean, d)?;
        check_finite("covariance entries", &cov)?;
        let chol = Cholesky::new(&cov, d).map_err(|e| {
            Error::input(format!(
                "the covariance must be symmetric positive definite: {e}"
            ))
        })?;
        Ok(GaussianSearch {
            mean,
            cov,
            chol,
            bounds,
            max_resamples,
        })
    }

    /// The diagonal Gaussian `N(mean, diag(std^2))`.
    pub fn diagonal(
        mean: Vec<f64>,
        std: &[f64],
        bounds: Bounds,
        max_resamples: usize,
    ) -> Result<Self> {
        let d = bounds.dim();
        check_vector("standard deviations", std, d)?;
        if let Some(j) = std.iter().position(|&s| s <= 0.0) {
            return Err(Error::input(format!(
                "standard deviation {j} is {}; every standard deviation must be positive",
                std[j]
            )));
        }
        let mut cov = vec![0.0; d * d];
        for (j, s) in std.iter().enumerate() {
            cov[j * d + j] = s * s;
        }
        Self::new(mean, cov, bounds, max_resamples)
    }

    /// The dimension `d`.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// The mean `mu`.
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    /// The covariance `Sigma`, row-major `d x d`.
    pub fn cov(&self) -> &[f64] {
        &self.cov
    }

    /// The Cholesky factor of `Sigma`.
    pub fn chol(&self) -> &Cholesky {
        &self.chol
    }

    /// The box samples are drawn in.
    pub fn bounds(&self) -> &Bounds {
        &self.bounds
    }

    /// The standard deviations `sqrt(Sigma_jj)`.
    pub fn stds(&self) -> Vec<f64> {
        let d = self.dim();
        (0..d).map(|j| self.cov[j * d + j].sqrt()).collect()
    }

    /// Replaces the mean and covariance (with its Cholesky factor), keeping the box.
    pub fn set(&mut self, mean: Vec<f64>, cov: Vec<f64>, chol: Cholesky) -> Result<()> {
        let d = self.dim();
        if mean.len() != d || cov.len() != d * d || chol.dim() != d {
            return Err(Error::input(format!(
                "new mean/covariance/factor have sizes {}/{}/{}, expected {d}/{}/{d}",
                mean.len(),
                cov.len(),
                chol.dim(),
                d * d
            )));
        }
        self.mean = mean;
        self.cov = cov;
        self.chol = chol;
        Ok(())
    }

    /// One draw inside the box (see the module documentation).
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> Vec<f64> {
        let d = self.dim();
        let mut z = vec![0.0; d];
        let mut x = vec![0.0; d];
        for _ in 0..=self.max_resamples {
            for v in z.iter_mut() {
                *v = StandardNormal.sample(rng);
            }
            self.chol.mul_lower(&z, &mut x);
            for (xi, m) in x.iter_mut().zip(&self.mean) {
                *xi += m;
            }
            if self.bounds.contains(&x) {
                return x;
            }
        }
        self.bounds.clamp(&mut x);
        x
    }

    /// `n` draws inside the box.
    pub fn sample_batch<R: Rng + ?Sized>(&self, n: usize, rng: &mut R) -> Vec<Vec<f64>> {
        (0..n).map(|_| self.sample(rng)).collect()
    }

    /// The log density of the (untruncated) Gaussian,
    /// `-(d ln(2 pi) + ln|Sigma| + (x - mu)^T Sigma^{-1} (x - mu)) / 2`.
    pub fn log_density(&self, x: &[f64]) -> Result<f64> {
        let d = self.dim();
        if x.len() != d {
            return Err(Error::input(format!(
                "the point has {} values, expected {d}",
                x.len()
            )));
        }
        let diff: Vec<f64> = x.iter().zip(&self.mean).map(|(a, b)| a - b).collect();
        let mut work = vec![0.0; d];
        let q = self.chol.inv_quad_form(&diff, &mut work);
        Ok(-0.5 * (d as f64 * LN_2PI + self.chol.log_det() + q))
    }
}

/// Checks that the vector `v` of `what` ("mean values") has one finite value
/// per coordinate of a box of dimension `d`.
fn check_vector(what: &str, v: &[f64], d: usize) -> Result<()> {
    if v.len() != d {
        return Err(Error::input(format!(
            "{} {what} given for a box of dimension {d}",
            v.len()
        )));
    }
    check_finite(what, v)
}

/// The saved form of a [`GaussianSearch`] in state files: the mean, the
/// covariance and its Cholesky factor, all row-major (the factor is kept, not
/// recomputed, so that a restored search continues bit for bit). The box and
/// the redraw limit are its owner's.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaussianSaved {
    /// mu.
    pub mean: Vec<f64>,
    /// Sigma, row-major.
    pub cov: Vec<f64>,
    /// L with Sigma = L L^T, row-major, lower triangular.
    pub factor: Vec<f64>,
}

impl GaussianSearch {
    /// The saved form.
    pub fn saved(&self) -> GaussianSaved {
        GaussianSaved {
            mean: self.mean.clone(),
            cov: self.cov.clone(),
            factor: self.chol.as_slice().to_vec(),
        }
    }

    /// The Gaussian of a saved form, sampled inside `bounds` (checked: sizes
    /// of dimension `bounds.dim()`, finite values, a lower-triangular factor
    /// with a positive diagonal).
    pub fn restore(saved: GaussianSaved, bounds: Bounds, max_resamples: usize) -> Result<Self> {
        let d = bounds.dim();
        if saved.mean.len() != d || saved.cov.len() != d * d {
            return Err(Error::input(format!(
                "a saved Gaussian has a mean of {} and a covariance of {} values in {d} dimensions",
                saved.mean.len(),
                saved.cov.len()
            )));
        }
        check_finite("saved mean values", &saved.mean)?;
        check_finite("saved covariance entries", &saved.cov)?;
        let chol = Cholesky::from_factor(saved.factor, d)?;
        Ok(GaussianSearch {
            mean: saved.mean,
            cov: saved.cov,
            chol,
            bounds,
            max_resamples,
        })
    }
}
