//! Equal optima at the bottoms of quadratic funnels of different shapes and
//! sizes, in any dimension: the test of "every optimum" beyond two dimensions.
//!
//! ```text
//! R(x) = -min_k q_k(x),   q_k(x) = a_k (x - c_k)^T A_k (x - c_k),
//! ```
//!
//! on the box `[-5, 5]^d`, with `K` centres `c_k` (the global optima, all of
//! reward 0), each funnel's shape `A_k = Q_k diag(lambda_k) Q_k^T` a random
//! rotation `Q_k` of eigenvalues log-uniform over a condition number
//! `kappa_k = 10^U(0, 2)` and normalised to mean 1 (`tr A_k = d`), and its
//! steepness `a_k = 2^U(-1/2, 1/2)`. The basin of funnel `k` (where `q_k` is
//! the least) is then a convex-ish region whose share of the box differs from
//! funnel to funnel (steeper funnels have smaller basins; in 20 dimensions the
//! shares of four funnels span about 5% to 50%), and whose shape follows the
//! funnel's: a learner that finds only the large, round basins fails here.
//!
//! The centres are uniform in `[-4, 4]^d`, at least `0.3 sqrt(d) + 1` apart
//! (redrawn otherwise), so that no two funnels merge. The problem is a
//! function of `(d, K, seed)` only (a `ChaCha8Rng` seeded with
//! `seed_from_u64(seed)`): `funnels:D`, `funnels:D:K` and `funnels:D:K:SEED`
//! in [`super::registry::by_name`].

use super::{Bounds, Problem};
use crate::error::{Error, Result};
use nalgebra::{DMatrix, DVector};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};

/// Half-width of the box `[-5, 5]^d`.
pub const FUNNELS_HALF_WIDTH: f64 = 5.0;

/// The largest dimension a funnel problem takes.
pub const FUNNELS_MAX_DIM: usize = 100;

/// The largest number of funnels.
pub const FUNNELS_MAX_K: usize = 32;

/// `K` quadratic funnels in `d` dimensions (module docs).
#[derive(Debug, Clone)]
pub struct Funnels {
    k: usize,
    seed: u64,
    bounds: Bounds,
    centres: Vec<Vec<f64>>,
    /// `L_k = sqrt(a_k) diag(sqrt(lambda_k)) Q_k^T`, so that `q_k(x) = |L_k (x - c_k)|^2`.
    factors: Vec<DMatrix<f64>>,
}

