//! `dp-reps`: infinite-mixture REPS that finds and keeps every optimum
//! (infimix's default algorithm; the derivation and every departure from the
//! thesis, with its reason, are in `docs/algorithm.md`).
//!
//! The search distribution is a mixture of Gaussian sub-policies whose number is
//! not fixed: it is inferred, every iteration, by Dirichlet-process mixture fits
//! (collapsed Gibbs with split-merge moves, [`crate::dpmm::gibbs`]) of the
//! REPS-reweighted samples. One iteration:
//!
//! 1. **Ask.** Every live sub-policy k draws `population` points from
//!    N(mu_k, Sigma_k) inside the box (the gating is uniform over the live
//!    sub-policies, so that no mode is starved). When no sub-policy is alive, an
//!    exploration batch of `exploration.samples` points is drawn uniformly in the box
//!    (half of it around the found solutions once 2 d are archived,
//!    `exploration.neighbour_fraction`: at their spacing, and, for half of those, at a found
//!    solution plus the step between two found neighbours, `exploration.difference_fraction`).
//! 2. **REPS per sub-policy** (thesis 3.1): the dual is solved on each
//!    sub-policy's own samples, with its own eta_k and KL bound epsilon, giving
//!    weights p_i ∝ exp(R_i / eta_k).
//! 3. **DP refit per sub-policy.** The weighted samples are turned into ESS
//!    particles by systematic resampling ([`crate::search::resample`]), whitened by the
//!    sub-policy's own factor (x -> L_k^{-1} (x - mu_k)), and fitted by a DP mixture
//!    with the data-scaled default prior ([`crate::niw::NiwPrior::from_data`]) and a
//!    Gamma(1, 1) prior on alpha. When the fit finds two or more clusters with at
//!    least `mixture.min_particles` particles each, the sub-policy splits into one child per
//!    cluster (the weighted maximum-likelihood Gaussian of its members, thesis
//!    3.1.3); otherwise it is updated by the weighted Gaussian fit of all its samples.
//!    An exploration batch is fitted the same way (whitened by the box); the best
//!    `exploration.anchors` samples of each cluster are candidate sub-policies, and a
//!    candidate becomes one only when hill-valley probes separate it from the
//!    nearest found solutions and from the better anchors of its cluster
//!    (hill-valley clustering, Maree et al. 2018; one test per batch, nearest
//!    first, until one puts it in a known basin), so that one exploration starts
//!    one sub-policy per basin it sampled.
//! 4. **Merge and retire.** Two sub-policies whose means lie within one standard
//!    deviation of each other (both ways) are the same mode: the worse is dropped;
//!    so is a sub-policy whose mean comes within one standard deviation of a good
//!    archived solution.
//!    A sub-policy has converged when its standard deviations all fall below
//!    `convergence.std_tolerance` times the box width and its batch's rewards span at most
//!    `convergence.reward_tolerance` (or, whatever the rewards, below `retirement.std_floor`); a converged
//!    sub-policy, or one whose best reward has not improved for `retirement.stall_iterations`
//!    iterations, is retired: its best sample joins the archive of solutions
//!    (merged with any archived solution within `duplicate_radius` times the box
//!    diagonal).
//!
//! Solutions are the archive and the live sub-policies' best samples, without
//! duplicates, keeping those within `report_tolerance` of the best reward.

mod archive;
mod basins;
mod explore;
mod params;
mod saved;
mod subpolicy;

pub use params::{
    DpRepsParams, ExplorationParams, HIGH_DIMENSIONAL, MixtureParams, RetirementParams,
};
pub use saved::DpRepsSaved;

use crate::error::{Result, check_finite};
use crate::linalg::euclidean as dist;
use crate::problems::Bounds;
use crate::search::ask_tell::{
    AskTell, ComponentView, IterationDiagnostics, Solution, StopReason, check_rewards,
    pending_batch, reward_stats,
};
use crate::search::params::{Checked, check_dim};
use explore::Candidate;
use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;
use subpolicy::{SubPolicy, mahalanobis2};

/// What a part of the batch is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Group {
    Explore,
    SubPolicy(usize),
    /// The hill-valley probes of candidate k.
    Probe(usize),
    /// The repeated hill-valley probes of sub-policy k, on probation.
    Retest(usize),
}

