//! The Gibbs sampler's state machine, [`GibbsSampler`]: data, weights, labels and
//! the per-cluster caches, the collapsed and uncollapsed label draws, and the
//! sweep. The split-merge moves are its child module `split_merge`.

mod split_merge;

pub use split_merge::SplitMergeStats;

use split_merge::SplitMerge;

use super::params::{GibbsParams, Init, Variant, Weighting};
use crate::dist::mvnormal::MvNormal;
use crate::dpmm::categorical::{LazyCategorical, Term, sample_log_categorical};
use crate::dpmm::checked_weights;
use crate::dpmm::mixture::Mixture;
use crate::error::{Error, Result};
use crate::niw::{ClusterCache, NiwPrior};
use crate::special::ln_gamma;
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};
use std::convert::Infallible;

/// What one sweep did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepStats {
    /// Sweep number, from 1.
    pub sweep: usize,
    /// Occupied clusters after the sweep.
    pub clusters: usize,
    /// alpha after the sweep's update.
    pub alpha: f64,
    /// ln p(z | alpha) + sum_k ln m(X_k) of the collapsed model (both variants).
    pub log_joint: f64,
    /// Split-merge proposals and acceptances.
    pub split_merge: SplitMergeStats,
}

/// The Gibbs sampler's state: data, weights, labels and per-cluster caches.
/// A state machine: each [`sweep`](Self::sweep) is one `&mut self` step.
#[derive(Debug, Clone)]
pub struct GibbsSampler {
    prior: NiwPrior,
    params: GibbsParams,
    d: usize,
    n: usize,
    data: Vec<f64>,
    weights: Vec<f64>,
    /// Points that take part in sampling (weight > 0).
    active_points: Vec<usize>,
    /// Cluster slot of each point; `NONE` for zero-weight points.
    labels: Vec<usize>,
    slots: Vec<ClusterCache>,
    /// Slots in use, in a deterministic order.
    occupied: Vec<usize>,
    free: Vec<usize>,
    /// Per point: ln Gamma(w_i) + ln m(x_i), the new-table term without ln alpha.
    new_table: Vec<f64>,
    alpha: f64,
    /// Component parameters theta_k of the uncollapsed sampler, per slot.
    theta: Vec<Option<MvNormal>>,
    sweeps_done: usize,
    // Scratch.
    logp: Vec<f64>,
    lazy: LazyCategorical,
    diff: Vec<f64>,
    work: Vec<f64>,
    /// The split-merge moves' scratch, kept between proposals.
    moves: SplitMerge,
}

const NONE: usize = usize::MAX;

/// Sweeps of the collapsed sampler between rebuilds of the cluster caches from
/// their points.
const REFRESH_EVERY: usize = 10;

impl GibbsSampler {
    /// A sampler for the points `data` (flat, n x d, point i at `data[i*d..(i+1)*d]`),
    /// optional weights (>= 0, finite, not all zero) and a starting partition.
    pub fn new<R: Rng + ?Sized>(
        prior: NiwPrior,
        data: &[f64],
        weights: Option<&[f64]>,
        params: GibbsParams,
        init: &Init,
        rng: &mut R,
    ) -> Result<Self> {
        params.validate()?;
        let d = prior.dim();
        let (n, weights) = checked_weights(data, d, weights)?;
        let active_points: Vec<usize> = (0..n).filter(|&i| weights[i] > 0.0).collect();
        let empty = ClusterCache::empty(&prior);
        let mut diff = vec![0.0; d];
        let mut work = vec![0.0; d];
        let mut new_table = vec![f64::NEG_INFINITY; n];
        for &i in &active_points {
            let w = eff_weight(params.weighting, weights[i]);
            let ln_gamma_w = if w == 1.0 { 0.0 } else { ln_gamma(w) };
            new_table[i] = ln_gamma_w
                + empty.log_marginal_gain(&data[i * d..(i + 1) * d], w, &mut diff, &mut work);
        }
        let mut s = GibbsSampler {
            alpha: params.concentration.initial(),
            prior,
            params,
            d,
            n,
            data: data.to_vec(),
            weights,
            active_points,
            labels: vec![NONE; n],
            slots: Vec::new(),
            occupied: Vec::new(),
            free: Vec::new(),
            new_table,
            theta: Vec::new(),
            sweeps_done: 0,
            logp: Vec::new(),
            lazy: LazyCategorical::default(),
            diff,
            work,
            moves: SplitMerge::default(),
        };
        s.initialise(init, rng)?;
        Ok(s)
    }

