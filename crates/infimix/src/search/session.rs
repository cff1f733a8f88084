//! The run loop: one [`Session`] drives any [`AskTell`] algorithm under an
//! evaluation budget, an iteration limit and a target reward, keeps a trace and
//! an archive of the best evaluated points, and can be saved between any two
//! steps and continued in another process.
//!
//! Everything that runs an algorithm goes through it: [`run`] (a problem in
//! this process), `infimix solve` (with parallel evaluation and a checkpoint
//! after every iteration), `infimix init/ask/tell` (the objective in another
//! program), every experiment, the demo and the Python `Optimizer`.
//!
//! # One iteration
//!
//! [`Session::ask`] hands out the algorithm's next batch (the same batch again
//! until it is told), [`Session::tell`] takes its rewards, in order. Driven by
//! [`Session::run`], the batch is evaluated by an [`Evaluate`] (a [`Problem`],
//! in parallel with rayon when asked: the order is kept, so the run is the same
//! for any number of threads), every reward is checked to be finite, and after
//! each tell an [`Observer`] sees the whole session (the algorithm, its
//! solutions, the diagnostics) and may stop the run or save it.
//!
//! # The budget rule
//!
//! Every evaluation counts. Algorithms are told only complete batches. When the
//! next batch is larger than the budget left, the run ends with
//! [`StopReason::Budget`] and, with [`FinalBatch::Truncate`] (the default), its
//! first `remaining` points are handed out and evaluated for the archive only
//! (and for the target), so that exactly `max_evaluations` evaluations are
//! used; the algorithm is not told them. With [`FinalBatch::Skip`] the run
//! stops before that batch and uses fewer.
//!
//! # Stopping
//!
//! Before each iteration: [`StopReason::MaxIterations`] when the iteration limit
//! is reached, [`StopReason::Budget`] when the budget is used up. After each
//! iteration: [`StopReason::TargetReached`] when a reward `>= target` was
//! evaluated, the algorithm's own [`AskTell::stop_reasons`] when
//! [`RunOptions::stop_on_algorithm`] (the default), and
//! [`StopReason::Requested`] when the observer stops the run. All reasons that
//! hold when the run stops are reported. An algorithm that asks for no
//! points ends the run with its own stop reasons. Once finished, `ask` returns
//! an empty batch.

use crate::error::{Error, Result, describe_non_finite};
use crate::problems::Problem;
use crate::search::ask_tell::{AskTell, IterationDiagnostics, Solution, StopReason, check_rewards};
use crate::search::registry::Algorithm;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::ops::ControlFlow;

/// What happens to a final batch that does not fit in the budget.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FinalBatch {
    /// Hand out its first `remaining` points, for the archive and the target
    /// only, so that the whole budget is used (the CEC 2013 protocol).
    #[default]
    Truncate,
    /// Stop before it.
    Skip,
}

/// Limits and options of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunOptions {
    /// The most evaluations. Default `None` (no budget).
    pub max_evaluations: Option<usize>,
    /// The most iterations (`tell`s). Default `None`. At least one of
    /// `max_evaluations` and `max_iterations` must be set.
    pub max_iterations: Option<usize>,
    /// Stop once a reward `>= target` was evaluated. Default `None`.
    pub target: Option<f64>,
    /// The number of best distinct points kept in the archive. Default 10, at least 1.
    pub archive_size: usize,
    /// The budget rule for a final batch that does not fit (see the module
    /// documentation). Default [`FinalBatch::Truncate`].
    pub final_batch: FinalBatch,
    /// Stop when the algorithm reports a stop reason. Default `true`.
    pub stop_on_algorithm: bool,
    /// Keep the per-iteration diagnostics in the trace. Default `true`.
    pub keep_trace: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            max_evaluations: None,
            max_iterations: None,
            target: None,
            archive_size: 10,
            final_batch: FinalBatch::Truncate,
            stop_on_algorithm: true,
            keep_trace: true,
        }
    }
}

impl RunOptions {
    /// Options with a budget of `max_evaluations` and the other defaults.
    pub fn budget(max_evaluations: usize) -> Self {
        RunOptions {
            max_evaluations: Some(max_evaluations),
            ..RunOptions::default()
        }
    }

