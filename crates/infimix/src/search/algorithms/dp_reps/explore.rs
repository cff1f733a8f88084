//! The exploration of `dp-reps`: batches drawn uniformly in the box and around
//! the found solutions, the DP clusters of their REPS particles as candidate
//! sub-policies, and the hill-valley tests that keep one candidate per unfound
//! basin (step 1 and the exploration half of step 3 of the iteration).

use super::DpReps;
use super::basins::novelty;
use super::subpolicy::{SubPolicy, Suspect, mahalanobis2};
use crate::error::Result;
use crate::linalg::{Cholesky, euclidean as dist};
use crate::search::gaussian::GaussianSearch;
use crate::search::reps::{RepsDual, RepsSolution};
use rand::RngExt;
use rand::rngs::ChaCha8Rng;
use rand_distr::Distribution;

/// A good archived solution around which explorations sample.
#[derive(Debug, Clone)]
pub(super) struct Centre {
    pub(super) x: Vec<f64>,
    /// The distance to its d-th nearest good neighbour (the spacing of the
    /// basins around it).
    pub(super) r: f64,
    /// Its d nearest good neighbours (indices into the centres), nearest first.
    pub(super) nearest: Vec<usize>,
}

/// A sub-policy proposed by an exploration batch, waiting for its hill-valley
/// tests against the solutions already found.
///
/// The tests run one per batch, nearest reference first, and the first that
/// finds no valley rejects the candidate: most candidates of a late exploration
/// lie in a basin already found, and its nearest reference shows it for three
/// evaluations instead of three per reference (on CEC 2013 problem 9 the
/// probes of all tests at once took 23% of the budget).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Candidate {
    pub(super) comp: SubPolicy,
    /// Its tests, nearest reference first.
    pub(super) tests: Vec<HillValleyTest>,
    /// The tests passed so far; `tests[passed]` is evaluated next.
    pub(super) passed: usize,
    /// Its anchor's novelty, when the exploration had basin models to measure
    /// it against ([`super::basins`]).
    pub(super) novelty: Option<f64>,
}

/// One hill-valley test of a candidate against a reference.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct HillValleyTest {
    /// The reference's reward.
    pub(super) reward: f64,
    /// The reference when it is a found solution (archived, or a live
    /// sub-policy's best sample); `None` for a better anchor of the
    /// candidate's own cluster.
    pub(super) solution: Option<Vec<f64>>,
    /// The probe points on the segment from the candidate's anchor to it.
    pub(super) probes: Vec<Vec<f64>>,
}

/// How little a found basin explains a sub-policy on probation: its anchor's
/// novelty when basins were modelled ([`super::basins`]), else
/// `|x - y|^2 / (R(y) - R(x))` for its anchor `x` and reference `y` (infinite
/// when the anchor is the better).
fn probation_score(c: &SubPolicy) -> f64 {
    match &c.suspect {
        Some(Suspect {
            novelty: Some(v), ..
        }) => *v,
        Some(p) if p.reference_reward > c.best_reward => {
            p.start * p.start / (p.reference_reward - c.best_reward)
        }
        Some(_) => f64::INFINITY,
        None => f64::NEG_INFINITY,
    }
}

/// `n` probes evenly spaced inside the segment from `a` to `b`, at
/// `t = k / (n + 1)` (Maree et al. 2018).
pub(super) fn segment_probes(a: &[f64], b: &[f64], n: usize) -> Vec<Vec<f64>> {
    (1..=n)
        .map(|k| {
            let t = k as f64 / (n + 1) as f64;
            a.iter().zip(b).map(|(u, v)| u + t * (v - u)).collect()
        })
        .collect()
}

