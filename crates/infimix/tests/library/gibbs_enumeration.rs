//! Exact enumeration: for n <= 5 points, the posterior probability of every
//! partition is computed exactly, and the Gibbs sampler's visit frequencies must
//! match it in total-variation distance, with and without non-uniform weights,
//! with split-merge moves on and off, and for the uncollapsed variant.
//!
//! Target (the weighted model of `infimix::dpmm::gibbs`):
//! p(z | x) ∝ alpha^K prod_k Gamma(W_k) m(X_k).

use infimix::dpmm::concentration::Concentration;
use infimix::dpmm::gibbs::SplitMergeParams;
use infimix::dpmm::gibbs::{GibbsParams, GibbsSampler, Init, Variant};
use infimix::niw::{HyperPoint, NiwHyperprior, NiwPrior, WeightedStats};
use infimix::special::ln_gamma;
use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;
use std::collections::HashMap;

/// All set partitions of n items as restricted growth strings.
fn partitions(n: usize) -> Vec<Vec<usize>> {
    fn rec(i: usize, n: usize, cur: &mut Vec<usize>, max: usize, out: &mut Vec<Vec<usize>>) {
        if i == n {
            out.push(cur.clone());
            return;
        }
        for k in 0..=max + 1 {
            cur.push(k);
            rec(i + 1, n, cur, max.max(k), out);
            cur.pop();
        }
    }
    let mut out = Vec::new();
    let mut cur = vec![0];
    rec(1, n, &mut cur, 0, &mut out);
    out
}

/// Relabels to a restricted growth string (first occurrence order).
fn canonical(labels: &[usize]) -> Vec<usize> {
    let mut map = HashMap::new();
    labels
        .iter()
        .map(|l| {
            let next = map.len();
            *map.entry(*l).or_insert(next)
        })
        .collect()
}

/// The exact posterior over partitions. With `unweighted_crp` the Chinese-restaurant
/// term uses counts instead of weights (the mutation the test must detect).
fn exact_posterior(
    prior: &NiwPrior,
    data: &[f64],
    weights: &[f64],
    alpha: f64,
    unweighted_crp: bool,
) -> HashMap<Vec<usize>, f64> {
    let joints = partition_log_joints(prior, data, weights, alpha, unweighted_crp);
    normalise(joints)
}

/// ln p(z, x) + const for every partition z of the points.
fn partition_log_joints(
    prior: &NiwPrior,
    data: &[f64],
    weights: &[f64],
    alpha: f64,
    unweighted_crp: bool,
) -> Vec<(Vec<usize>, f64)> {
    let d = prior.dim();
    let n = weights.len();
    let mut out = Vec::new();
    for z in partitions(n) {
        let k = z.iter().max().unwrap() + 1;
        let mut lp = 0.0;
        for c in 0..k {
            let mut s = WeightedStats::new(d);
            let mut count = 0.0;
            for i in 0..n {
                if z[i] == c {
                    s.observe(&data[i * d..(i + 1) * d], weights[i]);
                    count += 1.0;
                }
            }
            let crp = if unweighted_crp {
                ln_gamma(count)
            } else {
                ln_gamma(s.weight())
            };
            lp += alpha.ln() + crp + prior.log_marginal_likelihood(&s).unwrap();
        }
        out.push((z, lp));
    }
    out
}

/// Normalised probabilities from log weights.
fn normalise<K: std::hash::Hash + Eq>(logp: Vec<(K, f64)>) -> HashMap<K, f64> {
    let m = logp
        .iter()
        .map(|(_, l)| *l)
        .fold(f64::NEG_INFINITY, f64::max);
    let z: f64 = logp.iter().map(|(_, l)| (l - m).exp()).sum();
    logp.into_iter()
        .map(|(k, l)| (k, (l - m).exp() / z))
        .collect()
}

