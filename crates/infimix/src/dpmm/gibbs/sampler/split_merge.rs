//! The split-merge moves of the sampler (the maths and the acceptance ratios are
//! in the docs of [`crate::dpmm::gibbs`]): one proposal picks two points, builds
//! the launch state and runs the restricted Gibbs scans.
//!
//! **Cost.** A merge proposal draws u first and is rejected before any scan when
//! ln u is above the ratio without q (q <= 1, so the full ratio cannot be larger):
//! the same decisions, at O(d^3) for clusters that are clearly apart (the merged
//! marginal comes from the two posteriors, [`ClusterCache::log_marginal_of_union`]).
//! Restricted scans use the leave-one-out gain ([`ClusterCache::log_marginal_loss`])
//! so that members that stay cost no factor updates, and only the final scan
//! computes ln q.
//!
//! The moves go through the sampler's methods: they read its points, weights,
//! labels and caches through accessors and change its state only through
//! [`GibbsSampler::split_slot`] and [`GibbsSampler::absorb_slot`]; their own
//! scratch (the two restricted clusters) is [`SplitMerge`], which the sampler
//! keeps between sweeps.

use super::{GibbsSampler, log_join_full};
use crate::dpmm::sq_dist;
use crate::niw::{ClusterCache, NiwPrior, WeightedStats};
use crate::special::ln_gamma;
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};
use std::iter::once;

/// Counts of one sweep's split-merge proposals.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct SplitMergeStats {
    /// Split proposals made.
    pub splits_proposed: usize,
    /// Split proposals accepted.
    pub splits_accepted: usize,
    /// Merge proposals made.
    pub merges_proposed: usize,
    /// Merge proposals accepted.
    pub merges_accepted: usize,
}

/// The split-merge moves' own state: the scratch of one proposal, kept by the
/// sampler between proposals (allocated on first use), so that a sweep
/// allocates nothing once the buffers have grown.
#[derive(Debug, Clone, Default)]
pub(super) struct SplitMerge {
    scratch: Option<Box<Restricted>>,
}

impl SplitMerge {
    /// Makes the configured number of proposals on `s`.
    pub(super) fn propose<R: Rng + ?Sized>(
        &mut self,
        s: &mut GibbsSampler,
        rng: &mut R,
    ) -> SplitMergeStats {
        let r = self
            .scratch
            .get_or_insert_with(|| Box::new(Restricted::new(s.centred_prior())));
        let mut stats = SplitMergeStats::default();
        for _ in 0..s.params().split_merge.proposals_per_sweep {
            propose_one(s, r, rng, &mut stats);
        }
        stats
    }
}

/// Scratch for one proposal: the two restricted clusters, their members and their
/// statistics, and the caches' scratch (`diff` and `work` of length d, `psi_work`
/// of length d^2 for the union's scale matrix).
#[derive(Debug, Clone)]
struct Restricted {
    a: ClusterCache,
    b: ClusterCache,
    members: Vec<usize>,
    in_a: Vec<bool>,
    original: Vec<bool>,
    stats_a: WeightedStats,
    stats_b: WeightedStats,
    diff: Vec<f64>,
    work: Vec<f64>,
    psi_work: Vec<f64>,
}

impl Restricted {
    fn new(prior: &NiwPrior) -> Self {
        let d = prior.dim();
        Restricted {
            a: ClusterCache::empty(prior),
            b: ClusterCache::empty(prior),
            members: Vec::new(),
            in_a: Vec::new(),
            original: Vec::new(),
            stats_a: WeightedStats::new(d),
            stats_b: WeightedStats::new(d),
            diff: vec![0.0; d],
            work: vec![0.0; d],
            psi_work: vec![0.0; d * d],
        }
    }
}

/// The members of cluster c_j in a merge proposal (those that were not in c_i
/// when it was made: `original` is false), in order, then its anchor j: the
/// points that join c_i if the merge is accepted.
fn merged_from<'a>(
    members: &'a [usize],
    original: &'a [bool],
    j: usize,
) -> impl Iterator<Item = usize> + 'a {
    members
        .iter()
        .zip(original)
        .filter(|&(_, &in_ci)| !in_ci)
        .map(|(&k, _)| k)
        .chain(once(j))
}