impl DpReps {
    /// Appends an exploration batch to `points` and returns its size: uniform in
    /// the box, and once at least 2 d good solutions are archived, partly around
    /// them (`exploration.neighbour_fraction`), partly difference proposals
    /// (`exploration.difference_fraction`).
    pub(super) fn exploration_batch(
        &self,
        points: &mut Vec<Vec<f64>>,
        rng: &mut ChaCha8Rng,
    ) -> usize {
        let d = self.bounds.dim();
        // Each exploration that found nothing new doubles the next one (up to
        // 2^doublings times the base size), so that smaller basins are sampled
        // densely enough to be seen. The size check of the run
        // (`crate::sizes`) has refused a largest batch that does not fit.
        let doublings = self.empty_explorations.min(self.params.doublings(d));
        let n = self.params.explore_size(d) << doublings.min(usize::BITS as usize - 1);
        let centres = self.neighbour_centres();
        let around = if centres.is_empty() {
            0
        } else {
            (self.params.exploration.neighbour_fraction * n as f64).round() as usize
        };
        // The first `differences` of them are difference proposals.
        let differences =
            (self.params.exploration.difference_fraction * around as f64).round() as usize;
        for i in 0..around {
            if i < differences {
                points.push(self.difference_sample(&centres, rng));
            } else {
                let c = &centres[rng.random_range(0..centres.len())];
                points.push(self.neighbour_sample(c, rng));
            }
        }
        for _ in around..n {
            let x: Vec<f64> = (0..d)
                .map(|j| self.bounds.lower[j] + rng.random::<f64>() * self.widths[j])
                .collect();
            points.push(x);
        }
        n
    }

    /// An exploration batch: its DP clusters become candidate sub-policies, each
    /// with hill-valley tests against the nearest solutions already found.
    pub(super) fn explore(
        &self,
        points: &[Vec<f64>],
        rewards: &[f64],
        live: &[SubPolicy],
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<Candidate>> {
        // Once basins are modelled, in `exploration.novelty_from_dim`
        // dimensions or more, the samples they do not explain carry the
        // weight, the anchors and the probation (module docs of `basins`),
        // in one round of every `exploration.novelty_period`.
        let novel = if self
            .params
            .novelty_ranks(self.bounds.dim(), self.empty_explorations)
        {
            novelty(&self.basins, points, rewards)
        } else {
            None
        };
        let modelled = novel.is_some();
        let nu = novel.unwrap_or_else(|| rewards.to_vec());
        let sol = self.explore_weights(&nu)?;
        let lower = self.bounds.lower.clone();
        let widths = self.widths.clone();
        let whiten = move |x: &[f64], out: &mut [f64]| {
            for j in 0..x.len() {
                out[j] = (x[j] - lower[j]) / widths[j];
            }
        };
        let clusters = self.dp_clusters(
            points,
            &sol.weights,
            sol.ess,
            &whiten,
            self.params.exploration.sweeps,
            rng,
        )?;
        // References: good archived solutions (within the report tolerance of the
        // best; a basin whose sub-policy stalled short of its optimum may be
        // explored again) and the live sub-policies' best samples.
        let refs: Vec<(&[f64], f64)> = self
            .good_archived()
            .into_iter()
            .map(|s| (s.x.as_slice(), s.reward))
            .chain(live.iter().map(|c| (c.best_x.as_slice(), c.best_reward)))
            .collect();
        let n_probes = self.params.exploration.hill_valley_probes;
        let mut out = Vec::new();
        for m in &clusters {
            let mut base = self.child(points, rewards, &sol.weights, m, None)?;
            base.spread = None;
            // Anchors: the cluster's best samples (the first is `base.best_x`).
            let mut anchors = m.clone();
            anchors.sort_by(|&a, &b| nu[b].total_cmp(&nu[a]));
            anchors.truncate(self.params.exploration.anchors.max(1));
            for (a, &i) in anchors.iter().enumerate() {
                let x = &points[i];
                let mut near: Vec<(f64, usize)> = refs
                    .iter()
                    .enumerate()
                    .map(|(k, (y, _))| (dist(y, x), k))
                    .collect();
                near.sort_by(|p, q| p.0.total_cmp(&q.0));
                let mut tests: Vec<(f64, f64, &[f64], bool)> = near
                    .iter()
                    .take(self.params.exploration.hill_valley_references)
                    .map(|&(r, k)| (r, refs[k].1, refs[k].0, true))
                    .collect();
                // Every better anchor of the cluster is a reference too, so that
                // one exploration proposes one candidate per basin it sampled
                // (hill-valley clustering, Maree et al. 2018).
                tests.extend(
                    anchors[..a]
                        .iter()
                        .map(|&j| (dist(x, &points[j]), rewards[j], points[j].as_slice(), false)),
                );
                tests.sort_by(|p, q| p.0.total_cmp(&q.0));
                let tests = tests
                    .into_iter()
                    .map(|(_, reward, y, found)| HillValleyTest {
                        reward,
                        solution: found.then(|| y.to_vec()),
                        probes: segment_probes(x, y, n_probes),
                    })
                    .collect();
                let comp = if anchors.len() == 1 {
                    base.clone()
                } else {
                    let others = refs.iter().map(|(y, _)| *y).chain(
                        anchors
                            .iter()
                            .filter(|&&j| j != i)
                            .map(|&j| points[j].as_slice()),
                    );
                    self.anchored(&base, x, rewards[i], others)?
                };
                out.push(Candidate {
                    comp,
                    tests,
                    passed: 0,
                    novelty: modelled.then_some(nu[i]),
                });
            }
        }
        Ok(out)
    }

    /// The exploration batch's REPS weights: the KL bound `explore_epsilon`,
    /// lowered when its effective sample size is below `explore_min_ess` times
    /// `explore_samples` until it reaches that floor, so that heavy-tailed
    /// rewards still leave particles in several basins.
    fn explore_weights(&self, rewards: &[f64]) -> Result<RepsSolution> {
        let target =
            self.params.exploration.min_ess * self.params.explore_size(self.bounds.dim()) as f64;
        RepsDual::new(rewards)?.solve_with_min_ess(self.params.exploration.epsilon, target)
    }

    /// A candidate sub-policy centred on an anchor sample `x`: the cluster's
    /// covariance scaled by `s^2`, `s = min(1, m / (3 sqrt(d)))`, where `m` is the
    /// Mahalanobis distance (under that covariance) from `x` to the nearest other
    /// anchor or reference, so that the sub-policy starts inside its own basin
    /// (`s` at least 1e-3: an anchor on top of another is a duplicate, which the
    /// hill-valley test rejects).
    fn anchored<'a>(
        &self,
        base: &SubPolicy,
        x: &[f64],
        reward: f64,
        others: impl Iterator<Item = &'a [f64]>,
    ) -> Result<SubPolicy> {
        let at_x = GaussianSearch::new(
            x.to_vec(),
            base.dist.cov().to_vec(),
            self.bounds.clone(),
            self.params.max_resamples,
        )?;
        let mut scratch = vec![0.0; x.len()];
        let m = others
            .map(|y| mahalanobis2(&at_x, y, &mut scratch).sqrt())
            .fold(f64::INFINITY, f64::min);
        let s = (m / (3.0 * (x.len() as f64).sqrt())).clamp(1e-3, 1.0);
        // Scale the factor, not the covariance: refactorising a nearly singular
        // covariance after scaling can lose its last pivot to rounding.
        let cov: Vec<f64> = base.dist.cov().iter().map(|v| v * s * s).collect();
        let factor: Vec<f64> = base.dist.chol().as_slice().iter().map(|v| v * s).collect();
        let mut comp = base.clone();
        comp.dist = at_x;
        comp.dist
            .set(x.to_vec(), cov, Cholesky::from_factor(factor, x.len())?)?;
        comp.best_x = x.to_vec();
        comp.best_reward = reward;
        Ok(comp)
    }

