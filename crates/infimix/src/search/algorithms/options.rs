//! A finite mixture of `K` Gaussian options with a gating distribution on a
//! box, and the search that samples it and updates it by a rule of its own:
//! what `hireps` (one joint REPS problem over options and samples,
//! [`super::hireps`]) and `ladips` (one REPS problem per option and one for the
//! gating, [`super::ladips`]) share.
//!
//! **Sampling.** `N = K lambda` samples: option `o` draws `n_o` of them, the
//! counts `n_o` being `N pi(o)` rounded by largest remainders (stratified
//! sampling of the mixture; no random option labels). With `K = 1` the batch is
//! exactly the batch of `reps` with the same seed. The batch of iteration `k`
//! is drawn from `ChaCha8Rng::seed_from_u64(seed)` on stream `k`; the initial
//! means (for `K > 1`, uniform in the box) on stream `u64::MAX`.
//!
//! **Responsibilities.** `p~(o | theta_i) = pi(o) N(theta_i | mu_o, Sigma_o) /
//! sum_o' (...)` (densities of the untruncated Gaussians). Pairs whose
//! responsibility is below [`PRUNE`] times the sample's largest one are dropped
//! from the duals: their weight relative to that sample's dominant pair is at
//! most `(1e-30)^(1 + xi / eta)`.
//!
//! **Refits.** An option is refitted by the weighted Gaussian fit (thesis 3.1.3)
//! of the samples with its weights when their effective sample size is at least
//! `options.min_ess` (default `d + 1`, enough to estimate a full covariance);
//! otherwise it keeps its Gaussian.
//!
//! **Solutions.** Each option reports the best sample it drew that still lies
//! within three standard deviations (Mahalanobis distance `3 sqrt(d)`) of it:
//! an evaluated point, with its true reward (as `dp-reps` does). Options whose
//! points coincide (within `duplicate_radius` times the box diagonal) are one
//! solution. Weights are the gating weights.

use crate::error::{Error, Result, check_finite};
use crate::linalg::euclidean as dist;
use crate::problems::Bounds;
use crate::search::algorithms::reps::RepsParams;
use crate::search::ask_tell::{
    AskTell, ComponentView, IterationDiagnostics, Solution, StopReason, check_rewards,
    pending_batch, reward_stats,
};
use crate::search::gaussian::{GaussianSaved, GaussianSearch};
use crate::search::params::{Checked, ConvergenceParams, check_dim, non_negative, positive};
use crate::search::reps::weighted_gaussian_fit;
use crate::special::LN_2PI;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

/// The default number of options `K` of `hireps` and `ladips`.
pub const DEFAULT_OPTIONS: usize = 8;

/// The largest number of options accepted.
pub const MAX_OPTIONS: usize = 4096;

/// Responsibilities below this fraction of a sample's largest are dropped.
pub const PRUNE: f64 = 1e-30;

/// The options of a mixture search (`[algorithm.options]` of `hireps` and `ladips`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OptionsParams {
    /// The number of options `K` (fixed; `hireps:K` and `ladips:K` set it).
    /// Default 8. With `K = 1` the search is `reps`.
    pub k: usize,
    /// Samples per option and iteration, `lambda` (the batch is `K lambda`).
    /// Default `max(20, 2 d (d + 3))`, the `reps` population.
    pub population: Option<usize>,
    /// An option is refitted only when the effective sample size of its weights
    /// is at least this. Default `d + 1`.
    pub min_ess: Option<f64>,
    /// The initial means, one per option. Default: the centre of the box for
    /// `K = 1`, uniform in the box otherwise.
    pub means: Option<Vec<Vec<f64>>>,
    /// The initial standard deviations (the same for every option). Default
    /// `width_j / 4 K^(-1/d)`, so that the K options together cover about the box.
    pub std: Option<Vec<f64>>,
    /// Ridge for singular covariances, times the box width. Default `1e-10`.
    pub ridge: f64,
    /// Redraws of a sample outside the box before it is clamped. Default 20.
    pub max_resamples: usize,
    /// Solutions closer than this times the box diagonal are one. Default `1e-3`.
    pub duplicate_radius: f64,
}

