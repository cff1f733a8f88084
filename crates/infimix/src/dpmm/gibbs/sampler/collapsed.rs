//! The collapsed sampler's label draws (Neal 2000, algorithm 3; the conditional
//! of the [`gibbs`](crate::dpmm::gibbs) docs): a point's own cluster through its
//! leave-one-out term, the other clusters' terms exactly, or for a unit-weight
//! point lazily, as upper bounds where they cannot change the draw.

use super::{GibbsSampler, log_join_full};
use crate::dpmm::categorical::{LazyCategorical, Term};
use crate::dpmm::gibbs::params::Weighting;
use crate::niw::LAZY_INVERSE_FROM_D;
use rand::Rng;
use std::convert::Infallible;

impl GibbsSampler {
    /// The collapsed sampler's labels: every active point reseated in turn.
    ///
    /// From d = [`LAZY_INVERSE_FROM_D`] on, the occupied clusters' inverse
    /// factors are brought up to date before each point (only the clusters the
    /// last move changed need it): every point queries every cluster, so the
    /// product with the inverse pays for its refresh here (see
    /// [`LAZY_INVERSE_FROM_D`]). Below it they are always up to date.
    pub(super) fn sweep_collapsed<R: Rng + ?Sized>(&mut self, rng: &mut R) {
        let ln_alpha = self.alpha.ln();
        let lazy = self.d >= LAZY_INVERSE_FROM_D;
        for idx in 0..self.active_points.len() {
            if lazy {
                for &k in &self.occupied {
                    self.slots[k].refresh_inverse();
                }
            }
            let i = self.active_points[idx];
            self.reseat_collapsed(i, ln_alpha, rng);
        }
    }

    /// The collapsed conditional's term of point i (label weight w) joining slot
    /// k: the Chinese-restaurant term plus ln m(X_k + x_i) - ln m(X_k).
    fn log_join_term(&mut self, k: usize, i: usize, w: f64) -> f64 {
        let x = &self.data[i * self.d..(i + 1) * self.d];
        match self.params.weighting {
            Weighting::Full => {
                log_join_full(&mut self.slots[k], x, w, &mut self.diff, &mut self.work)
            }
            Weighting::StatisticsOnly => {
                self.ln_crp_join(k, w)
                    + self.slots[k].log_marginal_gain(x, w, &mut self.diff, &mut self.work)
            }
        }
    }

    /// Seats point i (not currently in any cluster) in the slot drawn from the
    /// collapsed conditional; opens a new slot for a new table.
    pub(super) fn seat_collapsed<R: Rng + ?Sized>(&mut self, i: usize, rng: &mut R) {
        let w = self.label_weight(i);
        let new_lp = self.alpha.ln() + self.new_table[i];
        let Ok(to) = self.draw_slot(new_lp, rng, |s, k| {
            Ok::<_, Infallible>(s.log_join_term(k, i, w))
        });
        let k = to.unwrap_or_else(|| self.open_slot());
        self.add_point(i, k);
    }

    /// One collapsed Gibbs step for point i (in a cluster): draws its label from
    /// the conditional of the [`gibbs`](crate::dpmm::gibbs) docs given every
    /// other label; `ln_alpha` is ln alpha.
    ///
    /// The point's own cluster without it enters through
    /// [`ClusterCache::log_marginal_loss`] (the same number as removing it and
    /// calling `log_marginal_gain`, computed from the current factor), so a point
    /// that stays where it is (most of them, once the chain has mixed) costs no
    /// rank-one downdate and update; only a move changes the two caches. For a
    /// point of weight 1 the other clusters' terms that are provably negligible
    /// against the own cluster's or the new table's enter the draw as upper bounds
    /// ([`ClusterCache::log_join_unit_upper`], no logarithm), and
    /// [`LazyCategorical`] computes only those that can still change it: the
    /// draw is bit-for-bit that of the full computation. Singletons (and the rare
    /// case the leave-one-out formula is not available) take the plain remove,
    /// draw, add path.
    ///
    /// [`ClusterCache::log_marginal_loss`]: crate::niw::ClusterCache::log_marginal_loss
    /// [`ClusterCache::log_join_unit_upper`]: crate::niw::ClusterCache::log_join_unit_upper
    fn reseat_collapsed<R: Rng + ?Sized>(&mut self, i: usize, ln_alpha: f64, rng: &mut R) {
        let w = self.label_weight(i);
        let Some(own_lp) = self.own_term(i, w) else {
            self.reseat_fresh(i, rng);
            return;
        };
        let new_lp = ln_alpha + self.new_table[i];
        let to = if w == 1.0 {
            self.draw_lazy(i, own_lp, new_lp, rng)
        } else {
            self.draw_exact(i, w, own_lp, new_lp, rng)
        };
        self.settle(i, to);
    }

