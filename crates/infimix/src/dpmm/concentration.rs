//! The Dirichlet-process concentration alpha: fixed, or resampled each sweep by
//! the auxiliary-variable method of Escobar and West (1995, section 6), thesis
//! Algorithm 1 step 5.
//!
//! Under a Gamma(a, b) prior (shape a, rate b), with K occupied clusters and n
//! observations, p(alpha | K, n) is proportional to
//! p(alpha) alpha^(K-1) (alpha + n) B(alpha + 1, n). Escobar and West introduce
//! eta ~ Beta(alpha + 1, n) and draw
//!
//! ```text
//! alpha | eta, K ~ pi_eta Gamma(a + K, b - ln eta) + (1 - pi_eta) Gamma(a + K - 1, b - ln eta),
//! pi_eta / (1 - pi_eta) = (a + K - 1) / (n (b - ln eta)).
//! ```
//!
//! With sample weights n is the total weight W (real); the update then treats the
//! weighted data as W exchangeable observations, which is exact for unit weights.

use crate::error::{Result, check_positive};
use rand::{Rng, RngExt};
use rand_distr::{Beta, Distribution, Gamma};
use serde::{Deserialize, Serialize};

/// How the concentration alpha is set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Concentration {
    /// alpha fixed at this value.
    Fixed(f64),
    /// alpha ~ Gamma(shape, rate), resampled every sweep (Escobar and West 1995),
    /// starting from `initial`.
    GammaPrior {
        /// Shape a.
        shape: f64,
        /// Rate b.
        rate: f64,
        /// Starting value of alpha.
        initial: f64,
    },
}

impl Default for Concentration {
    /// A vague Gamma(1, 1) prior, started at alpha = 1.
    fn default() -> Self {
        Concentration::GammaPrior {
            shape: 1.0,
            rate: 1.0,
            initial: 1.0,
        }
    }
}

impl Concentration {
    /// Checks the parameters: alpha, a, b and the initial value all finite and > 0.
    pub fn validate(&self) -> Result<()> {
        match *self {
            Concentration::Fixed(a) => check_positive("the concentration alpha", a),
            Concentration::GammaPrior {
                shape,
                rate,
                initial,
            } => {
                check_positive("the shape of the Gamma prior on alpha", shape)?;
                check_positive("the rate of the Gamma prior on alpha", rate)?;
                check_positive("the initial alpha", initial)
            }
        }
    }

    /// The starting value of alpha.
    pub fn initial(&self) -> f64 {
        match *self {
            Concentration::Fixed(a) => a,
            Concentration::GammaPrior { initial, .. } => initial,
        }
    }

    /// One update of alpha given K occupied clusters and total weight n: the same
    /// value when fixed, an Escobar-West draw otherwise.
    pub fn update<R: Rng + ?Sized>(&self, alpha: f64, k: usize, n: f64, rng: &mut R) -> f64 {
        match *self {
            Concentration::Fixed(a) => a,
            Concentration::GammaPrior { shape, rate, .. } => {
                escobar_west(alpha, k, n, shape, rate, rng)
            }
        }
    }
}

/// One Escobar-West auxiliary-variable draw of alpha | K, n under Gamma(a, b).
pub fn escobar_west<R: Rng + ?Sized>(
    alpha: f64,
    k: usize,
    n: f64,
    a: f64,
    b: f64,
    rng: &mut R,
) -> f64 {
    if !(n > 0.0) || k == 0 {
        // No data: the posterior is the prior.
        return Gamma::new(a, 1.0 / b).map_or(alpha, |g| g.sample(rng));
    }
    let eta: f64 = match Beta::new(alpha + 1.0, n) {
        Ok(beta) => beta.sample(rng),
        Err(_) => return alpha,
    };
    // Guard ln(0) for an underflowing Beta draw.
    let rate = b - eta.max(f64::MIN_POSITIVE).ln();
    let kf = k as f64;
    let odds = (a + kf - 1.0) / (n * rate);
    let pi_eta = odds / (1.0 + odds);
    let shape = if rng.random::<f64>() < pi_eta {
        a + kf
    } else {
        a + kf - 1.0
    };
    // shape > 0 always: a > 0 and K >= 1.
    match Gamma::new(shape, 1.0 / rate) {
        Ok(g) => g.sample(rng).max(f64::MIN_POSITIVE),
        Err(_) => alpha,
    }
}