/// One restricted Gibbs scan over the members. With `forced`, each member is put
/// on its given side instead of sampled. Returns ln q of the choices made
/// (0 unless `want_q`).
///
/// A member's own side without it enters through
/// [`ClusterCache::log_marginal_loss`] (the same conditional as removing it first),
/// so a member that stays costs no downdate and update of the factors.
fn restricted_scan<R: Rng + ?Sized>(
    s: &GibbsSampler,
    r: &mut Restricted,
    forced: Option<&[bool]>,
    want_q: bool,
    rng: &mut R,
) -> f64 {
    let prior = s.centred_prior();
    let (diff, work) = (&mut r.diff, &mut r.work);
    let mut log_q = 0.0;
    for m in 0..r.members.len() {
        let k = r.members[m];
        let (x, w) = (s.point(k), s.weights()[k]);
        let was_a = r.in_a[m];
        let (own, other) = if was_a {
            (&mut r.a, &mut r.b)
        } else {
            (&mut r.b, &mut r.a)
        };
        // ln of the two unnormalised conditionals, own side first.
        let (l_own, removed) = match own.log_marginal_loss(x, w, diff, work) {
            Some(g) => (own.ln_crp_rejoin(w) + g, false),
            None => {
                own.remove(x, w, prior, diff, work);
                (log_join_full(own, x, w, diff, work), true)
            }
        };
        let l_other = log_join_full(other, x, w, diff, work);
        let (la, lb) = if was_a {
            (l_own, l_other)
        } else {
            (l_other, l_own)
        };
        // p(A) = 1 / (1 + exp(lb - la)) from one exponential, e = exp(-|lb - la|) <= 1;
        // ln p(A) and ln p(B) (one more ln_1p) only for the scan whose q is needed.
        let delta = lb - la;
        let e = (-delta.abs()).exp();
        let p_a = if delta <= 0.0 {
            1.0 / (1.0 + e)
        } else {
            e / (1.0 + e)
        };
        let to_a = match forced {
            Some(f) => f[m],
            None => rng.random::<f64>() < p_a,
        };
        if want_q {
            // ln p(more likely side) = -ln(1 + e), the other side -|delta| - ln(1 + e).
            let l1 = e.ln_1p();
            let a_more_likely = delta <= 0.0;
            log_q += if to_a == a_more_likely {
                -l1
            } else {
                -delta.abs() - l1
            };
        }
        r.in_a[m] = to_a;
        if to_a == was_a {
            if removed {
                own.add(x, w, diff, work);
            }
        } else {
            if !removed {
                own.remove(x, w, prior, diff, work);
            }
            other.add(x, w, diff, work);
        }
    }
    log_q
}

/// The launch state of a proposal for the anchors i and j and the members S: i in
/// A, j in B, each member of S with the anchor it is nearer to (Euclidean; ties to
/// A), the two caches built from sufficient statistics (one factorisation each).
///
/// Jain and Neal (2004) start from a random split, but any launch that depends only
/// on i, j and S (not on how S is split now) keeps the moves reversible: the split
/// and the merge that undoes it build the same launch state, and only the final
/// restricted scan's probability q enters the acceptance ratio. A launch near a
/// sensible split needs fewer intermediate scans to propose one.
fn launch(s: &GibbsSampler, i: usize, j: usize, r: &mut Restricted) {
    let (prior, weights) = (s.centred_prior(), s.weights());
    let (xi, xj) = (s.point(i), s.point(j));
    r.stats_a.clear();
    r.stats_b.clear();
    r.stats_a.observe(xi, weights[i]);
    r.stats_b.observe(xj, weights[j]);
    r.in_a.clear();
    for &k in &r.members {
        let x = s.point(k);
        let to_a = sq_dist(x, xi) <= sq_dist(x, xj);
        if to_a {
            r.stats_a.observe(x, weights[k]);
        } else {
            r.stats_b.observe(x, weights[k]);
        }
        r.in_a.push(to_a);
    }
    let n_a = 1 + r.in_a.iter().filter(|&&a| a).count();
    let n_b = r.members.len() + 2 - n_a;
    let ok = r.a.set_from_stats(prior, &r.stats_a, n_a).is_ok()
        && r.b.set_from_stats(prior, &r.stats_b, n_b).is_ok();
    if !ok {
        // Rounding made a scatter matrix indefinite: build the caches point by point.
        let (diff, work) = (&mut r.diff, &mut r.work);
        r.a.reset(prior);
        r.b.reset(prior);
        r.a.add(xi, weights[i], diff, work);
        r.b.add(xj, weights[j], diff, work);
        for (m, &k) in r.members.iter().enumerate() {
            let x = s.point(k);
            if r.in_a[m] {
                r.a.add(x, weights[k], diff, work);
            } else {
                r.b.add(x, weights[k], diff, work);
            }
        }
    }
}

