//! The hyperparameters of `dp-reps`, in the groups a run file names
//! (`[algorithm.mixture]`, `[algorithm.exploration]`,
//! `[algorithm.convergence]`, `[algorithm.retirement]`), and their checks.

use crate::dpmm::concentration::Concentration;
use crate::error::{Error, Result};
use crate::search::algorithms::reps::RepsParams;
use crate::search::params::{
    Checked, ConvergenceParams, at_least, fraction, non_negative, positive,
};
use serde::{Deserialize, Serialize};

/// The dimension from which `dp-reps`'s defaults are those of high
/// dimension: a population of 10 (d + 3) that learns its shape over batches,
/// explorations ranked by novelty every other empty round, and explorations
/// that do not double (docs/algorithm.md, section 3). Below it a uniform
/// exploration sample lands in small basins often enough for larger batches to
/// find them; from it on, uniform samples are never near an optimum.
pub const HIGH_DIMENSIONAL: usize = 6;

/// Hyperparameters of [`super::DpReps`]; every one has a default.
///
/// # Example
///
/// ```
/// use infimix::prelude::*;
/// use infimix::problems::himmelblau::Himmelblau;
///
/// let problem = Himmelblau::new();
/// let mut params = DpRepsParams::default();
/// params.exploration.samples = Some(300); // a group of its own
/// let mut dp_reps = params.build(problem.bounds().clone(), 1)?;
/// let result = run(&mut dp_reps, &problem, &RunOptions::budget(50_000))?;
/// assert_eq!(result.solutions.len(), 4); // Himmelblau's four zeros
/// # Ok::<(), infimix::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DpRepsParams {
    /// KL bound epsilon of each sub-policy's REPS update. Default 1.0.
    pub epsilon: f64,
    /// Samples each live sub-policy draws per iteration. Default `max(20, (d +
    /// 3) min(2 d, 10))`: reps's population `2 d (d + 3)`, enough for a full
    /// covariance from one batch, up to 5 dimensions, and `10 (d + 3)` from 6
    /// on. A population below `max(20, 2 d (d + 3))` learns the covariance's
    /// shape over several batches, at the rate `population / max(20, 2 d (d +
    /// 3))`, and its scale from each: a sub-policy's climb is bounded by the KL
    /// bound (about sqrt(epsilon / d) in log standard deviation per iteration,
    /// whatever the batch), so a smaller batch climbs about as many iterations
    /// for fewer evaluations (20-D funnels: 10 (d + 3) = 230 converges on an
    /// optimum in about 14 000 evaluations instead of 40 000 with 2 d (d + 3) =
    /// 920; docs/algorithm.md). With `8 + 6 d` and no shape learning,
    /// sub-policies in 10 to 20 dimensions collapsed before reaching their
    /// optimum (docs/robot-skills.md).
    pub population: Option<usize>,
    /// At most this many live sub-policies (the best are kept). Default 64.
    pub max_sub_policies: usize,
    /// Solutions closer than this times the box diagonal are one. Default 1e-3.
    pub duplicate_radius: f64,
    /// Report solutions whose reward is within this of the best one. Default 1e-3.
    pub report_tolerance: f64,
    /// Ridge for singular covariances, times the box width (see
    /// [`crate::search::reps::weighted_gaussian_fit`]). Default 1e-10.
    pub ridge: f64,
    /// Redraws of an out-of-box sample before clamping. Default 20.
    pub max_resamples: usize,
    /// The Dirichlet-process mixture fits of the REPS particles
    /// (`[algorithm.mixture]`).
    pub mixture: MixtureParams,
    /// Exploration batches and the hill-valley tests of their candidates
    /// (`[algorithm.exploration]`).
    pub exploration: ExplorationParams,
    /// When a sub-policy has converged (`[algorithm.convergence]`): every
    /// standard deviation below `std_tolerance` times the box width and its last
    /// batch's rewards spanning at most `reward_tolerance` (in reward units; set
    /// it below the accuracy you need). A sub-policy whose standard deviations
    /// are below `std_tolerance` but whose rewards still span more goes on
    /// shrinking, down to `retirement.std_floor`: on a cusp such as the
    /// Weierstrass components of CEC 2013 problems 11 to 20 the reward is still
    /// 0.03 below the optimum when the standard deviation is 1e-7 of the box (and
    /// -1e-4 needs 3e-11). Defaults 1e-4 (it only guards against flat regions:
    /// the rewards decide; with 1e-7 and no reward condition, sub-policies spent
    /// the budget shrinking long after their rewards had stopped changing) and
    /// 1e-6 (CMA-ES's `tolfun` plays this part).
    pub convergence: ConvergenceParams,
    /// When a sub-policy is retired without having converged
    /// (`[algorithm.retirement]`).
    pub retirement: RetirementParams,
}

