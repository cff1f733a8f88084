//! The prior NIW(mu_0, kappa_0, Psi_0, nu_0): its checked parameters, the
//! posterior of weighted statistics and the log marginal likelihood ln m(X)
//! (Murphy 2012, eqs. 4.210-4.214, n replaced by W), and the check of the data
//! every fit runs first.

use super::{NiwPosterior, WeightedStats};
use crate::error::{Error, Result, check_finite, check_positive};
use crate::linalg::Cholesky;
use crate::special::{LN_PI, ln_mv_gamma};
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
        check_positive("NIW prior: kappa_0", kappa_0)?;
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

    /// A fixed prior set from the (weighted) data, so that it works on unscaled
    /// data (`infimix cluster --prior data`; dp-reps's sub-policy fits). Right in
    /// two dimensions; in ten or more its clusters are far too small a priori, and
    /// the default of the clustering commands is the learned prior
    /// ([`crate::niw::NiwHyperprior`]), which starts here in two dimensions:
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
        let (mean, var) = mean_and_variance(data, d, weights)?;
        let mut psi = vec![0.0; d * d];
        for j in 0..d {
            psi[j * d + j] = var[j] / 16.0;
        }
        Self::new(mean, 0.01, psi, d as f64 + 2.0)
    }

    /// The same prior with Psi_0 multiplied by `factor` > 0 (a priori cluster
    /// covariances `factor` times as large).
    pub fn with_psi_scaled(self, factor: f64) -> Result<Self> {
        let psi: Vec<f64> = self.psi_0.iter().map(|v| v * factor).collect();
        Self::new(self.mu_0, self.kappa_0, psi, self.nu_0)
    }

    /// The same prior with mean mu_0 + sign * delta (`sign` is +1 or -1), for the
    /// fits' change of frame ([`crate::dpmm`]'s reference point); everything but
    /// mu_0 is kept as it is, bit for bit. An error if the mean overflows.
    pub(crate) fn translated(&self, delta: &[f64], sign: f64) -> Result<Self> {
        let mut p = self.clone();
        for (m, &r) in p.mu_0.iter_mut().zip(delta) {
            if r != 0.0 {
                *m += sign * r;
            }
        }
        check_finite("NIW prior mu_0 values", &p.mu_0)?;
        Ok(p)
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
        let mut mu_n = vec![0.0; d];
        let mut psi_n = vec![0.0; d * d];
        let (kappa_n, nu_n) = self.posterior_into(stats, &mut mu_n, &mut psi_n);
        NiwPosterior {
            d,
            mu_n,
            kappa_n,
            psi_n,
            nu_n,
        }
    }

    /// [`posterior`](Self::posterior) written into `mu_n` (length d) and `psi_n`
    /// (d x d, row-major), returning (kappa_n, nu_n): the one place the update
    /// formulas are spelt out, shared with the cluster cache, which refills its
    /// buffers without allocating.
    pub(crate) fn posterior_into(
        &self,
        stats: &WeightedStats,
        mu_n: &mut [f64],
        psi_n: &mut [f64],
    ) -> (f64, f64) {
        let d = self.d;
        let w = stats.weight();
        let kappa_n = self.kappa_0 + w;
        let nu_n = self.nu_0 + w;
        let (mean, scatter) = (stats.mean(), stats.scatter());
        for j in 0..d {
            mu_n[j] = (self.kappa_0 * self.mu_0[j] + w * mean[j]) / kappa_n;
        }
        let c = if w > 0.0 {
            self.kappa_0 * w / kappa_n
        } else {
            0.0
        };
        let mu_0 = &self.mu_0;
        psi_n.copy_from_slice(&self.psi_0);
        for i in 0..d {
            for j in 0..d {
                psi_n[i * d + j] +=
                    scatter[i * d + j] + c * (mean[i] - mu_0[i]) * (mean[j] - mu_0[j]);
            }
        }
        (kappa_n, nu_n)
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

/// The weighted mean and per-coordinate variance of the data, dequantised (plus
/// q_j^2 / 12 for a coordinate of resolution q_j, `resolution`; a coordinate of
/// zero variance gets 1e-12 (1 + mean^2) so that priors built on it stay proper).
/// Errors as [`data_moments`] does, and when that floor overflows.
pub(super) fn mean_and_variance(
    data: &[f64],
    d: usize,
    weights: Option<&[f64]>,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let (mean, mut var) = data_moments(data, d, weights)?;
    // The variance of the data as the fits see them: dequantised (see
    // `resolution`); + 0 for every continuous coordinate.
    let q = super::resolution::resolution(data, d);
    for (v, &qj) in var.iter_mut().zip(&q) {
        *v += super::resolution::noise_variance(qj);
    }
    for j in 0..d {
        if !(var[j] > 0.0) {
            var[j] = 1e-12 * (1.0 + mean[j] * mean[j]);
            if !var[j].is_finite() {
                return Err(too_large(data, d, j));
            }
        }
    }
    Ok((mean, var))
}

/// The weighted mean m_j and variance v_j = S_jj / W of every coordinate of the
/// data (flat, n x d), after [`check_data`].
///
/// One weighted Welford pass (West 1979); for a coordinate far from the origin
/// (|m_j| > 2^20 sqrt(v_j), the rule of the fits' reference point) a second
/// pass over x_ij - m_j, whose subtraction is exact (the two are within a factor
/// 2 of each other), gives m_j + mean(x_.j - m_j) and the variance about it: the
/// first pass's running mean rounds at the scale of |m_j| each step, and around
/// 1e15 that is the size of a spread of 1. Coordinates near the origin keep the
/// one-pass values, bit for bit as before.
///
/// An error that says to rescale the data when a variance overflows (data near
/// 1e200, say: the square of their spread is not a finite f64).
pub(crate) fn data_moments(
    data: &[f64],
    d: usize,
    weights: Option<&[f64]>,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let n = check_data(data, d, weights)?;
    // The prior's d x d matrices, before they are allocated.
    crate::sizes::check_mixture_fits(n, d, 0)?;
    let w = |i: usize| weights.map_or(1.0, |w| w[i]);
    let mut stats = WeightedStats::new(d);
    for i in 0..n {
        stats.observe(&data[i * d..(i + 1) * d], w(i));
    }
    if !(stats.weight() > 0.0) {
        return Err(Error::input(
            "the sample weights sum to zero; give at least one positive weight",
        ));
    }
    let mut mean = stats.mean().to_vec();
    let mut var: Vec<f64> = (0..d)
        .map(|j| stats.scatter()[j * d + j] / stats.weight())
        .collect();
    let far: Vec<f64> = (0..d)
        .map(|j| {
            if mean[j].abs() > crate::dpmm::shift::FAR * var[j].sqrt() {
                mean[j]
            } else {
                0.0
            }
        })
        .collect();
    if far.iter().any(|&r| r != 0.0) {
        let mut second = WeightedStats::new(d);
        let mut y = vec![0.0; d];
        for i in 0..n {
            for j in 0..d {
                y[j] = data[i * d + j] - far[j];
            }
            second.observe(&y, w(i));
        }
        for j in (0..d).filter(|&j| far[j] != 0.0) {
            mean[j] = far[j] + second.mean()[j];
            var[j] = second.scatter()[j * d + j] / second.weight();
        }
    }
    if let Some(j) = (0..d).find(|&j| !var[j].is_finite()) {
        return Err(too_large(data, d, j));
    }
    Ok((mean, var))
}

/// The error for coordinate j of data too large for the variance to be a
/// finite f64: it names the largest value and a power of ten to divide by.
fn too_large(data: &[f64], d: usize, j: usize) -> Error {
    let max = data
        .iter()
        .skip(j)
        .step_by(d)
        .fold(0.0f64, |a, v| a.max(v.abs()));
    let scale = max.log10().floor();
    Error::input(format!(
        "coordinate {j} of the data is too large for the fit's arithmetic: its variance \
         overflows f64 (values up to {max:.3e} in magnitude); rescale the data, e.g. divide \
         every value by 1e{scale}, and scale the fitted means and covariances back"
    ))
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
        let total: f64 = w.iter().sum();
        if !(total > 0.0) {
            return Err(Error::input(
                "the sample weights sum to zero; give at least one positive weight",
            ));
        }
        if !total.is_finite() {
            let max = w.iter().fold(0.0f64, |a, &v| a.max(v));
            return Err(Error::input(format!(
                "the sample weights sum to more than f64 can hold (the largest is {max:e}); \
                 weights are multiplicities, so rescale them, e.g. divide them by the \
                 largest (if only their ratios matter, `infimix cluster --relative-weights` or \
                 `infimix.relative_weights(w)` in Python rescale them to sum to the number \
                 of points)"
            )));
        }
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::niw::fixtures::{prior2, pts};
    use approx::assert_relative_eq;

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
    fn moments_far_from_the_origin_are_those_of_the_centred_data() {
        // Multiples of 1/8 around 1e15: x + 1e15 is exact, so the moments must
        // be those of x (the one-pass running mean rounds by 0.06 a step there).
        let x: Vec<f64> = pts().iter().map(|v| (v * 8.0).round() / 8.0).collect();
        let far: Vec<f64> = x.iter().map(|v| v + 1e15).collect();
        let w = [1.0, 2.0, 0.5, 1.5, 3.0];
        let (m, v) = data_moments(&x, 2, Some(&w)).unwrap();
        let (mf, vf) = data_moments(&far, 2, Some(&w)).unwrap();
        for j in 0..2 {
            assert!(
                (mf[j] - (m[j] + 1e15)).abs() <= 0.125,
                "{} vs {}",
                mf[j],
                m[j]
            );
            assert_relative_eq!(vf[j], v[j], max_relative = 1e-13);
        }
        // Near the origin the one pass is kept, bit for bit.
        let s = WeightedStats::from_points(&x, 2, Some(&w));
        assert_eq!(m, s.mean());
        assert_eq!(v[1], s.scatter()[3] / s.weight());
    }

    #[test]
    fn overflows_are_errors_that_say_what_to_change() {
        let big: Vec<f64> = pts().iter().map(|v| v * 1e199 + 1e200).collect();
        let e = NiwPrior::from_data(&big, 2, None).unwrap_err().to_string();
        assert!(
            e.contains("rescale the data") && e.contains("by 1e200"),
            "{e}"
        );
        // A constant coordinate whose floor 1e-12 (1 + mean^2) overflows.
        let e = NiwPrior::from_data(&[1e170, 1.0, 1e170, 2.0], 2, None).unwrap_err();
        assert!(e.to_string().contains("coordinate 0"), "{e}");
        let e = check_data(&[1.0, 2.0], 1, Some(&[1e308, 1e308])).unwrap_err();
        assert!(e.to_string().contains("more than f64 can hold"), "{e}");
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