    /// Checks the options: a limit set, an archive of at least one point, a
    /// finite target.
    pub fn validate(&self) -> Result<()> {
        if self.max_evaluations.is_none() && self.max_iterations.is_none() {
            return Err(Error::param(
                "set max_evaluations or max_iterations (or both); without either a run may never end",
            ));
        }
        if self.max_evaluations == Some(0) {
            return Err(Error::param(
                "max_evaluations (the budget) must be at least 1",
            ));
        }
        if self.max_iterations == Some(0) {
            return Err(Error::param("max_iterations must be at least 1"));
        }
        if self.archive_size == 0 {
            return Err(Error::param("archive_size must be at least 1"));
        }
        if let Some(t) = self.target
            && !t.is_finite()
        {
            return Err(Error::param(format!(
                "target = {t}; it must be a finite number"
            )));
        }
        Ok(())
    }
}

/// One evaluated point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluated {
    /// The point.
    pub x: Vec<f64>,
    /// Its reward.
    pub reward: f64,
    /// Which evaluation of the run it was (0-based, in batch order).
    pub evaluation: usize,
}

/// The outcome of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// The algorithm's name.
    pub algorithm: String,
    /// The problem's name.
    pub problem: String,
    /// The exact number of evaluations (a partial final batch included).
    pub evaluations: usize,
    /// The number of completed iterations.
    pub iterations: usize,
    /// Why the run stopped.
    pub stop_reasons: Vec<StopReason>,
    /// The diagnostics of every iteration (empty unless [`RunOptions::keep_trace`]).
    pub trace: Vec<IterationDiagnostics>,
    /// The best distinct evaluated points, best first (ties: earlier first).
    pub archive: Vec<Evaluated>,
    /// The algorithm's [`AskTell::solutions`] at the end.
    pub solutions: Vec<Solution>,
}

impl RunResult {
    /// The best evaluated point, if any evaluation was made.
    pub fn best(&self) -> Option<&Evaluated> {
        self.archive.first()
    }
}

/// What [`Session::tell`] did.
#[derive(Debug, Clone, PartialEq)]
pub enum TellOutcome {
    /// The algorithm was told a full batch; its diagnostics.
    Iteration(IterationDiagnostics),
    /// A partial final batch went into the archive only (the budget is used up).
    Partial,
}

/// Evaluates batches of points for [`Session::run`]: rewards, maximised, in order.
pub trait Evaluate {
    /// The rewards of `points`, one per point, in order.
    fn evaluate(&mut self, points: &[Vec<f64>]) -> Result<Vec<f64>>;
    /// What is evaluated, for error messages (e.g. "problem himmelblau").
    fn describe(&self) -> String {
        "the objective".to_string()
    }
}

impl<F: FnMut(&[Vec<f64>]) -> Result<Vec<f64>>> Evaluate for F {
    fn evaluate(&mut self, points: &[Vec<f64>]) -> Result<Vec<f64>> {
        self(points)
    }
}

/// A [`Problem`] as an [`Evaluate`], serially or in parallel on the current
/// rayon pool (the results are the same).
pub struct ProblemEvaluator<'a> {
    problem: &'a dyn Problem,
    parallel: bool,
}

impl<'a> ProblemEvaluator<'a> {
    /// Evaluates the points one after the other.
    pub fn serial(problem: &'a dyn Problem) -> Self {
        ProblemEvaluator {
            problem,
            parallel: false,
        }
    }

    /// Evaluates the points of a batch in parallel (`par_iter().map().collect()`
    /// keeps their order).
    pub fn parallel(problem: &'a dyn Problem) -> Self {
        ProblemEvaluator {
            problem,
            parallel: true,
        }
    }
}

impl Evaluate for ProblemEvaluator<'_> {
    fn evaluate(&mut self, points: &[Vec<f64>]) -> Result<Vec<f64>> {
        let p = self.problem;
        Ok(if self.parallel {
            points.par_iter().map(|x| p.evaluate(x)).collect()
        } else {
            points.iter().map(|x| p.evaluate(x)).collect()
        })
    }

    fn describe(&self) -> String {
        format!("problem {}", self.problem.name())
    }
}

/// Sees the session after every tell ([`Session::run`]): for progress bars,
/// traces, checkpoints. Returning `ControlFlow::Break(())` stops the run with
/// [`StopReason::Requested`]; an error ends it with that error (the session is
/// left as it was after the tell).
pub trait Observer<A> {
    /// Called after each successful tell, with what it did.
    fn observe(&mut self, session: &Session<A>, step: &TellOutcome) -> Result<ControlFlow<()>>;
}

impl<A, F: FnMut(&Session<A>, &TellOutcome) -> Result<ControlFlow<()>>> Observer<A> for F {
    fn observe(&mut self, session: &Session<A>, step: &TellOutcome) -> Result<ControlFlow<()>> {
        self(session, step)
    }
}

/// The observer that only watches: every run goes on to its end.
pub struct Unobserved;