/// The DP mixture fits of `dp-reps` (`[algorithm.mixture]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MixtureParams {
    /// Gibbs sweeps of each sub-policy's DP refit. Default 5 (its particles are
    /// at most `population` points, which split-merge separates in a move or
    /// two; 10 found the same optima on CEC 2013 problems 6 to 20 in 5 runs, in
    /// 1.1 to 1.3 times the run time).
    pub sweeps: usize,
    /// The concentration of the DP fits. Default Gamma(1, 1), resampled.
    pub concentration: Concentration,
    /// A cluster needs at least this many particles to become a sub-policy.
    /// Default `d + 2`.
    pub min_particles: Option<usize>,
}

/// The exploration of `dp-reps` (`[algorithm.exploration]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExplorationParams {
    /// Size of an exploration batch. Default `max(200, 100 d)`.
    pub samples: Option<usize>,
    /// KL bound of the exploration batch's REPS weights. Default 1.5: the
    /// particles keep about a quarter of the uniform samples, the best ones.
    pub epsilon: f64,
    /// The smallest effective sample size of the exploration weights, as a
    /// fraction of `samples` (a doubled batch keeps the same floor, so that the
    /// DP fit stays small): when the KL bound `epsilon` gives fewer (heavy-tailed
    /// rewards: a few samples near high peaks take the weight), the bound is
    /// lowered until the ESS reaches it. Default 0.25 (on CEC 2013 problem 8 the
    /// KL bound alone kept an ESS of 9 of 300 uniform samples, too few particles
    /// for any cluster, and explorations of 300 to 4 800 samples proposed
    /// nothing). 0 disables it.
    pub min_ess: f64,
    /// Gibbs sweeps of an exploration batch's DP fit. Default 30.
    pub sweeps: usize,
    /// Candidate anchors per exploration cluster: its best samples, each tested
    /// against the found solutions and against the cluster's better anchors.
    /// 1 keeps one candidate per cluster (centred on its mean). Default 8 (on
    /// CEC 2013 problems 7 to 9 it raised the peak ratio at 1e-4 from 0.71, 0.08,
    /// 0.33 in 2 runs to 0.99, 0.32, 0.51 in 50; docs/cec2013.md).
    pub anchors: usize,
    /// Hill-valley tests of a candidate against its nearest found solutions.
    /// Default 3.
    pub hill_valley_references: usize,
    /// Probes of each hill-valley test, evenly spaced inside the segment
    /// between the candidate and the reference (at `t = k / (probes + 1)`).
    /// Default 3 (at 1/4, 1/2 and 3/4, as Maree et al. 2018 test).
    pub hill_valley_probes: usize,
    /// An exploration batch that finds nothing new doubles the next, at most
    /// this many times. Default 5 below [`HIGH_DIMENSIONAL`] dimensions and 0
    /// from there on: in 10 and 20 dimensions a uniform sample is never near an
    /// optimum (on CEC 2013 problem 20 the median distance from a uniform
    /// sample to each of the 8 optima is 17 to 19, and a sub-policy must start
    /// within about 8 of an optimum to climb into it), so a larger batch only
    /// samples the widest found basins more densely; the doubled batches took
    /// three quarters of the budget of problem 20 (seed 0: 314 000 of 400 000
    /// evaluations) and their anchors were all rejected. Batches of the base
    /// size give the same budget to more rounds, each with its probation and
    /// its turn of the novelty. Full budget, seeds 0-5, global optima found of
    /// 48: problem 19 (10-D) 26 -> 35 and problem 20 (20-D) 13 -> 23, problem
    /// 18 24 -> 24 (docs/algorithm.md; 30 runs in docs/cec2013.md).
    pub doublings: Option<usize>,
    /// Report [`crate::search::ask_tell::StopReason::Converged`] after this many
    /// exploration batches in a row that found no new mode, of each ranking
    /// (once rounds alternate between novelty and reward, this times
    /// `novelty_period`); 0 never stops. Default 6, `doublings + 1`, below
    /// [`HIGH_DIMENSIONAL`] dimensions, and 16 from there on (below). Below, the run stops only when a batch of the
    /// largest size, 2^doublings times the first, has found nothing after every
    /// smaller one did, since a basin too small for one batch size is often hit
    /// by a batch twice the size. At 3 (the default until issue 23) the run
    /// stopped before its largest batch and often short of the optima: on CEC
    /// 2013 problem 9 (216 optima) after 51 000 evaluations with 50 of them
    /// (seed 0), over 10 seeds at peak ratio 0.831 against 0.997 with the whole
    /// budget, and on problem 11 at 0.817 against 1.000. At 6 every problem 1 to
    /// 13 reaches its whole-budget peak ratio in 10 seeds, and problems 2, 4, 7,
    /// 9 and 10 still stop early (docs/cec2013.md). (Waiting after the
    /// last new solution as long as it took to find it, a doubling rule, left
    /// P11 at 0.817 on top of 3, and on top of 6 changed no peak ratio and cost
    /// evaluations.) From [`HIGH_DIMENSIONAL`] dimensions on the rounds keep
    /// their base size (`doublings`), and a late find can follow a long run of
    /// empty rounds: on CEC 2013 problems 19 and 20 (10-D, 20-D), seeds 0-3, up
    /// to 25 empty rounds in a row came before a round found something, and
    /// with 6 of each ranking (12 in all) the runs stopped short: peak ratio
    /// over seeds 0-9 0.537 and 0.362 at the stop against 0.700 and 0.475 with
    /// the whole budget (docs/cec2013.md). A driver may ignore the stop and
    /// spend its whole budget, as the CEC 2013 protocol does.
    pub stop_after_empty: Option<usize>,
    /// The fraction of each exploration batch drawn around the good archived
    /// solutions instead of uniformly, once at least 2 d of them are archived (a
    /// landscape tiled by many basins): around a solution at distance r from its
    /// d-th nearest good neighbour, a point at distance U(r / 2, 2 r) in a
    /// uniform direction. The unfound basins of such a landscape border the
    /// found ones, at about their spacing, while uniform samples hit a basin in
    /// proportion to its volume and miss the small ones. Default 0.5 (on CEC
    /// 2013 problem 9, Vincent 3-D, whose 216 basins differ in volume by a factor
    /// of 10^4: peak ratio 0.80 -> 0.99 in 5 runs; problems with fewer than 2 d
    /// optima never use it). 0 disables it.
    pub neighbour_fraction: f64,
    /// The fraction of the neighbour samples (`neighbour_fraction`) that are
    /// difference proposals `a + (b - c)`: a and c random good archived
    /// solutions and b one of c's d nearest good neighbours, so that the step
    /// from a found optimum to its neighbour is repeated from another (the
    /// mutation of differential evolution, Storn and Price 1997, with F = 1 and
    /// the difference taken between neighbours). Optima that repeat with a
    /// translation (a periodic landscape, a lattice of basins) are proposed at
    /// their places, where a shell around a found optimum hits a small basin
    /// only in proportion to its volume. Default 0.5 (on CEC 2013 problem 8,
    /// Shubert 3-D, whose 81 global optima have basins of about 1e-5 of the box
    /// among hundreds of local optima, peak ratio over 50 runs 0.924 -> 0.952,
    /// and on problem 9 0.988 -> 0.998; docs/cec2013.md). 0 disables them.
    pub difference_fraction: f64,
    /// The standard deviation of a difference proposal about `a + (b - c)`, as
    /// a fraction of the step `|b - c|` (spread over the d coordinates), so that
    /// the few distinct proposals of a small archive are not copies of one point,
    /// which no DP cluster can be fitted to. Default 0.05 (CEC 2013 problem 2,
    /// seed 3: without it two found optima gave 50 copies of one proposal and
    /// the run found 2 of 5 optima; with it, 5).
    pub difference_jitter: f64,
    /// From this dimension on, once a sub-policy has converged on a good
    /// solution, exploration rounds may be weighted, and their anchors and
    /// probation chosen, by novelty instead of reward (`novelty_period` says
    /// which rounds): how much better a sample is than the quadratic models of
    /// the found basins explain (the shape of each converged sub-policy's
    /// covariance, the scale fitted to the batch; docs/algorithm.md). For
    /// landscapes of roughly quadratic basins in 6 or more dimensions, where
    /// the best samples of a uniform batch all lie in the flattest, widest
    /// basins: on 20-D funnels the 500 best of 20 000 uniform samples held 0
    /// or 1 of a funnel whose basin is 0.4% or 3.5% of the box. In 2 and 3
    /// dimensions a quadratic extrapolated from a non-quadratic basin ranks the
    /// samples worse than their rewards do (novelty in every round of every
    /// dimension: Himmelblau all four zeros in 46 of 50 seeds instead of 50,
    /// CEC 2013 problem 9 peak ratio 0.68 instead of 0.998 in 5 runs).
    /// Default 6; `None` is never, 0 every dimension.
    pub novelty_from_dim: Option<usize>,
    /// Where the novelty applies, it ranks one exploration round in this
    /// many: the rounds that follow `period - 1`, `2 period - 1`, ... empty
    /// rounds in a row; the others are ranked by reward. A portfolio of the
    /// two rankings: the reward finds the basins whose tops a quadratic model
    /// extrapolates badly (the slaloms of `via-obstacle:2`, local optima that
    /// the novelty ranks high), the novelty the small steep basins that the
    /// reward never samples best. Default 2. With the default population, 10
    /// seeds of `funnels:D:4` all four found, period 2 / 1 / never: 10-D 10 /
    /// 10 / 9, 20-D 9 / 10 / 6 (never: with population 2 d (d + 3));
    /// `via-obstacle:2` all four classes in 20 / 16 / 20 of 20 seeds
    /// (docs/algorithm.md).
    pub novelty_period: usize,
}

