//! `dp-reps`: infinite-mixture REPS that finds and keeps every optimum
//! (infimix's default algorithm; the derivation and every departure from the
//! thesis, with its reason, are in `docs/algorithm.md`).
//!
//! The search distribution is a mixture of Gaussian sub-policies whose number is
//! not fixed: it is inferred, every iteration, by Dirichlet-process mixture fits
//! (collapsed Gibbs with split-merge moves, [`crate::dpmm::gibbs`]) of the
//! REPS-reweighted samples. One iteration:
//!
//! 1. **Ask.** Every live sub-policy k draws `samples_per_component` points from
//!    N(mu_k, Sigma_k) inside the box (the gating is uniform over the live
//!    sub-policies, so that no mode is starved). When no sub-policy is alive, an
//!    exploration batch of `explore_samples` points is drawn uniformly in the box
//!    (half of it around the found solutions once 2 d are archived,
//!    `neighbour_fraction`: at their spacing, and, for half of those, at a found
//!    solution plus the step between two found neighbours, `difference_fraction`).
//! 2. **REPS per sub-policy** (thesis 3.1): the dual is solved on each
//!    sub-policy's own samples, with its own eta_k and KL bound epsilon, giving
//!    weights p_i ∝ exp(R_i / eta_k).
//! 3. **DP refit per sub-policy.** The weighted samples are turned into ESS
//!    particles by systematic resampling ([`super::resample`]), whitened by the
//!    sub-policy's own factor (x -> L_k^{-1} (x - mu_k)), and fitted by a DP mixture
//!    with the data-scaled default prior ([`crate::niw::NiwPrior::from_data`]) and a
//!    Gamma(1, 1) prior on alpha. When the fit finds two or more clusters with at
//!    least `min_particles` particles each, the sub-policy splits into one child per
//!    cluster (the weighted maximum-likelihood Gaussian of its members, thesis
//!    3.1.3); otherwise it is updated by the weighted Gaussian fit of all its samples.
//!    An exploration batch is fitted the same way (whitened by the box); the best
//!    `explore_anchors` samples of each cluster are candidate sub-policies, and a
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
//!    `std_tolerance` times the box width and its batch's rewards span at most
//!    `reward_tolerance` (or, whatever the rewards, below `std_floor`); a converged
//!    sub-policy, or one whose best reward has not improved for `stall_iterations`
//!    iterations, is retired: its best sample joins the archive of solutions
//!    (merged with any archived solution within `duplicate_radius` times the box
//!    diagonal).
//!
//! Solutions are the archive and the live sub-policies' best samples, without
//! duplicates, keeping those within `report_tolerance` of the best reward.

use crate::dpmm::concentration::Concentration;
use crate::dpmm::gibbs::SplitMergeParams;
use crate::dpmm::gibbs::{Estimate, GibbsParams, GibbsSampler, Init, run_chain};
use crate::error::{Error, Result, check_finite};
use crate::linalg::{Cholesky, euclidean as dist, forward_solve_sq_norm};
use crate::niw::NiwPrior;
use crate::problems::Bounds;
use crate::search::ask_tell::{
    AskTell, ComponentView, IterationDiagnostics, Solution, StopReason, check_rewards,
};
use crate::search::gaussian::GaussianSearch;
use crate::search::reps::{RepsDual, RepsSolution, solve_reps, weighted_gaussian_fit};
use crate::search::resample::systematic;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rand_distr::Distribution;
use serde::{Deserialize, Serialize};

/// Where the hill-valley probes lie on the segment between two points.
const HILL_VALLEY_FRACTIONS: [f64; 3] = [0.25, 0.5, 0.75];

/// The standard deviation of a difference proposal about a + (b - c), as a
/// fraction of the step |b - c| (spread over the d coordinates).
const DIFFERENCE_JITTER: f64 = 0.05;

