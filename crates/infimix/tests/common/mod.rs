//! Test problems shared by the test files that `mod common;` them.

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
    #[allow(dead_code)]
    pub fn calls(&self) -> usize {
        self.calls.load(Ordering::Relaxed)
    }

    #[allow(dead_code)]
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