/// When `dp-reps` retires a sub-policy that has not converged
/// (`[algorithm.retirement]`); a retired sub-policy's best sample joins the
/// archive of solutions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RetirementParams {
    /// A sub-policy whose standard deviations are all below this times the box
    /// width has converged whatever its rewards. Default 1e-13 (near the
    /// resolution of a double on a box of width 1 to 100).
    pub std_floor: f64,
    /// Retire a sub-policy whose best reward has not improved for this many
    /// iterations. Default 30.
    pub stall_iterations: usize,
    /// Retire a sub-policy as a local optimum when its best reward is more than
    /// `report_tolerance` below the best found and more than this many times its
    /// batch's reward span below it: its samples differ far less than they lag,
    /// so it is converging in a basin whose top cannot be reported, and the
    /// budget goes to the other basins. 0 disables. Default 3 (for a quadratic
    /// top, a sub-policy at distance delta from it with standard deviation sigma
    /// has a lag about delta / (6 sigma) times its span, so one still climbing at
    /// more than 18 sigma a step is not cut short; on CEC 2013 problem 8, with
    /// hundreds of local optima, 1000 let each run nearly to convergence: peak
    /// ratio 0.83 -> 0.90 in 5 runs).
    pub local_gap_ratio: f64,
}

impl Default for DpRepsParams {
    fn default() -> Self {
        DpRepsParams {
            epsilon: 1.0,
            population: None,
            max_sub_policies: 64,
            duplicate_radius: 1e-3,
            report_tolerance: 1e-3,
            ridge: 1e-10,
            max_resamples: 20,
            mixture: MixtureParams::default(),
            exploration: ExplorationParams::default(),
            convergence: ConvergenceParams {
                std_tolerance: 1e-4,
                reward_tolerance: 1e-6,
            },
            retirement: RetirementParams::default(),
        }
    }
}

