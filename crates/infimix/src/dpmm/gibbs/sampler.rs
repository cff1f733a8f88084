//! The Gibbs sampler's state machine, [`GibbsSampler`]: data, weights, labels and
//! the per-cluster caches, the operations on slots and points, the sweep, and
//! what is read off the state (the joint density, labels, the fitted mixture).
//!
//! Its parts are child modules: `init` (the starting partition), `collapsed`
//! and `uncollapsed` (the label draws of the two variants) and `split_merge`
//! (the moves, which, like `init`, go through the methods of this file).

mod collapsed;
mod init;
mod split_merge;
mod uncollapsed;

pub use split_merge::SplitMergeStats;

use split_merge::SplitMerge;

use super::params::{GibbsParams, Init, Variant, Weighting};
use crate::dist::mvnormal::MvNormal;
use crate::dpmm::categorical::{LazyCategorical, sample_log_categorical};
use crate::dpmm::mixture::Mixture;
use crate::dpmm::shift::Shift;
use crate::dpmm::{checked_weights, prepared_data};
use crate::error::Result;
use crate::niw::{BaseMeasure, ClusterCache, HyperPoint, NiwHyperprior, NiwPrior, WeightedStats};
use crate::special::ln_gamma;
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::borrow::Cow;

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
///
/// Data far from the origin are sampled in a centred frame, y_i = x_i - r, under
/// the prior moved with them (mean mu_0 - r), which is exact in exact arithmetic
/// and keeps the caches' rounding at the scale of the spread (see
/// `dpmm::shift`); [`prior`](Self::prior) and [`mixture`](Self::mixture) are in
/// the data's frame. Data near the origin (r = 0) are sampled as they are.
#[derive(Debug, Clone)]
pub struct GibbsSampler {
    /// The prior in the sampler's frame (mean mu_0 - r).
    prior: NiwPrior,
    /// The reference point r subtracted from the data.
    shift: Shift,
    params: GibbsParams,
    d: usize,
    n: usize,
    /// The points in the sampler's frame, x_i - r.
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
    /// The hyperprior and the current grid point when the prior is learned
    /// ([`crate::niw::NiwHyperprior`]); `prior` is then the prior at that point.
    hyper: Option<(NiwHyperprior, HyperPoint)>,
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
    /// The base measure is a fixed [`NiwPrior`] or a [`NiwHyperprior`], whose
    /// hyperparameters are then resampled after every sweep.
    ///
    /// Data far from the origin are centred first (the reference point of
    /// `dpmm::shift`: the data mean in every coordinate whose mean exceeds 2^20
    /// standard deviations); this changes nothing but rounding. Coordinates
    /// recorded on a lattice (ties, such as grey levels) are dequantised with
    /// noise drawn from `rng` (`niw::resolution`); continuous data are sampled
    /// as they are.
    pub fn new<R: Rng + ?Sized>(
        base: impl Into<BaseMeasure>,
        data: &[f64],
        weights: Option<&[f64]>,
        params: GibbsParams,
        init: &Init,
        rng: &mut R,
    ) -> Result<Self> {
        Self::build(base.into(), data, weights, params, init, rng, true)
    }

    /// [`new`](Self::new), with the data centred when they are far from the
    /// origin, and dequantised, only if `prepare` (the burn-in on a subsample
    /// gets points and a prior already in its parent's frame, prepared, and must
    /// stay so).
    fn build<R: Rng + ?Sized>(
        base: BaseMeasure,
        data: &[f64],
        weights: Option<&[f64]>,
        params: GibbsParams,
        init: &Init,
        rng: &mut R,
        prepare: bool,
    ) -> Result<Self> {
        params.validate()?;
        let d = base.dim();
        // At least the cluster it starts from and the two of a split proposal.
        let (n, weights) = checked_weights(data, d, weights, (data.len() / d.max(1)).min(3))?;
        let (shift, points) = if prepare {
            prepared_data(data, d, &weights, rng)?
        } else {
            (Shift::none(), Cow::Borrowed(data))
        };
        let (prior, hyper) = shift.centre_base(base)?.start()?;
        let active_points: Vec<usize> = (0..n).filter(|&i| weights[i] > 0.0).collect();
        let mut s = GibbsSampler {
            alpha: params.concentration.initial(),
            prior,
            params,
            d,
            n,
            data: points.into_owned(),
            shift,
            weights,
            active_points,
            labels: vec![NONE; n],
            slots: Vec::new(),
            occupied: Vec::new(),
            free: Vec::new(),
            new_table: vec![f64::NEG_INFINITY; n],
            hyper,
            theta: Vec::new(),
            sweeps_done: 0,
            logp: Vec::new(),
            lazy: LazyCategorical::default(),
            diff: vec![0.0; d],
            work: vec![0.0; d],
            moves: SplitMerge::default(),
        };
        s.set_new_table_terms();
        s.initialise(init, rng)?;
        Ok(s)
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
    /// The prior (when it is learned, the prior at the current hyperparameters),
    /// in the data's frame.
    pub fn prior(&self) -> Cow<'_, NiwPrior> {
        self.shift.restore_prior(&self.prior)
    }
    /// The prior in the sampler's frame (mean mu_0 - r), which the sampling uses.
    fn centred_prior(&self) -> &NiwPrior {
        &self.prior
    }
    /// The current hyperparameters (c, g, kappa_0) when the prior is learned
    /// ([`NiwHyperprior`]).
    pub fn hyperparameters(&self) -> Option<(f64, f64, f64)> {
        self.hyper.as_ref().map(|(hp, at)| hp.values(*at))
    }

