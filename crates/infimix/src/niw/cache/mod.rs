//! [`ClusterCache`]: one cluster's posterior kept ready for the Gibbs sampler,
//! with the constants of its predictive refreshed after every change.
//!
//! This file keeps the state and its changes (points joining and leaving by
//! rank-one updates, fresh factorisations) and the marginal likelihoods of the
//! cluster and of a union of two; the terms the sampler asks for each point are
//! grouped by what they serve, each in a child module that reads the state and
//! fills only its own caches:
//! `predictive` (a unit-weight point: the Student-t predictive and its upper
//! bounds), `join` (a point of any weight joining) and `rejoin` (a member leaving
//! and rejoining, the leave-one-out gain).

mod join;
mod predictive;
mod rejoin;

use super::{NiwPosterior, NiwPrior, WeightedStats};
use crate::error::Result;
use crate::linalg::log_det_from_factor;
use crate::special::{LN_PI, ln_gamma};

/// One cluster's NIW posterior kept ready for the Gibbs sampler: kappa_n, nu_n,
/// mu_n, Psi_n and its Cholesky factor, with the constants of the posterior
/// predictive, updated by rank-one changes as points join and leave.
///
/// Adding x with weight w (Murphy 2012, 4.210-4.213 applied sequentially):
/// Psi_n += (kappa_n w / (kappa_n + w)) (x - mu_n)(x - mu_n)^T,
/// mu_n = (kappa_n mu_n + w x) / (kappa_n + w), kappa_n += w, nu_n += w.
/// Removing reverses these; a downdate that loses positive definiteness
/// (rounding) triggers a refactorisation of the explicitly kept Psi_n.
#[derive(Debug, Clone)]
pub struct ClusterCache {
    d: usize,
    /// Total weight W_k.
    pub weight: f64,
    /// Number of points.
    pub count: usize,
    kappa_n: f64,
    nu_n: f64,
    mu_n: Vec<f64>,
    psi_n: Vec<f64>,
    chol: Vec<f64>,
    /// L^{-1} for Psi_n = L L^T, packed by columns (column j holds rows j..d), so that
    /// the quadratic form of the predictive is ||L^{-1} (x - mu_n)||^2 with
    /// multiplications only; refreshed with the other constants after each change.
    /// From d = [`LAZY_INVERSE_FROM_D`] on, refreshed only by
    /// [`refresh_inverse`](Self::refresh_inverse).
    inv_l: Vec<f64>,
    /// Whether `inv_l` is out of date (the factor has changed since): the
    /// predictive then solves with the factor instead.
    inv_stale: bool,
    log_det_psi_n: f64,
    /// ln Gamma((nu_n + 1) / 2), ln Gamma(nu_n / 2), ln Gamma((nu_n + 1 - d) / 2) and
    /// ln Gamma((nu_n - d) / 2) (NaN when nu_n <= d): unit-weight moves update them by
    /// ln Gamma(a + 1) = ln Gamma(a) + ln a instead of calling ln Gamma.
    lg: [f64; 4],
    /// Constant of the weight-1 predictive: everything but the quadratic term.
    pred_const: f64,
    /// kappa_n / (kappa_n + 1), the scale of the quadratic term of the predictive.
    pred_ratio: f64,
    /// (nu_n + 1) / 2, the power of the predictive.
    pred_power: f64,
    /// pred_const and ln W_k + pred_const, each raised by 1e-12 of the magnitudes
    /// (+inf when not finite): the constants of the upper bounds
    /// [`log_predictive_upper`](Self::log_predictive_upper) and
    /// [`log_join_unit_upper`](Self::log_join_unit_upper).
    pred_upper: f64,
    join_unit_upper: f64,
    /// Constant of the leave-one-out gain of a unit-weight member (see
    /// [`log_marginal_loss`](Self::log_marginal_loss)); NaN when it does not exist.
    loo_const: f64,
    /// kappa_n / (kappa_n - 1).
    loo_ratio: f64,
    /// ln W_k (the Chinese-restaurant term of a unit-weight point), kept current.
    pub ln_weight: f64,
    /// ln (W_k - 1): the Chinese-restaurant term of a unit-weight member once it
    /// has left (NaN when W_k <= 1).
    pub ln_weight_less_one: f64,
    /// For a member of integer weight w = 2, 3, ..., `JOIN_CACHE + 1` (the
    /// multiplicities of resampled particles): the terms of
    /// [`log_join`](Self::log_join) that do not depend on the point, filled on
    /// first use after each change (NaN until then), so that a sweep computes
    /// its 2 d + 2 ln Gamma once per cluster and weight instead of once per point.
    join: [(f64, f64); JOIN_CACHE],
    /// For a member of the same integer weights: the terms of its rejoining
    /// ([`ln_crp_rejoin`](Self::ln_crp_rejoin) and the parts of
    /// [`log_marginal_loss`](Self::log_marginal_loss) without the point), filled
    /// in the same way: 2 d + 2 ln Gamma and a logarithm once per cluster and
    /// weight instead of once per member.
    rejoin: [Rejoin; JOIN_CACHE],
}