fn tv(a: &HashMap<Vec<usize>, f64>, b: &HashMap<Vec<usize>, f64>) -> f64 {
    let mut keys: Vec<&Vec<usize>> = a.keys().chain(b.keys()).collect();
    keys.sort();
    keys.dedup();
    0.5 * keys
        .iter()
        .map(|k| (a.get(*k).unwrap_or(&0.0) - b.get(*k).unwrap_or(&0.0)).abs())
        .sum::<f64>()
}

enum Moves {
    Gibbs,
    SplitMergeOnly,
}

fn visit_frequencies(
    prior: &NiwPrior,
    data: &[f64],
    weights: Option<&[f64]>,
    params: GibbsParams,
    moves: Moves,
    steps: usize,
    seed: u64,
) -> HashMap<Vec<usize>, f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut s = GibbsSampler::new(
        prior.clone(),
        data,
        weights,
        params,
        &Init::OneCluster,
        &mut rng,
    )
    .unwrap();
    let mut counts: HashMap<Vec<usize>, f64> = HashMap::new();
    let burn = steps / 20;
    for t in 0..steps + burn {
        match moves {
            Moves::Gibbs => {
                s.sweep(&mut rng).unwrap();
            }
            Moves::SplitMergeOnly => {
                s.split_merge_step(&mut rng).unwrap();
            }
        }
        if t >= burn {
            *counts.entry(canonical(&s.labels())).or_insert(0.0) += 1.0 / steps as f64;
        }
    }
    counts
}

fn setup_1d() -> (NiwPrior, Vec<f64>) {
    let prior = NiwPrior::new(vec![0.0], 0.5, vec![0.4], 3.0).unwrap();
    (prior, vec![-1.0, -0.6, 0.4, 1.1, 2.5])
}

const WEIGHTS: [f64; 5] = [0.5, 3.0, 1.0, 2.0, 0.4];
const ALPHA: f64 = 1.3;
/// TV threshold: the Monte-Carlo error at these chain lengths is about 0.01.
const THRESHOLD: f64 = 0.03;

fn params(split_merge: bool, variant: Variant) -> GibbsParams {
    GibbsParams {
        concentration: Concentration::Fixed(ALPHA),
        split_merge: if split_merge {
            SplitMergeParams {
                enabled: true,
                proposals_per_sweep: 1,
                intermediate_scans: 2,
                reallocations_per_sweep: 2,
                ..SplitMergeParams::targeted()
            }
        } else {
            SplitMergeParams::disabled()
        },
        variant,
        ..GibbsParams::default()
    }
}

fn check(weights: Option<&[f64]>, p: GibbsParams, moves: Moves, steps: usize, seed: u64) -> f64 {
    let (prior, data) = setup_1d();
    let w = weights.map_or_else(|| vec![1.0; 5], |w| w.to_vec());
    let exact = exact_posterior(&prior, &data, &w, ALPHA, false);
    let freq = visit_frequencies(&prior, &data, weights, p, moves, steps, seed);
    tv(&exact, &freq)
}

#[test]
fn the_mutation_is_detectable() {
    // Unweighted CRP counts give a posterior far from the weighted one, so a sampler
    // that used them would fail the threshold by a wide margin.
    let (prior, data) = setup_1d();
    let a = exact_posterior(&prior, &data, &WEIGHTS, ALPHA, false);
    let b = exact_posterior(&prior, &data, &WEIGHTS, ALPHA, true);
    assert!(tv(&a, &b) > 4.0 * THRESHOLD, "tv {}", tv(&a, &b));
}

#[test]
fn collapsed_gibbs_unweighted() {
    let t = check(
        None,
        params(false, Variant::Collapsed),
        Moves::Gibbs,
        60_000,
        1,
    );
    assert!(t < THRESHOLD, "tv {t}");
}

#[test]
fn collapsed_gibbs_weighted() {
    let t = check(
        Some(&WEIGHTS),
        params(false, Variant::Collapsed),
        Moves::Gibbs,
        60_000,
        2,
    );
    assert!(t < THRESHOLD, "tv {t}");
}