    /// The new-table term of every point under the current prior:
    /// ln Gamma(w_i) + ln m(x_i).
    fn set_new_table_terms(&mut self) {
        let d = self.d;
        let empty = ClusterCache::empty(&self.prior);
        for &i in &self.active_points {
            let w = eff_weight(self.params.weighting, self.weights[i]);
            let ln_gamma_w = if w == 1.0 { 0.0 } else { ln_gamma(w) };
            self.new_table[i] = ln_gamma_w
                + empty.log_marginal_gain(
                    &self.data[i * d..(i + 1) * d],
                    w,
                    &mut self.diff,
                    &mut self.work,
                );
        }
    }
    /// The per-point weights.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// The coordinates of point i.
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

    /// The number of slots, occupied or free (slots are numbered 0..this).
    fn slot_count(&self) -> usize {
        self.slots.len()
    }

    /// The weight of point i as the labels see it.
    #[inline]
    fn label_weight(&self, i: usize) -> f64 {
        eff_weight(self.params.weighting, self.weights[i])
    }

    /// Opens an empty slot (a free one, or a new one) and returns it.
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

    /// Closes slot k: its cache back to the prior, the slot free for reuse.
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

    /// Re-splits the points of slots `a` and `b` between them: each point of
    /// `sides` goes to `a` when its flag is set, else to `b`, and the slots' caches
    /// are swapped with the caller's caches of the two new parts (it gets back
    /// buffers of the right size).
    fn reassign_pair(
        &mut self,
        a: usize,
        b: usize,
        sides: impl IntoIterator<Item = (usize, bool)>,
        cache_a: &mut ClusterCache,
        cache_b: &mut ClusterCache,
    ) {
        for (k, to_a) in sides {
            self.labels[k] = if to_a { a } else { b };
        }
        std::mem::swap(&mut self.slots[a], cache_a);
        std::mem::swap(&mut self.slots[b], cache_b);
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

    /// One sweep: every point's label, then split-merge proposals, then (for the
    /// uncollapsed variant) every theta_k, then alpha.
    pub fn sweep<R: Rng + ?Sized>(&mut self, rng: &mut R) -> Result<SweepStats> {
        match self.params.variant {
            Variant::Collapsed => self.sweep_collapsed(rng),
            Variant::Uncollapsed => self.sweep_uncollapsed(rng)?,
        }
        self.finish_sweep(rng)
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
        // The hyperparameters from p(h | z, x) (theta integrated out), then for the
        // uncollapsed sampler theta from p(theta | z, x, h): one blocked draw of
        // (h, theta) given the labels.
        let prior_changed = self.update_hyperparameters(rng)?;
        if self.params.variant == Variant::Uncollapsed {
            self.sample_thetas(rng)?;
        }
        // The collapsed sampler updates the caches only when a point moves, so
        // rounding builds up slowly: a fresh factorisation every few sweeps is enough
        // (it costs O(n d^2), a tenth of a sweep at d = 2).
        if !prior_changed
            && (self.params.variant == Variant::Uncollapsed
                || (self.sweeps_done + 1).is_multiple_of(REFRESH_EVERY))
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
        let (stats, counts) = self.slot_stats();
        self.set_caches(&stats, &counts)
    }

    /// The weighted statistics and point counts of every slot, from its points.
    fn slot_stats(&self) -> (Vec<WeightedStats>, Vec<usize>) {
        let d = self.d;
        let mut stats = vec![WeightedStats::new(d); self.slots.len()];
        let mut counts = vec![0usize; self.slots.len()];
        for &i in &self.active_points {
            let k = self.labels[i];
            stats[k].observe(&self.data[i * d..(i + 1) * d], self.weights[i]);
            counts[k] += 1;
        }
        (stats, counts)
    }

    /// Sets every occupied slot's cache from its statistics under the current prior.
    fn set_caches(&mut self, stats: &[WeightedStats], counts: &[usize]) -> Result<()> {
        for &k in &self.occupied {
            self.slots[k].set_from_stats(&self.prior, &stats[k], counts[k])?;
        }
        Ok(())
    }

    /// When the prior is learned: one Gibbs update of the hyperparameters given
    /// the partition ([`NiwHyperprior::resample`]); if they moved, every cache,
    /// free slot and new-table term is rebuilt under the new prior. Returns whether
    /// the prior changed.
    fn update_hyperparameters<R: Rng + ?Sized>(&mut self, rng: &mut R) -> Result<bool> {
        let Some((hp, at)) = self.hyper.take() else {
            return Ok(false);
        };
        let (stats, counts) = self.slot_stats();
        let clusters: Vec<WeightedStats> =
            self.occupied.iter().map(|&k| stats[k].clone()).collect();
        let next = hp.resample(at, &clusters, rng);
        let next = match next {
            Ok(h) => h,
            Err(e) => {
                self.hyper = Some((hp, at));
                return Err(e);
            }
        };
        let changed = next != at;
        if changed {
            self.prior = hp.prior(next)?;
            for &k in &self.free {
                self.slots[k].reset(&self.prior);
            }
            self.set_new_table_terms();
            self.moves = SplitMerge::default();
        }
        self.hyper = Some((hp, next));
        if changed {
            self.set_caches(&stats, &counts)?;
        }
        Ok(changed)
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
            self.mixture_in(&Shift::none()).ok()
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
    /// the mean does not exist), in the order of [`labels`](Self::labels), in
    /// the data's frame.
    pub fn mixture(&self) -> Result<Mixture> {
        self.mixture_in(&self.shift)
    }

    /// [`mixture`](Self::mixture) with its means restored by `shift` (the
    /// sampler's own for the data's frame, none for the sampler's).
    fn mixture_in(&self, shift: &Shift) -> Result<Mixture> {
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
        shift.mixture(weights, means, covs)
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
