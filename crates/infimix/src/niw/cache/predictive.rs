//! The posterior predictive of one point of weight 1 (Murphy 2012, eq. 4.215)
//! from the cached constants: its quadratic form, the Student-t log density, the
//! joining term ln W_k + ln p(x | cluster) and upper bounds of both that need no
//! logarithm.

use super::{ClusterCache, UPPER_SLACK};
use crate::special::ln_1p_lower;

impl ClusterCache {
    /// (x - mu_n)^T Psi_n^{-1} (x - mu_n), with `diff` and `work` of length d.
    /// Always inlined: for d <= 3 it is a few multiplications, called for every
    /// point and cluster of a sweep (the same operations in the same order as
    /// [`quad_general`](Self::quad_general), so the same bits). L^{-1} is packed
    /// by columns ([`crate::linalg::invert_lower_packed`]).
    #[inline(always)]
    pub(crate) fn quad(&self, x: &[f64], diff: &mut [f64], work: &mut [f64]) -> f64 {
        let (mu, m) = (&self.mu_n[..], &self.inv_l[..]);
        match self.d {
            1 => {
                let y = m[0] * (x[0] - mu[0]);
                y * y
            }
            2 => {
                let (a, b) = (x[0] - mu[0], x[1] - mu[1]);
                let (y0, y1) = (m[0] * a, m[1] * a + m[2] * b);
                y0 * y0 + y1 * y1
            }
            3 => {
                let (a, b, c) = (x[0] - mu[0], x[1] - mu[1], x[2] - mu[2]);
                let (y0, y1) = (m[0] * a, m[1] * a + m[3] * b);
                let y2 = m[2] * a + m[4] * b + m[5] * c;
                y0 * y0 + y1 * y1 + y2 * y2
            }
            _ => self.quad_general(x, diff, work),
        }
    }

    /// [`quad`](Self::quad) for any d: the squared norm of L^{-1} (x - mu_n), by
    /// the product with the inverse ([`crate::linalg::lower_packed_sq_norm`]) or,
    /// when that is out of date (only from d =
    /// [`LAZY_INVERSE_FROM_D`](super::LAZY_INVERSE_FROM_D) on), by forward
    /// substitution with L ([`crate::linalg::forward_solve_sq_norm_lanes`]).
    #[inline(never)]
    fn quad_general(&self, x: &[f64], diff: &mut [f64], work: &mut [f64]) -> f64 {
        let (d, mu) = (self.d, &self.mu_n[..]);
        let diff = &mut diff[..d];
        for ((r, &xj), &mj) in diff.iter_mut().zip(&x[..d]).zip(&mu[..d]) {
            *r = xj - mj;
        }
        if self.inv_stale {
            crate::linalg::forward_solve_sq_norm_lanes(&self.chol, d, diff, work)
        } else {
            crate::linalg::lower_packed_sq_norm(&self.inv_l, diff, work)
        }
    }

    /// ln p(x | cluster), the Student-t posterior predictive of one point of
    /// weight 1 (Murphy 2012, eq. 4.215). `diff` and `work` are scratch of length d.
    #[inline]
    pub fn log_predictive(&self, x: &[f64], diff: &mut [f64], work: &mut [f64]) -> f64 {
        self.log_predictive_of_quad(self.quad(x, diff, work))
    }

    /// [`log_predictive`](Self::log_predictive) from the quadratic form
    /// q = (x - mu_n)^T Psi_n^{-1} (x - mu_n): with y = kappa_n q / (kappa_n + 1),
    /// pred_const - ((nu_n + 1) / 2) ln(1 + y).
    #[inline]
    pub(crate) fn log_predictive_of_quad(&self, q: f64) -> f64 {
        self.pred_const - self.pred_power * (q * self.pred_ratio).ln_1p()
    }

    /// ln W_k + ln p(x | cluster) for a point of weight 1 from its quadratic
    /// form: the term of joining this cluster in the collapsed sampler.
    #[inline]
    pub(crate) fn log_join_unit(&self, q: f64) -> f64 {
        self.ln_weight + self.log_predictive_of_quad(q)
    }

