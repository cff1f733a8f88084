//! The Wishart and inverse-Wishart distributions with real degrees of freedom,
//! sampled by the Bartlett decomposition.
//!
//! # Densities
//!
//! The Wishart W(S, nu) on `d x d` symmetric positive-definite matrices
//! (Murphy 2012, MLaPP, eq. 4.159), for real `nu > d - 1`:
//!
//! ```text
//! Wi(X | S, nu) = |X|^((nu - d - 1)/2) exp(-tr(S^-1 X) / 2) / Z,
//! Z = 2^(nu d / 2) Gamma_d(nu / 2) |S|^(nu / 2),
//! ```
//!
//! with mean `nu S` and `Var(X_ij) = nu (S_ij^2 + S_ii S_jj)`.
//!
//! The inverse-Wishart IW(Psi, nu) (Murphy 2012, eq. 4.165), the law of
//! `Sigma` when `Sigma^-1 ~ W(Psi^-1, nu)`:
//!
//! ```text
//! IW(Sigma | Psi, nu) = |Psi|^(nu/2) / (2^(nu d / 2) Gamma_d(nu / 2))
//!                       |Sigma|^(-(nu + d + 1)/2) exp(-tr(Psi Sigma^-1) / 2),
//! ```
//!
//! with mean `Psi / (nu - d - 1)` for `nu > d + 1`. This is the scale
//! parameterisation of Murphy's section 4.6.3 (his NIW prior `IW(Sigma | S_0, nu_0)`
//! with `S_0 = Psi`), of Gelman et al. (BDA3, table A.1) and of
//! `scipy.stats.invwishart`. In `d = 1`, `Wi(x | s, nu)` is `s chi2(nu)` and
//! `IW(x | psi, nu)` is the inverse gamma `IG(nu/2, psi/2)`.
//!
//! # Sampling (Bartlett 1933; Smith & Hocking 1972)
//!
//! If `A` is lower triangular with independent entries
//!
//! ```text
//! A_ii = sqrt(c_i),  c_i ~ chi2(nu - i)   (i = 0..d-1),      A_ij ~ N(0, 1)  (i > j),
//! ```
//!
//! then `A A^T ~ W(I, nu)`; this holds for every real `nu > d - 1`, not only
//! integers. With `S = L L^T`, `X = L A A^T L^T ~ W(S, nu)`, and `F = L A` is
//! lower triangular with a positive diagonal: it *is* the Cholesky factor of
//! the draw.
//!
//! For the inverse-Wishart, reverse the indices: `U = P A P` (`P` the
//! reversal permutation) is upper triangular and `U U^T = P A A^T P ~ W(I, nu)`
//! too, because `W(I, nu)` is invariant under permutations. Then
//! `(U U^T)^-1 = V V^T` with `V = U^-T` lower triangular, so with
//! `Psi = C C^T`
//!
//! ```text
//! Sigma = C V V^T C^T ~ IW(Psi, nu),    Cholesky factor of Sigma = C V,
//! ```
//!
//! which needs neither `Psi^-1` nor a factorisation of the draw.

use super::mvnormal::{check_symmetric, spd_cholesky};
use crate::error::{Error, Result};
use crate::linalg::Cholesky;
use crate::special::ln_mv_gamma;
use nalgebra::DMatrix;
use rand::Rng;
use rand_distr::{ChiSquared, Distribution, StandardNormal};
use std::marker::PhantomData;

/// Validates `dof > d - 1` and builds the Bartlett diagonal samplers
/// `chi2(nu - i)`, `i = 0..d-1`.
fn bartlett_chi2(name: &str, dof: f64, d: usize) -> Result<Vec<ChiSquared<f64>>> {
    if d == 0 {
        return Err(Error::input(format!(
            "the {name} scale matrix is empty; the dimension d must be at least 1"
        )));
    }
    let min = d as f64 - 1.0;
    if !dof.is_finite() || dof <= min {
        return Err(Error::param(format!(
            "{name} degrees of freedom must be a finite number > d - 1 = {min} for d = {d}, \
             got {dof}; raise the degrees of freedom above {min}"
        )));
    }
    (0..d)
        .map(|i| {
            ChiSquared::new(dof - i as f64).map_err(|e| {
                Error::param(format!(
                    "{name} degrees of freedom {dof}: chi-square({}) rejected ({e}); \
                     raise the degrees of freedom above {min}",
                    dof - i as f64
                ))
            })
        })
        .collect()
}