impl<A> Observer<A> for Unobserved {
    fn observe(&mut self, _: &Session<A>, _: &TellOutcome) -> Result<ControlFlow<()>> {
        Ok(ControlFlow::Continue(()))
    }
}

/// A run of an algorithm under limits, driven step by step or to its end, and
/// serialisable between steps (see the module documentation). `A` is the
/// algorithm: the registry's [`Algorithm`] (saved in state files), or any
/// [`AskTell`], e.g. `&mut dyn AskTell` or a type of your own.
///
/// # Example
///
/// Ask and tell by hand, with rewards computed anywhere (here: one peak at the
/// origin):
///
/// ```
/// use infimix::prelude::*;
///
/// let bounds = Bounds::cube(2, -1.0, 1.0)?;
/// let algorithm = Algorithm::by_name("reps", bounds, 0)?;
/// let mut session = Session::new(algorithm, RunOptions::budget(2_000))?;
/// loop {
///     let batch = session.ask()?;
///     if batch.is_empty() {
///         break; // the budget is used up, or the algorithm has converged
///     }
///     let rewards: Vec<f64> = batch.iter().map(|x| -(x[0] * x[0] + x[1] * x[1])).collect();
///     session.tell(&rewards)?;
/// }
/// assert!(session.is_finished() && session.evaluations() <= 2_000);
/// assert!(session.archive()[0].reward > -1e-2); // the best point evaluated
/// # Ok::<(), infimix::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Session<A = Algorithm> {
    pub(crate) algorithm: A,
    pub(crate) options: RunOptions,
    /// Evaluations made (partial final batch included).
    pub(crate) evaluations: usize,
    /// Completed iterations.
    pub(crate) iterations: usize,
    /// The best distinct evaluated points, best first.
    pub(crate) archive: Vec<Evaluated>,
    pub(crate) trace: Vec<IterationDiagnostics>,
    /// Why the run stopped; empty while it goes on.
    pub(crate) stop_reasons: Vec<StopReason>,
    /// The points handed out by the last `ask` and not yet told: the
    /// algorithm's whole batch, or its first `remaining` points.
    pub(crate) pending: Option<Pending>,
}

/// A batch handed out and not yet told.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Pending {
    /// The points, in the order they were handed out.
    pub(crate) points: Vec<Vec<f64>>,
    /// Whether they are only the first points of the algorithm's batch (the
    /// budget's final batch): then they go to the archive only.
    pub(crate) partial: bool,
}

impl<A: AskTell> Session<A> {
    /// A new run of `algorithm` under `options` (checked).
    pub fn new(algorithm: A, options: RunOptions) -> Result<Self> {
        options.validate()?;
        Ok(Session {
            algorithm,
            options,
            evaluations: 0,
            iterations: 0,
            archive: Vec::new(),
            trace: Vec::new(),
            stop_reasons: Vec::new(),
            pending: None,
        })
    }

    /// The algorithm.
    pub fn algorithm(&self) -> &A {
        &self.algorithm
    }
    /// The algorithm, taking the session apart.
    pub fn into_algorithm(self) -> A {
        self.algorithm
    }
    /// The limits and options.
    pub fn options(&self) -> &RunOptions {
        &self.options
    }
    /// Evaluations made so far (every told reward, a partial final batch included).
    pub fn evaluations(&self) -> usize {
        self.evaluations
    }
    /// Completed iterations.
    pub fn iterations(&self) -> usize {
        self.iterations
    }
    /// The best distinct evaluated points, best first (ties: earlier first).
    pub fn archive(&self) -> &[Evaluated] {
        &self.archive
    }
    /// The diagnostics of every iteration (empty unless [`RunOptions::keep_trace`]).
    pub fn trace(&self) -> &[IterationDiagnostics] {
        &self.trace
    }
    /// Why the run stopped (empty while it goes on).
    pub fn stop_reasons(&self) -> &[StopReason] {
        &self.stop_reasons
    }
    /// Whether the run has finished.
    pub fn is_finished(&self) -> bool {
        !self.stop_reasons.is_empty()
    }
    /// The number of points asked and not yet told, if any.
    pub fn pending(&self) -> Option<usize> {
        self.pending.as_ref().map(|p| p.points.len())
    }
    /// The algorithm's current solutions.
    pub fn solutions(&self) -> Vec<Solution> {
        self.algorithm.solutions()
    }

    fn budget(&self) -> usize {
        self.options.max_evaluations.unwrap_or(usize::MAX)
    }

