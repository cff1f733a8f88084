//! Test problems and settings shared by the test files that `mod common;`
//! them (each uses some of them).
#![allow(dead_code)]

use infimix::problems::{Bounds, Problem};
use std::sync::atomic::{AtomicUsize, Ordering};

/// -(x - c)^T A (x - c) with a fixed, well-conditioned A, on [-5, 5]^d; it
/// counts its evaluations.
pub struct Quadratic {
    pub c: Vec<f64>,
    a: Vec<f64>,
    bounds: Bounds,
    calls: AtomicUsize,
}

impl Quadratic {
    pub fn new(d: usize) -> Self {
        let c: Vec<f64> = (0..d).map(|i| 0.3 * i as f64 - 0.7).collect();
        let mut a = vec![0.0; d * d];
        for i in 0..d {
            a[i * d + i] = 1.0 + i as f64;
            if i + 1 < d {
                a[i * d + i + 1] = 0.3;
                a[(i + 1) * d + i] = 0.3;
            }
        }
        Quadratic {
            c,
            a,
            bounds: Bounds::cube(d, -5.0, 5.0).unwrap(),
            calls: AtomicUsize::new(0),
        }
    }

    /// The evaluations made since the last [`Quadratic::reset_calls`].
    pub fn calls(&self) -> usize {
        self.calls.load(Ordering::Relaxed)
    }

    pub fn reset_calls(&self) {
        self.calls.store(0, Ordering::Relaxed);
    }
}

impl Problem for Quadratic {
    fn name(&self) -> String {
        "quadratic".into()
    }
    fn dim(&self) -> usize {
        self.c.len()
    }
    fn bounds(&self) -> &Bounds {
        &self.bounds
    }
    fn evaluate(&self, x: &[f64]) -> f64 {
        self.calls.fetch_add(1, Ordering::Relaxed);
        let d = self.c.len();
        let diff: Vec<f64> = x.iter().zip(&self.c).map(|(a, b)| a - b).collect();
        let mut q = 0.0;
        for i in 0..d {
            for j in 0..d {
                q += diff[i] * self.a[i * d + j] * diff[j];
            }
        }
        -q
    }
}

/// A budget for a short run of the registry name `name` on Himmelblau (seeds
/// 5 and 6; quick in the debug test profile) that ends with a final batch that
/// does not fit (a partial batch), just before the algorithm would stop.
pub fn small_budget(name: &str) -> usize {
    match name.split(':').next().unwrap() {
        // 500 samples an iteration: three and a half.
        "dp-reps-thesis" => 1_750,
        // Explorations, hill-valley probes, sub-policies that split, retire
        // and are archived, explorations that find nothing new (seed 5 stops
        // at 3 373 evaluations).
        "dp-reps" => 3_010,
        // Past that: the preset goes on exploring (it stops at 5 381).
        "dp-reps-hd" => 5_010,
        // K = 3 options of 20 samples (seed 5 of hireps:3 converges at 1 740).
        "hireps" => 1_730,
        "ladips" => 2_030,
        // 20 samples an iteration (seed 5 converges at 640).
        _ => 630,
    }
}

/// The registry names of every algorithm and preset, `:K` as `:3`.
pub fn every_name() -> Vec<String> {
    infimix::search::registry::ALGORITHMS
        .iter()
        .map(|a| a.form.replace(":K", ":3"))
        .collect()
}

/// Offsets of the data of [`offset_clusters`], up to Unix times in
/// microseconds (1e15 is below 2^50, where f64 still resolves 1/8).
pub const OFFSETS: [f64; 5] = [1e6, 1e9, 1e12, 1e14, 1e15];

/// Two 2-D clusters of `n` points each, standard deviation 1, their means 10
/// apart, centred on the origin: the "centred data" of the offset tests. Every
/// coordinate is a multiple of 1/8, so that `offset + x` is exact for every
/// offset of [`OFFSETS`] and the shifted data minus the offset is this data to
/// the last bit: the offset data carry exactly the same information.
pub fn offset_clusters(n: usize, seed: u64) -> Vec<f64> {
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(seed);
    let mut x = Vec::with_capacity(4 * n);
    for centre in [-5.0, 5.0] {
        for _ in 0..n {
            let z0: f64 = StandardNormal.sample(&mut rng);
            let z1: f64 = StandardNormal.sample(&mut rng);
            x.push(((centre + z0) * 8.0).round() / 8.0);
            x.push((z1 * 8.0).round() / 8.0);
        }
    }
    x
}

/// `x + offset`, checked to be exact (`(x + offset) - offset == x`).
pub fn offset_by(x: &[f64], offset: f64) -> Vec<f64> {
    let y: Vec<f64> = x.iter().map(|v| v + offset).collect();
    assert!(y.iter().zip(x).all(|(a, b)| a - offset == *b));
    y
}

/// What the offset tests compare of a fit: its labels, its score (log joint
/// or ELBO), its component means and the prior's mean mu_0.
pub struct OffsetFit {
    pub labels: Vec<usize>,
    pub score: f64,
    pub means: Vec<Vec<f64>>,
    pub mu_0: Vec<f64>,
}

/// The offset test of a fit method: on [`offset_clusters`] shifted by every
/// offset of [`OFFSETS`], `fit(base, x)` with the learned hyperprior (the
/// CLI's default) and the fixed data prior, both built from `x`, gives the
/// labels of the centred data, its score to 1e-5 and its means and mu_0 plus
/// the offset.
pub fn check_offsets_give_the_centred_fit(
    fit: impl Fn(infimix::niw::BaseMeasure, &[f64]) -> infimix::Result<OffsetFit>,
) {
    use infimix::niw::{NiwHyperprior, NiwPrior};
    let centred = offset_clusters(100, 1);
    let base = |x: &[f64], learned: bool| -> infimix::niw::BaseMeasure {
        if learned {
            NiwHyperprior::from_data(x, 2, None).unwrap().into()
        } else {
            NiwPrior::from_data(x, 2, None).unwrap().into()
        }
    };
    for learned in [true, false] {
        let c = fit(base(&centred, learned), &centred).unwrap();
        assert_eq!(c.means.len(), 2, "learned prior {learned}: two clusters");
        for offset in OFFSETS {
            let what = format!("learned prior {learned}, offset {offset:e}");
            let x = offset_by(&centred, offset);
            let f = fit(base(&x, learned), &x).unwrap_or_else(|e| panic!("{what}: {e}"));
            assert_eq!(f.labels, c.labels, "{what}");
            assert_close(f.score, c.score, 1e-5, &what);
            // Locations come back in the data's frame.
            let located = f.means.iter().zip(&c.means).map(|(m, mc)| (m, mc, "mean"));
            for (m, mc, name) in located.chain([(&f.mu_0, &c.mu_0, "mu_0")]) {
                for (a, b) in m.iter().zip(mc) {
                    assert!(
                        (a - (b + offset)).abs() < 0.2,
                        "{what}: {name} {a} vs {b} + offset"
                    );
                }
            }
        }
    }
}

/// |a - b| <= tol (|a| + |b|) / 2, with a message.
pub fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
    assert!(
        (a - b).abs() <= tol * 0.5 * (a.abs() + b.abs()),
        "{what}: {a} vs {b}"
    );
}