fn propose_one<R: Rng + ?Sized>(
    s: &mut GibbsSampler,
    r: &mut Restricted,
    rng: &mut R,
    stats: &mut SplitMergeStats,
) {
    let np = s.active_points().len();
    if np < 2 {
        return;
    }
    let ia = rng.random_range(0..np);
    let mut ib = rng.random_range(0..np - 1);
    if ib >= ia {
        ib += 1;
    }
    let (i, j) = (s.active_points()[ia], s.active_points()[ib]);
    let (ci, cj) = (s.slot_of(i), s.slot_of(j));
    let ln_alpha = s.alpha().ln();
    // A merge is accepted when ln u < bound + ln q(original split), where bound is
    // the ratio of the joint densities and ln q <= 0. Drawing u first and rejecting
    // when ln u >= bound, before the launch state is built, makes the same
    // decisions (the launch only matters through ln q): most merge proposals of
    // well-separated clusters then cost O(d^3) instead of restricted scans over
    // both clusters. The bound needs ln m(X_A u X_B), computed from the two
    // posteriors.
    let merge_test = if ci == cj {
        None
    } else {
        let ln_u = rng.random::<f64>().ln();
        let (a, b, prior) = (s.cluster(ci), s.cluster(cj), s.centred_prior());
        let union = a.log_marginal_of_union(b, prior, &mut r.psi_work);
        let bound = union.map(|lm_union| {
            -ln_alpha + ln_gamma(a.weight + b.weight) - ln_gamma(a.weight) - ln_gamma(b.weight)
                + lm_union
                - a.log_marginal(prior)
                - b.log_marginal(prior)
        });
        if let Some(bound) = bound
            && !(ln_u < bound)
        {
            stats.merges_proposed += 1;
            return;
        }
        Some((ln_u, bound))
    };
    r.members.clear();
    r.members.extend(
        s.active_points()
            .iter()
            .copied()
            .filter(|&k| k != i && k != j && (s.slot_of(k) == ci || s.slot_of(k) == cj)),
    );
    // Launch state: i in A, j in B, each other member with the nearer of x_i and
    // x_j, then intermediate scans.
    launch(s, i, j, r);
    for _ in 0..s.params().split_merge.intermediate_scans {
        restricted_scan(s, r, None, false, rng);
    }
    match merge_test {
        None => {
            stats.splits_proposed += 1;
            let log_q = restricted_scan(s, r, None, true, rng);
            let (whole, prior) = (s.cluster(ci), s.centred_prior());
            let log_ratio = ln_alpha + ln_gamma(r.a.weight) + ln_gamma(r.b.weight)
                - ln_gamma(whole.weight)
                + r.a.log_marginal(prior)
                + r.b.log_marginal(prior)
                - whole.log_marginal(prior)
                - log_q;
            if accept(log_ratio, rng) {
                stats.splits_accepted += 1;
                // i and the members on side A go to a new slot; swap, not move,
                // the caches: the scratch keeps buffers of the right size.
                let side_a = r
                    .members
                    .iter()
                    .zip(&r.in_a)
                    .filter(|&(_, &to_a)| to_a)
                    .map(|(&k, _)| k);
                s.split_slot(ci, once(i).chain(side_a), &mut r.a, &mut r.b);
            }
        }
        Some((ln_u, bound)) => {
            stats.merges_proposed += 1;
            let mut original = std::mem::take(&mut r.original);
            original.clear();
            original.extend(r.members.iter().map(|&k| s.slot_of(k) == ci));
            let log_q = restricted_scan(s, r, Some(&original), true, rng);
            r.original = original;
            let (a, b, prior) = (s.cluster(ci), s.cluster(cj), s.centred_prior());
            // The bound from the posteriors when it exists; otherwise (rounding made
            // the union's scale matrix indefinite) from the merged points.
            let bound = bound.unwrap_or_else(|| {
                let mut merged = a.clone();
                let (diff, work) = (&mut r.diff, &mut r.work);
                for k in merged_from(&r.members, &r.original, j) {
                    merged.add(s.point(k), s.weights()[k], diff, work);
                }
                -ln_alpha + ln_gamma(merged.weight) - ln_gamma(a.weight) - ln_gamma(b.weight)
                    + merged.log_marginal(prior)
                    - a.log_marginal(prior)
                    - b.log_marginal(prior)
            });
            if ln_u < bound + log_q {
                stats.merges_accepted += 1;
                // Cluster cj's points join ci's cache, then cj closes.
                s.absorb_slot(ci, cj, merged_from(&r.members, &r.original, j));
            }
        }
    }
}

fn accept<R: Rng + ?Sized>(log_ratio: f64, rng: &mut R) -> bool {
    log_ratio >= 0.0 || rng.random::<f64>().ln() < log_ratio
}
