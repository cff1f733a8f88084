//! The one ask/tell interface that every search algorithm implements.
//!
//! An algorithm is a state machine (DESIGN.md, "Conventions"): [`AskTell::ask`]
//! proposes a batch of parameter vectors, the caller evaluates them (rewards
//! are maximised), and [`AskTell::tell`] hands back the rewards in the same
//! order and returns the iteration's diagnostics as data. The interface follows
//! pycma's `ask()` / `tell(X, f)` / `stop()` / `result`, with rewards instead of
//! costs, and is object safe, so a driver can hold a `Box<dyn AskTell>`.
//!
//! Contract, for every implementation:
//! - `ask` called again before `tell` returns the same batch (it does not draw
//!   a new one), so a caller that lost a batch can ask for it again;
//! - `tell` without a pending batch is an [`Error::InvalidInput`];
//! - `tell` with the wrong number of rewards, or a NaN or infinite reward, is
//!   an [`Error::InvalidInput`] naming the sample index, and leaves the state
//!   exactly as it was (the batch stays pending); so does any other error of
//!   `tell`;
//! - `stop_reasons` is advisory: it says why the algorithm would stop (e.g. its
//!   distribution collapsed); a driver decides whether to stop.
//!
//! [`Error::InvalidInput`]: crate::error::Error::InvalidInput

use crate::error::{Error, Result};

/// A policy-search algorithm driven by ask/tell steps (see the module documentation).
pub trait AskTell: Send {
    /// A short, stable name (e.g. `"reps"`).
    fn name(&self) -> &'static str;
    /// The number of parameters of each point.
    fn dim(&self) -> usize;
    /// The next batch of points to evaluate, each of length [`AskTell::dim`].
    /// Asking again before [`AskTell::tell`] returns the same batch.
    fn ask(&mut self) -> Result<Vec<Vec<f64>>>;
    /// The rewards (maximised) of the pending batch, in the order it was asked.
    /// Errors leave the state unchanged; see the module documentation.
    fn tell(&mut self, rewards: &[f64]) -> Result<IterationDiagnostics>;
    /// The current distinct modes of the search distribution, best first.
    /// Empty before the first [`AskTell::tell`].
    fn solutions(&self) -> Vec<Solution>;
    /// Why the algorithm would stop now (empty while it should go on).
    fn stop_reasons(&self) -> Vec<StopReason>;
    /// The number of completed iterations (successful `tell`s).
    fn iteration(&self) -> usize;
    /// The number of rewards told so far.
    fn evaluations(&self) -> usize;
    /// The Gaussian components of the current search distribution, for
    /// pictures and reports (empty if the algorithm has none to show).
    fn components(&self) -> Vec<ComponentView> {
        Vec::new()
    }
}

/// A borrowed algorithm is an algorithm (so that a [`crate::search::session::Session`]
/// can drive one it does not own).
impl<T: AskTell + ?Sized> AskTell for &mut T {
    fn name(&self) -> &'static str {
        (**self).name()
    }
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn ask(&mut self) -> Result<Vec<Vec<f64>>> {
        (**self).ask()
    }
    fn tell(&mut self, rewards: &[f64]) -> Result<IterationDiagnostics> {
        (**self).tell(rewards)
    }
    fn solutions(&self) -> Vec<Solution> {
        (**self).solutions()
    }
    fn stop_reasons(&self) -> Vec<StopReason> {
        (**self).stop_reasons()
    }
    fn iteration(&self) -> usize {
        (**self).iteration()
    }
    fn evaluations(&self) -> usize {
        (**self).evaluations()
    }
    fn components(&self) -> Vec<ComponentView> {
        (**self).components()
    }
}

/// One Gaussian component of a search distribution, as plain data.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ComponentView {
    /// Its weight in the distribution (or 1 / K under uniform gating).
    pub weight: f64,
    /// The mean.
    pub mean: Vec<f64>,
    /// The covariance, row-major.
    pub cov: Vec<f64>,
}

/// One mode of the search distribution.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Solution {
    /// The point (e.g. a component's mean).
    pub x: Vec<f64>,
    /// The algorithm's estimate of the reward at or around `x` (each algorithm
    /// documents which estimate it reports).
    pub reward: f64,
    /// The mode's weight in the search distribution (sums to 1 over the modes).
    pub weight: f64,
}