/// Draws the Bartlett factor `A` (row-major `d x d`, lower triangular):
/// row by row, `A_ij ~ N(0, 1)` for `j < i`, then `A_ii = sqrt(chi2(nu - i))`.
fn bartlett_lower<R: Rng + ?Sized>(chi2: &[ChiSquared<f64>], rng: &mut R) -> Vec<f64> {
    let d = chi2.len();
    let mut a = vec![0.0; d * d];
    for (i, c) in chi2.iter().enumerate() {
        for j in 0..i {
            a[i * d + j] = StandardNormal.sample(rng);
        }
        let u: f64 = c.sample(rng);
        a[i * d + i] = u.sqrt();
    }
    a
}

/// `L B` for row-major lower-triangular `l` and `b` (lower triangular result).
fn lower_times_lower(l: &[f64], b: &[f64], d: usize) -> DMatrix<f64> {
    DMatrix::from_fn(d, d, |i, j| {
        if j > i {
            0.0
        } else {
            (j..=i).map(|k| l[i * d + k] * b[k * d + j]).sum()
        }
    })
}

/// `F F^T` for lower-triangular `F`, exactly symmetric.
fn gram_lower(f: &DMatrix<f64>) -> DMatrix<f64> {
    let d = f.nrows();
    let mut x = DMatrix::zeros(d, d);
    for i in 0..d {
        for j in 0..=i {
            let s: f64 = (0..=j).map(|k| f[(i, k)] * f[(j, k)]).sum();
            x[(i, j)] = s;
            x[(j, i)] = s;
        }
    }
    x
}

/// Wraps the lower-triangular factor `F` of a draw as a [`Cholesky`] (no
/// refactorisation): fails only if a diagonal entry underflowed to 0 or the
/// draw overflowed.
fn factor_of(f: &DMatrix<f64>, name: &str) -> Result<Cholesky> {
    // nalgebra is column-major: the transpose's buffer is F row-major.
    Cholesky::from_factor(f.transpose().as_slice().to_vec(), f.nrows()).map_err(|e| {
        Error::numerical(format!(
            "a {name} draw is numerically singular ({e}); the degrees of freedom are too \
             close to d - 1 or the scale matrix too ill-conditioned"
        ))
    })
}

/// `sum_j ||L_a^-1 c_j||^2 = tr(A^-1 C C^T)`, for `A = L_a L_a^T` and the
/// columns `c_j` of the lower-triangular factor `C`.
fn trace_inv_times_gram(a: &Cholesky, c: &Cholesky) -> f64 {
    let d = a.dim();
    let cs = c.as_slice();
    let mut col = vec![0.0; d];
    let mut work = vec![0.0; d];
    let mut tr = 0.0;
    for j in 0..d {
        for (i, v) in col.iter_mut().enumerate() {
            *v = cs[i * d + j];
        }
        tr += a.inv_quad_form(&col, &mut work);
    }
    tr
}

/// The Wishart distribution W(S, nu) with real degrees of freedom
/// `nu > d - 1` (Murphy 2012, eq. 4.159), sampled by the Bartlett decomposition.
pub type Wishart = WishartFamily<Direct>;

/// The inverse-Wishart distribution IW(Psi, nu) with real degrees of freedom
/// `nu > d - 1` (Murphy 2012, eq. 4.165, scale parameterisation: see the
/// module docs): `Sigma ~ IW(Psi, nu)` iff `Sigma^-1 ~ W(Psi^-1, nu)`.
pub type InverseWishart = WishartFamily<Inverse>;

/// Marks a [`WishartFamily`] as the Wishart W(S, nu): a draw is `X = L A A^T L^T`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direct {}

/// Marks a [`WishartFamily`] as the inverse-Wishart IW(Psi, nu): a draw is
/// `Sigma = C U^-T U^-1 C^T` (`U` the reversed Bartlett factor of the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Inverse {}

mod kind {
    use super::WishartFamily;
    use crate::linalg::Cholesky;