    fn initialise<R: Rng + ?Sized>(&mut self, init: &Init, rng: &mut R) -> Result<()> {
        match init {
            Init::OneCluster => {
                let k = self.open_slot();
                for idx in 0..self.active_points.len() {
                    let i = self.active_points[idx];
                    self.add_point(i, k);
                }
            }
            Init::Labels(given) => {
                if given.len() != self.n {
                    return Err(Error::input(format!(
                        "the starting partition has {} labels for {} points; give one label per point",
                        given.len(),
                        self.n
                    )));
                }
                let mut map = std::collections::BTreeMap::new();
                for idx in 0..self.active_points.len() {
                    let i = self.active_points[idx];
                    let k = match map.get(&given[i]) {
                        Some(&k) => k,
                        None => {
                            let k = self.open_slot();
                            map.insert(given[i], k);
                            k
                        }
                    };
                    self.add_point(i, k);
                }
            }
            Init::Sequential => self.seat_remaining(rng),
            &Init::Subsample { points, sweeps } => {
                if points < 2 {
                    return Err(Error::param(format!(
                        "the subsample of Init::Subsample has {points} points; give at least 2"
                    )));
                }
                let na = self.active_points.len();
                if points < na {
                    self.seat_subsample(points, sweeps, rng)?;
                }
                self.seat_remaining(rng);
            }
        }
        if self.params.variant == Variant::Uncollapsed {
            self.sample_thetas(rng)?;
        }
        Ok(())
    }

    /// Seats every unseated active point in turn by the collapsed conditional
    /// given the points seated so far (one sequential pass of the restaurant).
    fn seat_remaining<R: Rng + ?Sized>(&mut self, rng: &mut R) {
        for idx in 0..self.active_points.len() {
            let i = self.active_points[idx];
            if self.labels[i] == NONE {
                let k = self.draw_label_collapsed(i, rng);
                self.add_point(i, k);
            }
        }
    }

    /// [`Init::Subsample`]'s burn-in: `points` active points drawn uniformly
    /// without replacement (partial Fisher-Yates), a sampler with the same prior
    /// and settings on them alone, `sweeps` sweeps, and its partition copied here.
    /// alpha stays the starting one: the subsample chain's is calibrated to its
    /// fewer points (larger for the same number of clusters) and would open
    /// needless tables when the other points are seated.
    fn seat_subsample<R: Rng + ?Sized>(
        &mut self,
        points: usize,
        sweeps: usize,
        rng: &mut R,
    ) -> Result<()> {
        let (d, na) = (self.d, self.active_points.len());
        let mut order: Vec<usize> = (0..na).collect();
        for r in 0..points {
            let pick = rng.random_range(r..na);
            order.swap(r, pick);
        }
        let mut chosen: Vec<usize> = order[..points]
            .iter()
            .map(|&r| self.active_points[r])
            .collect();
        chosen.sort_unstable();
        let mut sub_data = Vec::with_capacity(points * d);
        let mut sub_weights = Vec::with_capacity(points);
        for &i in &chosen {
            sub_data.extend_from_slice(&self.data[i * d..(i + 1) * d]);
            sub_weights.push(self.weights[i]);
        }
        let mut sub = GibbsSampler::new(
            self.prior.clone(),
            &sub_data,
            Some(&sub_weights),
            self.params.clone(),
            &Init::Sequential,
            rng,
        )?;
        for _ in 0..sweeps {
            sub.sweep(rng)?;
        }
        let mut slot_of = vec![NONE; sub.slots.len()];
        for (r, &i) in chosen.iter().enumerate() {
            let l = sub.labels[r];
            if slot_of[l] == NONE {
                slot_of[l] = self.open_slot();
            }
            self.add_point(i, slot_of[l]);
        }
        Ok(())
    }

