//! The multivariate normal distribution N(mu, Sigma).
//!
//! Density (Murphy 2012, MLaPP, eq. 4.1):
//!
//! ```text
//! N(x | mu, Sigma) = (2 pi)^(-d/2) |Sigma|^(-1/2) exp(-1/2 (x - mu)^T Sigma^-1 (x - mu))
//! ```
//!
//! With the Cholesky factor `Sigma = L L^T` the log density is
//!
//! ```text
//! ln N(x | mu, Sigma) = -1/2 (d ln(2 pi) + ln|Sigma| + ||L^-1 (x - mu)||^2),
//! ln|Sigma| = 2 sum_i ln L_ii,
//! ```
//!
//! evaluated by one forward substitution. A draw is `x = mu + L z` with
//! `z ~ N(0, I)` (Murphy 2012, section 23.2.3), since `Cov(L z) = L L^T`.

use super::{Multivariate, sealed};
use crate::error::{Error, Result, check_finite};
use crate::linalg::Cholesky;
use crate::special::LN_2PI;
use nalgebra::DMatrix;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

/// Dimensions up to this size use a stack buffer in [`MvNormal::log_pdf`] (and
/// in the other distributions of [`crate::dist`]); larger ones allocate once per call.
pub(crate) const STACK_DIM: usize = 16;

/// A multivariate normal distribution N(mu, Sigma), held as its mean and the
/// Cholesky factor `L` of its covariance (`Sigma = L L^T`).
#[derive(Debug, Clone, PartialEq)]
pub struct MvNormal {
    mean: Vec<f64>,
    chol: Cholesky,
    /// -1/2 (d ln(2 pi) + ln|Sigma|), cached.
    log_norm: f64,
}

impl MvNormal {
    /// N(mean, cov) from a mean and a symmetric positive-definite covariance.
    ///
    /// Errors: an empty or non-finite mean or a covariance of the wrong shape
    /// or with non-finite entries is [`Error::InvalidInput`]; a covariance that
    /// is not symmetric positive definite is [`Error::InvalidParameter`].
    pub fn new(mean: Vec<f64>, cov: &DMatrix<f64>) -> Result<Self> {
        let chol = spd_cholesky("covariance", cov, mean.len())?;
        Self::from_cholesky(mean, chol)
    }

    /// N(mean, L L^T) from a mean and the Cholesky factor `L` of the covariance.
    ///
    /// Errors: an empty or non-finite mean, or a factor whose dimension differs
    /// from the mean's, is [`Error::InvalidInput`].
    pub fn from_cholesky(mean: Vec<f64>, chol: Cholesky) -> Result<Self> {
        check_location(["mean", "a normal", "covariance"], &mean, &chol)?;
        let d = mean.len() as f64;
        let log_norm = -0.5 * (d * LN_2PI + chol.log_det());
        Ok(MvNormal {
            mean,
            chol,
            log_norm,
        })
    }

    /// The standard normal N(0, I) of dimension `d >= 1`.
    pub fn standard(d: usize) -> Result<Self> {
        Self::from_cholesky(vec![0.0; d], Cholesky::identity(d))
    }

    /// The dimension `d`.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// The mean `mu`.
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    /// The Cholesky factor `L` of the covariance.
    pub fn cholesky(&self) -> &Cholesky {
        &self.chol
    }

    /// The covariance `Sigma = L L^T`.
    pub fn covariance(&self) -> DMatrix<f64> {
        self.chol.reconstruct()
    }
}

impl Multivariate for MvNormal {
    fn dim(&self) -> usize {
        MvNormal::dim(self)
    }

    /// ln N(x | mu, Sigma) (Murphy 2012, eq. 4.1).
    fn log_pdf_with(&self, x: &[f64], work: &mut [f64]) -> f64 {
        if x.len() != self.dim() || work.len() < self.dim() {
            return f64::NAN;
        }
        let q = mahalanobis_sq(&self.chol, x, &self.mean, work);
        self.log_norm - 0.5 * q
    }
}

