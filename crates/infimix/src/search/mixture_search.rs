//! A mixture-of-Gaussians search distribution on a box: the finite mixture of
//! HiREPS-style policies and the fitted Dirichlet-process mixture alike
//! ([`crate::dpmm::mixture::Mixture`]).
//!
//! Sampling inside the bounds works as for [`super::gaussian::GaussianSearch`]:
//! a component k ~ pi is drawn, then x ~ N(mu_k, Sigma_k); a draw outside the box
//! is redrawn from the same component up to `max_resamples` times, then clamped
//! onto the box. The component of each draw is returned with it (the label the
//! next DP fit starts from). [`MixtureSearch::log_density`] is the density of the
//! untruncated mixture.

use crate::dpmm::mixture::Mixture;
use crate::error::{Error, Result};
use crate::problems::Bounds;
use rand::{Rng, RngExt};
use rand_distr::Distribution;

/// A Gaussian mixture to sample parameter vectors from, inside a box.
#[derive(Debug, Clone, PartialEq)]
pub struct MixtureSearch {
    mixture: Mixture,
    bounds: Bounds,
    max_resamples: usize,
}

impl MixtureSearch {
    /// The mixture `mixture`, sampled inside `bounds`.
    pub fn new(mixture: Mixture, bounds: Bounds, max_resamples: usize) -> Result<Self> {
        if mixture.dim() != bounds.dim() {
            return Err(Error::input(format!(
                "the mixture has dimension {} but the bounds have {}",
                mixture.dim(),
                bounds.dim()
            )));
        }
        Ok(MixtureSearch {
            mixture,
            bounds,
            max_resamples,
        })
    }

    /// The mixture.
    pub fn mixture(&self) -> &Mixture {
        &self.mixture
    }

    /// One draw inside the box and the component it came from.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> (usize, Vec<f64>) {
        let (k, mut x) = self.mixture.sample(rng);
        let comp = &self.mixture.components()[k];
        for _ in 0..self.max_resamples {
            if self.bounds.contains(&x) {
                return (k, x);
            }
            x = comp.sample(rng);
        }
        self.bounds.clamp(&mut x);
        (k, x)
    }

    /// `n` draws with their components.
    pub fn sample_batch<R: Rng + ?Sized>(
        &self,
        n: usize,
        rng: &mut R,
    ) -> (Vec<usize>, Vec<Vec<f64>>) {
        (0..n).map(|_| self.sample(rng)).unzip()
    }

    /// The uniform distribution on the box, drawn with labels 0 (the thesis's
    /// initial "data distribution" covering the bounds).
    pub fn uniform_batch<R: Rng + ?Sized>(bounds: &Bounds, n: usize, rng: &mut R) -> Vec<Vec<f64>> {
        let w = bounds.widths();
        (0..n)
            .map(|_| {
                (0..bounds.dim())
                    .map(|j| bounds.lower[j] + rng.random::<f64>() * w[j])
                    .collect()
            })
            .collect()
    }

    /// The log density of the untruncated mixture.
    pub fn log_density(&self, x: &[f64]) -> Result<f64> {
        self.mixture.log_density(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;
    use rand::SeedableRng;
    use rand::rngs::ChaCha8Rng;

    #[test]
    fn samples_stay_in_the_box_and_carry_their_component() {
        let m = Mixture::new(
            vec![0.5, 0.5],
            vec![vec![-0.9, 0.0], vec![0.9, 0.0]],
            vec![
                DMatrix::identity(2, 2) * 0.25,
                DMatrix::identity(2, 2) * 0.01,
            ],
        )
        .unwrap();
        let b = Bounds::cube(2, -1.0, 1.0).unwrap();
        let s = MixtureSearch::new(m, b.clone(), 5).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let (k, xs) = s.sample_batch(2000, &mut rng);
        assert!(xs.iter().all(|x| b.contains(x)));
        for (k, x) in k.iter().zip(&xs) {
            if *k == 1 {
                assert!(x[0] > 0.4, "{x:?}");
            }
        }
        assert!(s.log_density(&[0.9, 0.0]).unwrap() > s.log_density(&[0.0, 0.9]).unwrap());
        assert!(
            MixtureSearch::uniform_batch(&b, 100, &mut rng)
                .iter()
                .all(|x| b.contains(x))
        );
    }
}