#[derive(Debug, Clone, PartialEq)]
struct Batch {
    points: Vec<Vec<f64>>,
    /// (purpose, start, length) of each part of `points`.
    groups: Vec<(Group, usize, usize)>,
}

/// Counts of one iteration's events.
#[derive(Debug, Clone, Copy, Default)]
struct Events {
    spawned: usize,
    splits: usize,
    merged: usize,
    retired: usize,
    stalled: usize,
    local: usize,
    rejected: usize,
    probation: usize,
}

/// Infinite-mixture REPS (name `"dp-reps"`); see the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct DpReps {
    params: DpRepsParams,
    seed: u64,
    bounds: Bounds,
    widths: Vec<f64>,
    diagonal: f64,
    sub_policies: Vec<SubPolicy>,
    archive: Vec<Solution>,
    candidates: Vec<Candidate>,
    pending: Option<Batch>,
    iteration: usize,
    evaluations: usize,
    explorations: usize,
    /// Exploration batches in a row that spawned no sub-policy.
    empty_explorations: usize,
    /// Sub-policies spawned so far by the exploration whose candidates are
    /// being tested.
    round_spawned: usize,
    /// The most promising candidate of that exploration rejected by a found
    /// solution, on probation should the round spawn nothing
    /// ([`subpolicy::Suspect`]).
    rejected: Option<Box<SubPolicy>>,
    /// The basins of the good solutions sub-policies converged on, which the
    /// exploration's novelty is measured against ([`basins`]).
    basins: Vec<basins::BasinModel>,
}

impl DpReps {
    /// A new run on the box `bounds`, its random numbers drawn from `seed`.
    pub fn new(params: Checked<DpRepsParams>, bounds: Bounds, seed: u64) -> Result<Self> {
        check_dim("dp-reps", &params, &bounds)?;
        let params = params.into_inner();
        let widths = bounds.widths();
        let diagonal = widths.iter().map(|w| w * w).sum::<f64>().sqrt();
        Ok(DpReps {
            params,
            seed,
            bounds,
            widths,
            diagonal,
            sub_policies: Vec::new(),
            archive: Vec::new(),
            candidates: Vec::new(),
            pending: None,
            iteration: 0,
            evaluations: 0,
            explorations: 0,
            empty_explorations: 0,
            round_spawned: 0,
            rejected: None,
            basins: Vec::new(),
        })
    }

    /// The hyperparameters.
    pub fn params(&self) -> &DpRepsParams {
        &self.params
    }

    /// The archived (retired) solutions.
    pub fn archive(&self) -> &[Solution] {
        &self.archive
    }

    fn rng(&self, purpose: u64) -> ChaCha8Rng {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(2 * self.iteration as u64 + purpose);
        rng
    }

    fn ridge(&self) -> Vec<f64> {
        self.widths
            .iter()
            .map(|w| (self.params.ridge * w).powi(2))
            .collect()
    }

    fn max_relative_std(&self, c: &SubPolicy) -> f64 {
        c.dist
            .stds()
            .iter()
            .zip(&self.widths)
            .map(|(s, w)| s / w)
            .fold(0.0, f64::max)
    }