    /// ((nu_n + 1) / 2) times a lower bound of ln(1 + y) ([`ln_1p_lower`]),
    /// lowered by the relative slack; `None` when 1 + y is not finite.
    #[inline]
    fn predictive_drop_lower(&self, q: f64) -> Option<f64> {
        let ln_lower = ln_1p_lower(q * self.pred_ratio)?;
        Some(self.pred_power * ln_lower * (1.0 - UPPER_SLACK))
    }

    /// An upper bound of [`log_predictive_of_quad`](Self::log_predictive_of_quad)
    /// without a logarithm: at most 0.0597 (nu_n + 1) / 2 above it (plus the
    /// slack for rounding); +inf when 1 + y is not finite.
    #[inline]
    pub(crate) fn log_predictive_upper(&self, q: f64) -> f64 {
        match self.predictive_drop_lower(q) {
            Some(drop) => self.pred_upper - drop,
            None => f64::INFINITY,
        }
    }

    /// An upper bound of [`log_join_unit`](Self::log_join_unit), as
    /// [`log_predictive_upper`](Self::log_predictive_upper) is of the predictive.
    #[inline]
    pub(crate) fn log_join_unit_upper(&self, q: f64) -> f64 {
        match self.predictive_drop_lower(q) {
            Some(drop) => self.join_unit_upper - drop,
            None => f64::INFINITY,
        }
    }

    /// [`log_predictive`](Self::log_predictive) when it is at least `floor`;
    /// otherwise possibly (not always) `-inf`: the logarithm is skipped when an
    /// upper bound of the predictive that needs none (the crate's
    /// `log_predictive_upper`) is below `floor`.
    #[inline]
    pub fn log_predictive_above(
        &self,
        x: &[f64],
        floor: f64,
        diff: &mut [f64],
        work: &mut [f64],
    ) -> f64 {
        let q = self.quad(x, diff, work);
        if self.log_predictive_upper(q) < floor {
            return f64::NEG_INFINITY;
        }
        self.log_predictive_of_quad(q)
    }
}

#[cfg(test)]
mod tests {
    use crate::niw::fixtures::{add_pts, cluster_of, prior2, pts};
    use crate::niw::{ClusterCache, NiwPrior};

    #[test]
    fn predictive_above_is_exact_or_far_below_the_floor() {
        let p = prior2();
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        let c = cluster_of(&p, &[1.0; 5]);
        for far in [0.0, 3.0, 1e3, 1e6] {
            let y = [far, -far];
            let exact = c.log_predictive(&y, &mut a, &mut b);
            for floor in [exact - 1.0, exact + 1e-9, exact + 50.0, f64::NEG_INFINITY] {
                let v = c.log_predictive_above(&y, floor, &mut a, &mut b);
                if v == f64::NEG_INFINITY {
                    assert!(exact < floor);
                } else {
                    assert_eq!(v, exact);
                }
            }
        }
    }

