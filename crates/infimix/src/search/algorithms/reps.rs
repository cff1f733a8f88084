//! Episodic REPS with one Gaussian search distribution (thesis section 3.1;
//! Peters et al. 2010), as an [`AskTell`] state machine.
//!
//! Each iteration:
//! 1. `ask`: draw `N` points `theta_i ~ q = N(mu, Sigma)` inside the box
//!    ([`GaussianSearch`]);
//! 2. `tell`: given their rewards `R_i`, solve the REPS dual for `eta`
//!    ([`solve_reps`], thesis 3.1.2) and refit `mu, Sigma` by the weighted
//!    maximum-likelihood estimate with weights `d_i ∝ exp(R_i / eta)` and the
//!    unbiased normaliser `Z` ([`weighted_gaussian_fit`], thesis 3.1.3).
//!
//! Randomness: the batch of iteration `k` is drawn from
//! `ChaCha8Rng::seed_from_u64(seed)` on stream `k` (`set_stream(k)`), so the
//! state needs no generator state to be checkpointed and a run is
//! reproducible from its seed.

use crate::error::{Error, Result, check_finite};
use crate::problems::Bounds;
use crate::search::ask_tell::{
    AskTell, IterationDiagnostics, Solution, StopReason, check_rewards, flag, pending_batch,
    reward_stats,
};
use crate::search::gaussian::{GaussianSaved, GaussianSearch};
use crate::search::params::{
    Checked, ConvergenceParams, at_least, below_ln_n, check_dim, positive,
};
use crate::search::reps::{RepsRegime, solve_reps, weighted_gaussian_fit};
use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Hyperparameters of [`Reps`]. Every field has a default; unknown fields are
/// rejected when deserialising (e.g. from a run file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RepsParams {
    /// The KL bound `epsilon` of each update (thesis 3.1.1). Default `0.5`: a
    /// common choice for a single Gaussian (the thesis uses `0.1` for its
    /// mixtures, to keep components from converging prematurely; smaller is
    /// slower and safer). Must be positive and below `ln(N)`, the largest KL
    /// `N` samples can have.
    pub epsilon: f64,
    /// The number `N` of samples per iteration. Default `max(20, 2 d (d + 3))`,
    /// four times the `d (d + 3) / 2` parameters of a full Gaussian: with
    /// `epsilon = 0.5` the REPS weights keep an effective sample size of about
    /// `N / 2` (0.43 to 0.54 N measured on quadratics in d = 1..20), so about
    /// two effective samples per parameter. With `N = 10 d` the covariance
    /// collapsed before the mean reached the optimum on 17 of 40 seeds of a
    /// 10-dimensional quadratic; with the default, on none of 20 seeds in each
    /// of d = 1, 3, 5, 10, 20. At least 2.
    pub population: Option<usize>,
    /// Where the search starts (`[algorithm.start]`).
    pub start: StartParams,
    /// When the search has converged (`[algorithm.convergence]`): every
    /// standard deviation below `std_tolerance * width_j` is
    /// [`StopReason::Converged`]; a batch whose rewards span at most
    /// `reward_tolerance` is [`StopReason::FlatRewards`]. Defaults `1e-8` and
    /// `0` (only exactly equal rewards).
    pub convergence: ConvergenceParams,
    /// The regularisation of a singular covariance: `diag((ridge * width_j)^2)`
    /// (then 10, 100, ... times that) is added when the weighted covariance is
    /// not positive definite (see [`weighted_gaussian_fit`]). Default `1e-10`,
    /// below `convergence.std_tolerance` so that a collapse is still reported
    /// as converged.
    pub ridge: f64,
    /// The number of redraws of a sample outside the box before it is clamped
    /// onto the box (see [`GaussianSearch`]). Default 20.
    pub max_resamples: usize,
}

/// Where a single Gaussian starts (`[algorithm.start]`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StartParams {
    /// The initial mean. Default: the centre of the box. Must lie in the box.
    pub mean: Option<Vec<f64>>,
    /// The initial standard deviations (the initial covariance is diagonal).
    /// Default `width_j / 4`: close to the standard deviation `width / sqrt(12)`
    /// of the uniform distribution on the box, with 95% of each coordinate's
    /// mass inside it when started at the centre.
    pub std: Option<Vec<f64>>,
}

impl Default for RepsParams {
    fn default() -> Self {
        RepsParams {
            epsilon: 0.5,
            population: None,
            start: StartParams::default(),
            convergence: ConvergenceParams::strict(),
            ridge: 1e-10,
            max_resamples: 20,
        }
    }
}

impl RepsParams {
    /// The default population size `max(20, 2 d (d + 3))` for dimension `d`.
    pub fn default_population(d: usize) -> usize {
        (2 * d * (d + 3)).max(20)
    }

    /// The population `N` for dimension `d`.
    pub fn population(&self, d: usize) -> usize {
        self.population
            .unwrap_or_else(|| Self::default_population(d))
    }
    /// The algorithm on `bounds`, its random numbers drawn from `seed`: these
    /// hyperparameters checked for the box's dimension, then the run built.
    pub fn build(&self, bounds: crate::problems::Bounds, seed: u64) -> Result<Reps> {
        let d = bounds.dim();
        Reps::new(self.validate(d)?, bounds, seed)
    }

