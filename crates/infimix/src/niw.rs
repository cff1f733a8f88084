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

use crate::error::{Error, Result, check_finite};
use crate::linalg::{Cholesky, forward_solve_sq_norm, log_det_from_factor};
use crate::special::{LN_PI, ln_1p_lower, ln_gamma, ln_mv_gamma};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

/// The Normal-inverse-Wishart prior NIW(mu_0, kappa_0, Psi_0, nu_0).
///
/// Serialised as its four parameters; deserialising validates them again.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "NiwParams", into = "NiwParams")]
pub struct NiwPrior {
    d: usize,
    mu_0: Vec<f64>,
    kappa_0: f64,
    /// Psi_0, row-major d x d.
    psi_0: Vec<f64>,
    nu_0: f64,
    chol_psi_0: Cholesky,
    log_det_psi_0: f64,
    ln_mv_gamma_nu_0: f64,
}

/// The four parameters of a [`NiwPrior`], as stored in files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NiwParams {
    /// mu_0.
    pub mu_0: Vec<f64>,
    /// kappa_0.
    pub kappa_0: f64,
    /// Psi_0, row-major.
    pub psi_0: Vec<f64>,
    /// nu_0.
    pub nu_0: f64,
}

impl TryFrom<NiwParams> for NiwPrior {
    type Error = Error;
    fn try_from(p: NiwParams) -> Result<Self> {
        NiwPrior::new(p.mu_0, p.kappa_0, p.psi_0, p.nu_0)
    }
}

impl From<NiwPrior> for NiwParams {
    fn from(p: NiwPrior) -> Self {
        NiwParams {
            mu_0: p.mu_0,
            kappa_0: p.kappa_0,
            psi_0: p.psi_0,
            nu_0: p.nu_0,
        }
    }
}

impl NiwPrior {
    /// A checked prior: `mu_0` of length d >= 1, `kappa_0 > 0`, `Psi_0` symmetric
    /// positive definite (row-major, d x d), `nu_0 > d - 1`, everything finite.
    pub fn new(mu_0: Vec<f64>, kappa_0: f64, psi_0: Vec<f64>, nu_0: f64) -> Result<Self> {
        let d = mu_0.len();
        if d == 0 {
            return Err(Error::param("NIW prior: mu_0 must have at least one entry"));
        }
        check_finite("NIW prior mu_0 values", &mu_0)?;
        if !(kappa_0 > 0.0 && kappa_0.is_finite()) {
            return Err(Error::param(format!(
                "NIW prior: kappa_0 = {kappa_0} must be a finite number > 0"
            )));
        }
        if !(nu_0 > d as f64 - 1.0 && nu_0.is_finite()) {
            return Err(Error::param(format!(
                "NIW prior: nu_0 = {nu_0} must be finite and greater than d - 1 = {}",
                d - 1
            )));
        }
        if psi_0.len() != d * d {
            return Err(Error::param(format!(
                "NIW prior: Psi_0 has {} entries, expected {d} x {d}",
                psi_0.len()
            )));
        }
        check_finite("NIW prior Psi_0 entries", &psi_0)?;
        for i in 0..d {
            for j in 0..i {
                let (a, b) = (psi_0[i * d + j], psi_0[j * d + i]);
                if (a - b).abs() > 1e-10 * (1.0 + a.abs().max(b.abs())) {
                    return Err(Error::param(format!(
                        "NIW prior: Psi_0 is not symmetric (entry ({i}, {j}) = {a}, ({j}, {i}) = {b})"
                    )));
                }
            }
        }
        let chol_psi_0 = Cholesky::new(&psi_0, d)
            .map_err(|_| Error::param("NIW prior: Psi_0 must be positive definite"))?;
        Ok(NiwPrior {
            d,
            log_det_psi_0: chol_psi_0.log_det(),
            ln_mv_gamma_nu_0: ln_mv_gamma(d, nu_0 / 2.0),
            chol_psi_0,
            mu_0,
            kappa_0,
            psi_0,
            nu_0,
        })
    }

    /// The prior the thesis uses for every experiment (section 5.3):
    /// NIW(0, 4.5, I, d + 1).
    pub fn thesis(d: usize) -> Result<Self> {
        let mut psi = vec![0.0; d * d];
        for i in 0..d {
            psi[i * d + i] = 1.0;
        }
        Self::new(vec![0.0; d], 4.5, psi, d as f64 + 1.0)
    }

    /// infimix's default prior, set from the (weighted) data so that it works on
    /// unscaled data of any size:
    ///
    /// - mu_0 = the weighted data mean;
    /// - kappa_0 = 0.01: cluster means may lie anywhere within about ten cluster
    ///   widths of the data mean, and the posterior means are shrunk towards mu_0 by
    ///   only kappa_0 / (kappa_0 + W_k);
    /// - nu_0 = d + 2, the smallest integer for which `E[Sigma]` exists (weak);
    /// - Psi_0 = diag(v) / 16 with v the weighted per-coordinate data variance, i.e.
    ///   `E[Sigma] = Psi_0 / (nu_0 - d - 1)`: a priori a cluster's standard deviation is a
    ///   quarter of the data's in each coordinate. A coordinate of zero variance gets
    ///   the variance 1e-12 (1 + mean^2) so that the prior stays proper.
    pub fn from_data(data: &[f64], d: usize, weights: Option<&[f64]>) -> Result<Self> {
        let n = check_data(data, d, weights)?;
        let mut stats = WeightedStats::new(d);
        for i in 0..n {
            let w = weights.map_or(1.0, |w| w[i]);
            stats.observe(&data[i * d..(i + 1) * d], w);
        }
        if !(stats.weight() > 0.0) {
            return Err(Error::input(
                "the sample weights sum to zero; give at least one positive weight",
            ));
        }
        let mean = stats.mean().to_vec();
        let mut psi = vec![0.0; d * d];
        for j in 0..d {
            let var = stats.scatter()[j * d + j] / stats.weight();
            let var = if var > 0.0 {
                var
            } else {
                1e-12 * (1.0 + mean[j] * mean[j])
            };
            psi[j * d + j] = var / 16.0;
        }
        Self::new(mean, 0.01, psi, d as f64 + 2.0)
    }

    /// The same prior with Psi_0 multiplied by `factor` > 0 (a priori cluster
    /// covariances `factor` times as large).
    pub fn with_psi_scaled(self, factor: f64) -> Result<Self> {
        let psi: Vec<f64> = self.psi_0.iter().map(|v| v * factor).collect();
        Self::new(self.mu_0, self.kappa_0, psi, self.nu_0)
    }

    /// The dimension d.
    pub fn dim(&self) -> usize {
        self.d
    }
    /// mu_0.
    pub fn mu_0(&self) -> &[f64] {
        &self.mu_0
    }
    /// kappa_0.
    pub fn kappa_0(&self) -> f64 {
        self.kappa_0
    }
    /// Psi_0 (row-major).
    pub fn psi_0(&self) -> &[f64] {
        &self.psi_0
    }
    /// nu_0.
    pub fn nu_0(&self) -> f64 {
        self.nu_0
    }
    /// ln |Psi_0|.
    pub fn log_det_psi_0(&self) -> f64 {
        self.log_det_psi_0
    }
    /// The Cholesky factor of Psi_0.
    pub fn chol_psi_0(&self) -> &Cholesky {
        &self.chol_psi_0
    }

    /// The posterior given weighted sufficient statistics (Murphy 2012, 4.210-4.213).
    pub fn posterior(&self, stats: &WeightedStats) -> NiwPosterior {
        let d = self.d;
        let w = stats.weight();
        let kappa_n = self.kappa_0 + w;
        let nu_n = self.nu_0 + w;
        let mut mu_n = vec![0.0; d];
        let mut diff = vec![0.0; d];
        for j in 0..d {
            mu_n[j] = (self.kappa_0 * self.mu_0[j] + w * stats.mean()[j]) / kappa_n;
            diff[j] = stats.mean()[j] - self.mu_0[j];
        }
        let c = if w > 0.0 {
            self.kappa_0 * w / kappa_n
        } else {
            0.0
        };
        let mut psi_n = self.psi_0.clone();
        for i in 0..d {
            for j in 0..d {
                psi_n[i * d + j] += stats.scatter()[i * d + j] + c * diff[i] * diff[j];
            }
        }
        NiwPosterior {
            d,
            mu_n,
            kappa_n,
            psi_n,
            nu_n,
        }
    }

