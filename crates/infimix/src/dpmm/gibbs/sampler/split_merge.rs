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

use super::GibbsSampler;
use crate::niw::{ClusterCache, NiwPrior, WeightedStats};
use crate::special::ln_gamma;
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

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

/// Makes the configured number of proposals.
pub(super) fn propose_moves<R: Rng + ?Sized>(s: &mut GibbsSampler, rng: &mut R) -> SplitMergeStats {
    let mut stats = SplitMergeStats::default();
    for _ in 0..s.params.split_merge.proposals_per_sweep {
        propose_one(s, rng, &mut stats);
    }
    stats
}

/// Scratch for one proposal: the two restricted clusters, their members and their
/// statistics. Kept by the sampler between proposals, so that a sweep allocates
/// nothing once the buffers have grown.
#[derive(Debug, Clone)]
pub(super) struct Restricted {
    a: ClusterCache,
    b: ClusterCache,
    members: Vec<usize>,
    in_a: Vec<bool>,
    original: Vec<bool>,
    stats_a: WeightedStats,
    stats_b: WeightedStats,
}

impl Restricted {
    pub(super) fn new(prior: &NiwPrior) -> Self {
        Restricted {
            a: ClusterCache::empty(prior),
            b: ClusterCache::empty(prior),
            members: Vec::new(),
            in_a: Vec::new(),
            original: Vec::new(),
            stats_a: WeightedStats::new(prior.dim()),
            stats_b: WeightedStats::new(prior.dim()),
        }
    }
}

/// ln Gamma(W_c + w) - ln Gamma(W_c) + ln m(x | c) (ln W_c + ln m(x | c) for w = 1):
/// the conditional of x of weight w joining c ([`ClusterCache::log_join`], with
/// its cached constants, for w != 1).
fn ln_join(c: &mut ClusterCache, x: &[f64], w: f64, diff: &mut [f64], work: &mut [f64]) -> f64 {
    if w == 1.0 {
        c.ln_weight + c.log_marginal_gain(x, w, diff, work)
    } else {
        c.log_join(x, w, diff, work)
    }
}

/// One restricted Gibbs scan over the members. With `forced`, each member is put
/// on its given side instead of sampled. Returns ln q of the choices made
/// (0 unless `want_q`).
///
/// A member's own side without it enters through
/// [`ClusterCache::log_marginal_loss`] (the same conditional as removing it first),
/// so a member that stays costs no downdate and update of the factors.
fn restricted_scan<R: Rng + ?Sized>(
    s: &mut GibbsSampler,
    r: &mut Restricted,
    forced: Option<&[bool]>,
    want_q: bool,
    rng: &mut R,
) -> f64 {
    let d = s.d;
    let mut log_q = 0.0;
    for m in 0..r.members.len() {
        let k = r.members[m];
        let w = s.weights[k];
        let x = &s.data[k * d..(k + 1) * d];
        let was_a = r.in_a[m];
        let (own, other) = if was_a {
            (&mut r.a, &mut r.b)
        } else {
            (&mut r.b, &mut r.a)
        };
        // ln of the two unnormalised conditionals, own side first.
        let (l_own, removed) = match own.log_marginal_loss(x, w, &mut s.diff, &mut s.work) {
            Some(g) => (own.ln_crp_rejoin(w) + g, false),
            None => {
                own.remove(x, w, &s.prior, &mut s.diff, &mut s.work);
                (ln_join(own, x, w, &mut s.diff, &mut s.work), true)
            }
        };
        let l_other = ln_join(other, x, w, &mut s.diff, &mut s.work);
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
                own.add(x, w, &mut s.diff, &mut s.work);
            }
        } else {
            if !removed {
                own.remove(x, w, &s.prior, &mut s.diff, &mut s.work);
            }
            other.add(x, w, &mut s.diff, &mut s.work);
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
fn launch(s: &mut GibbsSampler, i: usize, j: usize, r: &mut Restricted) {
    let d = s.d;
    let (xi, xj) = (&s.data[i * d..(i + 1) * d], &s.data[j * d..(j + 1) * d]);
    r.stats_a.clear();
    r.stats_b.clear();
    r.stats_a.observe(xi, s.weights[i]);
    r.stats_b.observe(xj, s.weights[j]);
    r.in_a.clear();
    for &k in &r.members {
        let x = &s.data[k * d..(k + 1) * d];
        let to_a = sq_dist(x, xi) <= sq_dist(x, xj);
        if to_a {
            r.stats_a.observe(x, s.weights[k]);
        } else {
            r.stats_b.observe(x, s.weights[k]);
        }
        r.in_a.push(to_a);
    }
    let n_a = 1 + r.in_a.iter().filter(|&&a| a).count();
    let n_b = r.members.len() + 2 - n_a;
    let ok = r.a.set_from_stats(&s.prior, &r.stats_a, n_a).is_ok()
        && r.b.set_from_stats(&s.prior, &r.stats_b, n_b).is_ok();
    if !ok {
        // Rounding made a scatter matrix indefinite: build the caches point by point.
        r.a.reset(&s.prior);
        r.b.reset(&s.prior);
        r.a.add(xi, s.weights[i], &mut s.diff, &mut s.work);
        r.b.add(xj, s.weights[j], &mut s.diff, &mut s.work);
        for (m, &k) in r.members.iter().enumerate() {
            let x = &s.data[k * d..(k + 1) * d];
            if r.in_a[m] {
                r.a.add(x, s.weights[k], &mut s.diff, &mut s.work);
            } else {
                r.b.add(x, s.weights[k], &mut s.diff, &mut s.work);
            }
        }
    }
}

#[inline]
fn sq_dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(u, v)| (u - v) * (u - v)).sum()
}

