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
    /// Reallocation proposals made (pairs of different clusters).
    #[serde(default)]
    pub reallocations_proposed: usize,
    /// Reallocation proposals accepted.
    #[serde(default)]
    pub reallocations_accepted: usize,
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
        for _ in 0..s.params().split_merge.reallocations_per_sweep {
            reallocate_one(s, r, rng, &mut stats);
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
    /// The launch state of a reallocation, kept while the forced scan computes
    /// q(current split) from it.
    launch_a: ClusterCache,
    launch_b: ClusterCache,
    launch_in_a: Vec<bool>,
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
            launch_a: ClusterCache::empty(prior),
            launch_b: ClusterCache::empty(prior),
            launch_in_a: Vec::new(),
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

/// How a restricted scan chooses each member's side.
#[derive(Clone, Copy)]
enum Side<'a> {
    /// Drawn from its restricted conditional (a Gibbs scan).
    Sampled,
    /// The more probable side (ties to A): a deterministic scan, for the launch.
    Greedy,
    /// The side given, member by member (for q of a given split).
    Forced(&'a [bool]),
}

/// One restricted scan over the members, each member's side chosen as `side`
/// says. Returns ln q of the choices made under the restricted Gibbs conditionals
/// (0 unless `want_q`).
///
/// A member's own side without it enters through
/// [`ClusterCache::log_marginal_loss`] (the same conditional as removing it first),
/// so a member that stays costs no downdate and update of the factors.
fn restricted_scan<R: Rng + ?Sized>(
    s: &GibbsSampler,
    r: &mut Restricted,
    side: Side<'_>,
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
        let to_a = match side {
            Side::Forced(f) => f[m],
            Side::Greedy => p_a >= 0.5,
            Side::Sampled => rng.random::<f64>() < p_a,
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
fn launch<R: Rng + ?Sized>(s: &GibbsSampler, i: usize, j: usize, r: &mut Restricted, rng: &mut R) {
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
    for _ in 0..s.params().split_merge.launch_greedy_scans {
        // Greedy scans draw nothing: the launch stays a function of i, j and S.
        restricted_scan(s, r, Side::Greedy, false, rng);
    }
}

/// The two anchors of a split-merge proposal: i uniform among the active points,
/// then, with probability W = `within_cluster`, j uniform among the other points of i's
/// cluster (a split proposal; none when i is alone), else j uniform among all
/// other points. Random pairs alone make a split only about once in K proposals,
/// too seldom for the clusters that need one. The probability of the pair,
///
/// ```text
/// P(i, j | z) = (1 / n) [W 1{z_i = z_j} / (n_c - 1) + (1 - W) / (n - 1)],
/// ```
///
/// depends on the state, so it enters the acceptance ratio
/// ([`ln_selection_ratio`]); it is symmetric in i and j. With W = 0 nothing more
/// is drawn than for a uniform pair.
fn select_pair<R: Rng + ?Sized>(
    s: &GibbsSampler,
    r: &mut Restricted,
    rng: &mut R,
) -> Option<(usize, usize)> {
    let active = s.active_points();
    let np = active.len();
    let ia = rng.random_range(0..np);
    let i = active[ia];
    let within = s.params().split_merge.within_cluster;
    if within > 0.0 && rng.random::<f64>() < within {
        let ci = s.slot_of(i);
        r.members.clear();
        r.members.extend(
            active
                .iter()
                .copied()
                .filter(|&k| k != i && s.slot_of(k) == ci),
        );
        if r.members.is_empty() {
            return None;
        }
        Some((i, r.members[rng.random_range(0..r.members.len())]))
    } else {
        Some((i, active[other_than(ia, np, rng)]))
    }
}

/// An index drawn uniformly from 0..n without `ia`.
fn other_than<R: Rng + ?Sized>(ia: usize, n: usize, rng: &mut R) -> usize {
    let ib = rng.random_range(0..n - 1);
    if ib >= ia { ib + 1 } else { ib }
}

/// The members S of a proposal for the anchors (i, c_i) and (j, c_j) (the other
/// points of their clusters, in order), the launch state (i in A, j in B, each
/// member with the nearer anchor, then the greedy scans) and the intermediate
/// restricted scans, as split, merge and reallocation proposals all start.
fn prepare<R: Rng + ?Sized>(
    s: &GibbsSampler,
    (i, ci): (usize, usize),
    (j, cj): (usize, usize),
    r: &mut Restricted,
    rng: &mut R,
) {
    r.members.clear();
    r.members.extend(
        s.active_points()
            .iter()
            .copied()
            .filter(|&k| k != i && k != j && (s.slot_of(k) == ci || s.slot_of(k) == cj)),
    );
    launch(s, i, j, r, rng);
    for _ in 0..s.params().split_merge.intermediate_scans {
        restricted_scan(s, r, Side::Sampled, false, rng);
    }
}

/// ln P(i, j | split state) - ln P(i, j | merged state) for anchors whose merged
/// cluster has `n_c` of the `n` active points and the within-cluster probability
/// W (`select_pair`): ln[(1 - W) / (n - 1)] - ln[W / (n_c - 1) + (1 - W) / (n - 1)];
/// exactly 0 for W = 0.
fn ln_selection_ratio(within: f64, n_c: usize, n: usize) -> f64 {
    if within == 0.0 {
        return 0.0;
    }
    let (n_c, n) = ((n_c - 1) as f64, (n - 1) as f64);
    let apart = (1.0 - within) / n;
    apart.ln() - (within / n_c + apart).ln()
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
    let Some((i, j)) = select_pair(s, r, rng) else {
        return;
    };
    let (ci, cj) = (s.slot_of(i), s.slot_of(j));
    // ln P(select i, j | split state) - ln P(select i, j | merged state), with the
    // merged cluster's point count (see `select_pair`): the split's acceptance
    // ratio gains it, the merge's loses it.
    let n_c = s.cluster(ci).count + if ci == cj { 0 } else { s.cluster(cj).count };
    let ln_select = ln_selection_ratio(s.params().split_merge.within_cluster, n_c, np);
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
            -ln_alpha - ln_select + ln_gamma(a.weight + b.weight)
                - ln_gamma(a.weight)
                - ln_gamma(b.weight)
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
    prepare(s, (i, ci), (j, cj), r, rng);
    match merge_test {
        None => {
            stats.splits_proposed += 1;
            let log_q = restricted_scan(s, r, Side::Sampled, true, rng);
            let (whole, prior) = (s.cluster(ci), s.centred_prior());
            let log_ratio = ln_alpha + ln_select + ln_gamma(r.a.weight) + ln_gamma(r.b.weight)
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
            let log_q = restricted_scan(s, r, Side::Forced(&original), true, rng);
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
                -ln_alpha - ln_select + ln_gamma(merged.weight)
                    - ln_gamma(a.weight)
                    - ln_gamma(b.weight)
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

/// One reallocation proposal: two points i and j of different clusters A and B
/// (drawn as for a split-merge proposal; a pair from one cluster proposes
/// nothing), the launch state of A u B and the intermediate scans as for a merge,
/// then one more restricted scan proposes a new split (A', B') of the same points,
/// i in A' and j in B'. The number of clusters stays, so alpha cancels:
///
/// ```text
/// ln r = ln Gamma(W_A') + ln Gamma(W_B') + ln m(A') + ln m(B')
///      - ln Gamma(W_A) - ln Gamma(W_B) - ln m(A) - ln m(B)
///      + ln q(A, B) - ln q(A', B'),
/// ```
///
/// q(.) the final scan's probability of a split from the launch state. The move
/// is reversible for the reason the merge is (Jain and Neal 2004, section 3): the
/// launch state depends only on i, j and A u B, the same in both states, so the
/// reverse move, reallocating (A', B') with the same anchors, proposes (A, B) with
/// probability q(A, B) from the same launch distribution. Where a split-merge
/// proposal can only join two clusters or cut one, this moves the points between
/// two overlapping clusters at once: the repair that a partition cut along the
/// wrong line needs, and that single-point moves make only through states of
/// lower density.
fn reallocate_one<R: Rng + ?Sized>(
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
    let (i, j) = (
        s.active_points()[ia],
        s.active_points()[other_than(ia, np, rng)],
    );
    let (ci, cj) = (s.slot_of(i), s.slot_of(j));
    if ci == cj {
        return;
    }
    stats.reallocations_proposed += 1;
    prepare(s, (i, ci), (j, cj), r, rng);
    // q(current split) by a forced scan from a copy of the launch state, then the
    // proposal by a sampled scan from the launch state itself.
    r.launch_a.clone_from(&r.a);
    r.launch_b.clone_from(&r.b);
    r.launch_in_a.clone_from(&r.in_a);
    let mut original = std::mem::take(&mut r.original);
    original.clear();
    original.extend(r.members.iter().map(|&k| s.slot_of(k) == ci));
    let log_q_current = restricted_scan(s, r, Side::Forced(&original), true, rng);
    r.original = original;
    std::mem::swap(&mut r.a, &mut r.launch_a);
    std::mem::swap(&mut r.b, &mut r.launch_b);
    std::mem::swap(&mut r.in_a, &mut r.launch_in_a);
    let log_q_proposed = restricted_scan(s, r, Side::Sampled, true, rng);
    let (a, b, prior) = (s.cluster(ci), s.cluster(cj), s.centred_prior());
    let ln_joint = |c: &ClusterCache| ln_gamma(c.weight) + c.log_marginal(prior);
    let log_ratio = ln_joint(&r.a) + ln_joint(&r.b) - ln_joint(a) - ln_joint(b) + log_q_current
        - log_q_proposed;
    if accept(log_ratio, rng) {
        stats.reallocations_accepted += 1;
        let sides = once((i, true))
            .chain(once((j, false)))
            .chain(r.members.iter().copied().zip(r.in_a.iter().copied()));
        s.reassign_pair(ci, cj, sides, &mut r.a, &mut r.b);
    }
}

fn accept<R: Rng + ?Sized>(log_ratio: f64, rng: &mut R) -> bool {
    log_ratio >= 0.0 || rng.random::<f64>().ln() < log_ratio
}