    /// What tells the Wishart and the inverse-Wishart apart (sealed: [`super::Direct`]
    /// and [`super::Inverse`] only).
    pub trait Kind: Sized {
        /// The law's name in messages: "Wishart" or "inverse-Wishart".
        const NAME: &'static str;
        /// The cached log normaliser for `dof` and the scale's factor.
        fn log_norm(dof: f64, scale: &Cholesky) -> f64;
        /// The lower-triangular factor (row-major `d x d`) that the scale's
        /// factor multiplies to give a draw's factor, from the Bartlett factor `a`.
        fn draw_factor(a: Vec<f64>, d: usize) -> Vec<f64>;
        /// The log density at the point with factor `x` (of the law's dimension).
        fn log_pdf(law: &WishartFamily<Self>, x: &Cholesky) -> f64;
    }
}

use kind::Kind;

impl Kind for Direct {
    const NAME: &'static str = "Wishart";

    /// `-(nu d / 2 ln 2 + ln Gamma_d(nu / 2) + nu / 2 ln|S|)`.
    fn log_norm(dof: f64, scale: &Cholesky) -> f64 {
        let d = scale.dim();
        let df = d as f64;
        -(0.5 * dof * df * std::f64::consts::LN_2
            + ln_mv_gamma(d, 0.5 * dof)
            + 0.5 * dof * scale.log_det())
    }

    /// `A` itself: `F = L A`.
    fn draw_factor(a: Vec<f64>, _d: usize) -> Vec<f64> {
        a
    }

    /// `(nu - d - 1)/2 ln|X| - tr(S^-1 X)/2` plus the normaliser.
    fn log_pdf(law: &Wishart, x: &Cholesky) -> f64 {
        let d = law.dim();
        let tr = trace_inv_times_gram(&law.scale, x);
        law.log_norm + 0.5 * (law.dof - d as f64 - 1.0) * x.log_det() - 0.5 * tr
    }
}

impl Kind for Inverse {
    const NAME: &'static str = "inverse-Wishart";

    /// `nu / 2 ln|Psi| - nu d / 2 ln 2 - ln Gamma_d(nu / 2)`.
    fn log_norm(dof: f64, scale: &Cholesky) -> f64 {
        let d = scale.dim();
        let df = d as f64;
        0.5 * dof * scale.log_det()
            - 0.5 * dof * df * std::f64::consts::LN_2
            - ln_mv_gamma(d, 0.5 * dof)
    }

    /// `V = U^-T`: `F = C V`.
    fn draw_factor(a: Vec<f64>, d: usize) -> Vec<f64> {
        // T = U^T with U = P A P: T_ij = U_ji = A_{d-1-j, d-1-i}, lower triangular.
        let t = |i: usize, j: usize| a[(d - 1 - j) * d + (d - 1 - i)];
        // V = T^-1 (lower triangular), column by column by forward substitution.
        let mut v = vec![0.0; d * d];
        for j in 0..d {
            v[j * d + j] = 1.0 / t(j, j);
            for i in j + 1..d {
                let s: f64 = (j..i).map(|k| t(i, k) * v[k * d + j]).sum();
                v[i * d + j] = -s / t(i, i);
            }
        }
        v
    }

    /// `-(nu + d + 1)/2 ln|Sigma| - tr(Psi Sigma^-1)/2` plus the normaliser.
    fn log_pdf(law: &InverseWishart, sigma: &Cholesky) -> f64 {
        let d = law.dim();
        let tr = trace_inv_times_gram(sigma, &law.scale);
        law.log_norm - 0.5 * (law.dof + d as f64 + 1.0) * sigma.log_det() - 0.5 * tr
    }
}

/// The Wishart ([`Wishart`], `K = Direct`) or the inverse-Wishart
/// ([`InverseWishart`], `K = Inverse`) with real degrees of freedom `nu > d - 1`
/// and the scale matrix (`S`, or `Psi`) held as its Cholesky factor (`L`, or
/// `C`); both are sampled from the same Bartlett factor (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct WishartFamily<K> {
    dof: f64,
    scale: Cholesky,
    chi2: Vec<ChiSquared<f64>>,
    /// The log normaliser, cached: `-(nu d / 2 ln 2 + ln Gamma_d(nu / 2) + nu / 2 ln|S|)`
    /// for the Wishart, `nu / 2 ln|Psi| - nu d / 2 ln 2 - ln Gamma_d(nu / 2)` for the
    /// inverse-Wishart.
    log_norm: f64,
    kind: PhantomData<K>,
}