/// The point-free terms of a member of integer weight w rejoining its cluster:
/// `crp` = ln Gamma(W_k) - ln Gamma(W_k - w), and, of the leave-one-out gain,
/// `head` = -(d w / 2) ln pi + ln Gamma_d(nu_n / 2) - ln Gamma_d(nu_- / 2) and
/// `dims` = (d / 2) ln(kappa_- / kappa_n) (NaN until filled).
#[derive(Debug, Clone, Copy)]
struct Rejoin {
    crp: f64,
    head: f64,
    dims: f64,
}

impl Rejoin {
    const UNSET: Rejoin = Rejoin {
        crp: f64::NAN,
        head: f64::NAN,
        dims: f64::NAN,
    };
}

/// The integer weights 2..=JOIN_CACHE + 1 whose join constants are cached.
const JOIN_CACHE: usize = 8;

/// The dimension from which a cache refreshes its L^{-1} only when asked
/// ([`ClusterCache::refresh_inverse`]), not after every change. Until then its
/// predictive's quadratic form is a forward substitution with L
/// ([`crate::linalg::forward_solve_sq_norm_lanes`], O(d^2)) instead of the product with
/// the inverse, whose refresh costs O(d^3): at d = 128 the refreshes were most
/// of a Gibbs fit's time, because every point that a restricted scan of
/// split-merge or the start seats changes a cluster, and is followed by one
/// predictive only. The sweeps ask before each point, so a cluster queried for
/// many points uses the faster product. Below this dimension the inverse is
/// refreshed after every change, as it always was, and the fits keep their bits.
pub(crate) const LAZY_INVERSE_FROM_D: usize = 32;

/// The cache slot of weight w (0 for w = 2), if w is one of the cached weights.
#[inline]
fn weight_slot(w: f64) -> Option<usize> {
    let n = w as usize;
    (w.fract() == 0.0 && (2..JOIN_CACHE + 2).contains(&n)).then(|| n - 2)
}

/// The relative slack of the upper bounds of the predictive: the computed value
/// is within a few ulps (about 1e-15 of the magnitudes of its terms) of the exact
/// one, so raising the bound by 1e-12 of them keeps it above.
const UPPER_SLACK: f64 = 1e-12;

impl ClusterCache {
    /// An empty cluster: its posterior is the prior.
    pub fn empty(prior: &NiwPrior) -> Self {
        let d = prior.dim();
        let mut c = ClusterCache {
            d,
            weight: 0.0,
            count: 0,
            kappa_n: prior.kappa_0(),
            nu_n: prior.nu_0(),
            mu_n: prior.mu_0().to_vec(),
            psi_n: prior.psi_0().to_vec(),
            chol: prior.chol_psi_0().as_slice().to_vec(),
            inv_l: vec![0.0; d * (d + 1) / 2],
            inv_stale: true,
            log_det_psi_n: prior.log_det_psi_0(),
            lg: [0.0; 4],
            pred_const: 0.0,
            pred_ratio: 0.0,
            pred_power: 0.0,
            pred_upper: f64::INFINITY,
            join_unit_upper: f64::INFINITY,
            loo_const: f64::NAN,
            loo_ratio: f64::NAN,
            ln_weight: f64::NEG_INFINITY,
            ln_weight_less_one: f64::NAN,
            join: [(f64::NAN, f64::NAN); JOIN_CACHE],
            rejoin: [Rejoin::UNSET; JOIN_CACHE],
        };
        c.recompute_gammas();
        c.refresh_constants();
        c
    }