    /// ln m(X), the log marginal likelihood of the weighted data summarised by
    /// `stats` (thesis 4.1.1; Murphy 2012, eq. 4.214, n replaced by W).
    pub fn log_marginal_likelihood(&self, stats: &WeightedStats) -> Result<f64> {
        let post = self.posterior(stats);
        let log_det_psi_n = Cholesky::new(&post.psi_n, self.d)?.log_det();
        Ok(
            self.log_marginal_from_posterior(
                stats.weight(),
                post.kappa_n,
                post.nu_n,
                log_det_psi_n,
            ),
        )
    }

    /// ln m(X) from the posterior's kappa_n, nu_n and ln|Psi_n| (W = kappa_n - kappa_0).
    pub fn log_marginal_from_posterior(
        &self,
        w: f64,
        kappa_n: f64,
        nu_n: f64,
        log_det_psi_n: f64,
    ) -> f64 {
        let d = self.d as f64;
        -(d * w / 2.0) * LN_PI + ln_mv_gamma(self.d, nu_n / 2.0) - self.ln_mv_gamma_nu_0
            + (self.nu_0 / 2.0) * self.log_det_psi_0
            - (nu_n / 2.0) * log_det_psi_n
            + (d / 2.0) * (self.kappa_0 / kappa_n).ln()
    }
}

/// Validates a flat data buffer of n points of dimension d (and optional weights);
/// returns n.
pub fn check_data(data: &[f64], d: usize, weights: Option<&[f64]>) -> Result<usize> {
    if d == 0 {
        return Err(Error::input("the data must have at least one column"));
    }
    if data.is_empty() {
        return Err(Error::input("the data is empty; give at least one point"));
    }
    if !data.len().is_multiple_of(d) {
        return Err(Error::input(format!(
            "the data has {} values, which is not a whole number of {d}-dimensional points",
            data.len()
        )));
    }
    let n = data.len() / d;
    if let Some(i) = data.iter().position(|v| !v.is_finite()) {
        return Err(Error::input(format!(
            "point {} (coordinate {}) is {}; every value must be a finite number",
            i / d,
            i % d,
            crate::error::describe_non_finite(data[i])
        )));
    }
    if let Some(w) = weights {
        if w.len() != n {
            return Err(Error::input(format!(
                "there are {} weights for {n} points; give exactly one weight per point",
                w.len()
            )));
        }
        if let Some(i) = w.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(Error::input(format!(
                "weight {i} is {}; weights must be finite and >= 0",
                w[i]
            )));
        }
        if !(w.iter().sum::<f64>() > 0.0) {
            return Err(Error::input(
                "the sample weights sum to zero; give at least one positive weight",
            ));
        }
    }
    Ok(n)
}

/// The posterior NIW(mu_n, kappa_n, Psi_n, nu_n).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NiwPosterior {
    /// Dimension.
    pub d: usize,
    /// mu_n.
    pub mu_n: Vec<f64>,
    /// kappa_n = kappa_0 + W.
    pub kappa_n: f64,
    /// Psi_n, row-major.
    pub psi_n: Vec<f64>,
    /// nu_n = nu_0 + W.
    pub nu_n: f64,
}

impl NiwPosterior {
    /// The posterior mean of Sigma, Psi_n / (nu_n - d - 1), when nu_n > d + 1;
    /// otherwise the posterior mode Psi_n / (nu_n + d + 1).
    pub fn expected_covariance(&self) -> DMatrix<f64> {
        let d = self.d as f64;
        let denom = if self.nu_n > d + 1.0 {
            self.nu_n - d - 1.0
        } else {
            self.nu_n + d + 1.0
        };
        DMatrix::from_row_slice(self.d, self.d, &self.psi_n) / denom
    }

    /// One draw theta = (mu, Sigma) ~ NIW(mu_n, kappa_n, Psi_n, nu_n), returned as
    /// the Gaussian N(mu, Sigma): Sigma ~ IW(Psi_n, nu_n), then
    /// mu | Sigma ~ N(mu_n, Sigma / kappa_n) (thesis 4.1.1; Murphy 2012, 4.6.3).
    pub fn sample<R: rand::Rng + ?Sized>(
        &self,
        rng: &mut R,
    ) -> Result<crate::dist::mvnormal::MvNormal> {
        use rand_distr::{Distribution, StandardNormal};
        let d = self.d;
        let scale = Cholesky::new(&self.psi_n, d)?;
        let iw = crate::dist::wishart::InverseWishart::from_cholesky(self.nu_n, scale)?;
        let f = iw.sample_factor(rng);
        // Row-major copy of the lower factor F (F F^T = Sigma).
        let chol = Cholesky::from_factor(f.transpose().as_slice().to_vec(), d)?;
        let z: Vec<f64> = (0..d).map(|_| StandardNormal.sample(rng)).collect();
        let mut fz = vec![0.0; d];
        chol.mul_lower(&z, &mut fz);
        let s = 1.0 / self.kappa_n.sqrt();
        let mu: Vec<f64> = (0..d).map(|j| self.mu_n[j] + s * fz[j]).collect();
        crate::dist::mvnormal::MvNormal::from_cholesky(mu, chol)
    }

    /// ln of the posterior predictive density of one new point x (weight 1):
    /// a multivariate Student-t (Murphy 2012, eq. 4.215).
    pub fn log_predictive(&self, x: &[f64]) -> Result<f64> {
        let chol = Cholesky::new(&self.psi_n, self.d)?;
        let mut work = vec![0.0; self.d];
        let mut diff = vec![0.0; self.d];
        for j in 0..self.d {
            diff[j] = x[j] - self.mu_n[j];
        }
        let q = forward_solve_sq_norm(chol.as_slice(), self.d, &diff, &mut work);
        let d = self.d as f64;
        let v = self.nu_n - d + 1.0;
        let k = self.kappa_n;
        Ok(ln_gamma((v + d) / 2.0)
            - ln_gamma(v / 2.0)
            - (d / 2.0) * LN_PI
            - (d / 2.0) * ((k + 1.0) / k).ln()
            - 0.5 * chol.log_det()
            - ((v + d) / 2.0) * (1.0 + q * k / (k + 1.0)).ln())
    }
}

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

/// One cluster's NIW posterior kept ready for the Gibbs sampler: kappa_n, nu_n,
/// mu_n, Psi_n and its Cholesky factor, with the constants of the posterior
/// predictive, updated by rank-one changes as points join and leave.
///
/// Adding x with weight w (Murphy 2012, 4.210-4.213 applied sequentially):
/// Psi_n += (kappa_n w / (kappa_n + w)) (x - mu_n)(x - mu_n)^T,
/// mu_n = (kappa_n mu_n + w x) / (kappa_n + w), kappa_n += w, nu_n += w.
/// Removing reverses these; a downdate that loses positive definiteness
/// (rounding) triggers a refactorisation of the explicitly kept Psi_n.
#[derive(Debug, Clone)]
pub struct ClusterCache {
    d: usize,
    /// Total weight W_k.
    pub weight: f64,
    /// Number of points.
    pub count: usize,
    kappa_n: f64,
    nu_n: f64,
    mu_n: Vec<f64>,
    psi_n: Vec<f64>,
    chol: Vec<f64>,
    /// L^{-1} for Psi_n = L L^T, packed by rows (row i holds columns 0..=i), so that
    /// the quadratic form of the predictive is ||L^{-1} (x - mu_n)||^2 with
    /// multiplications only; refreshed with the other constants after each change.
    inv_l: Vec<f64>,
    log_det_psi_n: f64,
    /// ln Gamma((nu_n + 1) / 2), ln Gamma(nu_n / 2), ln Gamma((nu_n + 1 - d) / 2) and
    /// ln Gamma((nu_n - d) / 2) (NaN when nu_n <= d): unit-weight moves update them by
    /// ln Gamma(a + 1) = ln Gamma(a) + ln a instead of calling ln Gamma.
    lg: [f64; 4],
    /// Constant of the weight-1 predictive: everything but the quadratic term.
    pred_const: f64,
    /// kappa_n / (kappa_n + 1), the scale of the quadratic term of the predictive.
    pred_ratio: f64,
    /// (nu_n + 1) / 2, the power of the predictive.
    pred_power: f64,
    /// pred_const and ln W_k + pred_const, each raised by 1e-12 of the magnitudes
    /// (+inf when not finite): the constants of the upper bounds
    /// [`log_predictive_upper`](Self::log_predictive_upper) and
    /// [`log_join_unit_upper`](Self::log_join_unit_upper).
    pred_upper: f64,
    join_unit_upper: f64,
    /// Constant of the leave-one-out gain of a unit-weight member (see
    /// [`log_marginal_loss`](Self::log_marginal_loss)); NaN when it does not exist.
    loo_const: f64,
    /// kappa_n / (kappa_n - 1).
    loo_ratio: f64,
    /// ln W_k (the Chinese-restaurant term of a unit-weight point), kept current.
    pub ln_weight: f64,
    /// ln (W_k - 1): the Chinese-restaurant term of a unit-weight member once it
    /// has left (NaN when W_k <= 1).
    pub ln_weight_less_one: f64,
    /// For a member of integer weight w = 2, 3, ..., `JOIN_CACHE + 1` (the
    /// multiplicities of resampled particles): the terms of
    /// [`log_join`](Self::log_join) that do not depend on the point, filled on
    /// first use after each change (NaN until then), so that a sweep computes
    /// its 2 d + 2 ln Gamma once per cluster and weight instead of once per point.
    join: [(f64, f64); JOIN_CACHE],
    /// For a member of the same integer weights: the terms of its rejoining
    /// ([`ln_crp_rejoin`](Self::ln_crp_rejoin) and the parts of
    /// [`log_marginal_loss`](Self::log_marginal_loss) without the point), filled
    /// in the same way: 2 d + 2 ln Gamma and a logarithm once per cluster and
    /// weight instead of once per member.
    rejoin: [Rejoin; JOIN_CACHE],
}

