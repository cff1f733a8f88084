//! Systematic resampling of weighted samples into integer multiplicities.
//!
//! REPS represents the new policy pi(theta) ∝ q(theta) exp(R(theta) / eta) by the
//! current samples with weights p_i (thesis 3.1.3). The Dirichlet-process fit of
//! `dp-reps` reads weights as multiplicities (DESIGN.md, "Weights"); integer
//! multiplicities drawn by systematic resampling (Kitagawa 1996) turn the weighted
//! sample into particles of pi, where the weighted Chinese restaurant is exactly the
//! one of duplicated points, and points of negligible weight drop out instead of
//! sitting alone at tables of their own.

use rand::{Rng, RngExt};

/// Multiplicities m_i >= 0 with sum m_i = `m`, `E[m_i] = m p_i`, and
/// |m_i - m p_i| < 1 (systematic resampling: one uniform offset u, then the
/// points u + j for j = 0..m-1 on the cumulative weights scaled to m).
///
/// `p` must be non-negative with a positive sum (it is normalised here).
pub fn systematic<R: Rng + ?Sized>(p: &[f64], m: usize, rng: &mut R) -> Vec<usize> {
    let total: f64 = p.iter().sum();
    let mut out = vec![0; p.len()];
    if p.is_empty() || m == 0 || !(total > 0.0) {
        return out;
    }
    let u: f64 = rng.random::<f64>();
    let scale = m as f64 / total;
    let mut cum = 0.0;
    let mut j = 0usize;
    for (i, &pi) in p.iter().enumerate() {
        cum += pi * scale;
        // Count the points u + j that fall below the running cumulative sum.
        while j < m && u + (j as f64) < cum {
            out[i] += 1;
            j += 1;
        }
    }
    // Rounding can leave the last point(s) unassigned: give them to the heaviest.
    if j < m {
        let heaviest = (0..p.len())
            .max_by(|&a, &b| p[a].partial_cmp(&p[b]).unwrap_or(std::cmp::Ordering::Equal))
            .unwrap_or(0);
        out[heaviest] += m - j;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::ChaCha8Rng;

    #[test]
    fn multiplicities_sum_to_m_and_stay_within_one_of_their_mean() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let p = [0.1, 0.0, 0.35, 0.05, 0.5];
        for m in [1, 7, 20, 333] {
            for _ in 0..50 {
                let c = systematic(&p, m, &mut rng);
                assert_eq!(c.iter().sum::<usize>(), m);
                for (ci, pi) in c.iter().zip(&p) {
                    assert!((*ci as f64 - m as f64 * pi).abs() < 1.0 + 1e-9, "{c:?}");
                }
                assert_eq!(c[1], 0);
            }
        }
    }

    #[test]
    fn unbiased() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let p = [0.13, 0.27, 0.6];
        let m = 5;
        let mut acc = [0.0; 3];
        let reps = 20_000;
        for _ in 0..reps {
            for (a, c) in acc.iter_mut().zip(systematic(&p, m, &mut rng)) {
                *a += c as f64 / reps as f64;
            }
        }
        for (a, pi) in acc.iter().zip(&p) {
            // The variance of each count is below 1/4, so the standard error is < 0.004.
            assert!((a - m as f64 * pi).abs() < 0.02, "{acc:?}");
        }
    }
}