    /// Checks the hyperparameters for dimension `d`: `N >= 2`, `0 < epsilon <
    /// ln N`, the tolerances, a positive ridge, and starting values of
    /// dimension `d` (the mean is checked against the box when the run is built).
    pub fn validate(&self, d: usize) -> Result<Checked<Self>> {
        let population = self.population(d);
        at_least("reps", "population", population, 2)?;
        positive("reps", "epsilon", self.epsilon)?;
        below_ln_n("reps", self.epsilon, population)?;
        self.convergence.validate("reps")?;
        positive("reps", "ridge", self.ridge)?;
        for (name, v) in [
            ("start.mean", &self.start.mean),
            ("start.std", &self.start.std),
        ] {
            if let Some(v) = v {
                if v.len() != d {
                    return Err(Error::param(format!(
                        "reps: {name} has {} values but the problem has {d} dimensions",
                        v.len()
                    )));
                }
                check_finite(&format!("reps: {name} values"), v)?;
            }
        }
        Ok(Checked::new(self.clone(), d))
    }
}

/// The estimate made by the last update.
#[derive(Debug, Clone, PartialEq)]
struct LastUpdate {
    /// `sum_i p_i R_i` with the REPS weights of the last batch.
    weighted_reward: f64,
    /// Whether the last batch's rewards were flat (see `reward_tolerance`).
    flat: bool,
}

/// Episodic REPS with a Gaussian search distribution (name `"reps"`); see the
/// module documentation.
///
/// [`AskTell::solutions`] returns the mean `mu` with weight 1 and, as its
/// reward, the REPS-weighted mean reward `sum_i p_i R_i` of the last batch:
/// the importance-sampling estimate of the expected reward of the updated
/// distribution. Near a smooth maximum it is below `R(mu)` by about
/// `tr(A Sigma)` for a local curvature `A`, which vanishes as the distribution
/// converges. Empty before the first `tell`.
#[derive(Debug, Clone, PartialEq)]
pub struct Reps {
    params: RepsParams,
    seed: u64,
    population: usize,
    ridge: Vec<f64>,
    widths: Vec<f64>,
    dist: GaussianSearch,
    pending: Option<Vec<Vec<f64>>>,
    iteration: usize,
    evaluations: usize,
    last: Option<LastUpdate>,
}

impl Reps {
    /// The initial state on the box `bounds`, its random numbers drawn from `seed`.
    pub fn new(params: Checked<RepsParams>, bounds: Bounds, seed: u64) -> Result<Self> {
        let d = check_dim("reps", &params, &bounds)?;
        let params = params.into_inner();
        let widths = bounds.widths();
        let population = params.population(d);
        let mean = match &params.start.mean {
            None => bounds.center(),
            Some(m) => {
                if let Some(j) = (0..d).find(|&j| m[j] < bounds.lower[j] || m[j] > bounds.upper[j])
                {
                    return Err(Error::param(format!(
                        "reps: start.mean[{j}] = {} is outside the bounds [{}, {}]",
                        m[j], bounds.lower[j], bounds.upper[j]
                    )));
                }
                m.clone()
            }
        };
        let std = match &params.start.std {
            None => widths.iter().map(|w| w / 4.0).collect::<Vec<_>>(),
            Some(s) => s.clone(),
        };
        let dist = GaussianSearch::diagonal(mean, &std, bounds, params.max_resamples)
            .map_err(|e| Error::param(format!("reps: start.std: {e}")))?;
        let ridge = widths.iter().map(|w| (params.ridge * w).powi(2)).collect();
        Ok(Reps {
            params,
            seed,
            population,
            ridge,
            widths,
            dist,
            pending: None,
            iteration: 0,
            evaluations: 0,
            last: None,
        })
    }

    /// The hyperparameters.
    pub fn params(&self) -> &RepsParams {
        &self.params
    }

    /// The population size `N`.
    pub fn population(&self) -> usize {
        self.population
    }

    /// The current search distribution.
    pub fn distribution(&self) -> &GaussianSearch {
        &self.dist
    }

    /// The largest `sqrt(Sigma_jj) / width_j`.
    pub fn max_relative_std(&self) -> f64 {
        self.dist
            .stds()
            .iter()
            .zip(&self.widths)
            .map(|(s, w)| s / w)
            .fold(0.0, f64::max)
    }
}

