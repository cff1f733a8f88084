//! The settings of the Gibbs sampler and of its split-merge moves.

use crate::dpmm::concentration::Concentration;
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Which Gibbs sampler to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Variant {
    /// theta integrated out (Neal 2000, algorithm 3).
    #[default]
    Collapsed,
    /// theta_k sampled each sweep (thesis Algorithm 1, step 3).
    Uncollapsed,
}

/// How sample weights enter the sampler.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Weighting {
    /// Everywhere the model counts points: the Chinese-restaurant terms, the
    /// likelihood of the labels and the component posteriors (the weighted model of
    /// the [module docs](crate::dpmm::gibbs)).
    #[default]
    Full,
    /// Only in the component posteriors of the uncollapsed sampler, as the thesis
    /// describes (section 4.1.2); labels use plain counts. Reproduction only.
    StatisticsOnly,
}

/// How the labels start. The default is [`Init::Subsample`] with
/// [`Init::SUBSAMPLE_POINTS`] points and [`Init::SUBSAMPLE_SWEEPS`] sweeps, which
/// is [`Init::Sequential`] for data of at most that many points: the start that
/// `infimix cluster`, `infimix bench cluster` and the Python estimator share.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Init {
    /// Each point in turn is seated by the collapsed conditional given the points
    /// before it (one sequential pass of the Chinese restaurant process).
    Sequential,
    /// All points in one cluster.
    OneCluster,
    /// A given partition (warm start): one label per point, any non-negative
    /// integers; points with equal labels start together.
    Labels(Vec<usize>),
    /// Burn in on a random subsample first: `points` of the points drawn
    /// uniformly without replacement are seated sequentially and swept `sweeps`
    /// times (with the same settings, split-merge included); they keep the
    /// partition reached, and the other points are then seated in turn by the
    /// collapsed conditional given the points seated before them, as in
    /// [`Init::Sequential`]. With `points` at least the number of points of
    /// positive weight this is [`Init::Sequential`].
    ///
    /// Why: a sequential pass over many points can seat two well-separated true
    /// clusters at one table while the tables are young and the prior is broad;
    /// single-point moves then empty that table into *several* other tables,
    /// which can leave one Gaussian cut into large, heavily overlapping pieces.
    /// Split-merge cannot merge those: the merge's acceptance ratio contains the
    /// probability q that a restricted scan reproduces the current labelling of
    /// the pieces, about exp(-(entropy of that labelling)), thousands of nats for
    /// pieces of thousands of points (measured in docs/performance.md). On a
    /// subsample of a few thousand points the moves mix in a few sweeps, and the
    /// remaining points are seated against clusters that are already clean.
    /// Only the starting state changes; the chain's target does not.
    Subsample {
        /// Points in the subsample (at least 2).
        points: usize,
        /// Sweeps on the subsample.
        sweeps: usize,
    },
}

impl Init {
    /// The subsample size of the default start.
    pub const SUBSAMPLE_POINTS: usize = 2000;
    /// The sweeps on the subsample of the default start.
    pub const SUBSAMPLE_SWEEPS: usize = 20;
}

impl Default for Init {
    fn default() -> Self {
        Init::Subsample {
            points: Init::SUBSAMPLE_POINTS,
            sweeps: Init::SUBSAMPLE_SWEEPS,
        }
    }
}

/// Settings of the Gibbs sampler.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GibbsParams {
    /// The concentration alpha: fixed, or Gamma prior with Escobar-West updates.
    pub concentration: Concentration,
    /// Split-merge moves (Jain and Neal 2004).
    pub split_merge: SplitMergeParams,
    /// Collapsed or uncollapsed.
    pub variant: Variant,
    /// Where the weights enter.
    pub weighting: Weighting,
}

impl Default for GibbsParams {
    fn default() -> Self {
        GibbsParams {
            concentration: Concentration::default(),
            split_merge: SplitMergeParams::default(),
            variant: Variant::Collapsed,
            weighting: Weighting::Full,
        }
    }
}