/// ln p(alpha | K, n) up to a constant, under Gamma(a, b):
/// (a - 1) ln alpha - b alpha + K ln alpha + ln Gamma(alpha) - ln Gamma(alpha + n)
/// (Antoniak 1974; Escobar and West 1995, eq. 10).
pub fn log_posterior_unnormalised(alpha: f64, k: usize, n: f64, a: f64, b: f64) -> f64 {
    use crate::special::ln_gamma;
    (a - 1.0 + k as f64) * alpha.ln() - b * alpha + ln_gamma(alpha) - ln_gamma(alpha + n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::ChaCha8Rng;

    /// The exact posterior mean and second moment by numerical integration on a
    /// fine grid (trapezoid in alpha).
    fn exact_moments(k: usize, n: f64, a: f64, b: f64) -> (f64, f64) {
        let (lo, hi, m) = (1e-6, 60.0, 600_000);
        let h = (hi - lo) / m as f64;
        let lp: Vec<f64> = (0..=m)
            .map(|i| log_posterior_unnormalised(lo + i as f64 * h, k, n, a, b))
            .collect();
        let mx = lp.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let (mut z, mut m1, mut m2) = (0.0, 0.0, 0.0);
        for (i, l) in lp.iter().enumerate() {
            let x = lo + i as f64 * h;
            let wgt = if i == 0 || i == m { 0.5 } else { 1.0 } * (l - mx).exp();
            z += wgt;
            m1 += wgt * x;
            m2 += wgt * x * x;
        }
        (m1 / z, m2 / z)
    }

    #[test]
    fn escobar_west_matches_exact_posterior_of_alpha() {
        // The alpha chain alone, with K and n held fixed, has p(alpha | K, n) as its
        // stationary law. Compare mean and variance with numerical integration.
        for &(k, n, a, b) in &[
            (3usize, 100.0, 1.0, 1.0),
            (12, 500.0, 2.0, 0.5),
            (1, 20.0, 1.0, 1.0),
        ] {
            let (m1, m2) = exact_moments(k, n, a, b);
            let sd = (m2 - m1 * m1).sqrt();
            let mut rng = ChaCha8Rng::seed_from_u64(42 + k as u64);
            let mut alpha = 1.0;
            let draws = 40_000;
            let (mut s1, mut s2) = (0.0, 0.0);
            for _ in 0..200 {
                alpha = escobar_west(alpha, k, n, a, b, &mut rng);
            }
            for _ in 0..draws {
                alpha = escobar_west(alpha, k, n, a, b, &mut rng);
                s1 += alpha;
                s2 += alpha * alpha;
            }
            let mean = s1 / draws as f64;
            let var = s2 / draws as f64 - mean * mean;
            // The chain mixes fast (lag-1 autocorrelation well below 0.5), so 40 000
            // draws give a standard error of the mean below sd / 100.
            assert!(
                (mean - m1).abs() < 0.03 * sd + 1e-3,
                "k={k} n={n}: mean {mean} vs exact {m1}"
            );
            assert!(
                (var.sqrt() / sd - 1.0).abs() < 0.05,
                "k={k} n={n}: sd {} vs exact {sd}",
                var.sqrt()
            );
        }
    }

    #[test]
    fn invalid_concentrations_are_rejected() {
        assert!(Concentration::Fixed(0.0).validate().is_err());
        assert!(Concentration::Fixed(f64::NAN).validate().is_err());
        assert!(
            Concentration::GammaPrior {
                shape: 1.0,
                rate: -1.0,
                initial: 1.0
            }
            .validate()
            .is_err()
        );
        assert!(Concentration::default().validate().is_ok());
    }
}