/// The point-free terms of a member of integer weight w rejoining its cluster:
/// `crp` = ln Gamma(W_k) - ln Gamma(W_k - w), and, of the leave-one-out gain,
/// `head` = -(d w / 2) ln pi + ln Gamma_d(nu_n / 2) - ln Gamma_d(nu_- / 2) and
/// `dims` = (d / 2) ln(kappa_- / kappa_n) (NaN until filled).
#[derive(Debug, Clone, Copy)]
struct Rejoin {
    crp: f64,
    head: f64,
    dims: f64,
}

impl Rejoin {
    const UNSET: Rejoin = Rejoin {
        crp: f64::NAN,
        head: f64::NAN,
        dims: f64::NAN,
    };
}

/// The integer weights 2..=JOIN_CACHE + 1 whose join constants are cached.
const JOIN_CACHE: usize = 8;

/// The cache slot of weight w (0 for w = 2), if w is one of the cached weights.
#[inline]
fn weight_slot(w: f64) -> Option<usize> {
    let n = w as usize;
    (w.fract() == 0.0 && (2..JOIN_CACHE + 2).contains(&n)).then(|| n - 2)
}

/// The relative slack of the upper bounds of the predictive: the computed value
/// is within a few ulps (about 1e-15 of the magnitudes of its terms) of the exact
/// one, so raising the bound by 1e-12 of them keeps it above.
const UPPER_SLACK: f64 = 1e-12;

impl ClusterCache {
    /// An empty cluster: its posterior is the prior.
    pub fn empty(prior: &NiwPrior) -> Self {
        let d = prior.dim();
        let mut c = ClusterCache {
            d,
            weight: 0.0,
            count: 0,
            kappa_n: prior.kappa_0(),
            nu_n: prior.nu_0(),
            mu_n: prior.mu_0().to_vec(),
            psi_n: prior.psi_0().to_vec(),
            chol: prior.chol_psi_0().as_slice().to_vec(),
            inv_l: vec![0.0; d * (d + 1) / 2],
            log_det_psi_n: prior.log_det_psi_0(),
            lg: [0.0; 4],
            pred_const: 0.0,
            pred_ratio: 0.0,
            pred_power: 0.0,
            pred_upper: f64::INFINITY,
            join_unit_upper: f64::INFINITY,
            loo_const: f64::NAN,
            loo_ratio: f64::NAN,
            ln_weight: f64::NEG_INFINITY,
            ln_weight_less_one: f64::NAN,
            join: [(f64::NAN, f64::NAN); JOIN_CACHE],
            rejoin: [Rejoin::UNSET; JOIN_CACHE],
        };
        c.recompute_gammas();
        c.refresh_constants();
        c
    }

    /// Resets to the empty cluster without reallocating.
    pub fn reset(&mut self, prior: &NiwPrior) {
        self.weight = 0.0;
        self.count = 0;
        self.kappa_n = prior.kappa_0();
        self.nu_n = prior.nu_0();
        self.mu_n.copy_from_slice(prior.mu_0());
        self.psi_n.copy_from_slice(prior.psi_0());
        self.chol.copy_from_slice(prior.chol_psi_0().as_slice());
        self.log_det_psi_n = prior.log_det_psi_0();
        self.recompute_gammas();
        self.refresh_constants();
    }

    /// Sets the cluster from sufficient statistics (a fresh factorisation).
    pub fn set_from_stats(
        &mut self,
        prior: &NiwPrior,
        stats: &WeightedStats,
        count: usize,
    ) -> Result<()> {
        // Murphy 2012, 4.210-4.213, written into the existing buffers (no allocation).
        let d = self.d;
        let w = stats.weight();
        let (kappa_0, mu_0) = (prior.kappa_0(), prior.mu_0());
        self.weight = w;
        self.count = count;
        self.kappa_n = kappa_0 + w;
        self.nu_n = prior.nu_0() + w;
        let c = if w > 0.0 {
            kappa_0 * w / self.kappa_n
        } else {
            0.0
        };
        let (mean, scatter) = (stats.mean(), stats.scatter());
        for j in 0..d {
            self.mu_n[j] = (kappa_0 * mu_0[j] + w * mean[j]) / self.kappa_n;
        }
        self.psi_n.copy_from_slice(prior.psi_0());
        for i in 0..d {
            for j in 0..d {
                self.psi_n[i * d + j] +=
                    scatter[i * d + j] + c * (mean[i] - mu_0[i]) * (mean[j] - mu_0[j]);
            }
        }
        self.recompute_gammas();
        self.refactorise()?;
        Ok(())
    }

    fn refactorise(&mut self) -> Result<()> {
        self.chol.copy_from_slice(&self.psi_n);
        crate::linalg::cholesky_in_place(&mut self.chol, self.d)?;
        self.log_det_psi_n = log_det_from_factor(&self.chol, self.d);
        self.refresh_constants();
        Ok(())
    }

    /// Recomputes the four ln Gamma values of `lg` from nu_n.
    fn recompute_gammas(&mut self) {
        let (nu, d) = (self.nu_n, self.d as f64);
        let lo_prev = if nu > d {
            ln_gamma((nu - d) / 2.0)
        } else {
            f64::NAN
        };
        self.lg = [
            ln_gamma((nu + 1.0) / 2.0),
            ln_gamma(nu / 2.0),
            ln_gamma((nu + 1.0 - d) / 2.0),
            lo_prev,
        ];
    }

    /// Moves `lg` from nu_n to nu_n + w (w = +1 or -1 by recurrence, otherwise
    /// recomputed); call before nu_n changes.
    fn step_gammas(&mut self, w: f64) {
        let (nu, d) = (self.nu_n, self.d as f64);
        let [hi, hi_prev, lo, lo_prev] = self.lg;
        if w == 1.0 && lo_prev.is_finite() {
            // Gamma((nu + 2) / 2) = Gamma(nu / 2) nu / 2, likewise for nu - d.
            self.lg = [
                hi_prev + (nu / 2.0).ln(),
                hi,
                lo_prev + ((nu - d) / 2.0).ln(),
                lo,
            ];
        } else if w == -1.0 && nu - 1.0 > d {
            self.lg = [
                hi_prev,
                hi - ((nu - 1.0) / 2.0).ln(),
                lo_prev,
                lo - ((nu - 1.0 - d) / 2.0).ln(),
            ];
        } else {
            self.nu_n += w;
            self.recompute_gammas();
            self.nu_n -= w;
        }
    }

