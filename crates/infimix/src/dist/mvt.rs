//! The multivariate Student-t distribution T(mu, Sigma, nu) with real degrees
//! of freedom `nu > 0`.
//!
//! Density (Murphy 2012, MLaPP, eq. 2.71):
//!
//! ```text
//! T(x | mu, Sigma, nu) = Gamma(nu/2 + d/2) / Gamma(nu/2)
//!                        * |Sigma|^(-1/2) / (nu pi)^(d/2)
//!                        * [1 + (x - mu)^T Sigma^-1 (x - mu) / nu]^(-(nu + d)/2)
//! ```
//!
//! so that, with `Sigma = L L^T` and `q = ||L^-1 (x - mu)||^2`,
//!
//! ```text
//! ln T = ln Gamma((nu + d)/2) - ln Gamma(nu/2) - d/2 ln(nu pi) - 1/2 ln|Sigma|
//!        - (nu + d)/2 ln(1 + q / nu).
//! ```
//!
//! `Sigma` is the scale matrix, not the covariance: the mean is `mu` for
//! `nu > 1` and the covariance `nu / (nu - 2) Sigma` for `nu > 2` (Murphy 2012,
//! eq. 2.72). A draw is the Gaussian scale mixture (Murphy 2012, section 11.4.5)
//!
//! ```text
//! x = mu + L z / sqrt(u / nu),   z ~ N(0, I),   u ~ chi2(nu),
//! ```
//!
//! i.e. `x | u ~ N(mu, Sigma nu / u)`.

use super::mvnormal::{check_location, draw_correlated, mahalanobis_sq, spd_cholesky};
use super::{Multivariate, sealed};
use crate::error::{Error, Result};
use crate::linalg::Cholesky;
use crate::special::{LN_PI, ln_gamma};
use nalgebra::DMatrix;
use rand::Rng;
use rand_distr::{ChiSquared, Distribution};

/// A multivariate Student-t distribution T(mu, Sigma, nu) with location `mu`,
/// scale matrix `Sigma = L L^T` (held as its Cholesky factor) and real degrees
/// of freedom `nu > 0`.
#[derive(Debug, Clone, PartialEq)]
pub struct MvStudentT {
    dof: f64,
    loc: Vec<f64>,
    scale: Cholesky,
    /// ln Gamma((nu + d)/2) - ln Gamma(nu/2) - d/2 ln(nu pi) - 1/2 ln|Sigma|, cached.
    log_norm: f64,
    chi2: ChiSquared<f64>,
}

impl MvStudentT {
    /// T(loc, scale, dof) from a location, a symmetric positive-definite scale
    /// matrix and degrees of freedom `dof > 0` (any real number, `+inf` excluded).
    ///
    /// Errors: an empty or non-finite location or a scale of the wrong shape,
    /// asymmetric or with non-finite entries is [`Error::InvalidInput`]; a scale
    /// that is not positive definite, or `dof` not a finite number > 0, is
    /// [`Error::InvalidParameter`].
    pub fn new(dof: f64, loc: Vec<f64>, scale: &DMatrix<f64>) -> Result<Self> {
        let chol = spd_cholesky("scale matrix", scale, loc.len())?;
        Self::from_cholesky(dof, loc, chol)
    }

    /// T(loc, L L^T, dof) from the Cholesky factor `L` of the scale matrix.
    ///
    /// Errors as [`MvStudentT::new`].
    pub fn from_cholesky(dof: f64, loc: Vec<f64>, scale: Cholesky) -> Result<Self> {
        if !dof.is_finite() || dof <= 0.0 {
            return Err(Error::param(format!(
                "Student-t degrees of freedom must be a finite number > 0, got {dof}; \
                 for the normal limit (dof = infinity) use MvNormal"
            )));
        }
        check_location(["location", "a Student-t", "scale"], &loc, &scale)?;
        let d = loc.len() as f64;
        let log_norm = ln_gamma_ratio(0.5 * dof, 0.5 * d)
            - 0.5 * d * (dof.ln() + LN_PI)
            - 0.5 * scale.log_det();
        let chi2 = ChiSquared::new(dof).map_err(|e| {
            Error::param(format!(
                "Student-t degrees of freedom {dof} rejected by the chi-square sampler ({e}); use dof > 0"
            ))
        })?;
        Ok(MvStudentT {
            dof,
            loc,
            scale,
            log_norm,
            chi2,
        })
    }