impl Default for MixtureParams {
    fn default() -> Self {
        MixtureParams {
            sweeps: 5,
            concentration: Concentration::default(),
            min_particles: None,
        }
    }
}

impl Default for ExplorationParams {
    fn default() -> Self {
        ExplorationParams {
            samples: None,
            epsilon: 1.5,
            min_ess: 0.25,
            sweeps: 30,
            anchors: 8,
            hill_valley_references: 3,
            hill_valley_probes: 3,
            doublings: None,
            stop_after_empty: None,
            neighbour_fraction: 0.5,
            difference_fraction: 0.5,
            difference_jitter: 0.05,
            novelty_from_dim: Some(HIGH_DIMENSIONAL),
            novelty_period: 2,
        }
    }
}

impl Default for RetirementParams {
    fn default() -> Self {
        RetirementParams {
            std_floor: 1e-13,
            stall_iterations: 30,
            local_gap_ratio: 3.0,
        }
    }
}

impl DpRepsParams {
    /// The preset `dp-reps-hd`, for 10 to 50 parameters: up to 8 empty
    /// explorations in a row before the run stops (instead of 6), each at most
    /// twice the base size, so that a run goes on exploring where each
    /// exploration is expensive and basins are many (docs/robot-skills.md:
    /// with it, all four ways past two obstacles in 20 parameters, before the
    /// defaults did so too). The defaults now keep the base size from
    /// [`HIGH_DIMENSIONAL`] dimensions on (32 times below); the preset keeps
    /// its values, so that run files that name it run as before.
    pub fn high_dimensional() -> Self {
        DpRepsParams {
            exploration: ExplorationParams {
                stop_after_empty: Some(8),
                doublings: Some(1),
                ..ExplorationParams::default()
            },
            ..DpRepsParams::default()
        }
    }