    /// The limits checked before each iteration.
    fn limit_reasons(&self) -> Vec<StopReason> {
        let mut stop = Vec::new();
        if self.iterations >= self.options.max_iterations.unwrap_or(usize::MAX) {
            stop.push(StopReason::MaxIterations);
        }
        if self.evaluations >= self.budget() {
            stop.push(StopReason::Budget);
        }
        stop
    }

    /// The next points to evaluate; empty once the run has finished. Asking
    /// again before [`Session::tell`] returns the same points.
    pub fn ask(&mut self) -> Result<Vec<Vec<f64>>> {
        Ok(self.next_batch()?.map(<[_]>::to_vec).unwrap_or_default())
    }

    /// The pending batch, asked of the algorithm if there is none; `None` once
    /// the run has finished (see [`Session::ask`]).
    fn next_batch(&mut self) -> Result<Option<&[Vec<f64>]>> {
        if self.pending.is_none() && !self.is_finished() {
            self.pending = self.draw_batch()?;
        }
        Ok(self.pending.as_ref().map(|p| p.points.as_slice()))
    }

    /// The algorithm's next batch under the limits; `None` (and the stop
    /// reasons set) when the run ends instead.
    fn draw_batch(&mut self) -> Result<Option<Pending>> {
        let stop = self.limit_reasons();
        if !stop.is_empty() {
            self.stop_reasons = stop;
            return Ok(None);
        }
        let d = self.algorithm.dim();
        let mut points = self.algorithm.ask()?;
        if points.is_empty() {
            // An algorithm that has nothing more to ask ends the run, with the
            // reasons it gives (even when the run does not stop on them).
            let reasons = self.algorithm.stop_reasons();
            if !reasons.is_empty() {
                self.stop_reasons = reasons;
                return Ok(None);
            }
            return Err(Error::numerical(format!(
                "{} asked for an empty batch at iteration {}",
                self.algorithm.name(),
                self.iterations + 1
            )));
        }
        if let Some(i) = points.iter().position(|x| x.len() != d) {
            return Err(Error::numerical(format!(
                "{} asked for point {i} of dimension {} but the run has {d}",
                self.algorithm.name(),
                points[i].len()
            )));
        }
        let remaining = self.budget() - self.evaluations;
        let partial = points.len() > remaining;
        if partial {
            if self.options.final_batch == FinalBatch::Skip {
                self.stop_reasons = vec![StopReason::Budget];
                return Ok(None);
            }
            points.truncate(remaining);
        }
        Ok(Some(Pending { points, partial }))
    }

    /// The rewards (maximised) of the points of the last [`Session::ask`], in
    /// order. Errors (no pending points, the wrong number of rewards, a NaN or
    /// infinite reward naming its index, or an error of the algorithm) leave
    /// the session unchanged.
    pub fn tell(&mut self, rewards: &[f64]) -> Result<TellOutcome> {
        if self.is_finished() {
            return Err(Error::input(format!(
                "the run has finished ({}); there is no batch to tell",
                StopReason::describe_all(&self.stop_reasons)
            )));
        }
        let Some(pending) = &self.pending else {
            return Err(Error::input(
                "no batch is pending; ask for one before telling its rewards",
            ));
        };
        let n = pending.points.len();
        check_rewards(rewards, n)?;
        let diag = if pending.partial {
            None
        } else {
            Some(self.algorithm.tell(rewards)?)
        };
        // From here on nothing fails: commit.
        let batch = self.pending.take().map(|p| p.points).unwrap_or_default();
        for (i, (x, &r)) in batch.iter().zip(rewards).enumerate() {
            archive_insert(
                &mut self.archive,
                self.options.archive_size,
                x,
                r,
                self.evaluations + i,
            );
        }
        self.evaluations += n;
        let target_hit = self
            .options
            .target
            .is_some_and(|t| rewards.iter().any(|&r| r >= t));
        let Some(diag) = diag else {
            self.stop_reasons.push(StopReason::Budget);
            if target_hit {
                self.stop_reasons.push(StopReason::TargetReached);
            }
            return Ok(TellOutcome::Partial);
        };
        self.iterations += 1;
        if self.options.keep_trace {
            self.trace.push(diag.clone());
        }
        let mut stop = Vec::new();
        if target_hit {
            stop.push(StopReason::TargetReached);
        }
        if self.options.stop_on_algorithm {
            stop.extend(self.algorithm.stop_reasons());
        }
        // The limits: after the other reasons when those stop the run, and
        // before the next iteration otherwise (the same order either way).
        stop.extend(self.limit_reasons());
        self.stop_reasons = stop;
        Ok(TellOutcome::Iteration(diag))
    }