impl sealed::Fill for MvNormal {
    /// `x = mu + L z`, `z ~ N(0, I)`.
    fn fill_sample<R: Rng + ?Sized>(&self, rng: &mut R, out: &mut [f64]) {
        draw_correlated(&self.chol, rng, out);
        for (v, m) in out.iter_mut().zip(&self.mean) {
            *v += m;
        }
    }
}

impl Distribution<Vec<f64>> for MvNormal {
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> Vec<f64> {
        super::draw(self, rng)
    }
}

/// Runs `f` with a zeroed scratch buffer of length `d`, on the stack when
/// `d <= STACK_DIM`.
#[inline]
pub(crate) fn with_work<T>(d: usize, f: impl FnOnce(&mut [f64]) -> T) -> T {
    if d <= STACK_DIM {
        let mut buf = [0.0; STACK_DIM];
        f(&mut buf[..d])
    } else {
        let mut buf = vec![0.0; d];
        f(&mut buf)
    }
}

/// `(x - m)^T (L L^T)^-1 (x - m) = ||L^-1 (x - m)||^2`, by forward
/// substitution in `work[..d]` (overwritten). Lengths are the caller's job.
#[inline]
pub(crate) fn mahalanobis_sq(chol: &Cholesky, x: &[f64], m: &[f64], work: &mut [f64]) -> f64 {
    let work = &mut work[..chol.dim()];
    for ((w, xi), mi) in work.iter_mut().zip(x).zip(m) {
        *w = xi - mi;
    }
    chol.inv_quad_form_in_place(work)
}

/// A draw `L z` of N(0, L L^T) into `out` (length `d`): `z ~ N(0, I)` drawn
/// into `out`, then multiplied by `L` in place.
#[inline]
pub(crate) fn draw_correlated<R: Rng + ?Sized>(chol: &Cholesky, rng: &mut R, out: &mut [f64]) {
    for v in out.iter_mut() {
        *v = StandardNormal.sample(rng);
    }
    chol.mul_lower_in_place(out);
}

/// Checks the centre of a location-scale law against the Cholesky factor of
/// its scale: not empty, finite, of the factor's dimension. `names` are the
/// centre's name, the law's and the scale's for the messages (`["mean", "a
/// normal", "covariance"]`).
pub(crate) fn check_location(names: [&str; 3], center: &[f64], chol: &Cholesky) -> Result<()> {
    let [what, law, scale] = names;
    if center.is_empty() {
        return Err(Error::input(format!(
            "the {what} is empty; {law} distribution needs dimension d >= 1"
        )));
    }
    check_finite(&format!("the {what}"), center)?;
    let d = chol.dim();
    if d != center.len() {
        return Err(Error::input(format!(
            "the {what} has length {} but the {scale} factor is {d} x {d}; give both the same \
             dimension",
            center.len()
        )));
    }
    Ok(())
}

/// Checks that the vector `v` (`what`: "point", "output buffer") has the
/// distribution's dimension `d`.
pub(crate) fn check_len(what: &str, v: &[f64], d: usize) -> Result<()> {
    if v.len() != d {
        return Err(Error::input(format!(
            "the {what} has length {} but the distribution has dimension {d}",
            v.len()
        )));
    }
    Ok(())
}

/// Checks that `x` is a finite point of dimension `d`.
pub(crate) fn check_point(x: &[f64], d: usize) -> Result<()> {
    check_len("point", x, d)?;
    check_finite("the point", x)
}

/// Checks that `a` is a finite, symmetric `d x d` matrix (relative tolerance
/// 1e-10 on the asymmetry); `what` names it in the error message.
pub(crate) fn check_symmetric(what: &str, a: &DMatrix<f64>, d: usize) -> Result<()> {
    if a.nrows() != d || a.ncols() != d {
        return Err(Error::input(format!(
            "the {what} is {} x {}, expected {d} x {d}",
            a.nrows(),
            a.ncols()
        )));
    }
    check_finite(&format!("the {what}'s entries"), a.as_slice())?;
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for j in 0..d {
        for i in j + 1..d {
            if (a[(i, j)] - a[(j, i)]).abs() > 1e-10 * scale {
                return Err(Error::input(format!(
                    "the {what} is not symmetric: entry ({i}, {j}) is {} but ({j}, {i}) is {}; \
                     pass a symmetric matrix (e.g. (A + A^T) / 2)",
                    a[(i, j)],
                    a[(j, i)]
                )));
            }
        }
    }
    Ok(())
}