    /// The dimension `d`.
    pub fn dim(&self) -> usize {
        self.loc.len()
    }

    /// The degrees of freedom `nu`.
    pub fn dof(&self) -> f64 {
        self.dof
    }

    /// The location `mu` (the mean when `nu > 1`).
    pub fn loc(&self) -> &[f64] {
        &self.loc
    }

    /// The Cholesky factor `L` of the scale matrix `Sigma`.
    pub fn scale_cholesky(&self) -> &Cholesky {
        &self.scale
    }

    /// The scale matrix `Sigma = L L^T`.
    pub fn scale(&self) -> DMatrix<f64> {
        self.scale.reconstruct()
    }

    /// The covariance `nu / (nu - 2) Sigma` (Murphy 2012, eq. 2.72), or `None`
    /// when `nu <= 2` and it is infinite or undefined.
    pub fn covariance(&self) -> Option<DMatrix<f64>> {
        (self.dof > 2.0).then(|| self.scale.reconstruct() * (self.dof / (self.dof - 2.0)))
    }
}

impl Multivariate for MvStudentT {
    fn dim(&self) -> usize {
        MvStudentT::dim(self)
    }

    /// ln T(x | mu, Sigma, nu) (Murphy 2012, eq. 2.71).
    fn log_pdf_with(&self, x: &[f64], work: &mut [f64]) -> f64 {
        let d = self.dim();
        if x.len() != d || work.len() < d {
            return f64::NAN;
        }
        let q = mahalanobis_sq(&self.scale, x, &self.loc, work);
        self.log_norm - 0.5 * (self.dof + d as f64) * (q / self.dof).ln_1p()
    }
}

impl sealed::Fill for MvStudentT {
    /// `x = mu + L z / sqrt(u / nu)`, `z ~ N(0, I)`, `u ~ chi2(nu)`. For very
    /// small `nu` (below about 0.05) `u` can underflow to 0, giving an infinite
    /// draw: the distribution's tail is that heavy.
    fn fill_sample<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [f64]) {
        draw_correlated(&self.scale, rng, out);
        let u: f64 = self.chi2.sample(rng);
        // u > 0 almost surely; a u that underflows to 0 (possible only for tiny
        // nu) gives an infinite draw, which is the limit of the distribution's tail.
        let f = (self.dof / u).sqrt();
        for (v, m) in out.iter_mut().zip(&self.loc) {
            *v = m + *v * f;
        }
    }
}

impl Distribution<Vec<f64>> for MvStudentT {
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> Vec<f64> {
        super::draw(self, rng)
    }
}