impl<K: Kind> WishartFamily<K> {
    /// The law from a symmetric positive-definite scale matrix (`S`, or `Psi`)
    /// and real degrees of freedom `dof > d - 1`.
    ///
    /// Errors: a scale of the wrong shape, non-finite or asymmetric is
    /// [`Error::InvalidInput`]; a scale that is not positive definite or
    /// `dof <= d - 1` is [`Error::InvalidParameter`].
    pub fn new(dof: f64, scale: &DMatrix<f64>) -> Result<Self> {
        let what = format!("{} scale matrix", K::NAME);
        let chol = spd_cholesky(&what, scale, scale.nrows())?;
        Self::from_cholesky(dof, chol)
    }

    /// The law from the Cholesky factor of the scale matrix (`S = L L^T`, or
    /// `Psi = C C^T`).
    ///
    /// Errors: `dof <= d - 1` (or not finite) is [`Error::InvalidParameter`],
    /// `d = 0` is [`Error::InvalidInput`].
    pub fn from_cholesky(dof: f64, scale: Cholesky) -> Result<Self> {
        let chi2 = bartlett_chi2(K::NAME, dof, scale.dim())?;
        let log_norm = K::log_norm(dof, &scale);
        Ok(WishartFamily {
            dof,
            scale,
            chi2,
            log_norm,
            kind: PhantomData,
        })
    }

    /// The dimension `d`.
    pub fn dim(&self) -> usize {
        self.scale.dim()
    }

    /// The degrees of freedom `nu`.
    pub fn dof(&self) -> f64 {
        self.dof
    }

    /// The Cholesky factor (`L`, or `C`) of the scale matrix.
    pub fn scale_cholesky(&self) -> &Cholesky {
        &self.scale
    }

    /// The scale matrix (`S = L L^T`, or `Psi = C C^T`).
    pub fn scale(&self) -> DMatrix<f64> {
        self.scale.reconstruct()
    }

    /// One draw's lower-triangular Cholesky factor `F`: `L A` for the Wishart,
    /// `C U^-T` for the inverse-Wishart (`A` the Bartlett factor and `U` the
    /// reversed one, as in the module docs), so that `F F^T` is a draw.
    pub fn sample_factor<R: Rng + ?Sized>(&self, rng: &mut R) -> DMatrix<f64> {
        let d = self.dim();
        let a = bartlett_lower(&self.chi2, rng);
        lower_times_lower(self.scale.as_slice(), &K::draw_factor(a, d), d)
    }