/// Hyperparameters of [`DpReps`]; every one has a default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DpRepsParams {
    /// KL bound epsilon of each sub-policy's REPS update. Default 1.0.
    pub epsilon: f64,
    /// KL bound of the exploration batch's REPS weights. Default 1.5: the
    /// particles keep about a quarter of the uniform samples, the best ones.
    pub explore_epsilon: f64,
    /// The smallest effective sample size of the exploration weights, as a
    /// fraction of `explore_samples` (a doubled batch keeps the same floor, so
    /// that the DP fit stays small): when the KL bound `explore_epsilon` gives fewer
    /// (heavy-tailed rewards: a few samples near high peaks take the weight),
    /// the bound is lowered until the ESS reaches it. Default 0.25 (on CEC 2013
    /// problem 8 the KL bound alone kept an ESS of 9 of 300 uniform samples, too
    /// few particles for any cluster, and explorations of 300 to 4 800 samples
    /// proposed nothing). 0 disables it.
    pub explore_min_ess: f64,
    /// Samples each live sub-policy draws per iteration. Default `max(20, 2 d (d + 3))`
    /// (reps's population: with `8 + 6 d`, sub-policies in 10 to 20 dimensions
    /// collapsed before reaching their optimum; docs/robot-skills.md).
    pub samples_per_component: Option<usize>,
    /// Size of an exploration batch. Default `max(200, 100 d)`.
    pub explore_samples: Option<usize>,
    /// Gibbs sweeps of each sub-policy's DP refit. Default 5 (its particles are
    /// at most `samples_per_component` points, which split-merge separates in a
    /// move or two; 10 found the same optima on CEC 2013 problems 6 to 20 in 5
    /// runs, in 1.1 to 1.3 times the run time).
    pub gibbs_sweeps: usize,
    /// Gibbs sweeps of an exploration batch's DP fit. Default 30.
    pub explore_sweeps: usize,
    /// The exploration fit's prior scale Psi_0, relative to the default data
    /// prior ([`NiwPrior::from_data`]). Default 1.
    pub explore_prior_scale: f64,
    /// The concentration of the DP fits. Default Gamma(1, 1), resampled.
    pub concentration: Concentration,
    /// A cluster needs at least this many particles to become a sub-policy.
    /// Default `d + 2`.
    pub min_particles: Option<usize>,
    /// A sub-policy has converged when every standard deviation is below this
    /// times the box width and its last batch's rewards span at most
    /// `reward_tolerance`. Default 1e-4 (it only guards against flat regions:
    /// the rewards decide; with 1e-7 and no reward condition, sub-policies spent
    /// the budget shrinking long after their rewards had stopped changing).
    pub std_tolerance: f64,
    /// The span `max R - min R` of a sub-policy's last batch below which it may
    /// converge (in reward units; set it below the accuracy you need). A
    /// sub-policy whose standard deviations are below `std_tolerance` but whose
    /// rewards still span more goes on shrinking, down to `std_floor`: on a cusp
    /// such as the Weierstrass components of CEC 2013 problems 11 to 20 the
    /// reward is still 0.03 below the optimum when the standard deviation is
    /// 1e-7 of the box (and -1e-4 needs 3e-11). Default 1e-6 (CMA-ES's `tolfun`
    /// plays this part).
    pub reward_tolerance: f64,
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
    /// At most this many live sub-policies (the best are kept). Default 64.
    pub max_components: usize,
    /// Solutions closer than this times the box diagonal are one. Default 1e-3.
    pub duplicate_radius: f64,
    /// Report solutions whose reward is within this of the best one. Default 1e-3.
    pub report_tolerance: f64,
    /// Ridge for singular covariances, times the box width (see
    /// [`weighted_gaussian_fit`]). Default 1e-10.
    pub ridge: f64,
    /// Redraws of an out-of-box sample before clamping. Default 20.
    pub max_resamples: usize,
    /// Radius of the exploration's taboo regions around found solutions, as a
    /// fraction of the distance to the nearest other found solution; 0 disables
    /// them. Default 0 (off: on CEC 2013 problems 7 to 9 it helped one and hurt
    /// two in single runs).
    pub taboo_fraction: f64,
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
    /// Hill-valley tests of a candidate against its nearest found solutions.
    /// Default 3 (three probes each).
    pub hill_valley_references: usize,
    /// Candidate anchors per exploration cluster: its best samples, each tested
    /// against the found solutions and against the cluster's better anchors.
    /// 1 keeps one candidate per cluster (centred on its mean). Default 8 (on
    /// CEC 2013 problems 7 to 9 it raised the peak ratio at 1e-4 from 0.71, 0.08,
    /// 0.33 in 2 runs to 0.99, 0.32, 0.51 in 50; docs/cec2013.md).
    pub explore_anchors: usize,
    /// An exploration batch that finds nothing new doubles the next, at most
    /// this many times. Default 5.
    pub explore_doublings: usize,
    /// Report [`StopReason::Converged`] after this many exploration batches in a
    /// row that found no new mode; 0 never stops. Default 3. (A driver may ignore
    /// it and spend its whole budget, as the CEC 2013 protocol does.)
    pub stop_after_empty_explorations: usize,
    /// Seed of the random number generator. Default 0.
    pub seed: u64,
}

impl Default for DpRepsParams {
    fn default() -> Self {
        DpRepsParams {
            epsilon: 1.0,
            explore_epsilon: 1.5,
            explore_min_ess: 0.25,
            samples_per_component: None,
            explore_samples: None,
            gibbs_sweeps: 5,
            explore_sweeps: 30,
            explore_prior_scale: 1.0,
            concentration: Concentration::default(),
            min_particles: None,
            std_tolerance: 1e-4,
            reward_tolerance: 1e-6,
            std_floor: 1e-13,
            stall_iterations: 30,
            local_gap_ratio: 3.0,
            max_components: 64,
            duplicate_radius: 1e-3,
            report_tolerance: 1e-3,
            ridge: 1e-10,
            max_resamples: 20,
            taboo_fraction: 0.0,
            neighbour_fraction: 0.5,
            difference_fraction: 0.5,
            hill_valley_references: 3,
            explore_anchors: 8,
            explore_doublings: 5,
            stop_after_empty_explorations: 3,
            seed: 0,
        }
    }
}

