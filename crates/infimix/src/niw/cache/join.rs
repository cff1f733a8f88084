//! A point of any weight w joining the cluster: the change of the log marginal
//! likelihood and, with the weighted Chinese-restaurant term, the log
//! probability the collapsed sampler draws from; the point-free terms of the
//! integer weights 2..=9 are cached until the cluster changes.

use super::{ClusterCache, weight_slot};
use crate::special::{LN_PI, ln_gamma, ln_mv_gamma};

impl ClusterCache {
    /// ln m(X_k + (x, w)) - ln m(X_k): the change of the log marginal likelihood
    /// when x joins with weight w. For w = 1 this is [`log_predictive`](Self::log_predictive);
    /// in general, by the matrix determinant lemma
    /// |Psi'| = |Psi_n| (1 + (kappa_n w / (kappa_n + w)) q),
    ///
    /// ```text
    /// -(d w / 2) ln pi + ln Gamma_d((nu_n + w) / 2) - ln Gamma_d(nu_n / 2) - (w / 2) ln|Psi_n|
    ///   + (d / 2) ln(kappa_n / (kappa_n + w)) - ((nu_n + w) / 2) ln(1 + kappa_n w q / (kappa_n + w)).
    /// ```
    #[inline]
    pub fn log_marginal_gain(&self, x: &[f64], w: f64, diff: &mut [f64], work: &mut [f64]) -> f64 {
        if w == 1.0 {
            return self.log_predictive(x, diff, work);
        }
        if w == 0.0 {
            return 0.0;
        }
        let q = self.quad(x, diff, work);
        self.gain_of_quad(self.gain_head(w), w, q)
    }

    /// The terms of [`log_marginal_gain`](Self::log_marginal_gain) that do not
    /// depend on the point: -(d w / 2) ln pi + ln Gamma_d((nu_n + w) / 2) -
    /// ln Gamma_d(nu_n / 2) - (w / 2) ln|Psi_n| + (d / 2) ln(kappa_n / (kappa_n + w)).
    fn gain_head(&self, w: f64) -> f64 {
        let d = self.d as f64;
        let k = self.kappa_n;
        -(d * w / 2.0) * LN_PI + ln_mv_gamma(self.d, (self.nu_n + w) / 2.0)
            - ln_mv_gamma(self.d, self.nu_n / 2.0)
            - (w / 2.0) * self.log_det_psi_n
            + (d / 2.0) * (k / (k + w)).ln()
    }

    /// The gain from its point-free terms `head` and the quadratic form q:
    /// head - ((nu_n + w) / 2) ln(1 + kappa_n w q / (kappa_n + w)).
    #[inline]
    fn gain_of_quad(&self, head: f64, w: f64, q: f64) -> f64 {
        let k = self.kappa_n;
        head - ((self.nu_n + w) / 2.0) * (k * w * q / (k + w)).ln_1p()
    }

    /// The log probability (up to the normaliser) of a point x of weight w
    /// joining this cluster: the Chinese-restaurant term ln Gamma(W_k + w) -
    /// ln Gamma(W_k) plus [`log_marginal_gain`](Self::log_marginal_gain), with
    /// the same operations in the same order (so the same bits). For integer
    /// weights 2..=9 the terms without x are cached until the cluster changes.
    #[inline]
    pub fn log_join(&mut self, x: &[f64], w: f64, diff: &mut [f64], work: &mut [f64]) -> f64 {
        let Some(slot) = weight_slot(w) else {
            return self.crp_join_of(w) + self.log_marginal_gain(x, w, diff, work);
        };
        if self.join[slot].0.is_nan() {
            self.join[slot] = (self.crp_join_of(w), self.gain_head(w));
        }
        let (crp, head) = self.join[slot];
        let q = self.quad(x, diff, work);
        crp + self.gain_of_quad(head, w, q)
    }

    /// ln Gamma(W_k + w) - ln Gamma(W_k), the weighted Chinese-restaurant term of
    /// joining, for any w (also w = 1, where it equals ln W_k up to rounding).
    fn crp_join_of(&self, w: f64) -> f64 {
        ln_gamma(self.weight + w) - self.ln_gamma_weight()
    }

    /// ln Gamma(W_k), for the Chinese-restaurant term of a non-unit weight
    /// (computed on demand: the unit-weight path needs only ln W_k).
    pub fn ln_gamma_weight(&self) -> f64 {
        if self.weight > 0.0 {
            ln_gamma(self.weight)
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::niw::fixtures::{cluster_of, prior2, pts};
    use crate::niw::{ClusterCache, WeightedStats};
    use crate::special::ln_gamma;
    use approx::assert_relative_eq;

    #[test]
    fn cached_predictive_gain_and_marginal_are_the_ratio_of_marginals() {
        // ln m(X u y) - ln m(X) = ln p(y | X) for the cached cluster, for weight 1
        // and for a real weight, and its ln m(X) is the prior's.
        let p = prior2();
        let x = pts();
        let sx = WeightedStats::from_points(&x[..8], 2, None);
        let rhs = p.posterior(&sx).log_predictive(&x[8..10]).unwrap();
        let c = cluster_of(&p, &[1.0; 4]);
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        assert_relative_eq!(
            c.log_predictive(&x[8..10], &mut a, &mut b),
            rhs,
            epsilon = 1e-11
        );
        let mut sxw = sx.clone();
        sxw.observe(&x[8..10], 2.7);
        let lhs_w =
            p.log_marginal_likelihood(&sxw).unwrap() - p.log_marginal_likelihood(&sx).unwrap();
        assert_relative_eq!(
            c.log_marginal_gain(&x[8..10], 2.7, &mut a, &mut b),
            lhs_w,
            epsilon = 1e-10
        );
        assert_relative_eq!(
            c.log_marginal(&p),
            p.log_marginal_likelihood(&sx).unwrap(),
            epsilon = 1e-11
        );
    }

    #[test]
    fn cached_join_terms_give_the_same_bits_and_follow_changes() {
        // log_join must be exactly the sum it replaces, for cached (integer 2..=9)
        // and uncached weights, and its cache must be dropped when the cluster
        // changes (a stale constant would be off by the new point's terms).
        let p = prior2();
        let x = pts();
        let mut c = ClusterCache::empty(&p);
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        let direct = |c: &ClusterCache, y: &[f64], w: f64, a: &mut [f64], b: &mut [f64]| {
            ln_gamma(c.weight + w) - c.ln_gamma_weight() + c.log_marginal_gain(y, w, a, b)
        };
        for i in 0..4 {
            for w in [2.0, 3.0, 2.5, 9.0, 10.0, 17.0] {
                for y in [&x[8..10], &x[0..2]] {
                    let want = direct(&c, y, w, &mut a, &mut b);
                    let got = c.log_join(y, w, &mut a, &mut b);
                    assert_eq!(got.to_bits(), want.to_bits(), "point {i}, w {w}");
                    // The second call reads the cache.
                    let again = c.log_join(y, w, &mut a, &mut b);
                    assert_eq!(again.to_bits(), want.to_bits(), "point {i}, w {w}");
                }
            }
            c.add(&x[i * 2..i * 2 + 2], 3.0, &mut a, &mut b);
        }
        c.remove(&x[0..2], 3.0, &p, &mut a, &mut b);
        let want = direct(&c, &x[8..10], 2.0, &mut a, &mut b);
        assert_eq!(
            c.log_join(&x[8..10], 2.0, &mut a, &mut b).to_bits(),
            want.to_bits()
        );
    }
}