    /// Resets to the empty cluster without reallocating.
    pub fn reset(&mut self, prior: &NiwPrior) {
        self.weight = 0.0;
        self.count = 0;
        self.kappa_n = prior.kappa_0();
        self.nu_n = prior.nu_0();
        self.mu_n.copy_from_slice(prior.mu_0());
        self.psi_n.copy_from_slice(prior.psi_0());
        self.chol.copy_from_slice(prior.chol_psi_0().as_slice());
        self.log_det_psi_n = prior.log_det_psi_0();
        self.recompute_gammas();
        self.refresh_constants();
    }

    /// Sets the cluster from sufficient statistics (a fresh factorisation).
    pub fn set_from_stats(
        &mut self,
        prior: &NiwPrior,
        stats: &WeightedStats,
        count: usize,
    ) -> Result<()> {
        // Murphy 2012, 4.210-4.213, written into the existing buffers (no allocation).
        self.weight = stats.weight();
        self.count = count;
        (self.kappa_n, self.nu_n) = prior.posterior_into(stats, &mut self.mu_n, &mut self.psi_n);
        self.recompute_gammas();
        self.refactorise()?;
        Ok(())
    }

    fn refactorise(&mut self) -> Result<()> {
        self.chol.copy_from_slice(&self.psi_n);
        crate::linalg::cholesky_in_place(&mut self.chol, self.d)?;
        self.log_det_psi_n = log_det_from_factor(&self.chol, self.d);
        self.refresh_constants();
        Ok(())
    }

    /// Recomputes the four ln Gamma values of `lg` from nu_n.
    fn recompute_gammas(&mut self) {
        let (nu, d) = (self.nu_n, self.d as f64);
        let lo_prev = if nu > d {
            ln_gamma((nu - d) / 2.0)
        } else {
            f64::NAN
        };
        self.lg = [
            ln_gamma((nu + 1.0) / 2.0),
            ln_gamma(nu / 2.0),
            ln_gamma((nu + 1.0 - d) / 2.0),
            lo_prev,
        ];
    }

    /// Moves `lg` from nu_n to nu_n + w (w = +1 or -1 by recurrence, otherwise
    /// recomputed); call before nu_n changes.
    fn step_gammas(&mut self, w: f64) {
        let (nu, d) = (self.nu_n, self.d as f64);
        let [hi, hi_prev, lo, lo_prev] = self.lg;
        if w == 1.0 && lo_prev.is_finite() {
            // Gamma((nu + 2) / 2) = Gamma(nu / 2) nu / 2, likewise for nu - d.
            self.lg = [
                hi_prev + (nu / 2.0).ln(),
                hi,
                lo_prev + ((nu - d) / 2.0).ln(),
                lo,
            ];
        } else if w == -1.0 && nu - 1.0 > d {
            self.lg = [
                hi_prev,
                hi - ((nu - 1.0) / 2.0).ln(),
                lo_prev,
                lo - ((nu - 1.0 - d) / 2.0).ln(),
            ];
        } else {
            self.nu_n += w;
            self.recompute_gammas();
            self.nu_n -= w;
        }
    }

    /// Brings L^{-1} up to date if the factor has changed since it was last
    /// inverted (a no-op below [`LAZY_INVERSE_FROM_D`], where every change does).
    #[inline]
    pub(crate) fn refresh_inverse(&mut self) {
        if self.inv_stale {
            crate::linalg::invert_lower_packed(&self.chol, self.d, &mut self.inv_l);
            self.inv_stale = false;
        }
    }