impl DpRepsParams {
    fn validate(&self, d: usize) -> Result<()> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::param(format!(
                    "dp-reps: {name} = {v} must be a finite number > 0"
                )))
            }
        };
        let nonneg = |name: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(Error::param(format!(
                    "dp-reps: {name} = {v} must be a finite number >= 0"
                )))
            }
        };
        pos("epsilon", self.epsilon)?;
        pos("explore_epsilon", self.explore_epsilon)?;
        pos("std_tolerance", self.std_tolerance)?;
        pos("std_floor", self.std_floor)?;
        if self.std_floor > self.std_tolerance {
            return Err(Error::param(format!(
                "dp-reps: std_floor = {} must be at most std_tolerance = {}",
                self.std_floor, self.std_tolerance
            )));
        }
        nonneg("reward_tolerance", self.reward_tolerance)?;
        pos("duplicate_radius", self.duplicate_radius)?;
        if !(self.explore_min_ess >= 0.0 && self.explore_min_ess <= 1.0) {
            return Err(Error::param(
                "dp-reps: explore_min_ess must be in [0, 1] (a fraction of the exploration batch)",
            ));
        }
        if !(self.neighbour_fraction >= 0.0 && self.neighbour_fraction <= 1.0) {
            return Err(Error::param(
                "dp-reps: neighbour_fraction must be in [0, 1]",
            ));
        }
        if !(self.difference_fraction >= 0.0 && self.difference_fraction <= 1.0) {
            return Err(Error::param(
                "dp-reps: difference_fraction must be in [0, 1] (a fraction of the neighbour samples)",
            ));
        }
        if !(self.taboo_fraction >= 0.0 && self.taboo_fraction < 1.0) {
            return Err(Error::param("dp-reps: taboo_fraction must be in [0, 1)"));
        }
        nonneg("report_tolerance", self.report_tolerance)?;
        nonneg("local_gap_ratio", self.local_gap_ratio)?;
        nonneg("ridge", self.ridge)?;
        self.concentration.validate()?;
        if self.gibbs_sweeps == 0 || self.explore_sweeps == 0 {
            return Err(Error::param(
                "dp-reps: gibbs_sweeps and explore_sweeps must be at least 1",
            ));
        }
        if self.max_components == 0 {
            return Err(Error::param("dp-reps: max_components must be at least 1"));
        }
        if self.stall_iterations == 0 {
            return Err(Error::param("dp-reps: stall_iterations must be at least 1"));
        }
        let lambda = self.lambda(d);
        if lambda < 2 {
            return Err(Error::param(
                "dp-reps: samples_per_component must be at least 2",
            ));
        }
        if self.explore_size(d) < 2 * self.min_particles(d) {
            return Err(Error::param(format!(
                "dp-reps: explore_samples must be at least 2 min_particles = {}",
                2 * self.min_particles(d)
            )));
        }
        Ok(())
    }

    /// Samples per live sub-policy.
    pub fn lambda(&self, d: usize) -> usize {
        self.samples_per_component
            .unwrap_or((2 * d * (d + 3)).max(20))
    }
    /// Size of an exploration batch.
    pub fn explore_size(&self, d: usize) -> usize {
        self.explore_samples.unwrap_or((100 * d).max(200))
    }
    /// Minimum particles of a cluster.
    pub fn min_particles(&self, d: usize) -> usize {
        self.min_particles.unwrap_or(d + 2)
    }
}

/// Settings of one DP refit: Gibbs sweeps and the prior's Psi_0 scale relative to
/// the data prior.
#[derive(Debug, Clone, Copy)]
struct DpFit {
    sweeps: usize,
    psi_scale: f64,
}

/// One live sub-policy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Component {
    dist: GaussianSearch,
    best_x: Vec<f64>,
    best_reward: f64,
    last_improved: usize,
    /// `max R - min R` over the last batch this sub-policy drew; `None` for a
    /// new sub-policy (split off or spawned), whose members were drawn by
    /// another distribution and may be a few close samples.
    #[serde(default)]
    spread: Option<f64>,
}

/// A good archived solution around which explorations sample.
#[derive(Debug, Clone)]
struct Centre {
    x: Vec<f64>,
    /// The distance to its d-th nearest good neighbour (the spacing of the
    /// basins around it).
    r: f64,
    /// Its d nearest good neighbours (indices into the centres), nearest first.
    nearest: Vec<usize>,
}

/// What a part of the batch is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
enum Group {
    Explore,
    Component(usize),
    /// The hill-valley probes of candidate k.
    Probe(usize),
}