    fn refresh_constants(&mut self) {
        self.join = [(f64::NAN, f64::NAN); JOIN_CACHE];
        self.rejoin = [Rejoin::UNSET; JOIN_CACHE];
        crate::linalg::invert_lower_packed(&self.chol, self.d, &mut self.inv_l);
        let d = self.d as f64;
        let k = self.kappa_n;
        self.pred_const = self.lg[0]
            - self.lg[2]
            - (d / 2.0) * LN_PI
            - (d / 2.0) * (1.0 / k).ln_1p()
            - 0.5 * self.log_det_psi_n;
        self.pred_ratio = k / (k + 1.0);
        self.pred_power = 0.5 * (self.nu_n + 1.0);
        self.ln_weight = self.weight.ln();
        let raised = |c: f64, magnitude: f64| {
            if c.is_finite() {
                c + UPPER_SLACK * magnitude
            } else {
                f64::INFINITY
            }
        };
        self.pred_upper = raised(self.pred_const, self.pred_const.abs());
        self.join_unit_upper = raised(
            self.ln_weight + self.pred_const,
            self.ln_weight.abs() + self.pred_const.abs(),
        );
        // Leave-one-out constants (see `log_marginal_loss`): they need a member to
        // leave (W_k > 1, kappa_n > 1) and ln Gamma((nu_n - d) / 2) (nu_n > d).
        if self.count >= 2 && self.weight > 1.0 && k > 1.0 && self.lg[3].is_finite() {
            self.loo_ratio = k / (k - 1.0);
            self.loo_const = self.lg[1]
                - self.lg[3]
                - (d / 2.0) * LN_PI
                - (d / 2.0) * self.loo_ratio.ln()
                - 0.5 * self.log_det_psi_n;
            self.ln_weight_less_one = (self.weight - 1.0).ln();
        } else {
            self.loo_ratio = f64::NAN;
            self.loo_const = f64::NAN;
            self.ln_weight_less_one = f64::NAN;
        }
    }

    /// kappa_n.
    pub fn kappa_n(&self) -> f64 {
        self.kappa_n
    }
    /// nu_n.
    pub fn nu_n(&self) -> f64 {
        self.nu_n
    }
    /// mu_n.
    pub fn mu_n(&self) -> &[f64] {
        &self.mu_n
    }
    /// Psi_n (row-major).
    pub fn psi_n(&self) -> &[f64] {
        &self.psi_n
    }
    /// The Cholesky factor of Psi_n (row-major lower triangle).
    pub fn chol_psi_n(&self) -> &[f64] {
        &self.chol
    }
    /// ln |Psi_n|.
    pub fn log_det_psi_n(&self) -> f64 {
        self.log_det_psi_n
    }

    /// The posterior as a plain struct.
    pub fn posterior(&self) -> NiwPosterior {
        NiwPosterior {
            d: self.d,
            mu_n: self.mu_n.clone(),
            kappa_n: self.kappa_n,
            psi_n: self.psi_n.clone(),
            nu_n: self.nu_n,
        }
    }

    /// (x - mu_n)^T Psi_n^{-1} (x - mu_n), with `diff` and `work` of length d.
    /// Always inlined: for d <= 3 it is a few multiplications, called for every
    /// point and cluster of a sweep (the same operations in the same order as
    /// [`quad_general`](Self::quad_general), so the same bits).
    #[inline(always)]
    pub(crate) fn quad(&self, x: &[f64], diff: &mut [f64], _work: &mut [f64]) -> f64 {
        let (mu, m) = (&self.mu_n[..], &self.inv_l[..]);
        match self.d {
            1 => {
                let y = m[0] * (x[0] - mu[0]);
                y * y
            }
            2 => {
                let (a, b) = (x[0] - mu[0], x[1] - mu[1]);
                let (y0, y1) = (m[0] * a, m[1] * a + m[2] * b);
                y0 * y0 + y1 * y1
            }
            3 => {
                let (a, b, c) = (x[0] - mu[0], x[1] - mu[1], x[2] - mu[2]);
                let (y0, y1) = (m[0] * a, m[1] * a + m[2] * b);
                let y2 = m[3] * a + m[4] * b + m[5] * c;
                y0 * y0 + y1 * y1 + y2 * y2
            }
            _ => self.quad_general(x, diff),
        }
    }

    /// [`quad`](Self::quad) for any d: the squared norm of L^{-1} (x - mu_n), with
    /// L^{-1} packed row by row.
    #[inline(never)]
    fn quad_general(&self, x: &[f64], diff: &mut [f64]) -> f64 {
        let (d, mu, m) = (self.d, &self.mu_n[..], &self.inv_l[..]);
        let diff = &mut diff[..d];
        for ((r, &xj), &mj) in diff.iter_mut().zip(&x[..d]).zip(&mu[..d]) {
            *r = xj - mj;
        }
        let mut q = 0.0;
        let mut start = 0;
        for i in 0..d {
            let row = &m[start..start + i + 1];
            let y: f64 = row.iter().zip(&diff[..=i]).map(|(a, b)| a * b).sum();
            q += y * y;
            start += i + 1;
        }
        q
    }

    /// ln p(x | cluster), the Student-t posterior predictive of one point of
    /// weight 1 (Murphy 2012, eq. 4.215). `diff` and `work` are scratch of length d.
    #[inline]
    pub fn log_predictive(&self, x: &[f64], diff: &mut [f64], work: &mut [f64]) -> f64 {
        self.log_predictive_of_quad(self.quad(x, diff, work))
    }

    /// [`log_predictive`](Self::log_predictive) from the quadratic form
    /// q = (x - mu_n)^T Psi_n^{-1} (x - mu_n): with y = kappa_n q / (kappa_n + 1),
    /// pred_const - ((nu_n + 1) / 2) ln(1 + y).
    #[inline]
    pub(crate) fn log_predictive_of_quad(&self, q: f64) -> f64 {
        self.pred_const - self.pred_power * (q * self.pred_ratio).ln_1p()
    }

    /// ln W_k + ln p(x | cluster) for a point of weight 1 from its quadratic
    /// form: the term of joining this cluster in the collapsed sampler.
    #[inline]
    pub(crate) fn log_join_unit(&self, q: f64) -> f64 {
        self.ln_weight + self.log_predictive_of_quad(q)
    }

    /// ((nu_n + 1) / 2) times a lower bound of ln(1 + y) ([`ln_1p_lower`]),
    /// lowered by the relative slack; `None` when 1 + y is not finite.
    #[inline]
    fn predictive_drop_lower(&self, q: f64) -> Option<f64> {
        let ln_lower = ln_1p_lower(q * self.pred_ratio)?;
        Some(self.pred_power * ln_lower * (1.0 - UPPER_SLACK))
    }

    /// An upper bound of [`log_predictive_of_quad`](Self::log_predictive_of_quad)
    /// without a logarithm: at most 0.0597 (nu_n + 1) / 2 above it (plus the
    /// slack for rounding); +inf when 1 + y is not finite.
    #[inline]
    pub(crate) fn log_predictive_upper(&self, q: f64) -> f64 {
        match self.predictive_drop_lower(q) {
            Some(drop) => self.pred_upper - drop,
            None => f64::INFINITY,
        }
    }

    /// An upper bound of [`log_join_unit`](Self::log_join_unit), as
    /// [`log_predictive_upper`](Self::log_predictive_upper) is of the predictive.
    #[inline]
    pub(crate) fn log_join_unit_upper(&self, q: f64) -> f64 {
        match self.predictive_drop_lower(q) {
            Some(drop) => self.join_unit_upper - drop,
            None => f64::INFINITY,
        }
    }

    /// [`log_predictive`](Self::log_predictive) when it is at least `floor`;
    /// otherwise possibly (not always) `-inf`: the logarithm is skipped when
    /// [`log_predictive_upper`](Self::log_predictive_upper) is below `floor`.
    #[inline]
    pub fn log_predictive_above(
        &self,
        x: &[f64],
        floor: f64,
        diff: &mut [f64],
        work: &mut [f64],
    ) -> f64 {
        let q = self.quad(x, diff, work);
        if self.log_predictive_upper(q) < floor {
            return f64::NEG_INFINITY;
        }
        self.log_predictive_of_quad(q)
    }