    /// One draw `F F^T` (exactly symmetric): `X = L A A^T L^T ~ W(S, nu)`, or
    /// `Sigma = C U^-T U^-1 C^T ~ IW(Psi, nu)`.
    ///
    /// When `nu - d + 1` is tiny (below about 0.05) the smallest Bartlett
    /// chi-square draw can underflow to 0 in double precision: a Wishart draw
    /// is then singular, an inverse-Wishart draw has infinite or NaN entries
    /// (the law really puts mass on nearly singular `Sigma^-1`);
    /// [`WishartFamily::sample_with_cholesky`] reports such a draw as an error.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> DMatrix<f64> {
        gram_lower(&self.sample_factor(rng))
    }

    /// One draw's factor [`WishartFamily::sample_factor`] as a [`Cholesky`]
    /// (not refactorised; for sampling a normal-inverse-Wishart,
    /// `mu | Sigma ~ N(m, Sigma / kappa)`).
    ///
    /// Errors: [`Error::Numerical`] if the draw is numerically singular or
    /// infinite (see [`WishartFamily::sample`]).
    pub fn sample_cholesky<R: Rng + ?Sized>(&self, rng: &mut R) -> Result<Cholesky> {
        factor_of(&self.sample_factor(rng), K::NAME)
    }

    /// One draw and its Cholesky factor (taken from the Bartlett construction,
    /// not refactorised); the same draw as [`WishartFamily::sample`] for the
    /// same generator state.
    ///
    /// Errors: [`Error::Numerical`] if the draw is numerically singular or
    /// infinite (see [`WishartFamily::sample`]).
    pub fn sample_with_cholesky<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
    ) -> Result<(DMatrix<f64>, Cholesky)> {
        let f = self.sample_factor(rng);
        let c = factor_of(&f, K::NAME)?;
        Ok((gram_lower(&f), c))
    }

    /// The log density at a symmetric matrix: ln Wi(X | S, nu) (Murphy 2012,
    /// eq. 4.159),
    /// `(nu - d - 1)/2 ln|X| - tr(S^-1 X)/2 - nu d/2 ln 2 - ln Gamma_d(nu/2) - nu/2 ln|S|`,
    /// or ln IW(Sigma | Psi, nu) (Murphy 2012, eq. 4.165, scale form),
    /// `nu/2 ln|Psi| - nu d/2 ln 2 - ln Gamma_d(nu/2) - (nu + d + 1)/2 ln|Sigma| - tr(Psi Sigma^-1)/2`.
    ///
    /// A symmetric matrix that is not positive definite is outside the
    /// support: `-inf`. Errors: a wrong shape, non-finite entries or an
    /// asymmetric matrix are [`Error::InvalidInput`].
    pub fn log_pdf(&self, x: &DMatrix<f64>) -> Result<f64> {
        check_symmetric("matrix", x, self.dim())?;
        match Cholesky::from_matrix(x) {
            Err(_) => Ok(f64::NEG_INFINITY),
            Ok(c) => self.log_pdf_cholesky(&c),
        }
    }

    /// [`WishartFamily::log_pdf`] at `M M^T` given its Cholesky factor `M`.
    ///
    /// Errors: a factor of another dimension is [`Error::InvalidInput`].
    pub fn log_pdf_cholesky(&self, x: &Cholesky) -> Result<f64> {
        let d = self.dim();
        if x.dim() != d {
            return Err(Error::input(format!(
                "the matrix is {0} x {0} but the {1} distribution has dimension {d}",
                x.dim(),
                K::NAME
            )));
        }
        Ok(K::log_pdf(self, x))
    }
}

impl Wishart {
    /// The mean `nu S`.
    pub fn mean(&self) -> DMatrix<f64> {
        self.scale.reconstruct() * self.dof
    }
}

impl InverseWishart {
    /// The mean `Psi / (nu - d - 1)`, or `None` when `nu <= d + 1` and it is infinite.
    pub fn mean(&self) -> Option<DMatrix<f64>> {
        let k = self.dof - self.dim() as f64 - 1.0;
        (k > 0.0).then(|| self.scale.reconstruct() / k)
    }
}

impl<K: Kind> Distribution<DMatrix<f64>> for WishartFamily<K> {
    fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> DMatrix<f64> {
        WishartFamily::sample(self, rng)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::SeedableRng;
    use rand::rngs::ChaCha8Rng;

    fn psi3() -> DMatrix<f64> {
        DMatrix::from_row_slice(3, 3, &[2.0, 0.5, -0.3, 0.5, 1.0, 0.2, -0.3, 0.2, 1.5])
    }

    #[test]
    fn factors_are_the_cholesky_factors_of_the_draws() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let w = Wishart::new(3.7, &psi3()).unwrap();
        let iw = InverseWishart::new(3.7, &psi3()).unwrap();
        for _ in 0..5 {
            let (x, c) = w.sample_with_cholesky(&mut rng).unwrap();
            assert_relative_eq!(c.reconstruct(), x, epsilon = 1e-10);
            let (s, c) = iw.sample_with_cholesky(&mut rng).unwrap();
            assert_relative_eq!(c.reconstruct(), s, epsilon = 1e-10);
            for f in [w.sample_factor(&mut rng), iw.sample_factor(&mut rng)] {
                for i in 0..3 {
                    assert!(f[(i, i)] > 0.0);
                    for j in i + 1..3 {
                        assert_eq!(f[(i, j)], 0.0);
                    }
                }
            }
        }
    }