    /// The number of points.
    pub fn n(&self) -> usize {
        self.n
    }
    /// The dimension.
    pub fn dim(&self) -> usize {
        self.d
    }
    /// The current concentration alpha.
    pub fn alpha(&self) -> f64 {
        self.alpha
    }
    /// The number of occupied clusters.
    pub fn clusters(&self) -> usize {
        self.occupied.len()
    }
    /// Sweeps done so far.
    pub fn sweeps_done(&self) -> usize {
        self.sweeps_done
    }
    /// The prior.
    pub fn prior(&self) -> &NiwPrior {
        &self.prior
    }
    /// The per-point weights.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    fn point(&self, i: usize) -> &[f64] {
        &self.data[i * self.d..(i + 1) * self.d]
    }

    /// The points that take part in sampling (weight > 0), in sweep order.
    fn active_points(&self) -> &[usize] {
        &self.active_points
    }

    /// The slot of point i (`NONE` for a point of weight 0).
    fn slot_of(&self, i: usize) -> usize {
        self.labels[i]
    }

    /// The cache of slot k.
    fn cluster(&self, k: usize) -> &ClusterCache {
        &self.slots[k]
    }

    /// The settings.
    fn params(&self) -> &GibbsParams {
        &self.params
    }

    /// The weight of point i as the labels see it.
    #[inline]
    fn label_weight(&self, i: usize) -> f64 {
        eff_weight(self.params.weighting, self.weights[i])
    }

    fn open_slot(&mut self) -> usize {
        let k = match self.free.pop() {
            Some(k) => k,
            None => {
                self.slots.push(ClusterCache::empty(&self.prior));
                self.theta.push(None);
                self.slots.len() - 1
            }
        };
        self.occupied.push(k);
        k
    }

    fn close_slot(&mut self, k: usize) {
        if let Some(pos) = self.occupied.iter().position(|&s| s == k) {
            self.occupied.remove(pos);
        }
        self.slots[k].reset(&self.prior);
        self.theta[k] = None;
        self.free.push(k);
    }

    /// Adds point i to slot k (weighted statistics always use the true weight).
    fn add_point(&mut self, i: usize, k: usize) {
        let d = self.d;
        let (x, w) = (&self.data[i * d..(i + 1) * d], self.weights[i]);
        self.slots[k].add(x, w, &mut self.diff, &mut self.work);
        self.labels[i] = k;
    }

    /// Removes point i from its slot, closing the slot if it empties.
    fn remove_point(&mut self, i: usize) {
        let d = self.d;
        let k = self.labels[i];
        let (x, w) = (&self.data[i * d..(i + 1) * d], self.weights[i]);
        self.slots[k].remove(x, w, &self.prior, &mut self.diff, &mut self.work);
        self.labels[i] = NONE;
        if self.slots[k].count == 0 {
            self.close_slot(k);
        }
    }

    /// Splits slot `from` in two: the points `moved` go to a new slot, whose cache
    /// is swapped with `moved_cache`, and `from`'s cache is swapped with
    /// `kept_cache` (the caller's caches of the two parts; it gets back buffers of
    /// the right size). Returns the new slot.
    fn split_slot(
        &mut self,
        from: usize,
        moved: impl IntoIterator<Item = usize>,
        moved_cache: &mut ClusterCache,
        kept_cache: &mut ClusterCache,
    ) -> usize {
        let new = self.open_slot();
        for k in moved {
            self.labels[k] = new;
        }
        std::mem::swap(&mut self.slots[new], moved_cache);
        std::mem::swap(&mut self.slots[from], kept_cache);
        new
    }

    /// Merges slot `from` into slot `into`: the points `moved` (every point of
    /// `from`) join `into`'s cache in the order given, then `from` is closed.
    fn absorb_slot(&mut self, into: usize, from: usize, moved: impl IntoIterator<Item = usize>) {
        for k in moved {
            self.add_point(k, into);
        }
        self.close_slot(from);
    }

    /// ln of the weighted Chinese-restaurant term of joining slot k:
    /// ln Gamma(W_k + w) - ln Gamma(W_k) (ln W_k for w = 1).
    #[inline]
    fn ln_crp_join(&self, k: usize, w: f64) -> f64 {
        let c = &self.slots[k];
        match self.params.weighting {
            Weighting::StatisticsOnly => (c.count as f64).ln(),
            Weighting::Full => {
                if w == 1.0 {
                    c.ln_weight
                } else {
                    ln_gamma(c.weight + w) - c.ln_gamma_weight()
                }
            }
        }
    }

    /// Draws where point i goes from the log terms of joining each occupied slot
    /// (`term(self, k)`, in the order of `occupied`) and `new_lp` of a new table:
    /// the slot drawn, or `None` for a new table. Every draw from a full list of
    /// exact terms goes through here.
    fn draw_slot<R: Rng + ?Sized, E>(
        &mut self,
        new_lp: f64,
        rng: &mut R,
        mut term: impl FnMut(&mut Self, usize) -> std::result::Result<f64, E>,
    ) -> std::result::Result<Option<usize>, E> {
        self.logp.clear();
        for idx in 0..self.occupied.len() {
            let k = self.occupied[idx];
            let lp = term(self, k)?;
            self.logp.push(lp);
        }
        self.logp.push(new_lp);
        let choice = sample_log_categorical(&mut self.logp, rng);
        Ok(self.occupied.get(choice).copied())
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

    /// Draws a slot for point i (not currently in any cluster) from the collapsed
    /// conditional; opens a new slot for a new table.
    fn draw_label_collapsed<R: Rng + ?Sized>(&mut self, i: usize, rng: &mut R) -> usize {
        let w = self.label_weight(i);
        let new_lp = self.alpha.ln() + self.new_table[i];
        let Ok(to) = self.draw_slot(new_lp, rng, |s, k| {
            Ok::<_, Infallible>(s.log_join_term(k, i, w))
        });
        to.unwrap_or_else(|| self.open_slot())
    }

    /// One collapsed Gibbs step for point i (in a cluster): draws its label from
    /// the conditional of the module docs given every other label; `ln_alpha` is
    /// ln alpha.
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
        let k = self.draw_label_collapsed(i, rng);
        self.add_point(i, k);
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

    /// Draws a slot for point i from the uncollapsed conditional, given theta.
    fn draw_label_uncollapsed<R: Rng + ?Sized>(
        &mut self,
        i: usize,
        rng: &mut R,
    ) -> Result<Option<usize>> {
        let w = self.label_weight(i);
        let new_lp = self.alpha.ln() + self.new_table[i];
        self.draw_slot(new_lp, rng, |s, k| {
            let x = &s.data[i * s.d..(i + 1) * s.d];
            let lik = match &s.theta[k] {
                Some(t) => t.log_pdf_with(x, &mut s.work),
                None => {
                    return Err(Error::numerical(
                        "uncollapsed sampler lost a component's parameters",
                    ));
                }
            };
            Ok(s.ln_crp_join(k, w) + w * lik)
        })
    }

    /// One sweep: every point's label, then split-merge proposals, then (for the
    /// uncollapsed variant) every theta_k, then alpha.
    pub fn sweep<R: Rng + ?Sized>(&mut self, rng: &mut R) -> Result<SweepStats> {
        match self.params.variant {
            Variant::Collapsed => self.sweep_collapsed(rng),
            Variant::Uncollapsed => self.sweep_uncollapsed(rng)?,
        }
        self.finish_sweep(rng)
    }

    /// The collapsed sampler's labels: every active point reseated in turn.
    fn sweep_collapsed<R: Rng + ?Sized>(&mut self, rng: &mut R) {
        let ln_alpha = self.alpha.ln();
        for idx in 0..self.active_points.len() {
            let i = self.active_points[idx];
            self.reseat_collapsed(i, ln_alpha, rng);
        }
    }

    /// The uncollapsed sampler's labels (thesis Algorithm 1, step 2).
    fn sweep_uncollapsed<R: Rng + ?Sized>(&mut self, rng: &mut R) -> Result<()> {
        for idx in 0..self.active_points.len() {
            let i = self.active_points[idx];
            self.remove_point(i);
            match self.draw_label_uncollapsed(i, rng)? {
                Some(k) => self.add_point(i, k),
                None => {
                    let k = self.open_slot();
                    self.add_point(i, k);
                    // Step 2.e: theta_{K+1} from the posterior given x_i.
                    self.theta[k] = Some(self.sample_theta(k, rng)?);
                }
            }
        }
        Ok(())
    }

    /// The rest of a sweep after the labels: split-merge proposals, then (for the
    /// uncollapsed variant) every theta_k, the periodic rebuild of the caches, and
    /// alpha; returns what the sweep did.
    fn finish_sweep<R: Rng + ?Sized>(&mut self, rng: &mut R) -> Result<SweepStats> {
        let sm = if self.params.split_merge.enabled {
            self.propose_split_merge(rng)
        } else {
            SplitMergeStats::default()
        };
        if self.params.variant == Variant::Uncollapsed {
            self.sample_thetas(rng)?;
        }
        // The collapsed sampler updates the caches only when a point moves, so
        // rounding builds up slowly: a fresh factorisation every few sweeps is enough
        // (it costs O(n d^2), a tenth of a sweep at d = 2).
        if self.params.variant == Variant::Uncollapsed
            || (self.sweeps_done + 1).is_multiple_of(REFRESH_EVERY)
        {
            self.refresh_caches()?;
        }
        let total: f64 = self
            .active_points
            .iter()
            .map(|&i| self.label_weight(i))
            .sum();
        self.alpha = self
            .params
            .concentration
            .update(self.alpha, self.occupied.len(), total, rng);
        self.sweeps_done += 1;
        Ok(SweepStats {
            sweep: self.sweeps_done,
            clusters: self.occupied.len(),
            alpha: self.alpha,
            log_joint: self.log_joint(),
            split_merge: sm,
        })
    }

    /// Only the split-merge proposals of a sweep (then the caches are rebuilt and,
    /// for the uncollapsed sampler, theta redrawn); alpha is not updated. For tests
    /// of the moves on their own, and for callers that interleave moves themselves.
    pub fn split_merge_step<R: Rng + ?Sized>(&mut self, rng: &mut R) -> Result<SplitMergeStats> {
        let sm = self.propose_split_merge(rng);
        if self.params.variant == Variant::Uncollapsed {
            self.sample_thetas(rng)?;
        }
        self.refresh_caches()?;
        Ok(sm)
    }

    /// The split-merge proposals of a sweep; their scratch stays with the sampler.
    fn propose_split_merge<R: Rng + ?Sized>(&mut self, rng: &mut R) -> SplitMergeStats {
        let mut moves = std::mem::take(&mut self.moves);
        let stats = moves.propose(self, rng);
        self.moves = moves;
        stats
    }

    /// Rebuilds every cluster's cache from its points, so that rounding in the
    /// rank-one updates cannot accumulate across sweeps.
    fn refresh_caches(&mut self) -> Result<()> {
        let d = self.d;
        let mut stats: Vec<crate::niw::WeightedStats> =
            vec![crate::niw::WeightedStats::new(d); self.slots.len()];
        let mut counts = vec![0usize; self.slots.len()];
        for &i in &self.active_points {
            let k = self.labels[i];
            stats[k].observe(&self.data[i * d..(i + 1) * d], self.weights[i]);
            counts[k] += 1;
        }
        for &k in &self.occupied {
            self.slots[k].set_from_stats(&self.prior, &stats[k], counts[k])?;
        }
        Ok(())
    }

    fn sample_theta<R: Rng + ?Sized>(&self, k: usize, rng: &mut R) -> Result<MvNormal> {
        let post = self.slots[k].posterior();
        post.sample(rng)
    }

    /// Step 3 of the thesis's Algorithm 1: theta_k ~ NIW posterior of cluster k.
    fn sample_thetas<R: Rng + ?Sized>(&mut self, rng: &mut R) -> Result<()> {
        for idx in 0..self.occupied.len() {
            let k = self.occupied[idx];
            self.theta[k] = Some(self.sample_theta(k, rng)?);
        }
        Ok(())
    }

    /// ln p(z | alpha) + sum_k ln m(X_k) with
    /// ln p(z | alpha) = K ln alpha + sum_k ln Gamma(W_k) + ln Gamma(alpha) - ln Gamma(alpha + W)
    /// (exactly normalised for unit weights).
    pub fn log_joint(&self) -> f64 {
        let mut total_w = 0.0;
        let mut s = 0.0;
        for &k in &self.occupied {
            let c = &self.slots[k];
            let wk = match self.params.weighting {
                Weighting::Full => c.weight,
                Weighting::StatisticsOnly => c.count as f64,
            };
            total_w += wk;
            s += self.alpha.ln() + ln_gamma(wk) + c.log_marginal(&self.prior);
        }
        s + ln_gamma(self.alpha) - ln_gamma(self.alpha + total_w)
    }

    /// The labels of the sampled points as 0..K-1, clusters numbered by decreasing
    /// weight; points of weight 0 are labelled by the fitted mixture.
    pub fn labels(&self) -> Vec<usize> {
        let order = self.cluster_order();
        let mut map = vec![NONE; self.slots.len()];
        for (r, &k) in order.iter().enumerate() {
            map[k] = r;
        }
        let mixture = if self.active_points.len() < self.n {
            self.mixture().ok()
        } else {
            None
        };
        (0..self.n)
            .map(|i| {
                if self.labels[i] != NONE {
                    map[self.labels[i]]
                } else {
                    mixture.as_ref().map_or(0, |m| m.predict(self.point(i)))
                }
            })
            .collect()
    }

    /// Occupied slots ordered by decreasing weight (ties by slot).
    fn cluster_order(&self) -> Vec<usize> {
        let mut order = self.occupied.clone();
        order.sort_by(|&a, &b| {
            self.slots[b]
                .weight
                .partial_cmp(&self.slots[a].weight)
                .unwrap_or(std::cmp::Ordering::Equal)
                .then(a.cmp(&b))
        });
        order
    }

    /// The fitted mixture of the current state: one Gaussian per occupied cluster,
    /// weight W_k / W, mean mu_n and the posterior expected covariance (or mode when
    /// the mean does not exist), in the order of [`labels`](Self::labels).
    pub fn mixture(&self) -> Result<Mixture> {
        let order = self.cluster_order();
        let total: f64 = order.iter().map(|&k| self.slots[k].weight).sum();
        let mut weights = Vec::with_capacity(order.len());
        let mut means = Vec::with_capacity(order.len());
        let mut covs = Vec::with_capacity(order.len());
        for &k in &order {
            let post = self.slots[k].posterior();
            weights.push(self.slots[k].weight / total);
            covs.push(post.expected_covariance());
            means.push(post.mu_n);
        }
        Mixture::new(weights, means, covs)
    }
}