    fn refresh_constants(&mut self) {
        self.join = [(f64::NAN, f64::NAN); JOIN_CACHE];
        self.rejoin = [Rejoin::UNSET; JOIN_CACHE];
        self.inv_stale = true;
        if self.d < LAZY_INVERSE_FROM_D {
            self.refresh_inverse();
        }
        let d = self.d as f64;
        let k = self.kappa_n;
        self.pred_const = self.lg[0]
            - self.lg[2]
            - (d / 2.0) * LN_PI
            - (d / 2.0) * (1.0 / k).ln_1p()
            - 0.5 * self.log_det_psi_n;
        self.pred_ratio = k / (k + 1.0);
        self.pred_power = 0.5 * (self.nu_n + 1.0);
        self.ln_weight = self.weight.ln();
        let raised = |c: f64, magnitude: f64| {
            if c.is_finite() {
                c + UPPER_SLACK * magnitude
            } else {
                f64::INFINITY
            }
        };
        self.pred_upper = raised(self.pred_const, self.pred_const.abs());
        self.join_unit_upper = raised(
            self.ln_weight + self.pred_const,
            self.ln_weight.abs() + self.pred_const.abs(),
        );
        // Leave-one-out constants (see `log_marginal_loss`): they need a member to
        // leave (W_k > 1, kappa_n > 1) and ln Gamma((nu_n - d) / 2) (nu_n > d).
        if self.count >= 2 && self.weight > 1.0 && k > 1.0 && self.lg[3].is_finite() {
            self.loo_ratio = k / (k - 1.0);
            self.loo_const = self.lg[1]
                - self.lg[3]
                - (d / 2.0) * LN_PI
                - (d / 2.0) * self.loo_ratio.ln()
                - 0.5 * self.log_det_psi_n;
            self.ln_weight_less_one = (self.weight - 1.0).ln();
        } else {
            self.loo_ratio = f64::NAN;
            self.loo_const = f64::NAN;
            self.ln_weight_less_one = f64::NAN;
        }
    }

    /// kappa_n.
    pub fn kappa_n(&self) -> f64 {
        self.kappa_n
    }
    /// nu_n.
    pub fn nu_n(&self) -> f64 {
        self.nu_n
    }
    /// mu_n.
    pub fn mu_n(&self) -> &[f64] {
        &self.mu_n
    }
    /// Psi_n (row-major).
    pub fn psi_n(&self) -> &[f64] {
        &self.psi_n
    }
    /// The Cholesky factor of Psi_n (row-major lower triangle).
    pub fn chol_psi_n(&self) -> &[f64] {
        &self.chol
    }
    /// ln |Psi_n|.
    pub fn log_det_psi_n(&self) -> f64 {
        self.log_det_psi_n
    }

    /// The posterior as a plain struct.
    pub fn posterior(&self) -> NiwPosterior {
        NiwPosterior {
            d: self.d,
            mu_n: self.mu_n.clone(),
            kappa_n: self.kappa_n,
            psi_n: self.psi_n.clone(),
            nu_n: self.nu_n,
        }
    }

    /// ln m(X_k) of the cluster's points.
    pub fn log_marginal(&self, prior: &NiwPrior) -> f64 {
        prior.log_marginal_from_posterior(self.weight, self.kappa_n, self.nu_n, self.log_det_psi_n)
    }