    /// ln m(X_k) - ln m(X_k without (x, w)) for a member x of weight w, from the
    /// current posterior alone: the gain of x rejoining the cluster it is in, which
    /// the collapsed sampler needs for a point's own cluster, without downdating
    /// and re-updating the factor. With kappa_- = kappa_n - w, nu_- = nu_n - w, the
    /// cluster without x has mu_- = (kappa_n mu_n - w x) / kappa_-, so
    /// x - mu_- = (kappa_n / kappa_-) (x - mu_n), and
    /// Psi_n = Psi_- + c (x - mu_-)(x - mu_-)^T with c = kappa_- w / kappa_n. By the
    /// matrix determinant lemma and Sherman-Morrison, with
    /// q = (x - mu_n)^T Psi_n^{-1} (x - mu_n) and t = ln(1 - (kappa_n w / kappa_-) q),
    /// ln|Psi_-| = ln|Psi_n| + t and ln(1 + c (x - mu_-)^T Psi_-^{-1} (x - mu_-)) = -t,
    /// so that [`log_marginal_gain`](Self::log_marginal_gain) of the cluster without x
    /// is
    ///
    /// ```text
    /// -(d w / 2) ln pi + ln Gamma_d(nu_n / 2) - ln Gamma_d(nu_- / 2) - (w / 2)(ln|Psi_n| + t)
    ///   + (d / 2) ln(kappa_- / kappa_n) + (nu_n / 2) t,
    /// ```
    ///
    /// for w = 1: loo_const + ((nu_n - 1) / 2) t. `None` when x is the only member,
    /// when kappa_-, W_k - w or nu_- - d would not be positive, or when rounding
    /// makes 1 - (kappa_n w / kappa_-) q non-positive: the caller then removes x and
    /// uses [`log_marginal_gain`](Self::log_marginal_gain).
    #[inline]
    pub fn log_marginal_loss(
        &mut self,
        x: &[f64],
        w: f64,
        diff: &mut [f64],
        work: &mut [f64],
    ) -> Option<f64> {
        if w == 1.0 {
            if !self.loo_const.is_finite() {
                return None;
            }
            let q = self.quad(x, diff, work);
            let one_minus = 1.0 - self.loo_ratio * q;
            if !(one_minus > 0.0) {
                return None;
            }
            return Some(self.loo_const + 0.5 * (self.nu_n - 1.0) * one_minus.ln());
        }
        let (k, d) = (self.kappa_n, self.d as f64);
        let (k_minus, nu_minus) = (k - w, self.nu_n - w);
        if self.count < 2 || !(w > 0.0) || !(k_minus > 0.0) || !(self.weight - w > 0.0) {
            return None;
        }
        if !(nu_minus > d - 1.0) {
            return None;
        }
        let q = self.quad(x, diff, work);
        let one_minus = 1.0 - (k * w / k_minus) * q;
        if !(one_minus > 0.0) {
            return None;
        }
        let t = one_minus.ln();
        let (head, dims) = match self.rejoin_slot(w) {
            Some(r) => (r.head, r.dims),
            None => self.loss_terms(w),
        };
        Some(head - (w / 2.0) * (self.log_det_psi_n + t) + dims + (self.nu_n / 2.0) * t)
    }

    /// `head` and `dims` of [`Rejoin`] for weight w.
    fn loss_terms(&self, w: f64) -> (f64, f64) {
        let (k, d) = (self.kappa_n, self.d as f64);
        let head = -(d * w / 2.0) * LN_PI + ln_mv_gamma(self.d, self.nu_n / 2.0)
            - ln_mv_gamma(self.d, (self.nu_n - w) / 2.0);
        (head, (d / 2.0) * ((k - w) / k).ln())
    }

    /// ln Gamma(W_k) - ln Gamma(W_k - w) for w != 1.
    fn crp_rejoin_of(&self, w: f64) -> f64 {
        self.ln_gamma_weight() - ln_gamma(self.weight - w)
    }

    /// The cached rejoining terms of an integer weight 2..=`JOIN_CACHE` + 1,
    /// filled on first use; `None` for other weights.
    #[inline]
    fn rejoin_slot(&mut self, w: f64) -> Option<Rejoin> {
        let slot = weight_slot(w)?;
        if self.rejoin[slot].crp.is_nan() {
            let (head, dims) = self.loss_terms(w);
            self.rejoin[slot] = Rejoin {
                crp: self.crp_rejoin_of(w),
                head,
                dims,
            };
        }
        Some(self.rejoin[slot])
    }

    /// ln m(X_k + (x, w)) - ln m(X_k): the change of the log marginal likelihood
    /// when x joins with weight w. For w = 1 this is [`log_predictive`](Self::log_predictive);
    /// in general, by the matrix determinant lemma
    /// |Psi'| = |Psi_n| (1 + (kappa_n w / (kappa_n + w)) q),
    ///
    /// ```text
    /// -(d w / 2) ln pi + ln Gamma_d((nu_n + w) / 2) - ln Gamma_d(nu_n / 2) - (w / 2) ln|Psi_n|
    ///   + (d / 2) ln(kappa_n / (kappa_n + w)) - ((nu_n + w) / 2) ln(1 + kappa_n w q / (kappa_n + w)).
    /// ```
    #[inline]
    pub fn log_marginal_gain(&self, x: &[f64], w: f64, diff: &mut [f64], work: &mut [f64]) -> f64 {
        if w == 1.0 {
            return self.log_predictive(x, diff, work);
        }
        if w == 0.0 {
            return 0.0;
        }
        let q = self.quad(x, diff, work);
        let d = self.d as f64;
        let k = self.kappa_n;
        -(d * w / 2.0) * LN_PI + ln_mv_gamma(self.d, (self.nu_n + w) / 2.0)
            - ln_mv_gamma(self.d, self.nu_n / 2.0)
            - (w / 2.0) * self.log_det_psi_n
            + (d / 2.0) * (k / (k + w)).ln()
            - ((self.nu_n + w) / 2.0) * (k * w * q / (k + w)).ln_1p()
    }

    /// The log probability (up to the normaliser) of a point x of weight w
    /// joining this cluster: the Chinese-restaurant term ln Gamma(W_k + w) -
    /// ln Gamma(W_k) plus [`log_marginal_gain`](Self::log_marginal_gain), with
    /// the same operations in the same order (so the same bits). For integer
    /// weights 2..=9 the terms without x are cached until the cluster changes.
    #[inline]
    pub fn log_join(&mut self, x: &[f64], w: f64, diff: &mut [f64], work: &mut [f64]) -> f64 {
        let Some(slot) = weight_slot(w) else {
            return ln_gamma(self.weight + w) - self.ln_gamma_weight()
                + self.log_marginal_gain(x, w, diff, work);
        };
        let d = self.d as f64;
        let k = self.kappa_n;
        if self.join[slot].0.is_nan() {
            let crp = ln_gamma(self.weight + w) - self.ln_gamma_weight();
            let gain = -(d * w / 2.0) * LN_PI + ln_mv_gamma(self.d, (self.nu_n + w) / 2.0)
                - ln_mv_gamma(self.d, self.nu_n / 2.0)
                - (w / 2.0) * self.log_det_psi_n
                + (d / 2.0) * (k / (k + w)).ln();
            self.join[slot] = (crp, gain);
        }
        let (crp, gain) = self.join[slot];
        let q = self.quad(x, diff, work);
        crp + (gain - ((self.nu_n + w) / 2.0) * (k * w * q / (k + w)).ln_1p())
    }

    /// ln Gamma(W_k), for the Chinese-restaurant term of a non-unit weight
    /// (computed on demand: the unit-weight path needs only ln W_k).
    pub fn ln_gamma_weight(&self) -> f64 {
        if self.weight > 0.0 {
            ln_gamma(self.weight)
        } else {
            0.0
        }
    }

    /// ln Gamma(W_k) - ln Gamma(W_k - w): the weighted Chinese-restaurant term of a
    /// member of weight w rejoining this cluster (ln(W_k - 1) for w = 1).
    #[inline]
    pub fn ln_crp_rejoin(&mut self, w: f64) -> f64 {
        if w == 1.0 && self.ln_weight_less_one.is_finite() {
            self.ln_weight_less_one
        } else if let Some(r) = self.rejoin_slot(w) {
            r.crp
        } else {
            self.crp_rejoin_of(w)
        }
    }

