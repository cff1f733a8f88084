//! `dp-reps-thesis`: infinite-mixture REPS exactly as the thesis describes it
//! (sections 4.1, 5.2, 5.3), kept for reproduction; `dp-reps` is the method that
//! works.
//!
//! One iteration:
//! 1. draw n = 500 samples from the search distribution, the mixture of the
//!    sub-policies theta_k = (mu_k, Sigma_k) with weights proportional to their
//!    counts n_k (the first batch is uniform on the box, "the initial data
//!    distribution");
//! 2. one global REPS dual over all n rewards with epsilon = 0.1 (thesis 3.1), the
//!    weights d_i = exp(R_i / eta) normalised to mean 1;
//! 3. 150 sweeps of the thesis's Gibbs sampler (Algorithm 1, uncollapsed, fixed
//!    alpha_0, no split-merge), started from the labels of the sub-policies that drew
//!    the samples, with the prior NIW(0, 4.5, I, d + 1); the REPS weights enter only
//!    the component posteriors ("we apply them to the parameters of the inverse
//!    scale matrix Lambda right before the update step (3.a)", section 4.1.2), the
//!    labels use plain counts;
//! 4. the new search distribution is the last sweep's theta_k.
//!
//! The run stops after `iterations` iterations (100 in the thesis).

use crate::dpmm::concentration::Concentration;
use crate::dpmm::gibbs::SplitMergeParams;
use crate::dpmm::gibbs::{GibbsParams, GibbsSampler, Init, Variant, Weighting};
use crate::dpmm::mixture::Mixture;
use crate::error::{Error, Result, check_finite};
use crate::niw::NiwPrior;
use crate::problems::Bounds;
use crate::search::ask_tell::{
    AskTell, IterationDiagnostics, Solution, StopReason, check_rewards, pending_batch, reward_stats,
};
use crate::search::mixture_search::MixtureSearch;
use crate::search::params::{Checked, at_least, check_dim, fraction, positive};
use crate::search::reps::solve_reps;
use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Hyperparameters of [`DpRepsThesis`]; the defaults are the thesis's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DpRepsThesisParams {
    /// The DP concentration alpha_0, fixed (the thesis runs 10, 15 and 11). Default 10.
    pub alpha_0: f64,
    /// The KL bound of the one global REPS update. Default 0.1.
    pub epsilon: f64,
    /// Samples per iteration. Default 500.
    pub samples: usize,
    /// Gibbs sweeps per iteration. Default 150.
    pub sweeps: usize,
    /// Iterations of the optimisation loop. Default 100.
    pub iterations: usize,
    /// Sub-policies with at least this mixture weight are reported as solutions
    /// (the thesis shows the clusters holding more than 5% of the data). Default 0.05.
    pub min_solution_weight: f64,
    /// Redraws of an out-of-box sample before clamping. Default 20.
    pub max_resamples: usize,
}

impl Default for DpRepsThesisParams {
    fn default() -> Self {
        DpRepsThesisParams {
            alpha_0: 10.0,
            epsilon: 0.1,
            samples: 500,
            sweeps: 150,
            iterations: 100,
            min_solution_weight: 0.05,
            max_resamples: 20,
        }
    }
}
impl DpRepsThesisParams {
    /// The algorithm on `bounds`, its random numbers drawn from `seed`: these
    /// hyperparameters checked for the box's dimension, then the run built.
    pub fn build(&self, bounds: crate::problems::Bounds, seed: u64) -> Result<DpRepsThesis> {
        let d = bounds.dim();
        DpRepsThesis::new(self.validate(d)?, bounds, seed)
    }

    /// Checks the hyperparameters: `alpha_0 > 0`, `0 < epsilon`, at least 2
    /// samples, one sweep and one iteration, a solution weight in `[0, 1]`
    /// (none depends on the dimension).
    pub fn validate(&self, d: usize) -> Result<Checked<Self>> {
        Concentration::Fixed(self.alpha_0).validate()?;
        const A: &str = "dp-reps-thesis";
        positive(A, "epsilon", self.epsilon)?;
        at_least(A, "samples", self.samples, 2)?;
        at_least(A, "sweeps", self.sweeps, 1)?;
        at_least(A, "iterations", self.iterations, 1)?;
        fraction(A, "min_solution_weight", self.min_solution_weight)?;
        Ok(Checked::new(self.clone(), d))
    }
}