    /// ln m(X_k u X_l), the log marginal likelihood of the union of this cluster's
    /// points and `other`'s, from the two posteriors alone (no pass over the points).
    /// With delta = mu_n - mu_0 (Murphy 2012, 4.212 written around mu_0,
    /// Psi_n = Psi_0 + sum_i w_i (x_i - mu_0)(x_i - mu_0)^T - kappa_n delta delta^T):
    ///
    /// ```text
    /// kappa_u = kappa_k + kappa_l - kappa_0,   kappa_u delta_u = kappa_k delta_k + kappa_l delta_l,
    /// Psi_u = Psi_k + Psi_l - Psi_0 + kappa_k delta_k delta_k^T + kappa_l delta_l delta_l^T
    ///         - kappa_u delta_u delta_u^T,
    /// ```
    ///
    /// and nu_u = nu_0 + W_k + W_l. `psi_work` is scratch of length d^2. `None` when
    /// rounding makes Psi_u numerically indefinite.
    pub fn log_marginal_of_union(
        &self,
        other: &ClusterCache,
        prior: &NiwPrior,
        psi_work: &mut [f64],
    ) -> Option<f64> {
        let d = self.d;
        let (mu_0, psi_0, kappa_0) = (prior.mu_0(), prior.psi_0(), prior.kappa_0());
        let (ka, kb) = (self.kappa_n, other.kappa_n);
        let kappa_u = ka + kb - kappa_0;
        for i in 0..d {
            let (dai, dbi) = (self.mu_n[i] - mu_0[i], other.mu_n[i] - mu_0[i]);
            let dui = (ka * dai + kb * dbi) / kappa_u;
            for j in 0..=i {
                let (daj, dbj) = (self.mu_n[j] - mu_0[j], other.mu_n[j] - mu_0[j]);
                let duj = (ka * daj + kb * dbj) / kappa_u;
                psi_work[i * d + j] = self.psi_n[i * d + j] + other.psi_n[i * d + j]
                    - psi_0[i * d + j]
                    + ka * dai * daj
                    + kb * dbi * dbj
                    - kappa_u * dui * duj;
                psi_work[j * d + i] = psi_work[i * d + j];
            }
        }
        crate::linalg::cholesky_in_place(psi_work, d).ok()?;
        let w = self.weight + other.weight;
        Some(prior.log_marginal_from_posterior(
            w,
            kappa_u,
            prior.nu_0() + w,
            log_det_from_factor(psi_work, d),
        ))
    }

    /// Adds x with weight w; `diff` and `work` are scratch of length d.
    pub fn add(&mut self, x: &[f64], w: f64, diff: &mut [f64], work: &mut [f64]) {
        self.count += 1;
        if w == 0.0 {
            return;
        }
        let d = self.d;
        let k = self.kappa_n;
        let c = k * w / (k + w);
        for j in 0..d {
            diff[j] = x[j] - self.mu_n[j];
        }
        for i in 0..d {
            for j in 0..d {
                self.psi_n[i * d + j] += c * diff[i] * diff[j];
            }
        }
        work.copy_from_slice(diff);
        let ok = crate::linalg::rank_one_update_in_place(&mut self.chol, d, work, c);
        for j in 0..d {
            self.mu_n[j] = (k * self.mu_n[j] + w * x[j]) / (k + w);
        }
        self.kappa_n += w;
        self.step_gammas(w);
        self.nu_n += w;
        self.weight += w;
        self.after_change(ok);
    }

    /// Removes x with weight w (the inverse of [`add`](Self::add)).
    pub fn remove(
        &mut self,
        x: &[f64],
        w: f64,
        prior: &NiwPrior,
        diff: &mut [f64],
        work: &mut [f64],
    ) {
        self.count -= 1;
        if self.count == 0 {
            self.reset(prior);
            return;
        }
        if w == 0.0 {
            return;
        }
        let d = self.d;
        let k = self.kappa_n;
        let k_new = k - w;
        for j in 0..d {
            self.mu_n[j] = (k * self.mu_n[j] - w * x[j]) / k_new;
        }
        let c = k_new * w / k;
        for j in 0..d {
            diff[j] = x[j] - self.mu_n[j];
        }
        for i in 0..d {
            for j in 0..d {
                self.psi_n[i * d + j] -= c * diff[i] * diff[j];
            }
        }
        work.copy_from_slice(diff);
        let ok = crate::linalg::rank_one_update_in_place(&mut self.chol, d, work, -c);
        self.kappa_n = k_new;
        self.step_gammas(-w);
        self.nu_n -= w;
        self.weight -= w;
        self.after_change(ok);
    }

