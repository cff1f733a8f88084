//! A fitted Gaussian mixture: what every Gibbs and variational fit returns.
//!
//! p(x) = sum_k pi_k N(x | mu_k, Sigma_k). Log densities, responsibilities and
//! labels of new points are computed in log space with a max-shifted log-sum-exp.

use crate::dist::Multivariate;
use crate::dist::mvnormal::MvNormal;
use crate::error::{Error, Result, check_finite};
use crate::linalg::Cholesky;
use crate::special::log_sum_exp;
use nalgebra::DMatrix;
use rand::{Rng, RngExt};
use rand_distr::Distribution;
use serde::{Deserialize, Serialize};

/// A finite Gaussian mixture with weights pi_k (summing to 1), means mu_k and
/// covariances Sigma_k.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "MixtureParams", into = "MixtureParams")]
pub struct Mixture {
    d: usize,
    weights: Vec<f64>,
    log_weights: Vec<f64>,
    components: Vec<MvNormal>,
}

/// The stored form of a [`Mixture`]: weights, means, row-major covariances and
/// their Cholesky factors.
///
/// The factors `L_k` (Sigma_k = L_k L_k^T) are what the mixture computes with;
/// they are stored so that reading a mixture back gives the same factors bit
/// for bit (refactorising the covariance L L^T gives a factor that differs in
/// its last bits, and a restored search would drift from the original run).
/// A file without `cholesky` (written by hand, or by an older infimix) is
/// read by factorising its covariances. Weights that already sum to 1 (to
/// rounding) are kept as they are, for the same reason.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MixtureParams {
    /// pi_k.
    pub weights: Vec<f64>,
    /// mu_k.
    pub means: Vec<Vec<f64>>,
    /// Sigma_k as rows.
    pub covariances: Vec<Vec<Vec<f64>>>,
    /// L_k as rows (lower triangular), optional; when given it must agree with
    /// `covariances` (L_k L_k^T = Sigma_k to 1e-9 relative).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cholesky: Option<Vec<Vec<Vec<f64>>>>,
}

/// The rows of a square matrix, checked; `what` names it in errors.
fn square(what: &str, k: usize, rows: &[Vec<f64>]) -> Result<DMatrix<f64>> {
    let d = rows.len();
    if rows.iter().any(|r| r.len() != d) {
        return Err(Error::input(format!("{what} {k} is not square")));
    }
    Ok(DMatrix::from_row_iterator(
        d,
        d,
        rows.iter().flatten().copied(),
    ))
}

impl TryFrom<MixtureParams> for Mixture {
    type Error = Error;
    fn try_from(p: MixtureParams) -> Result<Self> {
        let covs = p
            .covariances
            .iter()
            .enumerate()
            .map(|(k, rows)| square("covariance", k, rows))
            .collect::<Result<Vec<_>>>()?;
        let Some(factors) = p.cholesky else {
            return Mixture::new(p.weights, p.means, covs);
        };
        // Checks the weights, means and covariances as for any mixture.
        let checked = Mixture::new(p.weights.clone(), p.means.clone(), covs.clone())?;
        if factors.len() != covs.len() {
            return Err(Error::input(format!(
                "a mixture needs as many Cholesky factors ({}) as covariances ({})",
                factors.len(),
                covs.len()
            )));
        }
        let mut components = Vec::with_capacity(covs.len());
        for (k, ((rows, cov), mean)) in factors.iter().zip(&covs).zip(p.means).enumerate() {
            let d = cov.nrows();
            let l = square("Cholesky factor", k, rows)?;
            if l.nrows() != d {
                return Err(Error::input(format!(
                    "Cholesky factor {k} is {} x {} but covariance {k} is {d} x {d}",
                    l.nrows(),
                    l.nrows()
                )));
            }
            let chol = Cholesky::from_factor(rows.iter().flatten().copied().collect(), d)
                .map_err(|e| Error::input(format!("Cholesky factor {k}: {e}")))?;
            let diff = (&l * l.transpose() - cov).abs().max();
            if !(diff <= 1e-9 * cov.abs().max()) {
                return Err(Error::input(format!(
                    "covariance {k} and its Cholesky factor disagree (L L^T differs by {diff:e}); \
                     edit both, or remove \"cholesky\" to factorise the covariances"
                )));
            }
            components.push(
                MvNormal::from_cholesky(mean, chol)
                    .map_err(|e| Error::input(format!("mixture component {k}: {e}")))?,
            );
        }
        let total: f64 = p.weights.iter().sum();
        let weights = if (total - 1.0).abs() <= 1e-12 {
            p.weights
        } else {
            checked.weights
        };
        let log_weights = weights.iter().map(|w| w.ln()).collect();
        Ok(Mixture {
            d: checked.d,
            weights,
            log_weights,
            components,
        })
    }
}