    /// ln m(X_k u X_l), the log marginal likelihood of the union of this cluster's
    /// points and `other`'s, from the two posteriors alone (no pass over the points).
    /// With delta = mu_n - mu_0 (Murphy 2012, 4.212 written around mu_0,
    /// Psi_n = Psi_0 + sum_i w_i (x_i - mu_0)(x_i - mu_0)^T - kappa_n delta delta^T):
    ///
    /// ```text
    /// kappa_u = kappa_k + kappa_l - kappa_0,   kappa_u delta_u = kappa_k delta_k + kappa_l delta_l,
    /// Psi_u = Psi_k + Psi_l - Psi_0 + kappa_k delta_k delta_k^T + kappa_l delta_l delta_l^T
    ///         - kappa_u delta_u delta_u^T,
    /// ```
    ///
    /// and nu_u = nu_0 + W_k + W_l. `psi_work` is scratch of length d^2. `None` when
    /// rounding makes Psi_u numerically indefinite.
    pub fn log_marginal_of_union(
        &self,
        other: &ClusterCache,
        prior: &NiwPrior,
        psi_work: &mut [f64],
    ) -> Option<f64> {
        let d = self.d;
        let (mu_0, psi_0, kappa_0) = (prior.mu_0(), prior.psi_0(), prior.kappa_0());
        let (ka, kb) = (self.kappa_n, other.kappa_n);
        let kappa_u = ka + kb - kappa_0;
        for i in 0..d {
            let (dai, dbi) = (self.mu_n[i] - mu_0[i], other.mu_n[i] - mu_0[i]);
            let dui = (ka * dai + kb * dbi) / kappa_u;
            for j in 0..=i {
                let (daj, dbj) = (self.mu_n[j] - mu_0[j], other.mu_n[j] - mu_0[j]);
                let duj = (ka * daj + kb * dbj) / kappa_u;
                psi_work[i * d + j] = self.psi_n[i * d + j] + other.psi_n[i * d + j]
                    - psi_0[i * d + j]
                    + ka * dai * daj
                    + kb * dbi * dbj
                    - kappa_u * dui * duj;
                psi_work[j * d + i] = psi_work[i * d + j];
            }
        }
        crate::linalg::cholesky_in_place(psi_work, d).ok()?;
        let w = self.weight + other.weight;
        Some(prior.log_marginal_from_posterior(
            w,
            kappa_u,
            prior.nu_0() + w,
            log_det_from_factor(psi_work, d),
        ))
    }

    /// ln m(X_k) of the cluster's points.
    pub fn log_marginal(&self, prior: &NiwPrior) -> f64 {
        prior.log_marginal_from_posterior(self.weight, self.kappa_n, self.nu_n, self.log_det_psi_n)
    }

    /// Adds x with weight w; `diff` and `work` are scratch of length d.
    pub fn add(&mut self, x: &[f64], w: f64, diff: &mut [f64], work: &mut [f64]) {
        self.count += 1;
        if w == 0.0 {
            return;
        }
        let d = self.d;
        let k = self.kappa_n;
        let c = k * w / (k + w);
        for j in 0..d {
            diff[j] = x[j] - self.mu_n[j];
        }
        for i in 0..d {
            for j in 0..d {
                self.psi_n[i * d + j] += c * diff[i] * diff[j];
            }
        }
        work.copy_from_slice(diff);
        let ok = crate::linalg::rank_one_update_in_place(&mut self.chol, d, work, c);
        for j in 0..d {
            self.mu_n[j] = (k * self.mu_n[j] + w * x[j]) / (k + w);
        }
        self.kappa_n += w;
        self.step_gammas(w);
        self.nu_n += w;
        self.weight += w;
        self.after_change(ok);
    }

    /// Removes x with weight w (the inverse of [`add`](Self::add)).
    pub fn remove(
        &mut self,
        x: &[f64],
        w: f64,
        prior: &NiwPrior,
        diff: &mut [f64],
        work: &mut [f64],
    ) {
        self.count -= 1;
        if self.count == 0 {
            self.reset(prior);
            return;
        }
        if w == 0.0 {
            return;
        }
        let d = self.d;
        let k = self.kappa_n;
        let k_new = k - w;
        for j in 0..d {
            self.mu_n[j] = (k * self.mu_n[j] - w * x[j]) / k_new;
        }
        let c = k_new * w / k;
        for j in 0..d {
            diff[j] = x[j] - self.mu_n[j];
        }
        for i in 0..d {
            for j in 0..d {
                self.psi_n[i * d + j] -= c * diff[i] * diff[j];
            }
        }
        work.copy_from_slice(diff);
        let ok = crate::linalg::rank_one_update_in_place(&mut self.chol, d, work, -c);
        self.kappa_n = k_new;
        self.step_gammas(-w);
        self.nu_n -= w;
        self.weight -= w;
        self.after_change(ok);
    }

    fn after_change(&mut self, rank_one_ok: bool) {
        if !rank_one_ok || self.refactorise_needed() {
            // Rounding has made the downdated factor indefinite: refactorise the
            // explicitly kept Psi_n; if even that fails, restore definiteness by
            // symmetrising and adding a tiny ridge.
            if self.refactorise().is_err() {
                let d = self.d;
                let scale = (0..d)
                    .map(|i| self.psi_n[i * d + i].abs())
                    .fold(0.0, f64::max)
                    .max(1e-300);
                for i in 0..d {
                    self.psi_n[i * d + i] += 1e-12 * scale;
                }
                if self.refactorise().is_err() {
                    self.chol.iter_mut().for_each(|v| *v = 0.0);
                    for i in 0..d {
                        self.chol[i * d + i] = scale.sqrt();
                    }
                    self.log_det_psi_n = log_det_from_factor(&self.chol, d);
                    self.refresh_constants();
                }
            }
        } else {
            // 2 ln prod L_ii: one logarithm instead of d (the product of d diagonal
            // entries stays in range unless the factor is extreme; then sum logs).
            let prod: f64 = (0..self.d).map(|i| self.chol[i * self.d + i]).product();
            self.log_det_psi_n = if prod.is_normal() {
                2.0 * prod.ln()
            } else {
                log_det_from_factor(&self.chol, self.d)
            };
            self.refresh_constants();
        }
    }