    fn after_change(&mut self, rank_one_ok: bool) {
        if !rank_one_ok || self.refactorise_needed() {
            // Rounding has made the downdated factor indefinite: refactorise the
            // explicitly kept Psi_n; if even that fails, restore definiteness by
            // symmetrising and adding a tiny ridge.
            if self.refactorise().is_err() {
                let d = self.d;
                let scale = (0..d)
                    .map(|i| self.psi_n[i * d + i].abs())
                    .fold(0.0, f64::max)
                    .max(1e-300);
                for i in 0..d {
                    self.psi_n[i * d + i] += 1e-12 * scale;
                }
                if self.refactorise().is_err() {
                    self.chol.iter_mut().for_each(|v| *v = 0.0);
                    for i in 0..d {
                        self.chol[i * d + i] = scale.sqrt();
                    }
                    self.log_det_psi_n = log_det_from_factor(&self.chol, d);
                    self.refresh_constants();
                }
            }
        } else {
            // 2 ln prod L_ii: one logarithm instead of d (the product of d diagonal
            // entries stays in range unless the factor is extreme; then sum logs).
            let prod: f64 = (0..self.d).map(|i| self.chol[i * self.d + i]).product();
            self.log_det_psi_n = if prod.is_normal() {
                2.0 * prod.ln()
            } else {
                log_det_from_factor(&self.chol, self.d)
            };
            self.refresh_constants();
        }
    }

    #[inline]
    fn refactorise_needed(&self) -> bool {
        (0..self.d)
            .any(|i| !(self.chol[i * self.d + i] > 0.0) || !self.chol[i * self.d + i].is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::Cholesky;
    use crate::niw::fixtures::{cluster_of, prior2, pts};
    use approx::assert_relative_eq;

    #[test]
    fn cluster_add_remove_matches_fresh_posterior() {
        let p = prior2();
        let x = pts();
        let w = [1.0, 0.3, 2.0, 1.0, 0.8];
        let mut c = cluster_of(&p, &w);
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        c.remove(&x[2..4], 0.3, &p, &mut a, &mut b);
        let keep = [0usize, 2, 3, 4];
        let mut s = WeightedStats::new(2);
        for &i in &keep {
            s.observe(&x[i * 2..i * 2 + 2], w[i]);
        }
        let post = p.posterior(&s);
        assert_relative_eq!(c.kappa_n(), post.kappa_n, epsilon = 1e-12);
        for j in 0..4 {
            assert_relative_eq!(c.psi_n()[j], post.psi_n[j], epsilon = 1e-10);
        }
        let fresh = Cholesky::new(&post.psi_n, 2).unwrap();
        for j in 0..4 {
            assert_relative_eq!(c.chol_psi_n()[j], fresh.as_slice()[j], epsilon = 1e-10);
        }
        assert_relative_eq!(
            c.log_marginal(&p),
            p.log_marginal_likelihood(&s).unwrap(),
            epsilon = 1e-10
        );
        // Removing everything returns to the prior exactly.
        for &i in &keep {
            c.remove(&x[i * 2..i * 2 + 2], w[i], &p, &mut a, &mut b);
        }
        assert_eq!(c.count, 0);
        assert_eq!(c.psi_n(), p.psi_0());
    }

    #[test]
    fn union_marginal_from_posteriors_matches_the_pooled_points() {
        let p = prior2();
        let x = pts();
        let w = [1.0, 0.3, 2.0, 1.0, 0.8];
        let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
        let (mut ca, mut cb) = (ClusterCache::empty(&p), ClusterCache::empty(&p));
        let mut pooled = WeightedStats::new(2);
        for i in 0..5 {
            let xi = &x[i * 2..i * 2 + 2];
            if i < 2 {
                ca.add(xi, w[i], &mut a, &mut b);
            } else {
                cb.add(xi, w[i], &mut a, &mut b);
            }
            pooled.observe(xi, w[i]);
        }
        let mut work = [0.0; 4];
        let union = ca.log_marginal_of_union(&cb, &p, &mut work).unwrap();
        assert_relative_eq!(
            union,
            p.log_marginal_likelihood(&pooled).unwrap(),
            epsilon = 1e-10
        );
    }
}