#[test]
fn collapsed_gibbs_with_split_merge_weighted() {
    let t = check(
        Some(&WEIGHTS),
        params(true, Variant::Collapsed),
        Moves::Gibbs,
        60_000,
        3,
    );
    assert!(t < THRESHOLD, "tv {t}");
}

/// Jain and Neal's moves as the defaults make them (uniform pairs, no greedy
/// launch, no reallocations); the other split-merge tests run the targeted moves.
fn plain_moves() -> GibbsParams {
    GibbsParams {
        split_merge: SplitMergeParams {
            proposals_per_sweep: 1,
            intermediate_scans: 2,
            ..SplitMergeParams::default()
        },
        ..params(true, Variant::Collapsed)
    }
}

#[test]
fn split_merge_alone_unweighted() {
    let t = check(None, plain_moves(), Moves::SplitMergeOnly, 120_000, 4);
    assert!(t < THRESHOLD, "tv {t}");
}

#[test]
fn split_merge_alone_weighted() {
    let t = check(
        Some(&WEIGHTS),
        params(true, Variant::Collapsed),
        Moves::SplitMergeOnly,
        120_000,
        5,
    );
    assert!(t < THRESHOLD, "tv {t}");
}

#[test]
fn plain_split_merge_alone_weighted() {
    let t = check(
        Some(&WEIGHTS),
        plain_moves(),
        Moves::SplitMergeOnly,
        120_000,
        13,
    );
    assert!(t < THRESHOLD, "tv {t}");
}