    #[test]
    fn sample_with_cholesky_is_the_same_draw_as_sample() {
        let w = Wishart::new(3.7, &psi3()).unwrap();
        let iw = InverseWishart::new(3.7, &psi3()).unwrap();
        let (x, _) = w
            .sample_with_cholesky(&mut ChaCha8Rng::seed_from_u64(5))
            .unwrap();
        assert_eq!(x, w.sample(&mut ChaCha8Rng::seed_from_u64(5)));
        let (s, _) = iw
            .sample_with_cholesky(&mut ChaCha8Rng::seed_from_u64(5))
            .unwrap();
        assert_eq!(s, iw.sample(&mut ChaCha8Rng::seed_from_u64(5)));
    }

    #[test]
    fn numerically_singular_draws_are_errors_not_panics() {
        // chi2(1e-4) underflows to 0 in most draws.
        let nu = 2.0 + 1e-4;
        let w = Wishart::new(nu, &psi3()).unwrap();
        let iw = InverseWishart::new(nu, &psi3()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut errors = 0;
        for _ in 0..20 {
            errors += w.sample_with_cholesky(&mut rng).is_err() as usize;
            errors += iw.sample_with_cholesky(&mut rng).is_err() as usize;
        }
        assert!(errors > 0);
        for _ in 0..20 {
            assert!(w.sample(&mut rng).iter().all(|v| v.is_finite()));
            let _ = iw.sample(&mut rng);
        }
    }

    #[test]
    fn bad_parameters_are_errors_with_advice() {
        let e = Wishart::new(2.0, &psi3()).unwrap_err();
        assert!(matches!(e, Error::InvalidParameter(ref m) if m.contains("raise")));
        assert!(matches!(
            InverseWishart::new(1.99, &psi3()),
            Err(Error::InvalidParameter(_))
        ));
        for nu in [f64::NAN, f64::INFINITY] {
            assert!(Wishart::new(nu, &psi3()).is_err());
        }
        let indef = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(matches!(
            Wishart::new(5.0, &indef),
            Err(Error::InvalidParameter(_))
        ));
        assert!(matches!(
            InverseWishart::new(5.0, &DMatrix::zeros(0, 0)),
            Err(Error::InvalidInput(_))
        ));
        assert!(Wishart::new(5.0, &DMatrix::zeros(2, 3)).is_err());
        // Just above d - 1 is allowed (real dof).
        assert!(Wishart::new(2.0001, &psi3()).is_ok());
    }

    #[test]
    fn log_pdf_outside_support_and_bad_points() {
        let w = Wishart::new(4.0, &psi3()).unwrap();
        let iw = InverseWishart::new(4.0, &psi3()).unwrap();
        let indef = DMatrix::from_row_slice(3, 3, &[1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
        assert_eq!(w.log_pdf(&indef).unwrap(), f64::NEG_INFINITY);
        assert_eq!(iw.log_pdf(&indef).unwrap(), f64::NEG_INFINITY);
        assert!(w.log_pdf(&DMatrix::identity(2, 2)).is_err());
        let mut nan = DMatrix::identity(3, 3);
        nan[(1, 1)] = f64::NAN;
        assert!(iw.log_pdf(&nan).is_err());
        let mut asym = DMatrix::identity(3, 3);
        asym[(0, 1)] = 0.5;
        assert!(w.log_pdf(&asym).is_err());
        assert!(w.log_pdf_cholesky(&Cholesky::identity(2)).is_err());
    }

    #[test]
    fn change_of_variables_links_the_two_densities() {
        // Sigma = X^-1: IW(Sigma | Psi, nu) = Wi(X | Psi^-1, nu) |Sigma|^-(d + 1).
        let psi = psi3();
        let nu = 4.3;
        let iw = InverseWishart::new(nu, &psi).unwrap();
        let w = Wishart::new(nu, &psi.clone().try_inverse().unwrap()).unwrap();
        let sigma = DMatrix::from_row_slice(3, 3, &[1.2, 0.1, 0.3, 0.1, 0.8, -0.2, 0.3, -0.2, 2.0]);
        let x = sigma.clone().try_inverse().unwrap();
        let x = (&x + x.transpose()) * 0.5;
        let ld = crate::linalg::log_det_spd(&sigma).unwrap();
        assert_relative_eq!(
            iw.log_pdf(&sigma).unwrap(),
            w.log_pdf(&x).unwrap() - 4.0 * ld,
            epsilon = 1e-10
        );
    }
}