fn propose_one<R: Rng + ?Sized>(s: &mut GibbsSampler, rng: &mut R, stats: &mut SplitMergeStats) {
    let np = s.active_points.len();
    if np < 2 {
        return;
    }
    let d = s.d;
    let ia = rng.random_range(0..np);
    let mut ib = rng.random_range(0..np - 1);
    if ib >= ia {
        ib += 1;
    }
    let (i, j) = (s.active_points[ia], s.active_points[ib]);
    let (ci, cj) = (s.labels[i], s.labels[j]);
    let ln_alpha = s.alpha.ln();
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
        let (a, b) = (&s.slots[ci], &s.slots[cj]);
        let union = a.log_marginal_of_union(b, &s.prior, &mut s.psi_work);
        let bound = union.map(|lm_union| {
            -ln_alpha + ln_gamma(a.weight + b.weight) - ln_gamma(a.weight) - ln_gamma(b.weight)
                + lm_union
                - a.log_marginal(&s.prior)
                - b.log_marginal(&s.prior)
        });
        if let Some(bound) = bound
            && !(ln_u < bound)
        {
            stats.merges_proposed += 1;
            return;
        }
        Some((ln_u, bound))
    };
    let mut r = s
        .restricted
        .take()
        .unwrap_or_else(|| Box::new(Restricted::new(&s.prior)));
    r.members.clear();
    r.members.extend(
        s.active_points
            .iter()
            .copied()
            .filter(|&k| k != i && k != j && (s.labels[k] == ci || s.labels[k] == cj)),
    );
    // Launch state: i in A, j in B, each other member with the nearer of x_i and
    // x_j, then intermediate scans.
    launch(s, i, j, &mut r);
    for _ in 0..s.params.split_merge.intermediate_scans {
        restricted_scan(s, &mut r, None, false, rng);
    }
    match merge_test {
        None => {
            stats.splits_proposed += 1;
            let log_q = restricted_scan(s, &mut r, None, true, rng);
            let whole = &s.slots[ci];
            let log_ratio = ln_alpha + ln_gamma(r.a.weight) + ln_gamma(r.b.weight)
                - ln_gamma(whole.weight)
                + r.a.log_marginal(&s.prior)
                + r.b.log_marginal(&s.prior)
                - whole.log_marginal(&s.prior)
                - log_q;
            if accept(log_ratio, rng) {
                stats.splits_accepted += 1;
                let new = s.open_slot();
                s.labels[i] = new;
                for (m, &k) in r.members.iter().enumerate() {
                    if r.in_a[m] {
                        s.labels[k] = new;
                    }
                }
                // Swap, not move: the scratch keeps buffers of the right size.
                std::mem::swap(&mut s.slots[new], &mut r.a);
                std::mem::swap(&mut s.slots[ci], &mut r.b);
            }
        }
        Some((ln_u, bound)) => {
            stats.merges_proposed += 1;
            let mut original = std::mem::take(&mut r.original);
            original.clear();
            original.extend(r.members.iter().map(|&k| s.labels[k] == ci));
            let log_q = restricted_scan(s, &mut r, Some(&original), true, rng);
            r.original = original;
            let (a, b) = (&s.slots[ci], &s.slots[cj]);
            // The bound from the posteriors when it exists; otherwise (rounding made
            // the union's scale matrix indefinite) from the merged points.
            let bound = bound.unwrap_or_else(|| {
                let mut merged = a.clone();
                for &k in r
                    .members
                    .iter()
                    .filter(|&&k| s.labels[k] == cj)
                    .chain(std::iter::once(&j))
                {
                    merged.add(
                        &s.data[k * d..(k + 1) * d],
                        s.weights[k],
                        &mut s.diff,
                        &mut s.work,
                    );
                }
                -ln_alpha + ln_gamma(merged.weight) - ln_gamma(a.weight) - ln_gamma(b.weight)
                    + merged.log_marginal(&s.prior)
                    - a.log_marginal(&s.prior)
                    - b.log_marginal(&s.prior)
            });
            if ln_u < bound + log_q {
                stats.merges_accepted += 1;
                // Cluster cj's points join ci's cache, then change label.
                for &k in r
                    .members
                    .iter()
                    .filter(|&&k| s.labels[k] == cj)
                    .chain(std::iter::once(&j))
                {
                    s.slots[ci].add(
                        &s.data[k * d..(k + 1) * d],
                        s.weights[k],
                        &mut s.diff,
                        &mut s.work,
                    );
                }
                s.labels[j] = ci;
                for &k in &r.members {
                    if s.labels[k] == cj {
                        s.labels[k] = ci;
                    }
                }
                s.close_slot(cj);
            }
        }
    }
    s.restricted = Some(r);
}

fn accept<R: Rng + ?Sized>(log_ratio: f64, rng: &mut R) -> bool {
    log_ratio >= 0.0 || rng.random::<f64>().ln() < log_ratio
}