/// Reallocations alone keep the number of clusters, so from a two-cluster start
/// the chain must visit the two-cluster partitions as the posterior restricted to
/// them (renormalised). With weights, so that the Gamma(W) terms count.
#[test]
fn reallocations_alone_sample_the_two_cluster_posterior() {
    let (prior, data) = setup_1d();
    let exact = exact_posterior(&prior, &data, &WEIGHTS, ALPHA, false);
    let clusters = |z: &Vec<usize>| z.iter().max().map_or(0, |m| m + 1);
    let total: f64 = exact
        .iter()
        .filter(|(z, _)| clusters(z) == 2)
        .map(|(_, p)| p)
        .sum();
    let restricted: HashMap<Vec<usize>, f64> = exact
        .into_iter()
        .filter(|(z, _)| clusters(z) == 2)
        .map(|(z, p)| (z, p / total))
        .collect();
    let params = GibbsParams {
        concentration: Concentration::Fixed(ALPHA),
        split_merge: SplitMergeParams {
            enabled: true,
            proposals_per_sweep: 0,
            intermediate_scans: 2,
            reallocations_per_sweep: 1,
            ..SplitMergeParams::targeted()
        },
        ..GibbsParams::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let start = Init::Labels(vec![0, 0, 1, 1, 0]);
    let mut s = GibbsSampler::new(prior, &data, Some(&WEIGHTS), params, &start, &mut rng).unwrap();
    let steps = 120_000;
    let mut freq: HashMap<Vec<usize>, f64> = HashMap::new();
    for t in 0..steps + steps / 20 {
        s.split_merge_step(&mut rng).unwrap();
        if t >= steps / 20 {
            *freq.entry(canonical(&s.labels())).or_insert(0.0) += 1.0 / steps as f64;
        }
    }
    let t = tv(&restricted, &freq);
    assert!(t < THRESHOLD, "tv {t}");
}

#[test]
fn uncollapsed_gibbs_weighted() {
    let t = check(
        Some(&WEIGHTS),
        params(false, Variant::Uncollapsed),
        Moves::Gibbs,
        150_000,
        6,
    );
    assert!(t < THRESHOLD, "tv {t}");
}

#[test]
fn two_dimensional_weighted_with_split_merge() {
    let prior = NiwPrior::new(vec![0.0, 0.0], 0.3, vec![0.5, 0.1, 0.1, 0.4], 4.0).unwrap();
    let data = vec![-1.0, 0.2, -0.7, -0.1, 0.9, 0.8, 1.3, 0.4];
    let w = [1.5, 0.7, 2.0, 1.0];
    let exact = exact_posterior(&prior, &data, &w, ALPHA, false);
    let freq = visit_frequencies(
        &prior,
        &data,
        Some(&w),
        params(true, Variant::Collapsed),
        Moves::Gibbs,
        60_000,
        7,
    );
    let t = tv(&exact, &freq);
    assert!(t < THRESHOLD, "tv {t}");
}

/// The learned prior: the chain over (partition, hyperparameters) against the
/// exact joint posterior p(z, h | x) ∝ p(h) alpha^K prod_k Gamma(W_k) m(X_k | h),
/// p(h) uniform on a small grid of c, g and kappa_0 (every Gibbs step of the
/// hyperprior: both blocks), weighted points, split-merge on.
#[test]
fn learned_prior_weighted_with_split_merge() {
    let data = vec![-1.0, -0.6, 0.4, 1.1, 2.5];
    let hp = NiwHyperprior::new(
        vec![0.3],
        vec![1.2],
        vec![0.05, 0.3, 1.5],
        vec![1.0, 6.0],
        vec![0.02, 0.5],
        HyperPoint {
            c: 0,
            g: 0,
            kappa: 0,
        },
    )
    .unwrap();
    let (cg, gg, kg) = hp.grids();
    let (cg, gg, kg) = (cg.to_vec(), gg.to_vec(), kg.to_vec());
    let mut joint = Vec::new();
    for c in 0..cg.len() {
        for g in 0..gg.len() {
            for kappa in 0..kg.len() {
                let prior = hp.prior(HyperPoint { c, g, kappa }).unwrap();
                for (z, lp) in partition_log_joints(&prior, &data, &WEIGHTS, ALPHA, false) {
                    joint.push(((z, c, g, kappa), lp));
                }
            }
        }
    }
    let exact = normalise(joint);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut s = GibbsSampler::new(
        hp,
        &data,
        Some(&WEIGHTS),
        params(true, Variant::Collapsed),
        &Init::OneCluster,
        &mut rng,
    )
    .unwrap();
    let index = |grid: &[f64], v: f64| grid.iter().position(|&x| x == v).unwrap();
    let steps = 80_000;
    let mut freq: HashMap<(Vec<usize>, usize, usize, usize), f64> = HashMap::new();
    for t in 0..steps + steps / 20 {
        s.sweep(&mut rng).unwrap();
        if t >= steps / 20 {
            let (c, g, kappa) = s.hyperparameters().unwrap();
            let key = (
                canonical(&s.labels()),
                index(&cg, c),
                index(&gg, g),
                index(&kg, kappa),
            );
            *freq.entry(key).or_insert(0.0) += 1.0 / steps as f64;
        }
    }
    let mut keys: Vec<_> = exact.keys().chain(freq.keys()).cloned().collect();
    keys.sort();
    keys.dedup();
    let t: f64 = 0.5
        * keys
            .iter()
            .map(|k| (exact.get(k).unwrap_or(&0.0) - freq.get(k).unwrap_or(&0.0)).abs())
            .sum::<f64>();
    // 52 partitions x 12 grid points: the Monte-Carlo TV at this length is about 0.02.
    assert!(t < 0.045, "tv {t}");
    // The hyperparameters' marginal alone, which a wrong conditional shifts first.
    let mut marg_exact = [0.0; 12];
    let mut marg_freq = [0.0; 12];
    for ((_, c, g, kappa), p) in &exact {
        marg_exact[(c * 2 + g) * 2 + kappa] += p;
    }
    for ((_, c, g, kappa), p) in &freq {
        marg_freq[(c * 2 + g) * 2 + kappa] += p;
    }
    let tv_h: f64 = 0.5
        * marg_exact
            .iter()
            .zip(&marg_freq)
            .map(|(a, b)| (a - b).abs())
            .sum::<f64>();
    assert!(
        tv_h < 0.02,
        "tv of the hyperparameters {tv_h}: {marg_exact:?} vs {marg_freq:?}"
    );
}