impl Default for OptionsParams {
    fn default() -> Self {
        OptionsParams {
            k: DEFAULT_OPTIONS,
            population: None,
            min_ess: None,
            means: None,
            std: None,
            ridge: 1e-10,
            max_resamples: 20,
            duplicate_radius: 1e-3,
        }
    }
}

impl OptionsParams {
    /// Samples per option, `lambda`, for dimension `d`.
    pub fn population(&self, d: usize) -> usize {
        self.population
            .unwrap_or_else(|| RepsParams::default_population(d))
    }

    /// The effective sample size an option's weights need for a refit.
    pub fn min_ess(&self, d: usize) -> f64 {
        self.min_ess.unwrap_or((d + 1) as f64)
    }

    /// Checks the options of `algo` for dimension `d` (the initial means are
    /// checked against the box when the run is built).
    pub fn validate(&self, algo: &str, d: usize) -> Result<()> {
        let k = self.k;
        if k == 0 || k > MAX_OPTIONS {
            return Err(Error::param(format!(
                "{algo}: options.k = {k}; the number of options K must be 1..={MAX_OPTIONS}"
            )));
        }
        let lambda = self.population(d);
        if lambda < 2 {
            return Err(Error::param(format!(
                "{algo}: options.population = {lambda}; each option needs at least 2 samples"
            )));
        }
        let min_ess = self.min_ess(d);
        if !(min_ess.is_finite() && min_ess >= 1.0) {
            return Err(Error::param(format!(
                "{algo}: options.min_ess = {min_ess}; it must be a finite number >= 1"
            )));
        }
        positive(algo, "options.ridge", self.ridge)?;
        positive(algo, "options.duplicate_radius", self.duplicate_radius)?;
        if let Some(s) = &self.std
            && s.len() != d
        {
            return Err(Error::param(format!(
                "{algo}: options.std has {} values but the problem has {d} dimensions",
                s.len()
            )));
        }
        if let Some(m) = &self.means {
            if m.len() != k {
                return Err(Error::param(format!(
                    "{algo}: options.means has {} means but there are {k} options",
                    m.len()
                )));
            }
            for (o, mu) in m.iter().enumerate() {
                if mu.len() != d {
                    return Err(Error::param(format!(
                        "{algo}: initial mean {o} has {} values but the problem has {d} dimensions",
                        mu.len()
                    )));
                }
                check_finite("initial mean values", mu)?;
            }
        }
        Ok(())
    }
}

/// The hyperparameters that every [`OptionRule`] has: the KL bound `epsilon`
/// and the relative entropy bound `kappa` of its updates, its options and its
/// convergence test.
#[derive(Debug, Clone, Copy)]
pub struct RuleCommon<'a> {
    /// The KL bound of the update (> 0).
    pub epsilon: f64,
    /// The entropy bound relative to the current entropy (>= 0).
    pub kappa: f64,
    /// The options.
    pub options: &'a OptionsParams,
    /// The convergence test.
    pub convergence: &'a ConvergenceParams,
}

/// What an update of an [`OptionRule`] learns from: the mixture that drew the
/// batch, its settings, the batch and the batch's rewards.
#[derive(Debug, Clone, Copy)]
pub struct Told<'a> {
    /// The mixture the batch was drawn from.
    pub mixture: &'a OptionMixture,
    /// The settings of the options' refits.
    pub settings: &'a OptionSettings,
    /// The batch.
    pub batch: &'a Batch,
    /// One reward per point of the batch.
    pub rewards: &'a [f64],
}

impl<'a> Told<'a> {
    /// (mixture, settings, batch, rewards).
    pub fn parts(&self) -> (&'a OptionMixture, &'a OptionSettings, &'a Batch, &'a [f64]) {
        (self.mixture, self.settings, self.batch, self.rewards)
    }
}

/// [`OptionRule::common`] for hyperparameters with the fields `epsilon`,
/// `kappa`, `options` and `convergence` (those of `hireps` and `ladips`).
macro_rules! common_from_fields {
    () => {
        fn common(&self) -> $crate::search::algorithms::options::RuleCommon<'_> {
            $crate::search::algorithms::options::RuleCommon {
                epsilon: self.epsilon,
                kappa: self.kappa,
                options: &self.options,
                convergence: &self.convergence,
            }
        }
    };
}
pub(crate) use common_from_fields;