impl GibbsParams {
    /// Checks the settings.
    pub fn validate(&self) -> Result<()> {
        self.concentration.validate()?;
        self.split_merge.validate()?;
        if self.weighting == Weighting::StatisticsOnly && self.variant == Variant::Collapsed {
            return Err(Error::param(
                "weighting = statistics_only is the thesis's uncollapsed sampler; use variant = uncollapsed or weighting = full",
            ));
        }
        if self.weighting == Weighting::StatisticsOnly && self.split_merge.enabled {
            return Err(Error::param(
                "split-merge moves need weighting = full (the thesis's statistics-only weighting targets no joint distribution)",
            ));
        }
        Ok(())
    }
}

/// Settings of the split-merge moves.
///
/// The defaults are Jain and Neal's moves (uniform pairs, the launch by the
/// nearer anchor); [`SplitMergeParams::targeted`] adds the greedy launch, split
/// proposals from within a cluster and reallocations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SplitMergeParams {
    /// Whether to make split-merge proposals.
    pub enabled: bool,
    /// Proposals after each Gibbs sweep.
    pub proposals_per_sweep: usize,
    /// Restricted Gibbs scans that build the launch state (Jain and Neal's t).
    pub intermediate_scans: usize,
    /// Greedy restricted scans that end the launch, before the intermediate
    /// scans: each member in turn to its more probable side. They bring the
    /// launch near a local mode of the two-cluster split (between two
    /// overlapping Gaussians, near the line between them rather than halfway
    /// between the anchors); deterministic, so the moves stay reversible.
    /// A file written before this setting existed reads as 0.
    #[serde(default)]
    pub launch_greedy_scans: usize,
    /// Probability that a proposal draws its second anchor from the first
    /// anchor's cluster (a split), instead of from all points; in [0, 1).
    /// Uniform pairs (0) propose a split about once in K proposals. The pair's
    /// probability enters the acceptance ratio. A file written before this
    /// setting existed reads as 0.
    #[serde(default)]
    pub within_cluster: f64,
    /// Reallocation proposals after each sweep's split-merge proposals: two
    /// points of different clusters, and the points of both clusters re-split
    /// between them by the restricted scans (the move that shifts many points
    /// between two overlapping clusters at once). A file written before this
    /// setting existed reads as 0.
    #[serde(default)]
    pub reallocations_per_sweep: usize,
}

impl Default for SplitMergeParams {
    fn default() -> Self {
        SplitMergeParams {
            enabled: true,
            proposals_per_sweep: 5,
            intermediate_scans: 3,
            launch_greedy_scans: 0,
            within_cluster: 0.0,
            reallocations_per_sweep: 0,
        }
    }
}

impl SplitMergeParams {
    /// No split-merge moves.
    pub fn disabled() -> Self {
        SplitMergeParams {
            enabled: false,
            ..Self::default()
        }
    }

    /// The default moves with the three additions on: 4 greedy launch scans,
    /// half of the proposals split proposals from within a cluster, 5
    /// reallocations per sweep. They mix better (a higher log joint reached in
    /// 100 sweeps) but cost more per sweep in high dimension, and with the
    /// learned prior the better-mixed chain is not the better clustering on
    /// every data set: the figures are in docs/clustering.md ("Split-merge
    /// moves that mix"), with why they are not the default.
    pub fn targeted() -> Self {
        SplitMergeParams {
            launch_greedy_scans: 4,
            within_cluster: 0.5,
            reallocations_per_sweep: 5,
            ..Self::default()
        }
    }

    /// Checks the settings.
    pub fn validate(&self) -> Result<()> {
        if self.enabled && self.proposals_per_sweep == 0 && self.reallocations_per_sweep == 0 {
            return Err(Error::param(
                "split-merge is enabled with 0 proposals and 0 reallocations per sweep; give at least 1 or disable it",
            ));
        }
        if !(0.0..1.0).contains(&self.within_cluster) {
            return Err(Error::param(format!(
                "split-merge within_cluster is {}; it is a probability below 1 (at 1 no merge would ever be proposed): give a value in [0, 1)",
                self.within_cluster
            )));
        }
        Ok(())
    }
}