    /// Samples per live sub-policy for dimension `d`.
    pub fn population(&self, d: usize) -> usize {
        self.population
            .unwrap_or_else(|| Self::default_population(d))
    }

    /// The default population for dimension `d`, `max(20, (d + 3) min(2 d,
    /// 10))` (see `population`).
    pub fn default_population(d: usize) -> usize {
        d.saturating_add(3)
            .saturating_mul(2 * d.min(HIGH_DIMENSIONAL - 1))
            .max(20)
    }

    /// Whether exploration in dimension `d` is ranked by novelty
    /// (`exploration.novelty_from_dim`), and so whether found basins are modelled.
    pub fn novelty_applies(&self, d: usize) -> bool {
        self.exploration.novelty_from_dim.is_some_and(|m| d >= m)
    }

    /// Whether the exploration round that follows `empty` empty rounds in a
    /// row, in dimension `d`, is ranked by novelty (`exploration.novelty_period`).
    pub fn novelty_ranks(&self, d: usize, empty: usize) -> bool {
        let period = self.exploration.novelty_period.max(1);
        self.novelty_applies(d) && empty % period == period - 1
    }

    /// The rate at which a sub-policy learns its covariance's shape: its
    /// population over the batch a full-covariance fit needs, `max(20, 2 d (d +
    /// 3))`, at most 1 (see `learn_shape` in `subpolicy.rs`).
    pub fn shape_rate(&self, d: usize) -> f64 {
        (self.population(d) as f64 / RepsParams::default_population(d) as f64).min(1.0)
    }

    /// How many times an empty exploration doubles the next in dimension `d`
    /// (`exploration.doublings`; default 5 below [`HIGH_DIMENSIONAL`]
    /// dimensions, 0 from there on).
    pub fn doublings(&self, d: usize) -> usize {
        self.exploration
            .doublings
            .unwrap_or(if d >= HIGH_DIMENSIONAL { 0 } else { 5 })
    }

    /// Empty exploration rounds of each ranking before the run stops, in
    /// dimension `d` (`exploration.stop_after_empty`; default 6 below
    /// [`HIGH_DIMENSIONAL`] dimensions, 16 from there on).
    pub fn stop_after_empty(&self, d: usize) -> usize {
        self.exploration
            .stop_after_empty
            .unwrap_or(if d >= HIGH_DIMENSIONAL { 16 } else { 6 })
    }

    /// Size of an exploration batch for dimension `d`.
    pub fn explore_size(&self, d: usize) -> usize {
        self.exploration.samples.unwrap_or((100 * d).max(200))
    }

    /// Minimum particles of a cluster for dimension `d`.
    pub fn min_particles(&self, d: usize) -> usize {
        self.mixture.min_particles.unwrap_or(d + 2)
    }
    /// The algorithm on `bounds`, its random numbers drawn from `seed`: these
    /// hyperparameters checked for the box's dimension, then the run built.
    pub fn build(&self, bounds: crate::problems::Bounds, seed: u64) -> Result<super::DpReps> {
        let d = bounds.dim();
        super::DpReps::new(self.validate(d)?, bounds, seed)
    }

