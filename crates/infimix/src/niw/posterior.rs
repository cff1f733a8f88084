//! The posterior NIW(mu_n, kappa_n, Psi_n, nu_n) as a plain value: its expected
//! covariance, a draw of (mu, Sigma) and the Student-t posterior predictive
//! (Murphy 2012, eq. 4.215).

use crate::error::Result;
use crate::linalg::{Cholesky, forward_solve_sq_norm};
use crate::special::{LN_PI, ln_gamma};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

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
        let chol = iw.sample_cholesky(rng)?;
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

#[cfg(test)]
mod tests {
    use crate::niw::WeightedStats;
    use crate::niw::fixtures::{prior2, pts};
    use approx::assert_relative_eq;

    #[test]
    fn predictive_is_the_ratio_of_marginals() {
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
    }
}