/// The thesis's infinite-mixture REPS (name `"dp-reps-thesis"`).
#[derive(Debug, Clone, PartialEq)]
pub struct DpRepsThesis {
    params: DpRepsThesisParams,
    seed: u64,
    bounds: Bounds,
    search: Option<MixtureSearch>,
    pending: Option<(Vec<usize>, Vec<Vec<f64>>)>,
    /// Per sub-policy of the current distribution: the weighted mean reward of the
    /// samples it held at the end of the last fit.
    component_rewards: Vec<f64>,
    iteration: usize,
    evaluations: usize,
}

impl DpRepsThesis {
    /// A new run on `bounds`, its random numbers drawn from `seed`.
    pub fn new(params: Checked<DpRepsThesisParams>, bounds: Bounds, seed: u64) -> Result<Self> {
        check_dim("dp-reps-thesis", &params, &bounds)?;
        Ok(DpRepsThesis {
            params: params.into_inner(),
            seed,
            bounds,
            search: None,
            pending: None,
            component_rewards: Vec::new(),
            iteration: 0,
            evaluations: 0,
        })
    }

    /// The current search distribution (None before the first update).
    pub fn mixture(&self) -> Option<&Mixture> {
        self.search.as_ref().map(|s| s.mixture())
    }

    fn rng(&self, purpose: u64) -> ChaCha8Rng {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(2 * self.iteration as u64 + purpose);
        rng
    }
}