impl Funnels {
    /// The problem of `k` funnels in `d` dimensions drawn from `seed`.
    ///
    /// Errors unless `1 <= d <= 100` and `1 <= k <= 32`.
    pub fn new(d: usize, k: usize, seed: u64) -> Result<Self> {
        if !(1..=FUNNELS_MAX_DIM).contains(&d) {
            return Err(Error::input(format!(
                "funnels: the dimension must be 1..{FUNNELS_MAX_DIM}, not {d}"
            )));
        }
        if !(1..=FUNNELS_MAX_K).contains(&k) {
            return Err(Error::input(format!(
                "funnels: the number of funnels must be 1..{FUNNELS_MAX_K}, not {k}"
            )));
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let inner = FUNNELS_HALF_WIDTH - 1.0;
        let min_gap = 0.3 * (d as f64).sqrt() + 1.0;
        let mut centres: Vec<Vec<f64>> = Vec::with_capacity(k);
        // In one dimension at most 8 / min_gap + 1 = 7 centres fit; past that
        // (or after many draws) the gap is relaxed rather than looping forever.
        let mut gap = min_gap;
        let mut tries = 0;
        while centres.len() < k {
            let c: Vec<f64> = (0..d)
                .map(|_| inner * (2.0 * rng.random::<f64>() - 1.0))
                .collect();
            if centres
                .iter()
                .all(|o| crate::linalg::euclidean(o, &c) >= gap)
            {
                centres.push(c);
            }
            tries += 1;
            if tries % 1000 == 0 {
                gap *= 0.9;
            }
        }
        let factors = (0..k)
            .map(|_| {
                let q = random_rotation(d, &mut rng);
                let log_kappa = 2.0 * std::f64::consts::LN_10 * rng.random::<f64>();
                let mut lambda: Vec<f64> = (0..d)
                    .map(|_| (log_kappa * rng.random::<f64>()).exp())
                    .collect();
                let mean = lambda.iter().sum::<f64>() / d as f64;
                lambda.iter_mut().for_each(|l| *l /= mean);
                let a = (rng.random::<f64>() - 0.5).exp2();
                let scale = DVector::from_iterator(d, lambda.iter().map(|l| (a * l).sqrt()));
                DMatrix::from_diagonal(&scale) * q.transpose()
            })
            .collect();
        Ok(Funnels {
            k,
            seed,
            bounds: Bounds::cube(d, -FUNNELS_HALF_WIDTH, FUNNELS_HALF_WIDTH)?,
            centres,
            factors,
        })
    }

    /// The centres `c_k`: the global optima, in funnel order.
    pub fn centres(&self) -> &[Vec<f64>] {
        &self.centres
    }

    /// `q_k(x)` for every funnel `k`; empty if `x` has the wrong length.
    pub fn funnel_values(&self, x: &[f64]) -> Vec<f64> {
        if x.len() != self.bounds.dim() {
            return Vec::new();
        }
        self.centres
            .iter()
            .zip(&self.factors)
            .map(|(c, l)| {
                let y = DVector::from_iterator(x.len(), x.iter().zip(c).map(|(x, c)| x - c));
                (l * y).norm_squared()
            })
            .collect()
    }

    /// The funnel whose basin holds `x` (the least `q_k`), if `x` has the right length.
    pub fn basin(&self, x: &[f64]) -> Option<usize> {
        self.funnel_values(x)
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .map(|(k, _)| k)
    }
}

/// A rotation drawn uniformly (Haar measure): the `Q` of the QR factorisation of
/// a matrix of standard normals, its columns' signs fixed by `R`'s diagonal
/// (Mezzadri 2007, "How to generate random matrices from the classical compact
/// groups").
fn random_rotation(d: usize, rng: &mut ChaCha8Rng) -> DMatrix<f64> {
    let g = DMatrix::from_fn(d, d, |_, _| StandardNormal.sample(rng));
    let qr = g.qr();
    let r = qr.r();
    let mut q = qr.q();
    for j in 0..d {
        if r[(j, j)] < 0.0 {
            q.column_mut(j).neg_mut();
        }
    }
    q
}

impl Problem for Funnels {
    fn name(&self) -> String {
        format!("funnels:{}:{}:{}", self.bounds.dim(), self.k, self.seed)
    }
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }
    /// `-min_k q_k(x)`; NaN if `x` has the wrong length.
    fn evaluate(&self, x: &[f64]) -> f64 {
        self.funnel_values(x)
            .into_iter()
            .reduce(f64::min)
            .map_or(f64::NAN, |q| -q)
    }
    fn known_optima(&self) -> Option<Vec<Vec<f64>>> {
        Some(self.centres.clone())
    }
    fn best_value(&self) -> Option<f64> {
        Some(0.0)
    }
    /// `funnel k` (1-based) for the basin that holds `x`.
    fn solution_class(&self, x: &[f64]) -> Option<String> {
        self.basin(x).map(|k| format!("funnel {}", k + 1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn optima_are_the_centres_and_basins_differ() {
        let p = Funnels::new(20, 4, 0).unwrap();
        for (k, c) in p.centres().iter().enumerate() {
            assert_eq!(p.evaluate(c), 0.0);
            assert_eq!(p.basin(c), Some(k));
            // Moving off the centre costs reward.
            let mut x = c.clone();
            x[0] += 0.1;
            assert!(p.evaluate(&x) < 0.0);
        }
        // Every basin takes a share of the box, and not the same share.
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut counts = [0usize; 4];
        let n = 20_000;
        for _ in 0..n {
            let x: Vec<f64> = (0..20).map(|_| 10.0 * rng.random::<f64>() - 5.0).collect();
            counts[p.basin(&x).unwrap()] += 1;
        }
        let shares: Vec<f64> = counts.iter().map(|&c| c as f64 / n as f64).collect();
        assert!(shares.iter().all(|&s| s > 0.01), "{shares:?}");
        let (lo, hi) = shares
            .iter()
            .fold((1.0f64, 0.0f64), |(l, h), &s| (l.min(s), h.max(s)));
        assert!(hi > 1.5 * lo, "{shares:?}");
        assert!(p.evaluate(&[0.0; 3]).is_nan());
        assert_eq!(p.name(), "funnels:20:4:0");
    }

    #[test]
    fn same_seed_same_problem_and_bad_sizes_refused() {
        let a = Funnels::new(5, 3, 7).unwrap();
        let b = Funnels::new(5, 3, 7).unwrap();
        assert_eq!(a.centres(), b.centres());
        let x = [0.3, -1.0, 2.0, 0.0, 4.0];
        assert_eq!(a.evaluate(&x), b.evaluate(&x));
        assert_ne!(Funnels::new(5, 3, 8).unwrap().centres(), a.centres());
        assert!(Funnels::new(0, 4, 0).is_err());
        assert!(Funnels::new(101, 4, 0).is_err());
        assert!(Funnels::new(5, 0, 0).is_err());
        assert!(Funnels::new(5, 33, 0).is_err());
        // Eight funnels fit in one dimension too (the gap relaxes).
        assert_eq!(Funnels::new(1, 8, 0).unwrap().centres().len(), 8);
    }
}