impl GibbsSampler {
    /// The uncollapsed sampler's current component parameters theta_k as a
    /// mixture, weighted by the clusters' label weights (counts under
    /// [`Weighting::StatisticsOnly`]), in the order of [`labels`](Self::labels).
    /// Errors for the collapsed sampler, which keeps no theta.
    pub fn sampled_mixture(&self) -> Result<Mixture> {
        if self.params.variant != Variant::Uncollapsed {
            return Err(Error::param(
                "sampled_mixture needs the uncollapsed sampler; use mixture() instead",
            ));
        }
        let order = self.cluster_order();
        let mut weights = Vec::with_capacity(order.len());
        let mut means = Vec::with_capacity(order.len());
        let mut covs = Vec::with_capacity(order.len());
        for &k in &order {
            let theta = self.theta[k].as_ref().ok_or_else(|| {
                Error::numerical("uncollapsed sampler lost a component's parameters")
            })?;
            weights.push(match self.params.weighting {
                Weighting::Full => self.slots[k].weight,
                Weighting::StatisticsOnly => self.slots[k].count as f64,
            });
            means.push(theta.mean().to_vec());
            covs.push(theta.covariance());
        }
        Mixture::new(weights, means, covs)
    }
}

/// The collapsed conditional's term of a point x of weight w joining the
/// cluster c when weights count everywhere ([`Weighting::Full`]):
/// ln W_c + ln p(x | c) for w = 1, and [`ClusterCache::log_join`]
/// (ln Gamma(W_c + w) - ln Gamma(W_c) + ln m(X_c + x) - ln m(X_c), with its
/// cached constants) otherwise. The split-merge scans use it too.
fn log_join_full(
    c: &mut ClusterCache,
    x: &[f64],
    w: f64,
    diff: &mut [f64],
    work: &mut [f64],
) -> f64 {
    if w == 1.0 {
        c.ln_weight + c.log_marginal_gain(x, w, diff, work)
    } else {
        c.log_join(x, w, diff, work)
    }
}

#[inline]
fn eff_weight(weighting: Weighting, w: f64) -> f64 {
    match weighting {
        Weighting::Full => w,
        Weighting::StatisticsOnly => 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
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