/// ln Gamma(a + h) - ln Gamma(a) for `a > 0`, `h >= 0`.
///
/// Taking the difference of two `ln_gamma` values loses about
/// `eps * a ln a` to cancellation when `a` is large (a Student-t with
/// `nu = 1e9` would lose seven digits); from `a >= 100` on, the difference of
/// the Stirling series (Abramowitz & Stegun 6.1.41),
/// `ln Gamma(x) = (x - 1/2) ln x - x + ln(2 pi)/2 + 1/(12 x) - 1/(360 x^3) + O(x^-5)`,
/// is taken term by term instead:
///
/// ```text
/// (a + h - 1/2) ln(1 + h/a) + h ln a - h + (1/(a+h) - 1/a)/12 - (1/(a+h)^3 - 1/a^3)/360,
/// ```
///
/// whose truncation error is below 1e-13.
pub(crate) fn ln_gamma_ratio(a: f64, h: f64) -> f64 {
    if a < 100.0 {
        return ln_gamma(a + h) - ln_gamma(a);
    }
    let b = a + h;
    (b - 0.5) * (h / a).ln_1p() + h * a.ln() - h + (1.0 / b - 1.0 / a) / 12.0
        - (1.0 / (b * b * b) - 1.0 / (a * a * a)) / 360.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::special::LN_2PI;
    use approx::assert_relative_eq;
    use rand::SeedableRng;
    use rand::rngs::ChaCha8Rng;

    #[test]
    fn log_pdf_d2_by_hand() {
        // Sigma = [[2, .6], [.6, 1]], |Sigma| = 1.64, x - mu = (1, -1),
        // q = 4.2 / 1.64; d = 2 so Gamma(nu/2 + 1) / Gamma(nu/2) = nu/2.
        let nu = 3.5;
        let scale = DMatrix::from_row_slice(2, 2, &[2.0, 0.6, 0.6, 1.0]);
        let t = MvStudentT::new(nu, vec![0.5, 1.0], &scale).unwrap();
        let q = 4.2 / 1.64;
        let expect = (nu / 2.0).ln()
            - (nu * std::f64::consts::PI).ln()
            - 0.5 * 1.64f64.ln()
            - 0.5 * (nu + 2.0) * (1.0 + q / nu).ln();
        assert_relative_eq!(t.log_pdf(&[1.5, 0.0]), expect, epsilon = 1e-13);
    }

    #[test]
    fn large_dof_approaches_the_normal() {
        let scale = DMatrix::from_row_slice(2, 2, &[2.0, 0.6, 0.6, 1.0]);
        let t = MvStudentT::new(1e9, vec![0.5, 1.0], &scale).unwrap();
        let q = 4.2 / 1.64;
        let normal = -LN_2PI - 0.5 * 1.64f64.ln() - 0.5 * q;
        assert_relative_eq!(t.log_pdf(&[1.5, 0.0]), normal, epsilon = 1e-8);
    }

    #[test]
    fn ln_gamma_ratio_is_continuous_and_exact() {
        // Just above the switch, the direct difference is still accurate to ~1e-12.
        for a in [100.0, 150.5, 1000.0] {
            for h in [0.0, 0.5, 1.0, 2.5, 10.0] {
                let direct = ln_gamma(a + h) - ln_gamma(a);
                assert_relative_eq!(ln_gamma_ratio(a, h), direct, epsilon = 1e-10);
            }
        }
        // Gamma(a + 1) / Gamma(a) = a, Gamma(a + 2) / Gamma(a) = a (a + 1).
        for a in [99.0, 250.0, 5e8] {
            assert_relative_eq!(ln_gamma_ratio(a, 1.0), f64::ln(a), epsilon = 1e-12);
            let two = f64::ln(a) + f64::ln(a + 1.0);
            assert_relative_eq!(ln_gamma_ratio(a, 2.0), two, epsilon = 1e-12);
        }
    }

    #[test]
    fn bad_parameters_are_errors() {
        let s = DMatrix::identity(2, 2);
        for nu in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                MvStudentT::new(nu, vec![0.0; 2], &s),
                Err(Error::InvalidParameter(_))
            ));
        }
        assert!(MvStudentT::new(3.0, vec![0.0; 3], &s).is_err());
        let t = MvStudentT::new(3.0, vec![0.0; 2], &s).unwrap();
        assert!(t.log_pdf(&[0.0]).is_nan());
        assert!(t.try_log_pdf(&[0.0, f64::NAN]).is_err());
        assert!(t.covariance().is_some());
        assert!(
            MvStudentT::new(1.5, vec![0.0; 2], &s)
                .unwrap()
                .covariance()
                .is_none()
        );
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        assert!(t.sample_into(&mut rng, &mut [0.0; 1]).is_err());
        assert_eq!(t.sample(&mut rng).len(), 2);
    }
}
