//! A member of weight w leaving and rejoining its cluster, from the current
//! posterior alone: the leave-one-out gain of the log marginal likelihood and the
//! weighted Chinese-restaurant term of rejoining, with the point-free terms of
//! the integer weights 2..=9 cached until the cluster changes.

use super::{ClusterCache, Rejoin, weight_slot};
use crate::special::{LN_PI, ln_gamma, ln_mv_gamma};

impl ClusterCache {
    /// ln m(X_k) - ln m(X_k without (x, w)) for a member x of weight w, from the
    /// current posterior alone: the gain of x rejoining the cluster it is in, which
    /// the collapsed sampler needs for a point's own cluster, without downdating
    /// and re-updating the factor. With kappa_- = kappa_n - w, nu_- = nu_n - w, the
    /// cluster without x has mu_- = (kappa_n mu_n - w x) / kappa_-, so
    /// x - mu_- = (kappa_n / kappa_-) (x - mu_n), and
    /// Psi_n = Psi_- + c (x - mu_-)(x - mu_-)^T with c = kappa_- w / kappa_n. By the
    /// matrix determinant lemma and Sherman-Morrison, with
    /// q = (x - mu_n)^T Psi_n^{-1} (x - mu_n) and t = ln(1 - (kappa_n w / kappa_-) q),
    /// ln|Psi_-| = ln|Psi_n| + t and ln(1 + c (x - mu_-)^T Psi_-^{-1} (x - mu_-)) = -t,
    /// so that [`log_marginal_gain`](Self::log_marginal_gain) of the cluster without x
    /// is
    ///
    /// ```text
    /// -(d w / 2) ln pi + ln Gamma_d(nu_n / 2) - ln Gamma_d(nu_- / 2) - (w / 2)(ln|Psi_n| + t)
    ///   + (d / 2) ln(kappa_- / kappa_n) + (nu_n / 2) t,
    /// ```
    ///
    /// for w = 1: loo_const + ((nu_n - 1) / 2) t. `None` when x is the only member,
    /// when kappa_-, W_k - w or nu_- - d would not be positive, or when rounding
    /// makes 1 - (kappa_n w / kappa_-) q non-positive: the caller then removes x and
    /// uses [`log_marginal_gain`](Self::log_marginal_gain).
    #[inline]
    pub fn log_marginal_loss(
        &mut self,
        x: &[f64],
        w: f64,
        diff: &mut [f64],
        work: &mut [f64],
    ) -> Option<f64> {
        if w == 1.0 {
            if !self.loo_const.is_finite() {
                return None;
            }
            let q = self.quad(x, diff, work);
            let one_minus = 1.0 - self.loo_ratio * q;
            if !(one_minus > 0.0) {
                return None;
            }
            return Some(self.loo_const + 0.5 * (self.nu_n - 1.0) * one_minus.ln());
        }
        let (k, d) = (self.kappa_n, self.d as f64);
        let (k_minus, nu_minus) = (k - w, self.nu_n - w);
        if self.count < 2 || !(w > 0.0) || !(k_minus > 0.0) || !(self.weight - w > 0.0) {
            return None;
        }
        if !(nu_minus > d - 1.0) {
            return None;
        }
        let q = self.quad(x, diff, work);
        let one_minus = 1.0 - (k * w / k_minus) * q;
        if !(one_minus > 0.0) {
            return None;
        }
        let t = one_minus.ln();
        let (head, dims) = match self.rejoin_slot(w) {
            Some(r) => (r.head, r.dims),
            None => self.loss_terms(w),
        };
        Some(head - (w / 2.0) * (self.log_det_psi_n + t) + dims + (self.nu_n / 2.0) * t)
    }

    /// `head` and `dims` of [`Rejoin`] for weight w.
    fn loss_terms(&self, w: f64) -> (f64, f64) {
        let (k, d) = (self.kappa_n, self.d as f64);
        let head = -(d * w / 2.0) * LN_PI + ln_mv_gamma(self.d, self.nu_n / 2.0)
            - ln_mv_gamma(self.d, (self.nu_n - w) / 2.0);
        (head, (d / 2.0) * ((k - w) / k).ln())
    }

    /// ln Gamma(W_k) - ln Gamma(W_k - w) for w != 1.
    fn crp_rejoin_of(&self, w: f64) -> f64 {
        self.ln_gamma_weight() - ln_gamma(self.weight - w)
    }

    /// The cached rejoining terms of an integer weight 2..=`JOIN_CACHE` + 1,
    /// filled on first use; `None` for other weights.
    #[inline]
    fn rejoin_slot(&mut self, w: f64) -> Option<Rejoin> {
        let slot = weight_slot(w)?;
        if self.rejoin[slot].crp.is_nan() {
            let (head, dims) = self.loss_terms(w);
            self.rejoin[slot] = Rejoin {
                crp: self.crp_rejoin_of(w),
                head,
                dims,
            };
        }
        Some(self.rejoin[slot])
    }