    #[inline]
    fn refactorise_needed(&self) -> bool {
        (0..self.d)
            .any(|i| !(self.chol[i * self.d + i] > 0.0) || !self.chol[i * self.d + i].is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn prior2() -> NiwPrior {
        NiwPrior::new(vec![0.5, -1.0], 0.7, vec![2.0, 0.3, 0.3, 1.5], 4.2).unwrap()
    }

    fn pts() -> Vec<f64> {
        vec![0.1, 0.2, 1.5, -0.7, -2.0, 0.4, 3.0, 3.1, 0.9, -1.2]
    }

    #[test]
    fn bad_parameters_are_rejected_with_reasons() {
        let e = NiwPrior::new(vec![0.0; 2], 0.0, vec![1.0, 0.0, 0.0, 1.0], 3.0).unwrap_err();
        assert!(e.to_string().contains("kappa_0"));
        let e = NiwPrior::new(vec![0.0; 2], 1.0, vec![1.0, 0.0, 0.0, 1.0], 0.5).unwrap_err();
        assert!(e.to_string().contains("nu_0"));
        let e = NiwPrior::new(vec![0.0; 2], 1.0, vec![1.0, 2.0, 2.0, 1.0], 3.0).unwrap_err();
        assert!(e.to_string().contains("positive definite"));
        let e = NiwPrior::new(vec![0.0; 2], 1.0, vec![1.0, 0.5, 0.0, 1.0], 3.0).unwrap_err();
        assert!(e.to_string().contains("symmetric"));
        assert!(NiwPrior::new(vec![f64::NAN, 0.0], 1.0, vec![1.0, 0.0, 0.0, 1.0], 3.0).is_err());
    }

    #[test]
    fn posterior_matches_murphy_batch_formulas() {
        // Direct batch formulas with raw sums, for comparison with the Welford path.
        let p = prior2();
        let x = pts();
        let w = [1.0, 2.0, 0.5, 1.5, 3.0];
        let s = WeightedStats::from_points(&x, 2, Some(&w));
        let post = p.posterior(&s);
        let wt: f64 = w.iter().sum();
        let mut xbar = [0.0; 2];
        for i in 0..5 {
            for j in 0..2 {
                xbar[j] += w[i] * x[i * 2 + j] / wt;
            }
        }
        let mut sc = [0.0; 4];
        for i in 0..5 {
            for a in 0..2 {
                for b in 0..2 {
                    sc[a * 2 + b] += w[i] * (x[i * 2 + a] - xbar[a]) * (x[i * 2 + b] - xbar[b]);
                }
            }
        }
        let kn = 0.7 + wt;
        assert_relative_eq!(post.kappa_n, kn);
        assert_relative_eq!(post.nu_n, 4.2 + wt);
        for j in 0..2 {
            assert_relative_eq!(
                post.mu_n[j],
                (0.7 * p.mu_0()[j] + wt * xbar[j]) / kn,
                epsilon = 1e-12
            );
        }
        for a in 0..2 {
            for b in 0..2 {
                let e = p.psi_0()[a * 2 + b]
                    + sc[a * 2 + b]
                    + 0.7 * wt / kn * (xbar[a] - p.mu_0()[a]) * (xbar[b] - p.mu_0()[b]);
                assert_relative_eq!(post.psi_n[a * 2 + b], e, epsilon = 1e-12);
            }
        }
    }

    #[test]
    fn marginal_likelihood_of_one_point_in_1d_matches_student_t() {
        // d = 1: the prior predictive is a Student-t with nu_0 dof, location mu_0 and
        // scale^2 = psi_0 (kappa_0 + 1) / (kappa_0 nu_0).
        let p = NiwPrior::new(vec![1.0], 2.0, vec![3.0], 5.0).unwrap();
        let x = 2.5;
        let s = WeightedStats::from_points(&[x], 1, None);
        let lm = p.log_marginal_likelihood(&s).unwrap();
        let scale = (3.0 * 3.0 / (2.0 * 5.0_f64)).sqrt();
        let t = statrs::distribution::StudentsT::new(1.0, scale, 5.0).unwrap();
        use statrs::distribution::Continuous;
        assert_relative_eq!(lm, t.ln_pdf(x), epsilon = 1e-12);
    }

    #[test]
    fn marginal_chain_rule_equals_predictive() {
        // ln m(X u y) - ln m(X) = ln p(y | X).
        let p = prior2();
        let x = pts();
        let sx = WeightedStats::from_points(&x[..8], 2, None);
        let mut sxy = sx.clone();
        sxy.observe(&x[8..10], 1.0);
        let lhs =
            p.log_marginal_likelihood(&sxy).unwrap() - p.log_marginal_likelihood(&sx).unwrap();
        let rhs = p.posterior(&sx).log_predictive(&x[8..10]).unwrap();
        assert_relative_eq!(lhs, rhs, epsilon = 1e-11);
        // And the cached cluster agrees, for weight 1 and for a real weight.
        let mut c = ClusterCache::empty(&p);
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        for i in 0..4 {
            c.add(&x[i * 2..i * 2 + 2], 1.0, &mut a, &mut b);
        }
        assert_relative_eq!(
            c.log_predictive(&x[8..10], &mut a, &mut b),
            rhs,
            epsilon = 1e-11
        );
        let mut sxw = sx.clone();
        sxw.observe(&x[8..10], 2.7);
        let lhs_w =
            p.log_marginal_likelihood(&sxw).unwrap() - p.log_marginal_likelihood(&sx).unwrap();
        assert_relative_eq!(
            c.log_marginal_gain(&x[8..10], 2.7, &mut a, &mut b),
            lhs_w,
            epsilon = 1e-10
        );
        assert_relative_eq!(
            c.log_marginal(&p),
            p.log_marginal_likelihood(&sx).unwrap(),
            epsilon = 1e-11
        );
    }

    #[test]
    fn cached_join_terms_give_the_same_bits_and_follow_changes() {
        // log_join must be exactly the sum it replaces, for cached (integer 2..=9)
        // and uncached weights, and its cache must be dropped when the cluster
        // changes (a stale constant would be off by the new point's terms).
        let p = prior2();
        let x = pts();
        let mut c = ClusterCache::empty(&p);
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        let direct = |c: &ClusterCache, y: &[f64], w: f64, a: &mut [f64], b: &mut [f64]| {
            ln_gamma(c.weight + w) - c.ln_gamma_weight() + c.log_marginal_gain(y, w, a, b)
        };
        for i in 0..4 {
            for w in [2.0, 3.0, 2.5, 9.0, 10.0, 17.0] {
                for y in [&x[8..10], &x[0..2]] {
                    let want = direct(&c, y, w, &mut a, &mut b);
                    let got = c.log_join(y, w, &mut a, &mut b);
                    assert_eq!(got.to_bits(), want.to_bits(), "point {i}, w {w}");
                    // The second call reads the cache.
                    let again = c.log_join(y, w, &mut a, &mut b);
                    assert_eq!(again.to_bits(), want.to_bits(), "point {i}, w {w}");
                }
            }
            c.add(&x[i * 2..i * 2 + 2], 3.0, &mut a, &mut b);
        }
        c.remove(&x[0..2], 3.0, &p, &mut a, &mut b);
        let want = direct(&c, &x[8..10], 2.0, &mut a, &mut b);
        assert_eq!(
            c.log_join(&x[8..10], 2.0, &mut a, &mut b).to_bits(),
            want.to_bits()
        );
    }

    #[test]
    fn weight_two_equals_a_duplicated_point() {
        let p = prior2();
        let x = pts();
        let mut dup = WeightedStats::new(2);
        let mut wtd = WeightedStats::new(2);
        for i in 0..5 {
            let xi = &x[i * 2..i * 2 + 2];
            dup.observe(xi, 1.0);
            if i == 2 {
                dup.observe(xi, 1.0);
                wtd.observe(xi, 2.0);
            } else {
                wtd.observe(xi, 1.0);
            }
        }
        assert_relative_eq!(
            p.log_marginal_likelihood(&dup).unwrap(),
            p.log_marginal_likelihood(&wtd).unwrap(),
            epsilon = 1e-11
        );
    }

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

    #[test]
    fn leave_one_out_gain_equals_remove_then_gain() {
        let p = prior2();
        let x = pts();
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        for w in [[1.0; 5], [1.0, 0.3, 2.0, 1.0, 0.8]] {
            let mut c = ClusterCache::empty(&p);
            for i in 0..5 {
                c.add(&x[i * 2..i * 2 + 2], w[i], &mut a, &mut b);
            }
            for i in 0..5 {
                let xi = &x[i * 2..i * 2 + 2];
                let loo = c.log_marginal_loss(xi, w[i], &mut a, &mut b).unwrap();
                let mut without = c.clone();
                without.remove(xi, w[i], &p, &mut a, &mut b);
                let gain = without.log_marginal_gain(xi, w[i], &mut a, &mut b);
                assert_relative_eq!(loo, gain, epsilon = 1e-10);
                assert_relative_eq!(
                    c.ln_crp_rejoin(w[i]),
                    ln_gamma(c.weight) - ln_gamma(without.weight),
                    epsilon = 1e-12
                );
            }
        }
        // A single member has no leave-one-out gain.
        let mut c = ClusterCache::empty(&p);
        c.add(&x[0..2], 1.0, &mut a, &mut b);
        assert!(c.log_marginal_loss(&x[0..2], 1.0, &mut a, &mut b).is_none());
    }

    #[test]
    fn cached_rejoin_terms_have_the_bits_of_the_formula() {
        // The leave-one-out gain and Chinese-restaurant term of a weighted member,
        // written out in the order of the formula, against the cached path (first
        // call fills the cache, second reads it), for cached and uncached weights.
        let p = prior2();
        let x = pts();
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        let d = 2.0;
        let mut c = ClusterCache::empty(&p);
        let mut checked = 0;
        for copies in 1..=12 {
            for i in 0..5 {
                c.add(&x[i * 2..i * 2 + 2], 3.0, &mut a, &mut b);
            }
            for (i, w) in [2.0, 3.0, 5.0, 9.0, 2.5, 10.0, 13.0]
                .into_iter()
                .enumerate()
            {
                let xi = &x[(i + copies) % 5 * 2..][..2];
                let (k, nu) = (c.kappa_n, c.nu_n);
                let q = c.quad(xi, &mut a, &mut b);
                let t = (1.0 - (k * w / (k - w)) * q).ln();
                if !t.is_finite() {
                    // Rounding or a far member: no leave-one-out gain.
                    assert!(c.log_marginal_loss(xi, w, &mut a, &mut b).is_none());
                    continue;
                }
                let loss = -(d * w / 2.0) * LN_PI + ln_mv_gamma(2, nu / 2.0)
                    - ln_mv_gamma(2, (nu - w) / 2.0)
                    - (w / 2.0) * (c.log_det_psi_n + t)
                    + (d / 2.0) * ((k - w) / k).ln()
                    + (nu / 2.0) * t;
                let crp = ln_gamma(c.weight) - ln_gamma(c.weight - w);
                for _ in 0..2 {
                    let got = c.log_marginal_loss(xi, w, &mut a, &mut b);
                    assert_eq!(got.map(f64::to_bits), Some(loss.to_bits()), "w = {w}");
                    assert_eq!(c.ln_crp_rejoin(w).to_bits(), crp.to_bits(), "w = {w}");
                }
                checked += 1;
            }
        }
        assert!(checked >= 70, "only {checked} of 84 cases had a gain");
        // A change of the cluster empties the cache.
        let before = c.ln_crp_rejoin(2.0);
        c.add(&x[..2], 1.0, &mut a, &mut b);
        assert_ne!(c.ln_crp_rejoin(2.0), before);
        assert_eq!(
            c.ln_crp_rejoin(2.0).to_bits(),
            (ln_gamma(c.weight) - ln_gamma(c.weight - 2.0)).to_bits()
        );
    }

    #[test]
    fn union_marginal_from_posteriors_matches_the_pooled_points() {
        let p = prior2();
        let x = pts();
        let w = [1.0, 0.3, 2.0, 1.0, 0.8];
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        let (mut ca, mut cb) = (ClusterCache::empty(&p), ClusterCache::empty(&p));
        let mut pooled = WeightedStats::new(2);
        for i in 0..5 {
            let xi = &x[i * 2..i * 2 + 2];
            if i < 2 {
                ca.add(xi, w[i], &mut a, &mut b);
            } else {
                cb.add(xi, w[i], &mut a, &mut b);
            }
            pooled.observe(xi, w[i]);
        }
        let mut work = [0.0; 4];
        let union = ca.log_marginal_of_union(&cb, &p, &mut work).unwrap();
        assert_relative_eq!(
            union,
            p.log_marginal_likelihood(&pooled).unwrap(),
            epsilon = 1e-10
        );
    }

    #[test]
    fn predictive_above_is_exact_or_far_below_the_floor() {
        let p = prior2();
        let x = pts();
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        let mut c = ClusterCache::empty(&p);
        for i in 0..5 {
            c.add(&x[i * 2..i * 2 + 2], 1.0, &mut a, &mut b);
        }
        for far in [0.0, 3.0, 1e3, 1e6] {
            let y = [far, -far];
            let exact = c.log_predictive(&y, &mut a, &mut b);
            for floor in [exact - 1.0, exact + 1e-9, exact + 50.0, f64::NEG_INFINITY] {
                let v = c.log_predictive_above(&y, floor, &mut a, &mut b);
                if v == f64::NEG_INFINITY {
                    assert!(exact < floor);
                } else {
                    assert_eq!(v, exact);
                }
            }
        }
    }

    #[test]
    fn unrolled_quadratic_forms_have_the_general_loops_bits() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(3);
        for d in 1..=4 {
            let pts: Vec<f64> = (0..20 * d)
                .map(|_| rng.random::<f64>() * 6.0 - 3.0)
                .collect();
            let p = NiwPrior::from_data(&pts, d, None).unwrap();
            let mut c = ClusterCache::empty(&p);
            let (mut a, mut b) = (vec![0.0; d], vec![0.0; d]);
            for x in pts.chunks(d).take(7) {
                c.add(x, 1.0, &mut a, &mut b);
            }
            for x in pts.chunks(d) {
                let y: Vec<f64> = x.iter().map(|v| v * 10.0 * rng.random::<f64>()).collect();
                let q = c.quad(&y, &mut a, &mut b);
                assert_eq!(q.to_bits(), c.quad_general(&y, &mut a).to_bits(), "d = {d}");
                assert!(q > 0.0);
            }
        }
    }

    #[test]
    fn join_unit_upper_bounds_the_term_tightly() {
        // Clusters of 5 to 2 000 points (nu_n up to about 2 000, where the bound
        // is loosest in nats), points from the centre to far out.
        let p = prior2();
        let x = pts();
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        for copies in [1, 10, 400] {
            let mut c = ClusterCache::empty(&p);
            for _ in 0..copies {
                for i in 0..5 {
                    c.add(&x[i * 2..i * 2 + 2], 1.0, &mut a, &mut b);
                }
            }
            for step in 0..2000 {
                let r = 1e-4 * 1.01f64.powi(step);
                let y = [r, 0.3 * r];
                let q = c.quad(&y, &mut a, &mut b);
                let (v, hi) = (c.log_join_unit(q), c.log_join_unit_upper(q));
                assert_eq!(v, c.ln_weight + c.log_predictive(&y, &mut a, &mut b));
                assert!(hi >= v, "{copies} copies, r = {r:e}: {hi} < {v}");
                assert!(hi - v <= 0.0597 * c.pred_power + 1e-9 * (1.0 + v.abs()));
                assert!(c.log_predictive_upper(q) >= c.log_predictive_of_quad(q));
            }
        }
        // An infinite quadratic form (a point at infinity): no bound.
        let mut c = ClusterCache::empty(&p);
        c.add(&x[..2], 1.0, &mut a, &mut b);
        assert!(c.log_join_unit_upper(1.0).is_finite());
        assert_eq!(c.log_join_unit_upper(f64::INFINITY), f64::INFINITY);
    }

    #[test]
    fn cluster_add_remove_matches_fresh_posterior() {
        let p = prior2();
        let x = pts();
        let mut c = ClusterCache::empty(&p);
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        let w = [1.0, 0.3, 2.0, 1.0, 0.8];
        for i in 0..5 {
            c.add(&x[i * 2..i * 2 + 2], w[i], &mut a, &mut b);
        }
        c.remove(&x[2..4], 0.3, &p, &mut a, &mut b);
        let keep = [0usize, 2, 3, 4];
        let mut s = WeightedStats::new(2);
        for &i in &keep {
            s.observe(&x[i * 2..i * 2 + 2], w[i]);
        }
        let post = p.posterior(&s);
        assert_relative_eq!(c.kappa_n(), post.kappa_n, epsilon = 1e-12);
        for j in 0..4 {
            assert_relative_eq!(c.psi_n()[j], post.psi_n[j], epsilon = 1e-10);
        }
        let fresh = Cholesky::new(&post.psi_n, 2).unwrap();
        for j in 0..4 {
            assert_relative_eq!(c.chol_psi_n()[j], fresh.as_slice()[j], epsilon = 1e-10);
        }
        assert_relative_eq!(
            c.log_marginal(&p),
            p.log_marginal_likelihood(&s).unwrap(),
            epsilon = 1e-10
        );
        // Removing everything returns to the prior exactly.
        for &i in &keep {
            c.remove(&x[i * 2..i * 2 + 2], w[i], &p, &mut a, &mut b);
        }
        assert_eq!(c.count, 0);
        assert_eq!(c.psi_n(), p.psi_0());
    }

    #[test]
    fn data_checks_name_the_problem() {
        let e = check_data(&[1.0, f64::NAN, 2.0, 3.0], 2, None).unwrap_err();
        assert!(
            e.to_string().contains("point 0 (coordinate 1) is NaN"),
            "{e}"
        );
        assert!(check_data(&[1.0, 2.0, 3.0], 2, None).is_err());
        assert!(check_data(&[], 2, None).is_err());
        let e = check_data(&[1.0, 2.0], 1, Some(&[1.0])).unwrap_err();
        assert!(e.to_string().contains("1 weights for 2 points"), "{e}");
        assert!(check_data(&[1.0, 2.0], 1, Some(&[0.0, 0.0])).is_err());
        assert!(check_data(&[1.0, 2.0], 1, Some(&[1.0, -1.0])).is_err());
    }

    #[test]
    fn default_prior_is_scale_free() {
        let x = pts();
        let p = NiwPrior::from_data(&x, 2, None).unwrap();
        let scaled: Vec<f64> = x.iter().map(|v| v * 1000.0 + 5.0e6).collect();
        let q = NiwPrior::from_data(&scaled, 2, None).unwrap();
        assert_relative_eq!(q.psi_0()[0], p.psi_0()[0] * 1e6, max_relative = 1e-8);
        assert_relative_eq!(
            q.mu_0()[1],
            p.mu_0()[1] * 1000.0 + 5.0e6,
            max_relative = 1e-12
        );
    }
}