    /// The log term of point i (label weight w) staying in its own cluster: the
    /// Chinese-restaurant term of rejoining, ln Gamma(W_k) - ln Gamma(W_k - w),
    /// plus [`ClusterCache::log_marginal_loss`]; `None` when that is not
    /// available (a singleton, or rounding).
    ///
    /// [`ClusterCache::log_marginal_loss`]: crate::niw::ClusterCache::log_marginal_loss
    fn own_term(&mut self, i: usize, w: f64) -> Option<f64> {
        let x = &self.data[i * self.d..(i + 1) * self.d];
        let own = &mut self.slots[self.labels[i]];
        let own_gain = own.log_marginal_loss(x, w, &mut self.diff, &mut self.work)?;
        let own_crp = if w == 1.0 {
            own.ln_weight_less_one
        } else {
            own.ln_crp_rejoin(w)
        };
        Some(own_crp + own_gain)
    }

    /// Reseats point i the plain way: removed from its cluster, drawn from the
    /// collapsed conditional, added where it was drawn.
    fn reseat_fresh<R: Rng + ?Sized>(&mut self, i: usize, rng: &mut R) {
        self.remove_point(i);
        self.seat_collapsed(i, rng);
    }

    /// The lazy draw of a unit-weight point i whose own-cluster term is `own_lp`
    /// and new-table term `new_lp`: the other clusters' terms that cannot change
    /// the draw enter as upper bounds, and [`LazyCategorical`] computes the rest
    /// only if needed. The slot drawn, or `None` for a new table.
    fn draw_lazy<R: Rng + ?Sized>(
        &mut self,
        i: usize,
        own_lp: f64,
        new_lp: f64,
        rng: &mut R,
    ) -> Option<usize> {
        let k0 = self.labels[i];
        let x = &self.data[i * self.d..(i + 1) * self.d];
        self.lazy.clear();
        let cut = LazyCategorical::cut(own_lp.max(new_lp), self.occupied.len() + 1);
        for &k in &self.occupied {
            let term = if k == k0 {
                Term::Exact(own_lp)
            } else {
                // ln W_k + ln p(x | cluster k), or a bound of it if that is negligible.
                let c = &self.slots[k];
                let q = c.quad(x, &mut self.diff, &mut self.work);
                let hi = c.log_join_unit_upper(q);
                if hi < cut {
                    Term::Bounded { hi, arg: q }
                } else {
                    Term::Exact(c.log_join_unit(q))
                }
            };
            self.lazy.push(term);
        }
        self.lazy.push(Term::Exact(new_lp));
        let (slots, occupied) = (&self.slots, &self.occupied);
        let pos = self
            .lazy
            .draw(|pos, q| slots[occupied[pos]].log_join_unit(q), rng);
        self.occupied.get(pos).copied()
    }

    /// The draw of point i (label weight w, in a cluster) from every term computed
    /// exactly: `own_lp` for its own cluster, [`log_join_term`](Self::log_join_term)
    /// for the others and `new_lp` for a new table. The slot drawn, or `None`.
    fn draw_exact<R: Rng + ?Sized>(
        &mut self,
        i: usize,
        w: f64,
        own_lp: f64,
        new_lp: f64,
        rng: &mut R,
    ) -> Option<usize> {
        let k0 = self.labels[i];
        let Ok(to) = self.draw_slot(new_lp, rng, |s, k| {
            Ok::<_, Infallible>(if k == k0 {
                own_lp
            } else {
                s.log_join_term(k, i, w)
            })
        });
        to
    }