impl From<Mixture> for MixtureParams {
    fn from(m: Mixture) -> Self {
        let rows = |a: &DMatrix<f64>| -> Vec<Vec<f64>> {
            (0..m.d)
                .map(|i| (0..m.d).map(|j| a[(i, j)]).collect())
                .collect()
        };
        MixtureParams {
            weights: m.weights.clone(),
            means: m.components.iter().map(|c| c.mean().to_vec()).collect(),
            covariances: m.components.iter().map(|c| rows(&c.covariance())).collect(),
            cholesky: Some(
                m.components
                    .iter()
                    .map(|c| rows(&c.cholesky().l_matrix()))
                    .collect(),
            ),
        }
    }
}

impl Mixture {
    /// A checked mixture: at least one component, weights finite, >= 0 and not all
    /// zero (they are renormalised to sum 1, by way of the largest when their sum
    /// overflows), means of one dimension, covariances
    /// symmetric positive definite.
    pub fn new(
        weights: Vec<f64>,
        means: Vec<Vec<f64>>,
        covariances: Vec<DMatrix<f64>>,
    ) -> Result<Self> {
        if weights.is_empty() {
            return Err(Error::input("a mixture needs at least one component"));
        }
        if means.len() != weights.len() || covariances.len() != weights.len() {
            return Err(Error::input(format!(
                "a mixture needs as many means ({}) and covariances ({}) as weights ({})",
                means.len(),
                covariances.len(),
                weights.len()
            )));
        }
        check_finite("mixture weights", &weights)?;
        if weights.iter().any(|w| *w < 0.0) {
            return Err(Error::input("mixture weights must be >= 0"));
        }
        let mut total: f64 = weights.iter().sum();
        let mut weights = weights;
        if total.is_infinite() {
            // Finite weights whose sum overflows (1e308 each): only their ratios
            // count, so divide by the largest first.
            let max = weights.iter().fold(0.0f64, |a, &w| a.max(w));
            weights.iter_mut().for_each(|w| *w /= max);
            total = weights.iter().sum();
        }
        if !(total > 0.0) {
            return Err(Error::input(
                "mixture weights sum to zero; give at least one positive weight",
            ));
        }
        let d = means[0].len();
        let mut components = Vec::with_capacity(weights.len());
        for (k, (m, c)) in means.into_iter().zip(&covariances).enumerate() {
            if m.len() != d || c.nrows() != d || c.ncols() != d {
                return Err(Error::input(format!(
                    "component {k} does not have dimension {d}"
                )));
            }
            components.push(
                MvNormal::new(m, c)
                    .map_err(|e| Error::input(format!("mixture component {k}: {e}")))?,
            );
        }
        let weights: Vec<f64> = weights.iter().map(|w| w / total).collect();
        let log_weights = weights.iter().map(|w| w.ln()).collect();
        Ok(Mixture {
            d,
            weights,
            log_weights,
            components,
        })
    }

    /// The dimension.
    pub fn dim(&self) -> usize {
        self.d
    }
    /// The number of components K.
    pub fn n_components(&self) -> usize {
        self.weights.len()
    }
    /// The weights pi_k.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }
    /// The components N(mu_k, Sigma_k).
    pub fn components(&self) -> &[MvNormal] {
        &self.components
    }
    /// The means mu_k.
    pub fn means(&self) -> Vec<Vec<f64>> {
        self.components.iter().map(|c| c.mean().to_vec()).collect()
    }
    /// The covariances Sigma_k.
    pub fn covariances(&self) -> Vec<DMatrix<f64>> {
        self.components.iter().map(|c| c.covariance()).collect()
    }

    fn check_point(&self, x: &[f64]) -> Result<()> {
        if x.len() != self.d {
            return Err(Error::input(format!(
                "point has {} coordinates but the mixture has dimension {}",
                x.len(),
                self.d
            )));
        }
        check_finite("point coordinates", x)
    }

    /// ln pi_k + ln N(x | mu_k, Sigma_k) for each k.
    pub fn log_joint_components(&self, x: &[f64]) -> Result<Vec<f64>> {
        self.check_point(x)?;
        Ok(self
            .components
            .iter()
            .zip(&self.log_weights)
            .map(|(c, lw)| lw + c.log_pdf(x))
            .collect())
    }

    /// ln p(x) = ln sum_k pi_k N(x | mu_k, Sigma_k).
    pub fn log_density(&self, x: &[f64]) -> Result<f64> {
        Ok(log_sum_exp(&self.log_joint_components(x)?))
    }

    /// The responsibilities p(k | x).
    pub fn responsibilities(&self, x: &[f64]) -> Result<Vec<f64>> {
        let mut lj = self.log_joint_components(x)?;
        let l = log_sum_exp(&lj);
        for v in &mut lj {
            *v = (*v - l).exp();
        }
        Ok(lj)
    }

    /// The most probable component of x (0 for an invalid point; use
    /// [`responsibilities`](Self::responsibilities) to get the error).
    pub fn predict(&self, x: &[f64]) -> usize {
        self.log_joint_components(x)
            .ok()
            .and_then(|lj| {
                lj.iter()
                    .enumerate()
                    .max_by(|a, b| a.1.partial_cmp(b.1).unwrap_or(std::cmp::Ordering::Equal))
                    .map(|(k, _)| k)
            })
            .unwrap_or(0)
    }