    /// One iteration's update from the rewards of `batch` (the pending one).
    /// `tell` calls it on a copy of the state, which it keeps only on success, so
    /// this moves the archive out of `self` instead of copying it.
    fn apply(&mut self, batch: &Batch, rewards: &[f64]) -> Result<IterationDiagnostics> {
        let mut rng = self.rng(1);
        let mut ev = Events::default();
        let mut next: Vec<SubPolicy> = Vec::new();
        let mut candidates: Vec<Candidate> = Vec::new();
        // An exploration round ends when its candidates have been tested (or when
        // it produced none): `Some(spawned)` then.
        let mut round_done: Option<usize> = None;
        let tested = batch
            .groups
            .iter()
            .any(|(g, _, _)| matches!(g, Group::Probe(_)));
        // Per sub-policy on probation whose test was repeated: whether a valley
        // separates it from its reference (the `Retest` parts come before the
        // `SubPolicy` parts).
        let mut verdicts: Vec<Option<bool>> = vec![None; self.sub_policies.len()];
        // A sub-policy on probation retired as a new good solution.
        let mut confirmed = false;
        for &(g, start, len) in &batch.groups {
            let pts = &batch.points[start..start + len];
            let rw = &rewards[start..start + len];
            match g {
                Group::Retest(k) => {
                    if let Some((floor, _)) = self.sub_policies[k]
                        .suspect
                        .as_ref()
                        .and_then(|s| s.retest.as_ref())
                    {
                        verdicts[k] = Some(rw.iter().any(|v| v < floor));
                    }
                }
                Group::SubPolicy(k) => {
                    let c = &self.sub_policies[k];
                    let suspect = match verdicts[k] {
                        // In its reference's basin after all: dropped.
                        Some(false) => {
                            ev.merged += 1;
                            continue;
                        }
                        // A basin of its own: no more tests.
                        Some(true) => c.suspect.clone().map(|mut s| {
                            s.cleared = true;
                            s.retest = None;
                            s
                        }),
                        None => c.suspect.clone(),
                    };
                    let mut children = self.update_component(c, pts, rw, &mut rng, &mut ev)?;
                    for child in &mut children {
                        child.suspect = suspect.clone();
                    }
                    next.extend(children);
                }
                Group::Probe(k) => {
                    let mut cand = self.candidates[k].clone();
                    if !Self::passes_hill_valley(&cand, rw) {
                        ev.rejected += 1;
                        self.keep_rejected(cand);
                    } else if cand.passed + 1 == cand.tests.len() {
                        ev.spawned += 1;
                        next.push(cand.comp);
                    } else {
                        cand.passed += 1;
                        candidates.push(cand);
                    }
                }
                Group::Explore => {
                    self.round_spawned = 0;
                    self.rejected = None;
                    for cand in self.explore(pts, rw, &next, &mut rng)? {
                        if cand.tests.is_empty() {
                            ev.spawned += 1;
                            next.push(cand.comp);
                        } else {
                            candidates.push(cand);
                        }
                    }
                }
            }
        }
        // An exploration round ends when none of its candidates is left to test.
        let explored = batch.groups.iter().any(|(g, _, _)| *g == Group::Explore);
        if (explored || tested) && candidates.is_empty() {
            let spawned = self.round_spawned + ev.spawned;
            if spawned == 0
                && let Some(c) = self.rejected.take()
            {
                ev.probation += 1;
                next.push(*c);
            }
            self.rejected = None;
            round_done = Some(spawned);
        }
        // Merge sub-policies that are the same mode.
        next.sort_by(|a, b| {
            b.best_reward
                .partial_cmp(&a.best_reward)
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        let radius = self.params.duplicate_radius * self.diagonal;
        let mut scratch = vec![0.0; self.bounds.dim()];
        let mut kept: Vec<SubPolicy> = Vec::new();
        for c in next {
            let same = kept.iter().any(|k| {
                dist(&k.best_x, &c.best_x) <= radius
                    || (mahalanobis2(&k.dist, c.dist.mean(), &mut scratch) < 1.0
                        && mahalanobis2(&c.dist, k.dist.mean(), &mut scratch) < 1.0)
            });
            if same {
                ev.merged += 1;
            } else {
                kept.push(c);
            }
        }
        kept.truncate(self.params.max_sub_policies);
        // Retire converged or stalled sub-policies.
        let iteration = self.iteration + 1;
        let mut live = Vec::new();
        let mut archive = std::mem::take(&mut self.archive);
        let best_found = archive
            .iter()
            .map(|s| s.reward)
            .chain(kept.iter().map(|c| c.best_reward))
            .fold(f64::NEG_INFINITY, f64::max);
        for mut c in kept {
            // A sub-policy whose mean is within one standard deviation of a good
            // archived solution is converging onto that solution again (the
            // one-way form of the merge rule above): it is dropped. Archived
            // local optima do not count: a sub-policy climbing past one towards
            // a better top is not on its way there (on CEC 2013 problem 8 the
            // unfound global optima lie 0.2 to 0.9 from archived local ones), and
            // a basin retired short of its top may be searched again.
            if archive.iter().any(|s| {
                s.reward >= best_found - self.params.report_tolerance
                    && mahalanobis2(&c.dist, &s.x, &mut scratch) < 1.0
            }) {
                ev.merged += 1;
                continue;
            }
            let std = self.max_relative_std(&c);
            let spread = c.spread.unwrap_or(f64::INFINITY);
            let converged = std < self.params.retirement.std_floor
                || (std < self.params.convergence.std_tolerance
                    && spread <= self.params.convergence.reward_tolerance);
            let stalled = iteration - c.last_improved.min(iteration)
                > self.params.retirement.stall_iterations;
            let gap = best_found - c.best_reward;
            let local = self.params.retirement.local_gap_ratio > 0.0
                && gap > self.params.report_tolerance
                && gap > self.params.retirement.local_gap_ratio * spread;
            if converged || stalled || local {
                ev.retired += 1;
                if local && !converged {
                    ev.local += 1;
                } else if !converged {
                    ev.stalled += 1;
                }
                let good = c.best_reward >= best_found - self.params.report_tolerance;
                let suspect = c.suspect.is_some();
                // Basins are modelled only where the novelty uses them: the
                // models (a d x d Gaussian each) would otherwise grow the state
                // of every run for nothing.
                if converged && good && self.params.novelty_applies(self.bounds.dim()) {
                    self.basins.push(basins::BasinModel {
                        top: c.best_x.clone(),
                        reward: c.best_reward,
                        shape: c.dist.clone(),
                    });
                }
                let new = Self::archive_insert(&mut archive, c.best_x, c.best_reward, radius);
                // A sub-policy on probation that ends as a new good solution
                // was in a basin of its own worth reporting: a new mode for the
                // stop rule. A new local optimum is not: on a landscape of many
                // local optima an empty round's probation often climbs to one,
                // and counting it would keep every such run from stopping.
                confirmed |= suspect && good && new;
            } else {
                if let Some(s) = &mut c.suspect
                    && s.retest.is_none()
                    && !s.cleared
                    && dist(&c.best_x, &s.reference) <= 0.5 * s.start
                {
                    s.retest = Some((
                        c.best_reward.min(s.reference_reward),
                        explore::segment_probes(
                            &c.best_x,
                            &s.reference,
                            self.params.exploration.hill_valley_probes,
                        ),
                    ));
                }
                live.push(c);
            }
        }
        let n = rewards.len();
        let (mean_reward, best, _) = reward_stats(rewards);
        self.sub_policies = live;
        self.candidates = candidates;
        self.archive = archive;
        self.iteration = iteration;
        self.evaluations += n;
        if explored {
            self.explorations += 1;
        }
        self.round_spawned += ev.spawned;
        match round_done {
            Some(0) => self.empty_explorations += 1,
            Some(_) => self.empty_explorations = 0,
            None => {}
        }
        if confirmed {
            self.empty_explorations = 0;
        }
        Ok(IterationDiagnostics {
            iteration: self.iteration,
            evaluations: self.evaluations,
            mean_reward,
            best_reward: best,
            components: self.sub_policies.len(),
            eta: None,
            kl: None,
            ess: None,
            extra: vec![
                ("archived".into(), self.archive.len() as f64),
                ("spawned".into(), ev.spawned as f64),
                ("splits".into(), ev.splits as f64),
                ("merged".into(), ev.merged as f64),
                ("retired".into(), ev.retired as f64),
                ("rejected".into(), ev.rejected as f64),
                ("probation".into(), ev.probation as f64),
                ("stalled".into(), ev.stalled as f64),
                ("local".into(), ev.local as f64),
                ("explored".into(), if explored { 1.0 } else { 0.0 }),
            ],
        })
    }
}

impl AskTell for DpReps {
    fn name(&self) -> &'static str {
        "dp-reps"
    }

    fn dim(&self) -> usize {
        self.bounds.dim()
    }

    fn ask(&mut self) -> Result<Vec<Vec<f64>>> {
        if let Some(b) = &self.pending {
            return Ok(b.points.clone());
        }
        let d = self.dim();
        let mut rng = self.rng(0);
        let mut points = Vec::new();
        let mut groups = Vec::new();
        for (k, c) in self.candidates.iter().enumerate() {
            let start = points.len();
            points.extend(c.tests[c.passed].probes.iter().cloned());
            groups.push((Group::Probe(k), start, points.len() - start));
        }
        for (k, c) in self.sub_policies.iter().enumerate() {
            if let Some((_, probes)) = c.suspect.as_ref().and_then(|s| s.retest.as_ref()) {
                let start = points.len();
                points.extend(probes.iter().cloned());
                groups.push((Group::Retest(k), start, probes.len()));
            }
        }
        if self.sub_policies.is_empty() && self.candidates.is_empty() {
            let n = self.exploration_batch(&mut points, &mut rng);
            groups.push((Group::Explore, points.len() - n, n));
        }
        let lambda = self.params.population(d);
        for (k, c) in self.sub_policies.iter().enumerate() {
            let start = points.len();
            points.extend(c.dist.sample_batch(lambda, &mut rng));
            groups.push((Group::SubPolicy(k), start, lambda));
        }
        self.pending = Some(Batch {
            points: points.clone(),
            groups,
        });
        Ok(points)
    }

    fn tell(&mut self, rewards: &[f64]) -> Result<IterationDiagnostics> {
        let batch = pending_batch(self.pending.take())?;
        // Work on a copy (without the batch, which is only read) so that an error
        // leaves the state exactly as it was.
        let result = check_rewards(rewards, batch.points.len())
            .and_then(|()| {
                let flat: Vec<f64> = batch.points.iter().flatten().copied().collect();
                check_finite("asked points", &flat)
            })
            .and_then(|()| {
                let mut next = self.clone();
                let diag = next.apply(&batch, rewards)?;
                Ok((next, diag))
            });
        match result {
            Ok((next, diag)) => {
                *self = next;
                Ok(diag)
            }
            Err(e) => {
                self.pending = Some(batch);
                Err(e)
            }
        }
    }

    fn solutions(&self) -> Vec<Solution> {
        let radius = self.params.duplicate_radius * self.diagonal;
        let mut all = self.archive.clone();
        for c in &self.sub_policies {
            Self::archive_insert(&mut all, c.best_x.clone(), c.best_reward, radius);
        }
        let best = all
            .iter()
            .map(|s| s.reward)
            .fold(f64::NEG_INFINITY, f64::max);
        let mut out: Vec<Solution> = all
            .into_iter()
            .filter(|s| s.reward >= best - self.params.report_tolerance)
            .collect();
        out.sort_by(|a, b| {
            b.reward
                .partial_cmp(&a.reward)
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        let k = out.len() as f64;
        for s in &mut out {
            s.weight = 1.0 / k;
        }
        out
    }

    /// [`StopReason::Converged`] once `exploration.stop_after_empty`
    /// exploration batches in a row found no new mode (every basin the
    /// exploration sees, up to its largest batch size by default, is already
    /// solved), of each ranking: once basins are modelled and the rounds
    /// alternate between novelty and reward (`exploration.novelty_period`),
    /// `stop_after_empty` times the period. Only the stop changes, not the
    /// rounds, so a run to the whole budget is the same either way (CEC 2013
    /// P18-P20, 10 seeds, with `stop_after_empty` rounds in all: peak ratio
    /// 0.633, 0.463, 0.287 at the stop against 0.667, 0.550, 0.313 with the
    /// whole budget; docs/cec2013.md).
    fn stop_reasons(&self) -> Vec<StopReason> {
        let period = if self.basins.is_empty() {
            1
        } else {
            self.params.exploration.novelty_period.max(1)
        };
        let rounds = self
            .params
            .stop_after_empty(self.bounds.dim())
            .saturating_mul(period);
        if rounds > 0 && self.empty_explorations >= rounds {
            vec![StopReason::Converged]
        } else {
            Vec::new()
        }
    }

    fn components(&self) -> Vec<ComponentView> {
        let k = self.sub_policies.len() as f64;
        self.sub_policies
            .iter()
            .map(|c| ComponentView {
                weight: 1.0 / k,
                mean: c.dist.mean().to_vec(),
                cov: c.dist.cov().to_vec(),
            })
            .collect()
    }

    fn iteration(&self) -> usize {
        self.iteration
    }

    fn evaluations(&self) -> usize {
        self.evaluations
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::search::gaussian::GaussianSearch;

    /// A run on [-1, 1]^2 with one archived solution at `(0.3, 0.3)` of reward
    /// `archived_reward` and one live sub-policy centred 0.05 from it (standard
    /// deviation 0.1), told the rewards `-|x - (0.3, 0.3)|^2` for 5 iterations.
    /// Returns the iteration after which the sub-policy was gone, if it was.
    fn sub_policy_near_an_archived_solution(archived_reward: f64) -> (DpReps, Option<usize>) {
        let bounds = Bounds::new(vec![-1.0; 2], vec![1.0; 2]).unwrap();
        let mut a = DpReps::new(
            DpRepsParams::default().validate(2).unwrap(),
            bounds.clone(),
            0,
        )
        .unwrap();
        a.archive.push(Solution {
            x: vec![0.3, 0.3],
            reward: archived_reward,
            weight: 0.0,
        });
        let mean = vec![0.35, 0.3];
        a.sub_policies.push(SubPolicy {
            dist: GaussianSearch::new(mean.clone(), vec![0.01, 0.0, 0.0, 0.01], bounds, 20)
                .unwrap(),
            best_x: mean,
            best_reward: -0.0025,
            last_improved: 0,
            spread: None,
            suspect: None,
        });
        for it in 1..=5 {
            let xs = a.ask().unwrap();
            let r: Vec<f64> = xs
                .iter()
                .map(|x| -(x[0] - 0.3).powi(2) - (x[1] - 0.3).powi(2))
                .collect();
            a.tell(&r).unwrap();
            if a.sub_policies.is_empty() {
                return (a, Some(it));
            }
        }
        (a, None)
    }

    /// `stop_after_empty` empty rounds stop a run (16 in 6 dimensions), but
    /// once a basin is modelled and the rounds alternate between novelty and
    /// reward, that many of each: 32.
    #[test]
    fn the_stop_waits_for_empty_rounds_of_each_ranking() {
        let d = 6;
        let bounds = Bounds::cube(d, -1.0, 1.0).unwrap();
        let k = DpRepsParams::default().stop_after_empty(d);
        assert_eq!(
            (DpRepsParams::default().stop_after_empty(d - 1), k),
            (6, 16)
        );
        let mut a = DpReps::new(
            DpRepsParams::default().validate(d).unwrap(),
            bounds.clone(),
            0,
        )
        .unwrap();
        let stops = |a: &DpReps| !a.stop_reasons().is_empty();
        a.empty_explorations = k;
        assert!(stops(&a));
        let mut cov = vec![0.0; d * d];
        for j in 0..d {
            cov[j * d + j] = 1e-6;
        }
        a.basins.push(basins::BasinModel {
            top: vec![0.0; d],
            reward: 0.0,
            shape: GaussianSearch::new(vec![0.0; d], cov, bounds, 0).unwrap(),
        });
        assert!(!stops(&a));
        a.empty_explorations = 2 * k - 1;
        assert!(!stops(&a));
        a.empty_explorations = 2 * k;
        assert!(stops(&a));
    }

    /// Dropped within a few iterations, long before it could converge (its
    /// standard deviation is still about 0.04, against 2e-4 for convergence).
    #[test]
    fn a_sub_policy_converging_onto_a_good_archived_solution_is_dropped() {
        let (a, gone) = sub_policy_near_an_archived_solution(0.0);
        assert!(gone.is_some(), "{:?}", a.sub_policies);
        assert_eq!(a.archive.len(), 1, "{:?}", a.archive);
        assert_eq!(a.archive[0].reward, 0.0);
    }

    /// Two found optima 0.4 apart in [0, 1] (CEC 2013 problem 2, seed 3, after
    /// its first explorations) leave one valid difference: 0.5 - 0.4 = 0.1. The
    /// proposals must lie about it, a few hundredths apart, not be copies of one
    /// point, which no DP cluster can be fitted to (that run then found 2 of 5).
    #[test]
    fn difference_proposals_of_a_small_archive_are_distinct_points_about_the_step() {
        let bounds = Bounds::new(vec![0.0], vec![1.0]).unwrap();
        let mut a = DpReps::new(DpRepsParams::default().validate(1).unwrap(), bounds, 0).unwrap();
        for x in [0.5, 0.9] {
            a.archive.push(Solution {
                x: vec![x],
                reward: 1.0,
                weight: 0.0,
            });
        }
        let centres = a.neighbour_centres();
        assert_eq!(centres.len(), 2);
        let mut rng = a.rng(0);
        let xs: Vec<f64> = (0..50)
            .map(|_| a.difference_sample(&centres, &mut rng)[0])
            .collect();
        assert!(xs.iter().all(|x| (x - 0.1).abs() < 0.1), "{xs:?}");
        let mut sorted = xs.clone();
        sorted.sort_by(f64::total_cmp);
        sorted.dedup();
        assert_eq!(sorted.len(), xs.len(), "{xs:?}");
        let sd = (xs.iter().map(|x| (x - 0.1).powi(2)).sum::<f64>() / 50.0).sqrt();
        assert!(sd > 0.01 && sd < 0.04, "{sd}");
    }

    /// Runs `a` on the quadratic top at (0.3, ..., 0.3) until it stops or has
    /// spent `budget`, and returns the size of each exploration batch it drew.
    fn exploration_sizes(a: &mut DpReps, budget: usize) -> Vec<usize> {
        let mut sizes = Vec::new();
        while a.stop_reasons().is_empty() && a.evaluations() < budget {
            let xs = a.ask().unwrap();
            let batch = a.pending.as_ref().unwrap();
            sizes.extend(
                batch
                    .groups
                    .iter()
                    .filter(|(g, _, _)| *g == Group::Explore)
                    .map(|&(_, _, len)| len),
            );
            let r: Vec<f64> = xs
                .iter()
                .map(|x| -x.iter().map(|v| (v - 0.3).powi(2)).sum::<f64>())
                .collect();
            a.tell(&r).unwrap();
        }
        sizes
    }

    /// With the defaults, a run on one quadratic top stops only after an
    /// exploration of the largest size (2^doublings times the first) found
    /// nothing: smaller ones miss the small basins (issue 23).
    #[test]
    fn the_default_stop_comes_after_an_exploration_of_the_largest_size() {
        let bounds = Bounds::new(vec![-1.0], vec![1.0]).unwrap();
        let params = DpRepsParams::default();
        let largest = params.explore_size(1) << params.doublings(1);
        let mut a = DpReps::new(params.validate(1).unwrap(), bounds, 0).unwrap();
        let sizes = exploration_sizes(&mut a, 100_000);
        assert_eq!(a.stop_reasons(), vec![StopReason::Converged], "{sizes:?}");
        assert_eq!(sizes.last(), Some(&largest), "{sizes:?}");
        assert_eq!(a.solutions().len(), 1);
    }

    /// From [`HIGH_DIMENSIONAL`] dimensions on, an empty exploration
    /// does not double the next (a larger uniform batch only samples the
    /// found basins more densely there), and the run still stops by itself
    /// once the rounds of each ranking have found nothing.
    #[test]
    fn in_high_dimension_explorations_keep_their_size_and_the_run_stops() {
        let d = HIGH_DIMENSIONAL;
        let bounds = Bounds::cube(d, -1.0, 1.0).unwrap();
        let params = DpRepsParams::default();
        assert_eq!((params.doublings(d - 1), params.doublings(d)), (5, 0));
        let base = params.explore_size(d);
        let mut a = DpReps::new(params.validate(d).unwrap(), bounds, 0).unwrap();
        let sizes = exploration_sizes(&mut a, 400_000);
        assert_eq!(a.stop_reasons(), vec![StopReason::Converged], "{sizes:?}");
        // The first round and at least the empty ones of the stop.
        assert!(sizes.len() > params.stop_after_empty(d), "{sizes:?}");
        assert!(sizes.iter().all(|&n| n == base), "{sizes:?}");
        assert_eq!(a.solutions().len(), 1);
    }

    #[test]
    fn an_archived_local_optimum_does_not_stop_a_sub_policy() {
        // The archived point is 10 below the sub-policy's rewards: a local optimum
        // (as if the reward had another top nearby), which must not block it.
        let (a, gone) = sub_policy_near_an_archived_solution(-10.0);
        assert_eq!(gone, None, "{:?}", a.archive);
        assert_eq!(a.sub_policies.len(), 1);
    }
}