    /// Moves point i to slot `to` (`None`: a new table) unless it is there
    /// already. Its own cluster keeps at least one point (the leave-one-out term
    /// existed), so `occupied` keeps its order and `to` its meaning.
    fn settle(&mut self, i: usize, to: Option<usize>) {
        if to == Some(self.labels[i]) {
            return;
        }
        self.remove_point(i);
        let k = to.unwrap_or_else(|| self.open_slot());
        self.add_point(i, k);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dpmm::gibbs::params::{GibbsParams, Init};
    use crate::dpmm::gibbs::sampler::SweepStats;
    use crate::niw::NiwPrior;
    use rand::SeedableRng;
    use rand::rngs::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    /// Points from k Gaussian clusters in d dimensions whose means are `spread`
    /// apart (in units of the clusters' spread).
    fn blobs(n: usize, d: usize, k: usize, spread: f64, seed: u64) -> Vec<f64> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let means: Vec<f64> = (0..k * d)
            .map(|_| spread * Distribution::<f64>::sample(&StandardNormal, &mut rng))
            .collect();
        let mut x = Vec::with_capacity(n * d);
        for i in 0..n {
            let c = i % k;
            for j in 0..d {
                let z: f64 = StandardNormal.sample(&mut rng);
                x.push(means[c * d + j] + z);
            }
        }
        x
    }

    /// A collapsed sweep whose every label is drawn from all its terms computed
    /// exactly ([`GibbsSampler::draw_exact`], also for unit weights), followed by
    /// the rest of the sweep as the sampler does it: the chain the lazy draws
    /// must reproduce bit for bit.
    fn sweep_with_exact_draws(s: &mut GibbsSampler, rng: &mut ChaCha8Rng) -> SweepStats {
        let ln_alpha = s.alpha.ln();
        for idx in 0..s.active_points.len() {
            let i = s.active_points[idx];
            let w = s.label_weight(i);
            match s.own_term(i, w) {
                Some(own_lp) => {
                    let to = s.draw_exact(i, w, own_lp, ln_alpha + s.new_table[i], rng);
                    s.settle(i, to);
                }
                None => s.reseat_fresh(i, rng),
            }
        }
        s.finish_sweep(rng).unwrap()
    }

    #[test]
    fn lazy_draws_give_the_chain_of_plain_draws() {
        // Overlapping, separated and far-apart clusters, d = 1, 2 (the inlined
        // quadratic forms) and 3: the same labels, alpha and joint density after
        // every sweep as the sampler that computes every term.
        for (d, spread, seed) in [
            (1, 3.0, 1),
            (2, 0.5, 2),
            (2, 4.0, 3),
            (2, 40.0, 4),
            (3, 6.0, 5),
        ] {
            let x = blobs(600, d, 6, spread, seed);
            let prior = NiwPrior::from_data(&x, d, None).unwrap();
            let start = || {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let s = GibbsSampler::new(
                    prior.clone(),
                    &x,
                    None,
                    GibbsParams::default(),
                    &Init::OneCluster,
                    &mut rng,
                )
                .unwrap();
                (s, rng)
            };
            let (mut lazy, mut r1) = start();
            let (mut plain, mut r2) = start();
            for sweep in 0..15 {
                let a = lazy.sweep(&mut r1).unwrap();
                let b = sweep_with_exact_draws(&mut plain, &mut r2);
                assert_eq!(
                    lazy.labels, plain.labels,
                    "d {d} spread {spread} sweep {sweep}"
                );
                assert_eq!(a.alpha.to_bits(), b.alpha.to_bits());
                assert_eq!(a.log_joint.to_bits(), b.log_joint.to_bits());
            }
        }
    }
}