    /// The unrolled forms (d <= 3) and the column-by-column one have the bits of
    /// the plain loop, one row's dot product after the other, in every dimension.
    #[test]
    fn quadratic_forms_have_the_row_by_row_bits() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(5);
        for d in 1..=13 {
            let pts: Vec<f64> = (0..30 * d)
                .map(|_| rng.random::<f64>() * 6.0 - 3.0)
                .collect();
            let p = NiwPrior::from_data(&pts, d, None).unwrap();
            let mut c = ClusterCache::empty(&p);
            let (mut a, mut b) = (vec![0.0; d], vec![0.0; d]);
            for x in pts.chunks(d).take(2 * d + 5) {
                c.add(x, 1.0, &mut a, &mut b);
            }
            let at = |i: usize, j: usize| c.inv_l[crate::linalg::packed_column_start(j, d) + i - j];
            for x in pts.chunks(d) {
                let y: Vec<f64> = x.iter().map(|v| v * 10.0 * rng.random::<f64>()).collect();
                let r: Vec<f64> = y.iter().zip(&c.mu_n).map(|(u, m)| u - m).collect();
                let mut plain = 0.0;
                for i in 0..d {
                    let v: f64 = (0..=i).map(|j| at(i, j) * r[j]).sum();
                    plain += v * v;
                }
                let q = c.quad(&y, &mut a, &mut b);
                assert_eq!(q.to_bits(), plain.to_bits(), "d = {d}");
                let general = c.quad_general(&y, &mut a, &mut b);
                assert_eq!(general.to_bits(), plain.to_bits(), "d = {d}");
                assert!(q > 0.0);
            }
        }
    }

    /// From d = LAZY_INVERSE_FROM_D on a change leaves the inverse out of date
    /// and the quadratic form solves with the factor: the same number, to
    /// rounding, as the product with the refreshed inverse. Below, every change
    /// refreshes it.
    #[test]
    fn out_of_date_inverses_solve_to_the_same_quadratic_form() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(9);
        for d in [
            super::super::LAZY_INVERSE_FROM_D - 1,
            super::super::LAZY_INVERSE_FROM_D,
            70,
        ] {
            let pts: Vec<f64> = (0..(3 * d) * d)
                .map(|_| rng.random::<f64>() * 6.0 - 3.0)
                .collect();
            let p = NiwPrior::from_data(&pts, d, None).unwrap();
            let mut c = ClusterCache::empty(&p);
            let (mut a, mut b) = (vec![0.0; d], vec![0.0; d]);
            for x in pts.chunks(d).take(2 * d) {
                c.add(x, 1.0, &mut a, &mut b);
            }
            c.remove(&pts[..d], 1.0, &p, &mut a, &mut b);
            let lazy = d >= super::super::LAZY_INVERSE_FROM_D;
            assert_eq!(c.inv_stale, lazy, "d = {d}");
            let x = &pts[(2 * d + 1) * d..(2 * d + 2) * d];
            let solved = c.quad(x, &mut a, &mut b);
            c.refresh_inverse();
            assert!(!c.inv_stale);
            let by_inverse = c.quad(x, &mut a, &mut b);
            if lazy {
                assert!((solved - by_inverse).abs() <= 1e-12 * by_inverse, "d = {d}");
            } else {
                assert_eq!(solved.to_bits(), by_inverse.to_bits(), "d = {d}");
            }
        }
    }

    #[test]
    fn join_unit_upper_bounds_the_term_tightly() {
        // Clusters of 5 to 2 000 points (nu_n up to about 2 000, where the bound
        // is loosest in nats), points from the centre to far out.
        let p = prior2();
        let x = pts();
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        for copies in [1, 10, 400] {
            let mut c = ClusterCache::empty(&p);
            for _ in 0..copies {
                add_pts(&mut c, &[1.0; 5]);
            }
            for step in 0..2000 {
                let r = 1e-4 * 1.01f64.powi(step);
                let y = [r, 0.3 * r];
                let q = c.quad(&y, &mut a, &mut b);
                let (v, hi) = (c.log_join_unit(q), c.log_join_unit_upper(q));
                assert_eq!(v, c.ln_weight + c.log_predictive(&y, &mut a, &mut b));
                assert!(hi >= v, "{copies} copies, r = {r:e}: {hi} < {v}");
                assert!(hi - v <= 0.0597 * c.pred_power + 1e-9 * (1.0 + v.abs()));
                assert!(c.log_predictive_upper(q) >= c.log_predictive_of_quad(q));
            }
        }
        // An infinite quadratic form (a point at infinity): no bound.
        let mut c = ClusterCache::empty(&p);
        c.add(&x[..2], 1.0, &mut a, &mut b);
        assert!(c.log_join_unit_upper(1.0).is_finite());
        assert_eq!(c.log_join_unit_upper(f64::INFINITY), f64::INFINITY);
    }
}