/// Why a run stops or an algorithm would stop.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum StopReason {
    /// The evaluation budget is used up.
    Budget,
    /// The iteration limit is reached.
    MaxIterations,
    /// A reward at least as good as the target was evaluated.
    TargetReached,
    /// The search distribution collapsed: its largest standard deviation fell
    /// below the algorithm's tolerance.
    Converged,
    /// The rewards of the last batch were all equal (to the algorithm's
    /// tolerance), so the update cannot move the search distribution.
    FlatRewards,
    /// The caller stopped the run (an observer of [`crate::search::session::Session::run`]).
    Requested,
    /// Another reason, described in words (for algorithms with stop rules of
    /// their own).
    Other(String),
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::Budget => f.write_str("the evaluation budget is used up"),
            StopReason::MaxIterations => f.write_str("the iteration limit is reached"),
            StopReason::TargetReached => f.write_str("the target reward was reached"),
            StopReason::Converged => f.write_str("the search distribution converged"),
            StopReason::FlatRewards => f.write_str("the last rewards were all equal"),
            StopReason::Requested => f.write_str("the caller stopped the run"),
            StopReason::Other(s) => f.write_str(s),
        }
    }
}

impl StopReason {
    /// The short, stable name of the reason (`"budget"`, `"converged"`, ...;
    /// `"other"` for [`StopReason::Other`]), as Python's `Optimizer.stop()` keys them.
    pub fn key(&self) -> &'static str {
        match self {
            StopReason::Budget => "budget",
            StopReason::MaxIterations => "max_iterations",
            StopReason::TargetReached => "target_reached",
            StopReason::Converged => "converged",
            StopReason::FlatRewards => "flat_rewards",
            StopReason::Requested => "requested",
            StopReason::Other(_) => "other",
        }
    }

    /// The reasons in words, joined by "; " (e.g. "the evaluation budget is used up").
    pub fn describe_all(reasons: &[StopReason]) -> String {
        reasons
            .iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>()
            .join("; ")
    }
}

/// What one iteration did, as plain data (the driver or the CLI decides what
/// to print).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IterationDiagnostics {
    /// The iteration just completed (1 for the first `tell`).
    pub iteration: usize,
    /// Rewards told so far, this batch included.
    pub evaluations: usize,
    /// The mean reward of the batch.
    pub mean_reward: f64,
    /// The best reward of the batch.
    pub best_reward: f64,
    /// The number of components of the search distribution after the update.
    pub components: usize,
    /// The REPS temperature, when the algorithm has one (0 in the greedy limit).
    pub eta: Option<f64>,
    /// The KL divergence of the update's weights from uniform, when defined.
    pub kl: Option<f64>,
    /// The effective sample size of the update's weights, when defined.
    pub ess: Option<f64>,
    /// Further algorithm-specific values, as (name, value) pairs.
    pub extra: Vec<(String, f64)>,
}

impl IterationDiagnostics {
    /// The value of an `extra` entry by name.
    pub fn extra(&self, name: &str) -> Option<f64> {
        self.extra.iter().find(|(k, _)| k == name).map(|(_, v)| *v)
    }
}

/// Basic statistics of a batch of rewards for [`IterationDiagnostics`]:
/// (mean, best, worst).
pub fn reward_stats(rewards: &[f64]) -> (f64, f64, f64) {
    let n = rewards.len() as f64;
    let best = rewards.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let worst = rewards.iter().copied().fold(f64::INFINITY, f64::min);
    (rewards.iter().sum::<f64>() / n, best, worst)
}

/// 1 for `true`, 0 for `false`, for [`IterationDiagnostics::extra`].
pub fn flag(b: bool) -> f64 {
    if b { 1.0 } else { 0.0 }
}

/// The pending batch for [`AskTell::tell`] (`pending` as the algorithm keeps
/// it), or the error of a `tell` before `ask`.
pub(crate) fn pending_batch<T>(pending: Option<T>) -> Result<T> {
    pending.ok_or_else(|| Error::input("tell was called without a pending batch; call ask first"))
}

/// Checks a batch of rewards for [`AskTell::tell`]: exactly `expected` values,
/// all finite. The error names the first bad sample index. Implementations
/// call this before they change any state.
pub fn check_rewards(rewards: &[f64], expected: usize) -> Result<()> {
    if rewards.len() != expected {
        return Err(Error::input(format!(
            "tell got {} rewards but the batch has {expected} points; give one reward per \
             asked point, in the order they were asked",
            rewards.len()
        )));
    }
    if let Some(i) = rewards.iter().position(|v| !v.is_finite()) {
        return Err(Error::input(format!(
            "the reward of sample {i} is {}; every reward must be a finite number",
            crate::error::describe_non_finite(rewards[i])
        )));
    }
    Ok(())
}