    /// One iteration: asks, evaluates the batch with `objective`, checks the
    /// rewards and tells them. `None` once the run has finished.
    pub fn step(&mut self, objective: &mut dyn Evaluate) -> Result<Option<TellOutcome>> {
        let iteration = self.iterations + 1;
        let Some(batch) = self.next_batch()? else {
            return Ok(None);
        };
        let rewards = objective.evaluate(batch)?;
        if rewards.len() != batch.len() {
            return Err(Error::input(format!(
                "{} returned {} rewards for a batch of {} points",
                objective.describe(),
                rewards.len(),
                batch.len()
            )));
        }
        if let Some(i) = rewards.iter().position(|r| !r.is_finite()) {
            return Err(Error::input(format!(
                "{} returned {} for sample {i} of iteration {} at x = {:?}; \
                 a reward must be a finite number",
                objective.describe(),
                describe_non_finite(rewards[i]),
                iteration,
                batch[i]
            )));
        }
        self.tell(&rewards).map(Some)
    }

    /// Runs the session to its end: [`Session::step`] after step, calling
    /// `observer` after every tell (see [`Observer`]).
    pub fn run(
        &mut self,
        objective: &mut dyn Evaluate,
        observer: &mut dyn Observer<A>,
    ) -> Result<()> {
        while let Some(step) = self.step(objective)? {
            if observer.observe(self, &step)?.is_break() && !self.is_finished() {
                self.stop_reasons.push(StopReason::Requested);
            }
        }
        Ok(())
    }

    /// The run's outcome (`problem` names the problem).
    pub fn result(&self, problem: &str) -> RunResult {
        RunResult {
            algorithm: self.algorithm.name().to_string(),
            problem: problem.to_string(),
            evaluations: self.evaluations,
            iterations: self.iterations,
            stop_reasons: self.stop_reasons.clone(),
            trace: self.trace.clone(),
            archive: self.archive.clone(),
            solutions: self.algorithm.solutions(),
        }
    }
}

/// Runs `algorithm` on `problem` to the end under `options`, evaluating the
/// batches one point after the other, and calling `observer` after every tell;
/// returns the session (for the algorithm's state and the run's outcome).
/// What the experiments use: they run many runs in parallel, one per thread.
pub fn drive<A: AskTell>(
    algorithm: A,
    problem: &dyn Problem,
    options: RunOptions,
    observer: &mut dyn Observer<A>,
) -> Result<Session<A>> {
    check_dim(algorithm.dim(), problem)?;
    let mut session = Session::new(algorithm, options)?;
    session.run(&mut ProblemEvaluator::serial(problem), observer)?;
    Ok(session)
}

/// Runs `algorithm` on `problem` to the end under `options`, evaluating each
/// batch in parallel on the current rayon pool (the result does not depend on
/// the number of threads).
pub fn run(
    algorithm: &mut dyn AskTell,
    problem: &dyn Problem,
    options: &RunOptions,
) -> Result<RunResult> {
    run_observed(algorithm, problem, options, &mut Unobserved)
}

/// [`run`], with an observer that sees the session after every tell.
pub fn run_observed<'a>(
    algorithm: &'a mut dyn AskTell,
    problem: &dyn Problem,
    options: &RunOptions,
    observer: &mut dyn Observer<&'a mut dyn AskTell>,
) -> Result<RunResult> {
    check_dim(algorithm.dim(), problem)?;
    let mut session = Session::new(algorithm, options.clone())?;
    session.run(&mut ProblemEvaluator::parallel(problem), observer)?;
    Ok(session.result(&problem.name()))
}

/// The error of an algorithm whose dimension is not the problem's.
pub fn check_dim(algorithm_dim: usize, problem: &dyn Problem) -> Result<()> {
    if algorithm_dim != problem.dim() {
        return Err(Error::input(format!(
            "the algorithm searches {algorithm_dim} dimensions but the problem {} has {}",
            problem.name(),
            problem.dim()
        )));
    }
    Ok(())
}

/// The archive rule: keep the best `capacity` distinct points, best first,
/// ties in evaluation order.
fn archive_insert(
    items: &mut Vec<Evaluated>,
    capacity: usize,
    x: &[f64],
    reward: f64,
    evaluation: usize,
) {
    if items.len() == capacity && items.last().is_some_and(|w| reward <= w.reward) {
        return;
    }
    if items.iter().any(|e| e.x == x) {
        return;
    }
    let pos = items.partition_point(|e| e.reward >= reward);
    items.insert(
        pos,
        Evaluated {
            x: x.to_vec(),
            reward,
            evaluation,
        },
    );
    items.truncate(capacity);
}