impl AskTell for Reps {
    fn name(&self) -> &'static str {
        "reps"
    }

    fn dim(&self) -> usize {
        self.dist.dim()
    }

    fn ask(&mut self) -> Result<Vec<Vec<f64>>> {
        if let Some(batch) = &self.pending {
            return Ok(batch.clone());
        }
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(self.iteration as u64);
        let batch = self.dist.sample_batch(self.population, &mut rng);
        self.pending = Some(batch.clone());
        Ok(batch)
    }

    fn tell(&mut self, rewards: &[f64]) -> Result<IterationDiagnostics> {
        let batch = pending_batch(self.pending.as_ref())?;
        check_rewards(rewards, batch.len())?;
        // Everything below is computed before any state changes.
        let sol = solve_reps(rewards, self.params.epsilon)?;
        let d = self.dim();
        let flat: Vec<f64> = batch.iter().flatten().copied().collect();
        let fit = weighted_gaussian_fit(&flat, d, &sol.weights, &self.ridge)?;
        let n = rewards.len();
        let weighted_reward: f64 = sol.weights.iter().zip(rewards).map(|(p, r)| p * r).sum();
        let (mean_reward, best, worst) = reward_stats(rewards);

        self.dist.set(fit.mean, fit.cov, fit.chol)?;
        self.pending = None;
        self.iteration += 1;
        self.evaluations += n;
        self.last = Some(LastUpdate {
            weighted_reward,
            flat: best - worst <= self.params.convergence.reward_tolerance,
        });
        Ok(IterationDiagnostics {
            iteration: self.iteration,
            evaluations: self.evaluations,
            mean_reward,
            best_reward: best,
            components: 1,
            eta: Some(sol.eta),
            kl: Some(sol.kl),
            ess: Some(sol.ess),
            extra: vec![
                ("weighted_reward".into(), weighted_reward),
                ("max_relative_std".into(), self.max_relative_std()),
                ("dual_iterations".into(), sol.iterations as f64),
                ("ridge_multiplier".into(), fit.ridge_multiplier),
                ("greedy".into(), flag(sol.regime == RepsRegime::Greedy)),
            ],
        })
    }

    fn solutions(&self) -> Vec<Solution> {
        match &self.last {
            None => Vec::new(),
            Some(last) => vec![Solution {
                x: self.dist.mean().to_vec(),
                reward: last.weighted_reward,
                weight: 1.0,
            }],
        }
    }

    fn stop_reasons(&self) -> Vec<StopReason> {
        let mut out = Vec::new();
        if self.max_relative_std() < self.params.convergence.std_tolerance {
            out.push(StopReason::Converged);
        }
        if self.last.as_ref().is_some_and(|l| l.flat) {
            out.push(StopReason::FlatRewards);
        }
        out
    }

    fn components(&self) -> Vec<crate::search::ask_tell::ComponentView> {
        vec![crate::search::ask_tell::ComponentView {
            weight: 1.0,
            mean: self.dist.mean().to_vec(),
            cov: self.dist.cov().to_vec(),
        }]
    }

    fn iteration(&self) -> usize {
        self.iteration
    }

    fn evaluations(&self) -> usize {
        self.evaluations
    }
}

/// The saved form of a [`Reps`] run in state files (see [`crate::persist`]):
/// what the run cannot recompute from its hyperparameters and box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RepsSaved {
    params: RepsParams,
    seed: u64,
    bounds: Bounds,
    distribution: GaussianSaved,
    /// The points of a pending batch: only in files written before `asked`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pending: Option<Vec<Vec<f64>>>,
    /// Whether a batch is pending; its points, drawn from stream t of the seed
    /// at iteration t, are asked again when the file is read (see
    /// [`crate::search::algorithms::dp_reps::DpRepsSaved`]).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    asked: bool,
    iteration: usize,
    evaluations: usize,
    last: Option<LastSaved>,
}

/// The last update of a [`Reps`] run, saved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct LastSaved {
    weighted_reward: f64,
    flat: bool,
}

impl From<&Reps> for RepsSaved {
    fn from(r: &Reps) -> Self {
        RepsSaved {
            params: r.params.clone(),
            seed: r.seed,
            bounds: r.dist.bounds().clone(),
            distribution: r.dist.saved(),
            pending: None,
            asked: r.pending.is_some(),
            iteration: r.iteration,
            evaluations: r.evaluations,
            last: r.last.as_ref().map(|l| LastSaved {
                weighted_reward: l.weighted_reward,
                flat: l.flat,
            }),
        }
    }
}

impl RepsSaved {
    /// The run, checked against its hyperparameters and box.
    pub fn restore(self) -> Result<Reps> {
        let d = self.bounds.dim();
        let mut r = Reps::new(self.params.validate(d)?, self.bounds.clone(), self.seed)?;
        r.dist = GaussianSearch::restore(self.distribution, self.bounds, r.params.max_resamples)?;
        if let Some(p) = &self.pending {
            crate::saved::check_points("reps: the pending batch", p, d)?;
        }
        r.pending = self.pending;
        r.iteration = self.iteration;
        r.evaluations = self.evaluations;
        r.last = self.last.map(|l| LastUpdate {
            weighted_reward: l.weighted_reward,
            flat: l.flat,
        });
        if self.asked {
            if r.pending.is_some() {
                return Err(Error::input(
                    "reps: the state has both a pending batch and the mark to ask it again",
                ));
            }
            r.ask()?;
        }
        Ok(r)
    }
}