/// The update rule of a mixture search, and where its options and convergence
/// test are: implemented by the hyperparameters of `hireps` and `ladips`.
pub trait OptionRule: Clone {
    /// The algorithm's name.
    const NAME: &'static str;
    /// The hyperparameters every rule has.
    fn common(&self) -> RuleCommon<'_>;
    /// Checks the rule's own hyperparameters for dimension `d`, after the
    /// common ones have passed [`OptionRule::validate`]'s checks.
    fn check_own(&self, d: usize) -> Result<()>;
    /// The new mixture after the batch and its rewards, and the update's
    /// diagnostics.
    fn update(&self, told: &Told<'_>) -> Result<(OptionMixture, UpdateStats)>;

    /// The options.
    fn options(&self) -> &OptionsParams {
        self.common().options
    }

    /// The convergence test.
    fn convergence(&self) -> &ConvergenceParams {
        self.common().convergence
    }

    /// Checks the hyperparameters for dimension `d`: `epsilon > 0`,
    /// `kappa >= 0`, the options and the convergence test, then the rule's own
    /// ([`OptionRule::check_own`]).
    fn validate(&self, d: usize) -> Result<Checked<Self>> {
        let c = self.common();
        positive(Self::NAME, "epsilon", c.epsilon)?;
        non_negative(Self::NAME, "kappa", c.kappa)?;
        c.options.validate(Self::NAME, d)?;
        c.convergence.validate(Self::NAME)?;
        self.check_own(d)?;
        Ok(Checked::new(self.clone(), d))
    }

    /// The algorithm on `bounds`, its random numbers drawn from `seed`: these
    /// hyperparameters checked for the box's dimension, then the run built.
    fn build(&self, bounds: Bounds, seed: u64) -> Result<OptionSearch<Self>> {
        OptionSearch::new(self.validate(bounds.dim())?, bounds, seed)
    }
}

/// The diagnostics of one update of an [`OptionRule`].
#[derive(Debug, Clone, PartialEq)]
pub struct UpdateStats {
    /// The REPS temperature (its mean over the options for `ladips`).
    pub eta: f64,
    /// The KL divergence the update reports.
    pub kl: f64,
    /// The effective sample size it reports.
    pub ess: f64,
    /// Further values, as (name, value) pairs.
    pub extra: Vec<(String, f64)>,
}

/// The settings of a mixture search with the defaults that depend on the
/// dimension resolved, and the ridge in squared units.
#[derive(Debug, Clone, PartialEq)]
pub struct OptionSettings {
    /// Samples per option.
    pub lambda: usize,
    /// The effective sample size a refit needs.
    pub min_ess: f64,
    /// `(ridge * width_j)^2` per coordinate.
    pub ridge: Vec<f64>,
}

/// One option (sub-policy): its Gaussian and the best sample it drew.
#[derive(Debug, Clone, PartialEq)]
pub struct OptionPolicy {
    pub(crate) dist: GaussianSearch,
    pub(crate) best_x: Option<Vec<f64>>,
    pub(crate) best_reward: f64,
}

/// A finite mixture of options with a gating distribution, on a box.
#[derive(Debug, Clone, PartialEq)]
pub struct OptionMixture {
    pub(crate) options: Vec<OptionPolicy>,
    pub(crate) gating: Vec<f64>,
    pub(crate) bounds: Bounds,
    pub(crate) widths: Vec<f64>,
    pub(crate) diagonal: f64,
}

/// A pending batch: the points and the option that drew each.
#[derive(Debug, Clone, PartialEq)]
pub struct Batch {
    pub(crate) points: Vec<Vec<f64>>,
    pub(crate) labels: Vec<usize>,
}

/// A search with a finite mixture of options, updated by the rule `R`: `hireps`
/// and `ladips` (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct OptionSearch<R> {
    pub(crate) params: R,
    pub(crate) seed: u64,
    pub(crate) settings: OptionSettings,
    pub(crate) mixture: OptionMixture,
    pub(crate) pending: Option<Batch>,
    pub(crate) iteration: usize,
    pub(crate) evaluations: usize,
    /// Whether the last batch's rewards were flat (within
    /// `convergence.reward_tolerance`); `None` before the first update.
    pub(crate) flat: Option<bool>,
}