/// The Cholesky factor of a parameter matrix that must be symmetric positive
/// definite: shape/finiteness/asymmetry are [`Error::InvalidInput`],
/// indefiniteness is [`Error::InvalidParameter`].
pub(crate) fn spd_cholesky(what: &str, a: &DMatrix<f64>, d: usize) -> Result<Cholesky> {
    check_symmetric(what, a, d)?;
    if d == 0 {
        return Err(Error::input(format!(
            "the {what} is empty; the dimension d must be at least 1"
        )));
    }
    Cholesky::from_matrix(a).map_err(|e| {
        Error::param(format!(
            "the {what} is not positive definite ({e}); pass a symmetric positive-definite matrix"
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::SeedableRng;
    use rand::rngs::ChaCha8Rng;

    fn cov2() -> DMatrix<f64> {
        DMatrix::from_row_slice(2, 2, &[2.0, 0.6, 0.6, 1.0])
    }

    #[test]
    fn log_pdf_d2_by_hand() {
        // Sigma = [[2, .6], [.6, 1]], |Sigma| = 1.64,
        // Sigma^-1 = [[1, -.6], [-.6, 2]] / 1.64; x - mu = (1, -1):
        // q = (1 + 1.2 + 2) / 1.64 = 4.2 / 1.64.
        let n = MvNormal::new(vec![0.5, 1.0], &cov2()).unwrap();
        let q = 4.2 / 1.64;
        let expect = -LN_2PI - 0.5 * 1.64f64.ln() - 0.5 * q;
        assert_relative_eq!(n.log_pdf(&[1.5, 0.0]), expect, epsilon = 1e-13);
        assert_relative_eq!(n.try_log_pdf(&[1.5, 0.0]).unwrap(), expect, epsilon = 1e-13);
        let mut work = [0.0; 2];
        assert_relative_eq!(
            n.log_pdf_with(&[1.5, 0.0], &mut work),
            expect,
            epsilon = 1e-13
        );
    }

    #[test]
    fn large_dimension_uses_heap_path() {
        let d = STACK_DIM + 3;
        let n = MvNormal::standard(d).unwrap();
        let x = vec![1.0; d];
        let expect = -0.5 * (d as f64 * LN_2PI + d as f64);
        assert_relative_eq!(n.log_pdf(&x), expect, epsilon = 1e-12);
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        assert!(matches!(
            MvNormal::new(vec![], &DMatrix::zeros(0, 0)),
            Err(Error::InvalidInput(_))
        ));
        assert!(matches!(
            MvNormal::new(vec![0.0, f64::NAN], &cov2()),
            Err(Error::InvalidInput(_))
        ));
        assert!(matches!(
            MvNormal::new(vec![0.0; 3], &cov2()),
            Err(Error::InvalidInput(_))
        ));
        let asym = DMatrix::from_row_slice(2, 2, &[2.0, 0.6, 0.5, 1.0]);
        assert!(matches!(
            MvNormal::new(vec![0.0; 2], &asym),
            Err(Error::InvalidInput(_))
        ));
        let indef = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(matches!(
            MvNormal::new(vec![0.0; 2], &indef),
            Err(Error::InvalidParameter(_))
        ));
        let n = MvNormal::new(vec![0.0; 2], &cov2()).unwrap();
        assert!(n.log_pdf(&[0.0]).is_nan());
        assert!(n.try_log_pdf(&[0.0]).is_err());
        assert!(n.try_log_pdf(&[0.0, f64::INFINITY]).is_err());
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut out = [0.0; 3];
        assert!(n.sample_into(&mut rng, &mut out).is_err());
    }

    #[test]
    fn sample_and_sample_into_agree_for_the_same_seed() {
        let n = MvNormal::new(vec![0.5, 1.0], &cov2()).unwrap();
        let a = n.sample(&mut ChaCha8Rng::seed_from_u64(3));
        let mut b = [0.0; 2];
        n.sample_into(&mut ChaCha8Rng::seed_from_u64(3), &mut b)
            .unwrap();
        assert_eq!(a, b.to_vec());
    }
}