/// A sub-policy proposed by an exploration batch, waiting for its hill-valley
/// tests against the solutions already found.
///
/// The tests run one per batch, nearest reference first, and the first that
/// finds no valley rejects the candidate: most candidates of a late exploration
/// lie in a basin already found, and its nearest reference shows it for three
/// evaluations instead of three per reference (on CEC 2013 problem 9 the
/// probes of all tests at once took 23% of the budget).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Candidate {
    comp: Component,
    /// Per reference (nearest first): its reward and the probe points on the
    /// segment from the candidate's best sample to it.
    tests: Vec<(f64, Vec<Vec<f64>>)>,
    /// The tests passed so far; `tests[passed]` is evaluated next.
    #[serde(default)]
    passed: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
}

/// Infinite-mixture REPS (name `"dp-reps"`); see the module documentation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DpReps {
    params: DpRepsParams,
    bounds: Bounds,
    widths: Vec<f64>,
    diagonal: f64,
    components: Vec<Component>,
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
    #[serde(default)]
    round_spawned: usize,
}

impl DpReps {
    /// A new run on the box `bounds`.
    pub fn new(params: DpRepsParams, bounds: Bounds) -> Result<Self> {
        let d = bounds.dim();
        params.validate(d)?;
        let widths = bounds.widths();
        let diagonal = widths.iter().map(|w| w * w).sum::<f64>().sqrt();
        Ok(DpReps {
            params,
            bounds,
            widths,
            diagonal,
            components: Vec::new(),
            archive: Vec::new(),
            candidates: Vec::new(),
            pending: None,
            iteration: 0,
            evaluations: 0,
            explorations: 0,
            empty_explorations: 0,
            round_spawned: 0,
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
        let mut rng = ChaCha8Rng::seed_from_u64(self.params.seed);
        rng.set_stream(2 * self.iteration as u64 + purpose);
        rng
    }

    fn ridge(&self) -> Vec<f64> {
        self.widths
            .iter()
            .map(|w| (self.params.ridge * w).powi(2))
            .collect()
    }

    fn max_relative_std(&self, c: &Component) -> f64 {
        c.dist
            .stds()
            .iter()
            .zip(&self.widths)
            .map(|(s, w)| s / w)
            .fold(0.0, f64::max)
    }

    /// Fits a DP mixture to the REPS particles of `points` (whitened by `whiten`)
    /// and returns the clusters with at least `min_particles` particles and `d + 1`
    /// distinct samples, as lists of sample indices.
    fn dp_clusters(
        &self,
        points: &[Vec<f64>],
        weights: &[f64],
        ess: f64,
        whiten: &dyn Fn(&[f64], &mut [f64]),
        fit: DpFit,
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<Vec<usize>>> {
        let DpFit { sweeps, psi_scale } = fit;
        let d = self.bounds.dim();
        let m = (ess.ceil() as usize).max(1);
        let mult = systematic(weights, m, rng);
        let kept: Vec<usize> = (0..points.len()).filter(|&i| mult[i] > 0).collect();
        if kept.len() < 2 {
            return Ok(vec![kept]);
        }
        let mut y = vec![0.0; kept.len() * d];
        for (r, &i) in kept.iter().enumerate() {
            whiten(&points[i], &mut y[r * d..(r + 1) * d]);
        }
        let w: Vec<f64> = kept.iter().map(|&i| mult[i] as f64).collect();
        let prior = NiwPrior::from_data(&y, d, Some(&w))?.with_psi_scaled(psi_scale)?;
        let params = GibbsParams {
            concentration: self.params.concentration,
            split_merge: SplitMergeParams::default(),
            ..GibbsParams::default()
        };
        // Only the labels of the chosen state are used: no mixture is built.
        let mut sampler = GibbsSampler::new(prior, &y, Some(&w), params, &Init::OneCluster, rng)?;
        let keep = |s: &GibbsSampler| Ok(s.labels());
        let labels = run_chain(
            &mut sampler,
            sweeps,
            Estimate::MaxJoint,
            rng,
            keep,
            |_, _| {},
        )?
        .kept;
        let k = labels.iter().copied().max().unwrap_or(0) + 1;
        let mut clusters: Vec<Vec<usize>> = vec![Vec::new(); k];
        let mut mass = vec![0usize; k];
        for (r, &i) in kept.iter().enumerate() {
            clusters[labels[r]].push(i);
            mass[labels[r]] += mult[i];
        }
        // A cluster also needs d + 1 distinct samples: resampling repeats the
        // heaviest samples, and the fit of fewer distinct points is singular (held
        // up only by the ridge), a sub-policy collapsed where it stands.
        let min = self.params.min_particles(d);
        Ok(clusters
            .into_iter()
            .zip(mass)
            .filter(|(c, m)| *m >= min && c.len() > d)
            .map(|(c, _)| c)
            .collect())
    }

    /// The weighted Gaussian of the members (weights renormalised) as a new
    /// sub-policy, with its best member.
    ///
    /// With `old_mean`, the covariance is taken about the old mean instead of the
    /// new one: Sigma = sum_i d_i (x_i - mu_old)(x_i - mu_old)^T / Z
    /// = Sigma_fit + (sum d / Z) delta delta^T with delta = mu_new - mu_old, so that a
    /// sub-policy moving along a slope keeps its spread in the direction it moves.
    fn child(
        &self,
        points: &[Vec<f64>],
        rewards: &[f64],
        weights: &[f64],
        members: &[usize],
        old_mean: Option<&[f64]>,
    ) -> Result<Component> {
        let d = self.bounds.dim();
        let flat: Vec<f64> = members
            .iter()
            .flat_map(|&i| points[i].iter().copied())
            .collect();
        let w: Vec<f64> = members.iter().map(|&i| weights[i]).collect();
        let fit = weighted_gaussian_fit(&flat, d, &w, &self.ridge())?;
        let mut cov = fit.cov.clone();
        if let Some(m0) = old_mean {
            let sw: f64 = w.iter().sum();
            let sw2: f64 = w.iter().map(|v| v * v).sum();
            let z = (sw * sw - sw2) / sw;
            if z > 0.0 {
                let delta: Vec<f64> = fit.mean.iter().zip(m0).map(|(a, b)| a - b).collect();
                for i in 0..d {
                    for j in 0..d {
                        cov[i * d + j] += sw / z * delta[i] * delta[j];
                    }
                }
            }
        }
        // The augmented covariance is positive definite in exact arithmetic; when
        // rounding makes it numerically singular (a collapsed fit plus a large
        // shift), fall back to the plain fit, whose factorisation succeeded.
        let dist = match GaussianSearch::new(
            fit.mean.clone(),
            cov,
            self.bounds.clone(),
            self.params.max_resamples,
        ) {
            Ok(g) => g,
            Err(_) => GaussianSearch::new(
                fit.mean,
                fit.cov,
                self.bounds.clone(),
                self.params.max_resamples,
            )?,
        };
        let best = members
            .iter()
            .copied()
            .max_by(|&a, &b| {
                rewards[a]
                    .partial_cmp(&rewards[b])
                    .unwrap_or(std::cmp::Ordering::Equal)
            })
            .ok_or_else(|| Error::numerical("dp-reps: empty cluster"))?;
        let worst = members
            .iter()
            .map(|&i| rewards[i])
            .fold(f64::INFINITY, f64::min);
        Ok(Component {
            dist,
            best_x: points[best].clone(),
            best_reward: rewards[best],
            last_improved: self.iteration,
            spread: Some(rewards[best] - worst),
        })
    }

    /// Step 2 and 3 for one sub-policy: its REPS weights, DP refit, and children.
    fn update_component(
        &self,
        c: &Component,
        points: &[Vec<f64>],
        rewards: &[f64],
        rng: &mut ChaCha8Rng,
        ev: &mut Events,
    ) -> Result<Vec<Component>> {
        let d = self.bounds.dim();
        let sol = solve_reps(rewards, self.params.epsilon)?;
        let chol = c.dist.chol().clone();
        let mean = c.dist.mean().to_vec();
        let whiten = move |x: &[f64], out: &mut [f64]| {
            let diff: Vec<f64> = x.iter().zip(&mean).map(|(a, b)| a - b).collect();
            forward_solve_sq_norm(chol.as_slice(), d, &diff, out);
        };
        let clusters = self.dp_clusters(
            points,
            &sol.weights,
            sol.ess,
            &whiten,
            DpFit {
                sweeps: self.params.gibbs_sweeps,
                psi_scale: 1.0,
            },
            rng,
        )?;
        if clusters.len() >= 2 {
            ev.splits += 1;
            return clusters
                .iter()
                .map(|m| {
                    let mut child = self.child(points, rewards, &sol.weights, m, None)?;
                    child.spread = None;
                    Ok(child)
                })
                .collect();
        }
        let all: Vec<usize> = (0..points.len()).collect();
        let mut next = self.child(points, rewards, &sol.weights, &all, Some(c.dist.mean()))?;
        if c.best_reward >= next.best_reward {
            next.best_x = c.best_x.clone();
            next.best_reward = c.best_reward;
            next.last_improved = c.last_improved;
        }
        Ok(vec![next])
    }

    /// An exploration batch: its DP clusters become candidate sub-policies, each
    /// with hill-valley tests against the nearest solutions already found.
    fn explore(
        &self,
        points: &[Vec<f64>],
        rewards: &[f64],
        live: &[Component],
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<Candidate>> {
        let sol = self.explore_weights(rewards)?;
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
            DpFit {
                sweeps: self.params.explore_sweeps,
                psi_scale: self.params.explore_prior_scale,
            },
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
        let probes = |a: &[f64], b: &[f64]| -> Vec<Vec<f64>> {
            HILL_VALLEY_FRACTIONS
                .iter()
                .map(|t| a.iter().zip(b).map(|(u, v)| u + t * (v - u)).collect())
                .collect()
        };
        let mut out = Vec::new();
        for m in &clusters {
            let mut base = self.child(points, rewards, &sol.weights, m, None)?;
            base.spread = None;
            // Anchors: the cluster's best samples (the first is `base.best_x`).
            let mut anchors = m.clone();
            anchors.sort_by(|&a, &b| rewards[b].total_cmp(&rewards[a]));
            anchors.truncate(self.params.explore_anchors.max(1));
            for (a, &i) in anchors.iter().enumerate() {
                let x = &points[i];
                let mut near: Vec<(f64, usize)> = refs
                    .iter()
                    .enumerate()
                    .map(|(k, (y, _))| (dist(y, x), k))
                    .collect();
                near.sort_by(|p, q| p.0.total_cmp(&q.0));
                let mut tests: Vec<(f64, f64, &[f64])> = near
                    .iter()
                    .take(self.params.hill_valley_references)
                    .map(|&(r, k)| (r, refs[k].1, refs[k].0))
                    .collect();
                // Every better anchor of the cluster is a reference too, so that
                // one exploration proposes one candidate per basin it sampled
                // (hill-valley clustering, Maree et al. 2018).
                tests.extend(
                    anchors[..a]
                        .iter()
                        .map(|&j| (dist(x, &points[j]), rewards[j], points[j].as_slice())),
                );
                tests.sort_by(|p, q| p.0.total_cmp(&q.0));
                let tests = tests
                    .into_iter()
                    .map(|(_, r, y)| (r, probes(x, y)))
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
            self.params.explore_min_ess * self.params.explore_size(self.bounds.dim()) as f64;
        RepsDual::new(rewards)?.solve_with_min_ess(self.params.explore_epsilon, target)
    }

    /// A candidate sub-policy centred on an anchor sample `x`: the cluster's
    /// covariance scaled by `s^2`, `s = min(1, m / (3 sqrt(d)))`, where `m` is the
    /// Mahalanobis distance (under that covariance) from `x` to the nearest other
    /// anchor or reference, so that the sub-policy starts inside its own basin
    /// (`s` at least 1e-3: an anchor on top of another is a duplicate, which the
    /// hill-valley test rejects).
    fn anchored<'a>(
        &self,
        base: &Component,
        x: &[f64],
        reward: f64,
        others: impl Iterator<Item = &'a [f64]>,
    ) -> Result<Component> {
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

    /// The hill-valley test (Maree et al. 2018, "Real-valued evolutionary
    /// multi-modal optimization driven by hill-valley clustering") of the
    /// candidate's next reference: the candidate lies in that reference's basin
    /// when no probe on the segment between them is worse than both ends.
    /// Returns whether a valley separates them.
    fn passes_hill_valley(cand: &Candidate, probe_rewards: &[f64]) -> bool {
        let ref_reward = cand.tests[cand.passed].0;
        let floor = cand.comp.best_reward.min(ref_reward);
        probe_rewards.iter().any(|v| *v < floor)
    }

    /// The archived solutions within `report_tolerance` of the best archived one.
    fn good_archived(&self) -> Vec<&Solution> {
        let best = self
            .archive
            .iter()
            .map(|s| s.reward)
            .fold(f64::NEG_INFINITY, f64::max);
        self.archive
            .iter()
            .filter(|s| s.reward >= best - self.params.report_tolerance)
            .collect()
    }

    /// Taboo regions of the exploration (after Ahrari et al.'s RS-CMSA, 2017):
    /// around each good archived solution, a ball of `taboo_fraction` times the
    /// distance to its nearest other archived solution; exploration samples are
    /// not drawn there, since that basin is solved. With one solution, the radius
    /// is `taboo_fraction` times a tenth of the box diagonal.
    fn taboo_regions(&self) -> Vec<(Vec<f64>, f64)> {
        if self.params.taboo_fraction == 0.0 {
            return Vec::new();
        }
        let good = self.good_archived();
        good.iter()
            .map(|a| {
                let nn = good
                    .iter()
                    .filter(|b| !std::ptr::eq(**b, *a))
                    .map(|b| dist(&a.x, &b.x))
                    .fold(0.1 * self.diagonal, f64::min);
                (a.x.clone(), self.params.taboo_fraction * nn)
            })
            .collect()
    }

    /// The good archived solutions (within `report_tolerance` of the best), each
    /// with its d nearest good neighbours, when there are at least 2 d of them.
    fn neighbour_centres(&self) -> Vec<Centre> {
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
    fn neighbour_sample(&self, centre: &Centre, rng: &mut ChaCha8Rng) -> Vec<f64> {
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
    /// c to b repeated at a, plus a normal jitter of `DIFFERENCE_JITTER` times
    /// the step. A proposal outside the box or within a quarter of
    /// the step of a found solution is redrawn (up to `max_resamples` times,
    /// then a neighbour sample is drawn instead).
    fn difference_sample(&self, centres: &[Centre], rng: &mut ChaCha8Rng) -> Vec<f64> {
        let n = centres.len();
        let mut x = vec![0.0; self.bounds.dim()];
        for _ in 0..=self.params.max_resamples {
            let a = &centres[rng.random_range(0..n)].x;
            let c = &centres[rng.random_range(0..n)];
            let b = &centres[c.nearest[rng.random_range(0..c.nearest.len())]].x;
            let step = dist(b, &c.x);
            // Jittered, so that the few distinct proposals of a small archive are
            // not many copies of one point (which no DP cluster can be fitted to).
            let jitter = DIFFERENCE_JITTER * step / (x.len() as f64).sqrt();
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

    fn archive_insert(archive: &mut Vec<Solution>, x: Vec<f64>, reward: f64, radius: f64) {
        if let Some(s) = archive.iter_mut().find(|s| dist(&s.x, &x) <= radius) {
            if reward > s.reward {
                s.x = x;
                s.reward = reward;
            }
            return;
        }
        archive.push(Solution {
            x,
            reward,
            weight: 0.0,
        });
    }

    /// One iteration's update from the rewards of `batch` (the pending one).
    /// `tell` calls it on a copy of the state, which it keeps only on success, so
    /// this moves the archive out of `self` instead of copying it.
    fn apply(&mut self, batch: &Batch, rewards: &[f64]) -> Result<IterationDiagnostics> {
        let mut rng = self.rng(1);
        let mut ev = Events::default();
        let mut next: Vec<Component> = Vec::new();
        let mut candidates: Vec<Candidate> = Vec::new();
        // An exploration round ends when its candidates have been tested (or when
        // it produced none): `Some(spawned)` then.
        let mut round_done: Option<usize> = None;
        let tested = batch
            .groups
            .iter()
            .any(|(g, _, _)| matches!(g, Group::Probe(_)));
        for &(g, start, len) in &batch.groups {
            let pts = &batch.points[start..start + len];
            let rw = &rewards[start..start + len];
            match g {
                Group::Component(k) => {
                    let c = &self.components[k];
                    next.extend(self.update_component(c, pts, rw, &mut rng, &mut ev)?);
                }
                Group::Probe(k) => {
                    let mut cand = self.candidates[k].clone();
                    if !Self::passes_hill_valley(&cand, rw) {
                        ev.rejected += 1;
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
            round_done = Some(self.round_spawned + ev.spawned);
        }
        // Merge sub-policies that are the same mode.
        next.sort_by(|a, b| {
            b.best_reward
                .partial_cmp(&a.best_reward)
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        let radius = self.params.duplicate_radius * self.diagonal;
        let mut scratch = vec![0.0; self.bounds.dim()];
        let mut kept: Vec<Component> = Vec::new();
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
        kept.truncate(self.params.max_components);
        // Retire converged or stalled sub-policies.
        let iteration = self.iteration + 1;
        let mut live = Vec::new();
        let mut archive = std::mem::take(&mut self.archive);
        let best_found = archive
            .iter()
            .map(|s| s.reward)
            .chain(kept.iter().map(|c| c.best_reward))
            .fold(f64::NEG_INFINITY, f64::max);
        for c in kept {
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
            let converged = std < self.params.std_floor
                || (std < self.params.std_tolerance && spread <= self.params.reward_tolerance);
            let stalled = iteration - c.last_improved.min(iteration) > self.params.stall_iterations;
            let gap = best_found - c.best_reward;
            let local = self.params.local_gap_ratio > 0.0
                && gap > self.params.report_tolerance
                && gap > self.params.local_gap_ratio * spread;
            if converged || stalled || local {
                ev.retired += 1;
                if local && !converged {
                    ev.local += 1;
                } else if !converged {
                    ev.stalled += 1;
                }
                Self::archive_insert(&mut archive, c.best_x, c.best_reward, radius);
            } else {
                live.push(c);
            }
        }
        let n = rewards.len();
        let best = rewards.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mean_reward = rewards.iter().sum::<f64>() / n as f64;
        self.components = live;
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
        Ok(IterationDiagnostics {
            iteration: self.iteration,
            evaluations: self.evaluations,
            mean_reward,
            best_reward: best,
            components: self.components.len(),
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
                ("stalled".into(), ev.stalled as f64),
                ("local".into(), ev.local as f64),
                ("explored".into(), if explored { 1.0 } else { 0.0 }),
            ],
        })
    }
}

/// (x - mu)^T Sigma^{-1} (x - mu) under a sub-policy's Gaussian; `scratch` has
/// length d (the callers' loops run it for every pair of sub-policies and every
/// archived solution, so it allocates nothing).
fn mahalanobis2(g: &GaussianSearch, x: &[f64], scratch: &mut [f64]) -> f64 {
    for ((r, a), b) in scratch.iter_mut().zip(x).zip(g.mean()) {
        *r = a - b;
    }
    g.chol().inv_quad_form_in_place(scratch)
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
            points.extend(c.tests[c.passed].1.iter().cloned());
            groups.push((Group::Probe(k), start, points.len() - start));
        }
        if self.components.is_empty() && self.candidates.is_empty() {
            // Each exploration that found nothing new doubles the next one (up to
            // 2^explore_doublings times the base size), so that smaller basins are
            // sampled densely enough to be seen.
            let n = self.params.explore_size(d)
                << self.empty_explorations.min(self.params.explore_doublings);
            let taboo = self.taboo_regions();
            let centres = self.neighbour_centres();
            let around = if centres.is_empty() {
                0
            } else {
                (self.params.neighbour_fraction * n as f64).round() as usize
            };
            // The first `differences` of them are difference proposals.
            let differences = (self.params.difference_fraction * around as f64).round() as usize;
            for i in 0..around {
                if i < differences {
                    points.push(self.difference_sample(&centres, &mut rng));
                } else {
                    let c = &centres[rng.random_range(0..centres.len())];
                    points.push(self.neighbour_sample(c, &mut rng));
                }
            }
            let mut drawn = around;
            let mut tries = 0;
            while drawn < n {
                let x: Vec<f64> = (0..d)
                    .map(|j| self.bounds.lower[j] + rng.random::<f64>() * self.widths[j])
                    .collect();
                tries += 1;
                // Give up on the taboo regions if they cover almost everything.
                if tries < 50 * n && taboo.iter().any(|(c, r)| dist(c, &x) < *r) {
                    continue;
                }
                points.push(x);
                drawn += 1;
            }
            groups.push((Group::Explore, points.len() - n, n));
        }
        let lambda = self.params.lambda(d);
        for (k, c) in self.components.iter().enumerate() {
            let start = points.len();
            points.extend(c.dist.sample_batch(lambda, &mut rng));
            groups.push((Group::Component(k), start, lambda));
        }
        self.pending = Some(Batch {
            points: points.clone(),
            groups,
        });
        Ok(points)
    }

    fn tell(&mut self, rewards: &[f64]) -> Result<IterationDiagnostics> {
        let Some(batch) = self.pending.take() else {
            return Err(Error::input(
                "tell was called without a pending batch; call ask first",
            ));
        };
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
        for c in &self.components {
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

    /// [`StopReason::Converged`] once `stop_after_empty_explorations` exploration
    /// batches in a row found no new mode (every basin the exploration sees is
    /// already solved).
    fn stop_reasons(&self) -> Vec<StopReason> {
        if self.params.stop_after_empty_explorations > 0
            && self.empty_explorations >= self.params.stop_after_empty_explorations
        {
            vec![StopReason::Converged]
        } else {
            Vec::new()
        }
    }

    fn components(&self) -> Vec<ComponentView> {
        let k = self.components.len() as f64;
        self.components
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

    /// A run on [-1, 1]^2 with one archived solution at `(0.3, 0.3)` of reward
    /// `archived_reward` and one live sub-policy centred 0.05 from it (standard
    /// deviation 0.1), told the rewards `-|x - (0.3, 0.3)|^2` for 5 iterations.
    /// Returns the iteration after which the sub-policy was gone, if it was.
    fn sub_policy_near_an_archived_solution(archived_reward: f64) -> (DpReps, Option<usize>) {
        let bounds = Bounds::new(vec![-1.0; 2], vec![1.0; 2]).unwrap();
        let mut a = DpReps::new(DpRepsParams::default(), bounds.clone()).unwrap();
        a.archive.push(Solution {
            x: vec![0.3, 0.3],
            reward: archived_reward,
            weight: 0.0,
        });
        let mean = vec![0.35, 0.3];
        a.components.push(Component {
            dist: GaussianSearch::new(mean.clone(), vec![0.01, 0.0, 0.0, 0.01], bounds, 20)
                .unwrap(),
            best_x: mean,
            best_reward: -0.0025,
            last_improved: 0,
            spread: None,
        });
        for it in 1..=5 {
            let xs = a.ask().unwrap();
            let r: Vec<f64> = xs
                .iter()
                .map(|x| -(x[0] - 0.3).powi(2) - (x[1] - 0.3).powi(2))
                .collect();
            a.tell(&r).unwrap();
            if a.components.is_empty() {
                return (a, Some(it));
            }
        }
        (a, None)
    }

    /// Dropped within a few iterations, long before it could converge (its
    /// standard deviation is still about 0.04, against 2e-4 for convergence).
    #[test]
    fn a_sub_policy_converging_onto_a_good_archived_solution_is_dropped() {
        let (a, gone) = sub_policy_near_an_archived_solution(0.0);
        assert!(gone.is_some(), "{:?}", a.components);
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
        let mut a = DpReps::new(DpRepsParams::default(), bounds).unwrap();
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

    #[test]
    fn an_archived_local_optimum_does_not_stop_a_sub_policy() {
        // The archived point is 10 below the sub-policy's rewards: a local optimum
        // (as if the reward had another top nearby), which must not block it.
        let (a, gone) = sub_policy_near_an_archived_solution(-10.0);
        assert_eq!(gone, None, "{:?}", a.archive);
        assert_eq!(a.components.len(), 1);
    }
}