    /// Keeps `cand`, just rejected by a found solution, as the round's
    /// candidate for probation (see [`super::subpolicy::Suspect`]) if the found
    /// basins explain it less than the one kept: the larger novelty once basins
    /// are modelled, before that the larger `|x - y|^2 / (R(y) - R(x))`. On a quadratic top at `y` that ratio is the
    /// same for every point of the slope (the inverse curvature), so a
    /// candidate whose reward is too high for its distance from `y` lies near
    /// another top. (The best-rewarded rejected candidate instead lies, most
    /// often, in the widest basin already found: on 20-D funnels, 6 of 6
    /// probations so chosen were duplicates. Putting every rejected anchor of
    /// a round on probation in turn spent 4 000 evaluations on each, and the
    /// anchors of one cluster mostly share a basin.)
    pub(super) fn keep_rejected(&mut self, cand: Candidate) {
        let test = &cand.tests[cand.passed];
        let Some(reference) = &test.solution else {
            return;
        };
        let mut comp = cand.comp;
        comp.suspect = Some(Suspect {
            reference: reference.clone(),
            reference_reward: test.reward,
            start: dist(&comp.best_x, reference),
            novelty: cand.novelty,
            retest: None,
            cleared: false,
        });
        if self
            .rejected
            .as_ref()
            .is_none_or(|r| probation_score(r) < probation_score(&comp))
        {
            self.rejected = Some(Box::new(comp));
        }
    }