impl<R: OptionRule> OptionSearch<R> {
    /// The initial search on `bounds`, its random numbers drawn from `seed`.
    pub fn new(params: Checked<R>, bounds: Bounds, seed: u64) -> Result<Self> {
        let algo = R::NAME;
        let d = check_dim(algo, &params, &bounds)?;
        let params = params.into_inner();
        let p = params.options();
        let k = p.k;
        let widths = bounds.widths();
        let diagonal = widths.iter().map(|w| w * w).sum::<f64>().sqrt();
        let std: Vec<f64> = match &p.std {
            None => {
                let f = (k as f64).powf(-1.0 / d as f64) / 4.0;
                widths.iter().map(|w| w * f).collect()
            }
            Some(s) => s.clone(),
        };
        let means: Vec<Vec<f64>> = match &p.means {
            Some(m) => {
                if let Some(o) = m.iter().position(|mu| !bounds.contains(mu)) {
                    return Err(Error::param(format!(
                        "{algo}: initial mean {o} = {:?} is outside the bounds",
                        m[o]
                    )));
                }
                m.clone()
            }
            None if k == 1 => vec![bounds.center()],
            None => {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                rng.set_stream(u64::MAX);
                (0..k)
                    .map(|_| {
                        (0..d)
                            .map(|j| bounds.lower[j] + rng.random::<f64>() * widths[j])
                            .collect()
                    })
                    .collect()
            }
        };
        let options = means
            .into_iter()
            .map(|m| {
                Ok(OptionPolicy {
                    dist: GaussianSearch::diagonal(m, &std, bounds.clone(), p.max_resamples)
                        .map_err(|e| Error::param(format!("{algo}: options.std: {e}")))?,
                    best_x: None,
                    best_reward: f64::NEG_INFINITY,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let settings = OptionSettings {
            lambda: p.population(d),
            min_ess: p.min_ess(d),
            ridge: widths.iter().map(|w| (p.ridge * w).powi(2)).collect(),
        };
        let mixture = OptionMixture {
            options,
            gating: vec![1.0 / k as f64; k],
            bounds,
            widths,
            diagonal,
        };
        Ok(OptionSearch {
            params,
            seed,
            settings,
            mixture,
            pending: None,
            iteration: 0,
            evaluations: 0,
            flat: None,
        })
    }

    /// The hyperparameters.
    pub fn params(&self) -> &R {
        &self.params
    }

    /// The number of options `K`.
    pub fn options(&self) -> usize {
        self.mixture.k()
    }

    /// The gating distribution `pi(o)`.
    pub fn gating(&self) -> &[f64] {
        &self.mixture.gating
    }

    /// The Gaussian of option `o`.
    pub fn option(&self, o: usize) -> Option<&GaussianSearch> {
        self.mixture.options.get(o).map(|p| &p.dist)
    }

    /// The points of the pending batch, drawn (from stream `iteration` of the
    /// seed) if there is none.
    fn pending_points(&mut self) -> &[Vec<f64>] {
        if self.pending.is_none() {
            let counts = allocate(&self.mixture.gating, self.population());
            self.pending = Some(self.mixture.sample(&counts, self.seed, self.iteration));
        }
        self.pending.as_ref().map_or(&[], |b| b.points.as_slice())
    }

    /// The batch size `N = K lambda`.
    pub fn population(&self) -> usize {
        self.settings.lambda * self.mixture.k()
    }

    fn converged(&self) -> bool {
        self.mixture
            .converged(self.params.convergence().std_tolerance)
    }
}

impl<R: OptionRule + Send> AskTell for OptionSearch<R> {
    fn name(&self) -> &'static str {
        R::NAME
    }

    fn dim(&self) -> usize {
        self.mixture.dim()
    }

    fn ask(&mut self) -> Result<Vec<Vec<f64>>> {
        Ok(self.pending_points().to_vec())
    }

    fn tell(&mut self, rewards: &[f64]) -> Result<IterationDiagnostics> {
        let batch = pending_batch(self.pending.as_ref())?;
        check_rewards(rewards, batch.points.len())?;
        let (mut next, stats) = self.params.update(&Told {
            mixture: &self.mixture,
            settings: &self.settings,
            batch,
            rewards,
        })?;
        next.update_bests(batch, rewards);
        let (mean_reward, best, worst) = reward_stats(rewards);
        let n = rewards.len();
        self.mixture = next;
        self.pending = None;
        self.iteration += 1;
        self.evaluations += n;
        self.flat = Some(best - worst <= self.params.convergence().reward_tolerance);
        Ok(IterationDiagnostics {
            iteration: self.iteration,
            evaluations: self.evaluations,
            mean_reward,
            best_reward: best,
            components: self.mixture.live(self.settings.lambda),
            eta: Some(stats.eta),
            kl: Some(stats.kl),
            ess: Some(stats.ess),
            extra: stats.extra,
        })
    }

    fn solutions(&self) -> Vec<Solution> {
        self.mixture
            .solutions(self.params.options().duplicate_radius)
    }

    fn stop_reasons(&self) -> Vec<StopReason> {
        let mut out = Vec::new();
        if self.converged() {
            out.push(StopReason::Converged);
        }
        if self.flat == Some(true) {
            out.push(StopReason::FlatRewards);
        }
        out
    }

    fn iteration(&self) -> usize {
        self.iteration
    }

    fn evaluations(&self) -> usize {
        self.evaluations
    }

    fn components(&self) -> Vec<ComponentView> {
        self.mixture.components()
    }
}

/// `N` samples split over the options by largest remainders of `N w_o`.
pub fn allocate(weights: &[f64], n: usize) -> Vec<usize> {
    let total: f64 = weights.iter().sum();
    let k = weights.len();
    if k == 0 {
        return Vec::new();
    }
    if !(total > 0.0) {
        let mut c = vec![n / k; k];
        for v in c.iter_mut().take(n % k) {
            *v += 1;
        }
        return c;
    }
    let exact: Vec<f64> = weights.iter().map(|w| w / total * n as f64).collect();
    let mut counts: Vec<usize> = exact.iter().map(|e| e.floor() as usize).collect();
    let used: usize = counts.iter().sum();
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by(|&a, &b| {
        let (fa, fb) = (exact[a] - exact[a].floor(), exact[b] - exact[b].floor());
        fb.partial_cmp(&fa)
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(a.cmp(&b))
    });
    for &o in order.iter().take(n.saturating_sub(used)) {
        counts[o] += 1;
    }
    counts
}

impl OptionMixture {
    pub fn k(&self) -> usize {
        self.options.len()
    }

    pub fn dim(&self) -> usize {
        self.bounds.dim()
    }

    /// The batch of iteration `iteration`: `n_o` draws from each option.
    pub fn sample(&self, counts: &[usize], seed: u64, iteration: usize) -> Batch {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(iteration as u64);
        let mut points = Vec::new();
        let mut labels = Vec::new();
        for (o, (&n, opt)) in counts.iter().zip(&self.options).enumerate() {
            points.extend(opt.dist.sample_batch(n, &mut rng));
            labels.extend(std::iter::repeat_n(o, n));
        }
        Batch { points, labels }
    }

    /// `ln p~(o | theta_i)` for every sample (rows) and option (columns);
    /// `-inf` for an option of zero gating weight.
    pub fn log_responsibilities(&self, points: &[Vec<f64>]) -> Vec<Vec<f64>> {
        let d = self.dim();
        let consts: Vec<(f64, f64)> = self
            .options
            .iter()
            .zip(&self.gating)
            .map(|(o, &g)| {
                (
                    if g > 0.0 { g.ln() } else { f64::NEG_INFINITY },
                    -0.5 * (d as f64 * LN_2PI + o.dist.chol().log_det()),
                )
            })
            .collect();
        let mut diff = vec![0.0; d];
        let mut work = vec![0.0; d];
        points
            .iter()
            .map(|x| {
                let mut row: Vec<f64> = self
                    .options
                    .iter()
                    .zip(&consts)
                    .map(|(o, &(lg, c))| {
                        if lg == f64::NEG_INFINITY {
                            return f64::NEG_INFINITY;
                        }
                        for ((df, a), m) in diff.iter_mut().zip(x).zip(o.dist.mean()) {
                            *df = a - m;
                        }
                        lg + c - 0.5 * o.dist.chol().inv_quad_form(&diff, &mut work)
                    })
                    .collect();
                let m = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                if m == f64::NEG_INFINITY || !m.is_finite() {
                    // Cannot happen for a live gating; fall back to uniform.
                    let k = row.len() as f64;
                    row.iter_mut().for_each(|v| *v = -k.ln());
                    return row;
                }
                let l = m + row.iter().map(|v| (v - m).exp()).sum::<f64>().ln();
                row.iter_mut().for_each(|v| *v -= l);
                row
            })
            .collect()
    }

    /// The weighted Gaussian fit of option `o`'s samples with `weights` (one per
    /// sample), or `None` when their effective sample size is below `min_ess`.
    pub fn fit(
        &self,
        points: &[Vec<f64>],
        weights: &[f64],
        settings: &OptionSettings,
    ) -> Result<Option<GaussianSearch>> {
        let sw: f64 = weights.iter().sum();
        if !(sw > 0.0) {
            return Ok(None);
        }
        let sw2: f64 = weights.iter().map(|w| (w / sw) * (w / sw)).sum();
        if 1.0 / sw2 < settings.min_ess {
            return Ok(None);
        }
        let d = self.dim();
        let (mut flat, mut w) = (Vec::new(), Vec::new());
        for (x, &wi) in points.iter().zip(weights) {
            if wi > 0.0 {
                flat.extend_from_slice(x);
                w.push(wi);
            }
        }
        let fit = weighted_gaussian_fit(&flat, d, &w, &settings.ridge)?;
        let mut g = self.options[0].dist.clone();
        g.set(fit.mean, fit.cov, fit.chol)?;
        Ok(Some(g))
    }

    /// Updates each option's best sample from the batch it drew (after its
    /// Gaussian was updated).
    pub fn update_bests(&mut self, batch: &Batch, rewards: &[f64]) {
        let d = self.dim();
        let limit = 9.0 * d as f64;
        let mut work = vec![0.0; d];
        for (o, opt) in self.options.iter_mut().enumerate() {
            let best = batch
                .labels
                .iter()
                .enumerate()
                .filter(|&(_, &l)| l == o)
                .map(|(i, _)| i)
                .max_by(|&a, &b| {
                    rewards[a]
                        .partial_cmp(&rewards[b])
                        .unwrap_or(std::cmp::Ordering::Equal)
                        .then(b.cmp(&a))
                });
            let stale = opt.best_x.as_ref().is_none_or(|x| {
                let diff: Vec<f64> = x.iter().zip(opt.dist.mean()).map(|(a, b)| a - b).collect();
                opt.dist.chol().inv_quad_form(&diff, &mut work) > limit
            });
            if let Some(i) = best
                && (stale || rewards[i] > opt.best_reward)
            {
                opt.best_x = Some(batch.points[i].clone());
                opt.best_reward = rewards[i];
            }
        }
    }

    /// The largest `sqrt(Sigma_jj) / width_j` of an option.
    pub fn relative_std(&self, o: usize) -> f64 {
        self.options[o]
            .dist
            .stds()
            .iter()
            .zip(&self.widths)
            .map(|(s, w)| s / w)
            .fold(0.0, f64::max)
    }

    /// Converged when every option that holds gating weight has collapsed.
    pub fn converged(&self, tol: f64) -> bool {
        let k = self.k() as f64;
        (0..self.k())
            .filter(|&o| self.gating[o] >= 1e-3 / k)
            .all(|o| self.relative_std(o) < tol)
    }

    pub fn solutions(&self, radius: f64) -> Vec<Solution> {
        let mut all: Vec<Solution> = self
            .options
            .iter()
            .zip(&self.gating)
            .filter_map(|(o, &g)| {
                o.best_x.as_ref().map(|x| Solution {
                    x: x.clone(),
                    reward: o.best_reward,
                    weight: g,
                })
            })
            .collect();
        all.sort_by(|a, b| {
            b.reward
                .partial_cmp(&a.reward)
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        let r = radius * self.diagonal;
        let mut out: Vec<Solution> = Vec::new();
        for s in all {
            if let Some(k) = out.iter_mut().find(|k| dist(&k.x, &s.x) <= r) {
                k.weight += s.weight;
            } else {
                out.push(s);
            }
        }
        let total: f64 = out.iter().map(|s| s.weight).sum();
        if total > 0.0 {
            out.iter_mut().for_each(|s| s.weight /= total);
        }
        out
    }

    pub fn components(&self) -> Vec<ComponentView> {
        self.options
            .iter()
            .zip(&self.gating)
            .map(|(o, &g)| ComponentView {
                weight: g,
                mean: o.dist.mean().to_vec(),
                cov: o.dist.cov().to_vec(),
            })
            .collect()
    }

    /// Options that will draw at least one sample of the next batch.
    pub fn live(&self, lambda: usize) -> usize {
        allocate(&self.gating, lambda * self.k())
            .iter()
            .filter(|&&c| c > 0)
            .count()
    }
}

/// The saved form of an [`OptionSearch`] (`hireps`, `ladips`) in state files
/// (see [`crate::persist`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptionSearchSaved<R> {
    params: R,
    seed: u64,
    bounds: Bounds,
    options: Vec<OptionSaved>,
    gating: Vec<f64>,
    /// The points of a pending batch: only in files written before `asked`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pending: Option<BatchSaved>,
    /// Whether a batch is pending; its points, a function of the rest of the
    /// state and the seed, are asked again when the file is read (see
    /// [`crate::search::algorithms::dp_reps::DpRepsSaved`]).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    asked: bool,
    iteration: usize,
    evaluations: usize,
    flat: Option<bool>,
}

/// One option, saved: its Gaussian and its best sample (`None` and -infinity
/// before it drew one).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct OptionSaved {
    distribution: GaussianSaved,
    best_x: Option<Vec<f64>>,
    #[serde(with = "crate::saved::float")]
    best_reward: f64,
}

/// A pending batch, saved: the points and the option that drew each.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct BatchSaved {
    points: Vec<Vec<f64>>,
    labels: Vec<usize>,
}

impl<R: Clone> From<&OptionSearch<R>> for OptionSearchSaved<R> {
    fn from(a: &OptionSearch<R>) -> Self {
        OptionSearchSaved {
            params: a.params.clone(),
            seed: a.seed,
            bounds: a.mixture.bounds.clone(),
            options: a
                .mixture
                .options
                .iter()
                .map(|o| OptionSaved {
                    distribution: o.dist.saved(),
                    best_x: o.best_x.clone(),
                    best_reward: o.best_reward,
                })
                .collect(),
            gating: a.mixture.gating.clone(),
            pending: None,
            asked: a.pending.is_some(),
            iteration: a.iteration,
            evaluations: a.evaluations,
            flat: a.flat,
        }
    }
}

impl<R: OptionRule> OptionSearchSaved<R> {
    /// The run, checked against its hyperparameters and box.
    pub fn restore(self) -> Result<OptionSearch<R>> {
        let algo = R::NAME;
        let d = self.bounds.dim();
        let mut a = OptionSearch::new(self.params.validate(d)?, self.bounds.clone(), self.seed)?;
        let k = a.mixture.k();
        if self.options.len() != k || self.gating.len() != k {
            return Err(Error::input(format!(
                "{algo}: {} saved options and {} gating weights for K = {k}",
                self.options.len(),
                self.gating.len()
            )));
        }
        check_finite(&format!("{algo}: gating weights"), &self.gating)?;
        let max_resamples = a.params.options().max_resamples;
        for (slot, o) in a.mixture.options.iter_mut().zip(self.options) {
            if let Some(x) = &o.best_x {
                crate::saved::check_points(
                    &format!("{algo}: a best sample"),
                    std::slice::from_ref(x),
                    d,
                )?;
            }
            *slot = OptionPolicy {
                dist: GaussianSearch::restore(o.distribution, self.bounds.clone(), max_resamples)?,
                best_x: o.best_x,
                best_reward: o.best_reward,
            };
        }
        a.mixture.gating = self.gating;
        if let Some(b) = &self.pending {
            crate::saved::check_points(&format!("{algo}: the pending batch"), &b.points, d)?;
            if b.labels.len() != b.points.len() || b.labels.iter().any(|&l| l >= k) {
                return Err(Error::input(format!(
                    "{algo}: the pending batch's labels do not match its points and options"
                )));
            }
        }
        a.pending = self.pending.map(|b| Batch {
            points: b.points,
            labels: b.labels,
        });
        a.iteration = self.iteration;
        a.evaluations = self.evaluations;
        a.flat = self.flat;
        if self.asked {
            if a.pending.is_some() {
                return Err(Error::input(format!(
                    "{algo}: the state has both a pending batch and the mark to ask it again"
                )));
            }
            a.pending_points();
        }
        Ok(a)
    }
}