    /// Draws a component k ~ pi, then x ~ N(mu_k, Sigma_k); returns (k, x).
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> (usize, Vec<f64>) {
        let u = rng.random::<f64>();
        let mut acc = 0.0;
        let mut k = self.weights.len() - 1;
        for (j, w) in self.weights.iter().enumerate() {
            acc += w;
            if u < acc {
                k = j;
                break;
            }
        }
        (k, self.components[k].sample(rng))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::SeedableRng;
    use rand::rngs::ChaCha8Rng;

    fn two() -> Mixture {
        Mixture::new(
            vec![1.0, 3.0],
            vec![vec![0.0, 0.0], vec![5.0, 5.0]],
            vec![DMatrix::identity(2, 2), DMatrix::identity(2, 2) * 2.0],
        )
        .unwrap()
    }

    #[test]
    fn weights_whose_sum_overflows_keep_their_ratios() {
        let m = Mixture::new(
            vec![0.5e308, 1.5e308],
            vec![vec![0.0, 0.0], vec![5.0, 5.0]],
            vec![DMatrix::identity(2, 2), DMatrix::identity(2, 2) * 2.0],
        )
        .unwrap();
        assert_relative_eq!(m.weights()[0], 0.25, max_relative = 1e-15);
        assert_relative_eq!(m.weights()[1], 0.75, max_relative = 1e-15);
    }

    #[test]
    fn density_responsibilities_and_labels() {
        let m = two();
        assert_relative_eq!(m.weights()[1], 0.75);
        let x = [0.1, -0.2];
        let r = m.responsibilities(&x).unwrap();
        assert_relative_eq!(r.iter().sum::<f64>(), 1.0, epsilon = 1e-12);
        assert_eq!(m.predict(&x), 0);
        assert_eq!(m.predict(&[5.0, 4.0]), 1);
        let direct = (0.25 * (-0.5f64 * (0.01 + 0.04)).exp() / (2.0 * std::f64::consts::PI)
            + 0.75 * m.components()[1].log_pdf(&x).exp())
        .ln();
        assert_relative_eq!(m.log_density(&x).unwrap(), direct, epsilon = 1e-12);
        assert!(m.log_density(&[1.0]).is_err());
        assert!(m.log_density(&[f64::NAN, 0.0]).is_err());
    }

    #[test]
    fn sampling_follows_the_weights() {
        let m = two();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let n = 20_000;
        let ones = (0..n).filter(|_| m.sample(&mut rng).0 == 1).count();
        // Binomial(20000, 0.75): sd = 61.
        assert!((ones as f64 - 15_000.0).abs() < 300.0, "{ones}");
    }

    #[test]
    fn serde_round_trip_and_validation() {
        let m = two();
        let s = serde_json::to_string(&m).unwrap();
        let back: Mixture = serde_json::from_str(&s).unwrap();
        assert_relative_eq!(
            back.log_density(&[1.0, 2.0]).unwrap(),
            m.log_density(&[1.0, 2.0]).unwrap(),
            epsilon = 1e-12
        );
        let mut bad: serde_json::Value = serde_json::from_str(&s).unwrap();
        bad["covariances"][1][1][1] = serde_json::json!(-2.0);
        let e = serde_json::from_value::<Mixture>(bad).unwrap_err();
        assert!(e.to_string().contains("component 1"), "{e}");
        // A covariance edited without its factor is refused; without the
        // factors, the covariances are factorised.
        let mut edited: serde_json::Value = serde_json::from_str(&s).unwrap();
        edited["covariances"][1][0][0] = serde_json::json!(3.0);
        let e = serde_json::from_value::<Mixture>(edited.clone()).unwrap_err();
        assert!(e.to_string().contains("disagree"), "{e}");
        edited.as_object_mut().unwrap().remove("cholesky");
        let m3: Mixture = serde_json::from_value(edited).unwrap();
        assert_relative_eq!(m3.covariances()[1][(0, 0)], 3.0);
    }

    /// A fitted mixture, with factors and weights that are not round numbers,
    /// reads back bit for bit: the same factors, weights and densities.
    #[test]
    fn serde_round_trip_is_exact() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let a = DMatrix::from_fn(3, 3, |_, _| rng.random::<f64>() - 0.5);
        let spd = &a * a.transpose() + DMatrix::identity(3, 3) * 0.1;
        let m = Mixture::new(
            vec![0.3, 1.0 / 3.0, std::f64::consts::PI],
            vec![
                vec![0.1, 0.2, 0.3],
                vec![-1.0 / 7.0, 2.0, 0.0],
                vec![5.0, 5.0, 1e-3],
            ],
            vec![spd.clone(), spd * 2.5, DMatrix::identity(3, 3) / 3.0],
        )
        .unwrap();
        let back: Mixture = serde_json::from_value(serde_json::to_value(&m).unwrap()).unwrap();
        assert_eq!(back, m);
        let x = [0.3, -0.2, 0.9];
        assert_eq!(
            back.log_density(&x).unwrap().to_bits(),
            m.log_density(&x).unwrap().to_bits()
        );
    }
}