    /// The hill-valley test (Maree et al. 2018, "Real-valued evolutionary
    /// multi-modal optimization driven by hill-valley clustering") of the
    /// candidate's next reference: the candidate lies in that reference's basin
    /// when no probe on the segment between them is worse than both ends.
    /// Returns whether a valley separates them.
    pub(super) fn passes_hill_valley(cand: &Candidate, probe_rewards: &[f64]) -> bool {
        let ref_reward = cand.tests[cand.passed].reward;
        let floor = cand.comp.best_reward.min(ref_reward);
        probe_rewards.iter().any(|v| *v < floor)
    }

    /// The good archived solutions (within `report_tolerance` of the best), each
    /// with its d nearest good neighbours, when there are at least 2 d of them.
    pub(super) fn neighbour_centres(&self) -> Vec<Centre> {
        let good = self.good_archived();
        let d = self.bounds.dim();
        if good.len() < 2 * d {
            return Vec::new();
        }
        good.iter()
            .enumerate()
            .map(|(i, a)| {
                let mut ds: Vec<(f64, usize)> = good
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(j, b)| (dist(&a.x, &b.x), j))
                    .collect();
                ds.sort_by(|p, q| p.0.total_cmp(&q.0));
                ds.truncate(d);
                Centre {
                    x: a.x.clone(),
                    r: ds[ds.len() - 1].0,
                    nearest: ds.into_iter().map(|(_, j)| j).collect(),
                }
            })
            .collect()
    }

    /// One point around a found solution (see `neighbour_fraction`), inside the
    /// box (redrawn up to `max_resamples` times, then clamped).
    pub(super) fn neighbour_sample(&self, centre: &Centre, rng: &mut ChaCha8Rng) -> Vec<f64> {
        let c = &centre.x;
        let mut x = c.clone();
        for _ in 0..=self.params.max_resamples {
            let z: Vec<f64> = (0..c.len())
                .map(|_| rand_distr::StandardNormal.sample(rng))
                .collect();
            let norm = z.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-300);
            let rho = centre.r * (0.5 + 1.5 * rng.random::<f64>());
            for j in 0..c.len() {
                x[j] = c[j] + rho * z[j] / norm;
            }
            if self.bounds.contains(&x) {
                return x;
            }
        }
        self.bounds.clamp(&mut x);
        x
    }

    /// A difference proposal (see `difference_fraction`): `a + (b - c)` for
    /// random found solutions a and c and b one of c's d nearest, the step from
    /// c to b repeated at a, plus a normal jitter of `exploration.difference_jitter` times
    /// the step. A proposal outside the box or within a quarter of
    /// the step of a found solution is redrawn (up to `max_resamples` times,
    /// then a neighbour sample is drawn instead).
    pub(super) fn difference_sample(&self, centres: &[Centre], rng: &mut ChaCha8Rng) -> Vec<f64> {
        let n = centres.len();
        let mut x = vec![0.0; self.bounds.dim()];
        for _ in 0..=self.params.max_resamples {
            let a = &centres[rng.random_range(0..n)].x;
            let c = &centres[rng.random_range(0..n)];
            let b = &centres[c.nearest[rng.random_range(0..c.nearest.len())]].x;
            let step = dist(b, &c.x);
            // Jittered, so that the few distinct proposals of a small archive are
            // not many copies of one point (which no DP cluster can be fitted to).
            let jitter = self.params.exploration.difference_jitter * step / (x.len() as f64).sqrt();
            for j in 0..x.len() {
                let z: f64 = rand_distr::StandardNormal.sample(rng);
                x[j] = a[j] + (b[j] - c.x[j]) + jitter * z;
            }
            if self.bounds.contains(&x) && centres.iter().all(|y| dist(&y.x, &x) > 0.25 * step) {
                return x;
            }
        }
        self.neighbour_sample(&centres[rng.random_range(0..n)], rng)
    }
}