    /// Checks every hyperparameter for dimension `d` (with the defaults that
    /// depend on it resolved).
    pub fn validate(&self, d: usize) -> Result<Checked<Self>> {
        const A: &str = "dp-reps";
        let e = &self.exploration;
        positive(A, "epsilon", self.epsilon)?;
        positive(A, "exploration.epsilon", e.epsilon)?;
        self.convergence.validate(A)?;
        positive(
            A,
            "convergence.std_tolerance",
            self.convergence.std_tolerance,
        )?;
        positive(A, "retirement.std_floor", self.retirement.std_floor)?;
        if self.retirement.std_floor > self.convergence.std_tolerance {
            return Err(Error::param(format!(
                "{A}: retirement.std_floor = {} must be at most convergence.std_tolerance = {}",
                self.retirement.std_floor, self.convergence.std_tolerance
            )));
        }
        positive(A, "duplicate_radius", self.duplicate_radius)?;
        fraction(A, "exploration.min_ess", e.min_ess)?;
        fraction(A, "exploration.neighbour_fraction", e.neighbour_fraction)?;
        fraction(A, "exploration.difference_fraction", e.difference_fraction)?;
        non_negative(A, "exploration.difference_jitter", e.difference_jitter)?;
        non_negative(A, "report_tolerance", self.report_tolerance)?;
        non_negative(
            A,
            "retirement.local_gap_ratio",
            self.retirement.local_gap_ratio,
        )?;
        non_negative(A, "ridge", self.ridge)?;
        self.mixture.concentration.validate()?;
        at_least(A, "mixture.sweeps", self.mixture.sweeps, 1)?;
        at_least(A, "exploration.sweeps", e.sweeps, 1)?;
        at_least(A, "exploration.hill_valley_probes", e.hill_valley_probes, 1)?;
        at_least(A, "exploration.novelty_period", e.novelty_period, 1)?;
        at_least(A, "max_sub_policies", self.max_sub_policies, 1)?;
        at_least(
            A,
            "retirement.stall_iterations",
            self.retirement.stall_iterations,
            1,
        )?;
        at_least(A, "population", self.population(d), 2)?;
        at_least(A, "mixture.min_particles", self.min_particles(d), 1)?;
        // In u128: a min_particles of a run or state file may be near
        // usize::MAX, and twice it must not overflow. An exploration round must
        // be able to hold two clusters of the smallest size a sub-policy keeps.
        let twice = 2 * self.min_particles(d) as u128;
        if (self.explore_size(d) as u128) < twice {
            return Err(Error::param(format!(
                "{A}: mixture.min_particles = {} needs exploration.samples of at least twice \
                 that, {twice}, but exploration.samples is {}: lower mixture.min_particles to at \
                 most {} or raise exploration.samples",
                self.min_particles(d),
                self.explore_size(d),
                self.explore_size(d) / 2
            )));
        }
        Ok(Checked::new(self.clone(), d))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_population_is_reps_s_up_to_5_dimensions_and_10_d_plus_3_after() {
        for d in 1..=5 {
            assert_eq!(
                DpRepsParams::default_population(d),
                RepsParams::default_population(d)
            );
        }
        assert_eq!(DpRepsParams::default_population(6), 90);
        assert_eq!(DpRepsParams::default_population(20), 230);
        assert_eq!(DpRepsParams::default_population(usize::MAX), usize::MAX);
    }

    #[test]
    fn the_novelty_ranks_one_round_in_a_period_from_its_dimension() {
        let mut p = DpRepsParams::default();
        let ranked = |p: &DpRepsParams, d| -> Vec<bool> {
            (0..6).map(|empty| p.novelty_ranks(d, empty)).collect()
        };
        // Defaults: from 6 dimensions on, after 1, 3, 5 empty rounds.
        assert_eq!(ranked(&p, 5), [false; 6]);
        assert_eq!(ranked(&p, 6), [false, true, false, true, false, true]);
        p.exploration.novelty_period = 3;
        assert_eq!(ranked(&p, 10), [false, false, true, false, false, true]);
        p.exploration.novelty_period = 1;
        assert_eq!(ranked(&p, 10), [true; 6]);
        p.exploration.novelty_from_dim = None;
        assert_eq!(ranked(&p, 10), [false; 6]);
        p.exploration.novelty_period = 0;
        assert!(p.validate(10).is_err());
    }
}