    /// ln Gamma(W_k) - ln Gamma(W_k - w): the weighted Chinese-restaurant term of a
    /// member of weight w rejoining this cluster (ln(W_k - 1) for w = 1).
    #[inline]
    pub fn ln_crp_rejoin(&mut self, w: f64) -> f64 {
        if w == 1.0 && self.ln_weight_less_one.is_finite() {
            self.ln_weight_less_one
        } else if let Some(r) = self.rejoin_slot(w) {
            r.crp
        } else {
            self.crp_rejoin_of(w)
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::niw::ClusterCache;
    use crate::niw::fixtures::{add_pts, cluster_of, prior2, pts};
    use crate::special::{LN_PI, ln_gamma, ln_mv_gamma};
    use approx::assert_relative_eq;

    #[test]
    fn leave_one_out_gain_equals_remove_then_gain() {
        let p = prior2();
        let x = pts();
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        for w in [[1.0; 5], [1.0, 0.3, 2.0, 1.0, 0.8]] {
            let mut c = cluster_of(&p, &w);
            for i in 0..5 {
                let xi = &x[i * 2..i * 2 + 2];
                let loo = c.log_marginal_loss(xi, w[i], &mut a, &mut b).unwrap();
                let mut without = c.clone();
                without.remove(xi, w[i], &p, &mut a, &mut b);
                let gain = without.log_marginal_gain(xi, w[i], &mut a, &mut b);
                assert_relative_eq!(loo, gain, epsilon = 1e-10);
                assert_relative_eq!(
                    c.ln_crp_rejoin(w[i]),
                    ln_gamma(c.weight) - ln_gamma(without.weight),
                    epsilon = 1e-12
                );
            }
        }
        // A single member has no leave-one-out gain.
        let mut c = ClusterCache::empty(&p);
        c.add(&x[0..2], 1.0, &mut a, &mut b);
        assert!(c.log_marginal_loss(&x[0..2], 1.0, &mut a, &mut b).is_none());
    }

    #[test]
    fn cached_rejoin_terms_have_the_bits_of_the_formula() {
        // The leave-one-out gain and Chinese-restaurant term of a weighted member,
        // written out in the order of the formula, against the cached path (first
        // call fills the cache, second reads it), for cached and uncached weights.
        let p = prior2();
        let x = pts();
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        let d = 2.0;
        let mut c = ClusterCache::empty(&p);
        let mut checked = 0;
        for copies in 1..=12 {
            add_pts(&mut c, &[3.0; 5]);
            for (i, w) in [2.0, 3.0, 5.0, 9.0, 2.5, 10.0, 13.0]
                .into_iter()
                .enumerate()
            {
                let xi = &x[(i + copies) % 5 * 2..][..2];
                let (k, nu) = (c.kappa_n, c.nu_n);
                let q = c.quad(xi, &mut a, &mut b);
                let t = (1.0 - (k * w / (k - w)) * q).ln();
                if !t.is_finite() {
                    // Rounding or a far member: no leave-one-out gain.
                    assert!(c.log_marginal_loss(xi, w, &mut a, &mut b).is_none());
                    continue;
                }
                let loss = -(d * w / 2.0) * LN_PI + ln_mv_gamma(2, nu / 2.0)
                    - ln_mv_gamma(2, (nu - w) / 2.0)
                    - (w / 2.0) * (c.log_det_psi_n + t)
                    + (d / 2.0) * ((k - w) / k).ln()
                    + (nu / 2.0) * t;
                let crp = ln_gamma(c.weight) - ln_gamma(c.weight - w);
                for _ in 0..2 {
                    let got = c.log_marginal_loss(xi, w, &mut a, &mut b);
                    assert_eq!(got.map(f64::to_bits), Some(loss.to_bits()), "w = {w}");
                    assert_eq!(c.ln_crp_rejoin(w).to_bits(), crp.to_bits(), "w = {w}");
                }
                checked += 1;
            }
        }
        assert!(checked >= 70, "only {checked} of 84 cases had a gain");
        // A change of the cluster empties the cache.
        let before = c.ln_crp_rejoin(2.0);
        c.add(&x[..2], 1.0, &mut a, &mut b);
        assert_ne!(c.ln_crp_rejoin(2.0), before);
        assert_eq!(
            c.ln_crp_rejoin(2.0).to_bits(),
            (ln_gamma(c.weight) - ln_gamma(c.weight - 2.0)).to_bits()
        );
    }
}