impl AskTell for DpRepsThesis {
    fn name(&self) -> &'static str {
        "dp-reps-thesis"
    }

    fn dim(&self) -> usize {
        self.bounds.dim()
    }

    fn ask(&mut self) -> Result<Vec<Vec<f64>>> {
        if let Some((_, x)) = &self.pending {
            return Ok(x.clone());
        }
        if self.iteration >= self.params.iterations {
            return Ok(Vec::new());
        }
        let mut rng = self.rng(0);
        let n = self.params.samples;
        let (labels, x) = match &self.search {
            None => (
                vec![0; n],
                MixtureSearch::uniform_batch(&self.bounds, n, &mut rng),
            ),
            Some(s) => s.sample_batch(n, &mut rng),
        };
        self.pending = Some((labels, x.clone()));
        Ok(x)
    }

    fn tell(&mut self, rewards: &[f64]) -> Result<IterationDiagnostics> {
        let (labels, x) = pending_batch(self.pending.as_ref())?;
        check_rewards(rewards, x.len())?;
        let d = self.dim();
        let flat: Vec<f64> = x.iter().flatten().copied().collect();
        check_finite("asked points", &flat)?;
        let sol = solve_reps(rewards, self.params.epsilon)?;
        let n = rewards.len() as f64;
        let weights: Vec<f64> = sol.weights.iter().map(|p| p * n).collect();
        let mut rng = self.rng(1);
        let params = GibbsParams {
            concentration: Concentration::Fixed(self.params.alpha_0),
            split_merge: SplitMergeParams::disabled(),
            variant: Variant::Uncollapsed,
            weighting: Weighting::StatisticsOnly,
        };
        let init = if self.search.is_none() {
            Init::Sequential
        } else {
            Init::Labels(labels.clone())
        };
        let mut sampler = GibbsSampler::new(
            NiwPrior::thesis(d)?,
            &flat,
            Some(&weights),
            params,
            &init,
            &mut rng,
        )?;
        for _ in 0..self.params.sweeps {
            sampler.sweep(&mut rng)?;
        }
        let mixture = sampler.sampled_mixture()?;
        let final_labels = sampler.labels();
        let k = mixture.n_components();
        let mut num = vec![0.0; k];
        let mut den = vec![0.0; k];
        for (i, &l) in final_labels.iter().enumerate() {
            num[l] += sol.weights[i] * rewards[i];
            den[l] += sol.weights[i];
        }
        let component_rewards = num
            .iter()
            .zip(&den)
            .map(|(a, b)| if *b > 0.0 { a / b } else { f64::NEG_INFINITY })
            .collect();
        let search = MixtureSearch::new(mixture, self.bounds.clone(), self.params.max_resamples)?;
        // Everything succeeded: commit.
        self.search = Some(search);
        self.component_rewards = component_rewards;
        self.pending = None;
        self.iteration += 1;
        self.evaluations += rewards.len();
        let (mean_reward, best_reward, _) = reward_stats(rewards);
        Ok(IterationDiagnostics {
            iteration: self.iteration,
            evaluations: self.evaluations,
            mean_reward,
            best_reward,
            components: k,
            eta: Some(sol.eta),
            kl: Some(sol.kl),
            ess: Some(sol.ess),
            extra: vec![("alpha".into(), self.params.alpha_0)],
        })
    }

    /// The sub-policy means holding at least `min_solution_weight` of the mixture,
    /// with the REPS-weighted mean reward of their samples in the last fit.
    fn solutions(&self) -> Vec<Solution> {
        let Some(s) = &self.search else {
            return Vec::new();
        };
        let m = s.mixture();
        let mut out: Vec<Solution> = m
            .components()
            .iter()
            .zip(m.weights())
            .zip(&self.component_rewards)
            .filter(|((_, w), _)| **w >= self.params.min_solution_weight)
            .map(|((c, w), r)| Solution {
                x: c.mean().to_vec(),
                reward: *r,
                weight: *w,
            })
            .collect();
        out.sort_by(|a, b| {
            b.reward
                .partial_cmp(&a.reward)
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        out
    }

    fn stop_reasons(&self) -> Vec<StopReason> {
        if self.iteration >= self.params.iterations {
            vec![StopReason::MaxIterations]
        } else {
            Vec::new()
        }
    }

    fn components(&self) -> Vec<crate::search::ask_tell::ComponentView> {
        let Some(s) = &self.search else {
            return Vec::new();
        };
        let m = s.mixture();
        m.components()
            .iter()
            .zip(m.weights())
            .map(|(c, w)| {
                let cov = c.covariance();
                let d = cov.nrows();
                crate::search::ask_tell::ComponentView {
                    weight: *w,
                    mean: c.mean().to_vec(),
                    cov: (0..d * d).map(|i| cov[(i / d, i % d)]).collect(),
                }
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

/// The saved form of a [`DpRepsThesis`] run in state files (see
/// [`crate::persist`]): the fitted mixture keeps its Cholesky factors
/// ([`Mixture`]'s own saved form), so that a restored run continues bit for bit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DpRepsThesisSaved {
    params: DpRepsThesisParams,
    seed: u64,
    bounds: Bounds,
    mixture: Option<Mixture>,
    pending: Option<PendingSaved>,
    #[serde(with = "crate::saved::float::vec")]
    component_rewards: Vec<f64>,
    iteration: usize,
    evaluations: usize,
}

/// A pending batch of [`DpRepsThesis`]: the points and the sub-policy that drew each.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PendingSaved {
    labels: Vec<usize>,
    points: Vec<Vec<f64>>,
}

impl From<&DpRepsThesis> for DpRepsThesisSaved {
    fn from(a: &DpRepsThesis) -> Self {
        DpRepsThesisSaved {
            params: a.params.clone(),
            seed: a.seed,
            bounds: a.bounds.clone(),
            mixture: a.search.as_ref().map(|s| s.mixture().clone()),
            pending: a.pending.as_ref().map(|(labels, points)| PendingSaved {
                labels: labels.clone(),
                points: points.clone(),
            }),
            component_rewards: a.component_rewards.clone(),
            iteration: a.iteration,
            evaluations: a.evaluations,
        }
    }
}

impl DpRepsThesisSaved {
    /// The run, checked against its hyperparameters and box.
    pub fn restore(self) -> Result<DpRepsThesis> {
        let d = self.bounds.dim();
        let mut a = DpRepsThesis::new(self.params.validate(d)?, self.bounds.clone(), self.seed)?;
        let k = self.mixture.as_ref().map_or(0, |m| m.n_components());
        if self.component_rewards.len() != k {
            return Err(Error::input(format!(
                "dp-reps-thesis: {} sub-policy rewards for {k} sub-policies",
                self.component_rewards.len()
            )));
        }
        a.search = self
            .mixture
            .map(|m| MixtureSearch::new(m, self.bounds, a.params.max_resamples))
            .transpose()?;
        if let Some(p) = &self.pending {
            crate::saved::check_points("dp-reps-thesis: the pending batch", &p.points, d)?;
            let max_label = if k == 0 { 1 } else { k };
            if p.labels.len() != p.points.len() || p.labels.iter().any(|&l| l >= max_label) {
                return Err(Error::input(
                    "dp-reps-thesis: the pending batch's labels do not match its points and sub-policies",
                ));
            }
        }
        a.pending = self.pending.map(|p| (p.labels, p.points));
        a.component_rewards = self.component_rewards;
        a.iteration = self.iteration;
        a.evaluations = self.evaluations;
        Ok(a)
    }
}
