//! Command-line arguments that the `infimix` commands and the experiments
//! share: how a Dirichlet-process mixture is fitted (the prior, the sampler,
//! the concentration).

use anyhow::{Context as _, Result};
use clap::ValueEnum;
use infimix::dpmm::concentration::Concentration;
use infimix::dpmm::gibbs::{GibbsParams, SplitMergeParams, Variant};
use infimix::niw::{BaseMeasure, NiwHyperprior, NiwPrior};
use serde::Serialize;

/// Options of the Gibbs sampler shared by the commands that run it.
#[derive(Debug, Clone, clap::Args)]
pub struct SamplerArgs {
    /// Gibbs sampler: `collapsed` integrates the component parameters out (Neal 2000,
    /// algorithm 3); `uncollapsed` samples them every sweep, as the thesis's
    /// Algorithm 1 is written.
    #[arg(long, value_enum, default_value_t = SamplerVariant::Collapsed)]
    pub sampler: SamplerVariant,

    /// Gibbs sampler: turn off the split-merge moves (Jain and Neal 2004) made after
    /// every sweep (the thesis has none).
    #[arg(long)]
    pub no_split_merge: bool,

    /// Gibbs sampler: which split-merge moves. `plain`: Jain and Neal's, uniform
    /// pairs of points and the launch by the nearer anchor. `targeted`: besides,
    /// a greedy launch, half of the proposals splits from within a cluster, and 5
    /// reallocations per sweep (the points of two clusters re-split between them);
    /// they mix better but cost more per sweep in high dimension
    /// (docs/clustering.md).
    #[arg(long, value_enum, default_value_t = Moves::Plain, conflicts_with = "no_split_merge")]
    pub moves: Moves,
}

/// Which split-merge moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Moves {
    /// Jain and Neal's moves (`SplitMergeParams::default`).
    Plain,
    /// With the greedy launch, within-cluster splits and reallocations
    /// (`SplitMergeParams::targeted`).
    Targeted,
}

/// Which Gibbs sampler.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SamplerVariant {
    /// Component parameters integrated out.
    Collapsed,
    /// Component parameters sampled each sweep (thesis Algorithm 1).
    Uncollapsed,
}

impl SamplerArgs {
    /// The Gibbs settings with this concentration.
    pub fn params(&self, concentration: Concentration) -> GibbsParams {
        GibbsParams {
            concentration,
            variant: match self.sampler {
                SamplerVariant::Collapsed => Variant::Collapsed,
                SamplerVariant::Uncollapsed => Variant::Uncollapsed,
            },
            split_merge: match (self.no_split_merge, self.moves) {
                (true, _) => SplitMergeParams::disabled(),
                (false, Moves::Plain) => SplitMergeParams::default(),
                (false, Moves::Targeted) => SplitMergeParams::targeted(),
            },
            ..GibbsParams::default()
        }
    }
}

/// Which prior.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PriorKind {
    /// Learned from the data: a cluster's scale, how alike the clusters' shapes
    /// are and how far their means spread are resampled under a hyperprior
    /// (Gibbs) or set by type-II maximum likelihood (VI); right in any dimension.
    Learned,
    /// Fixed, set from the data: NIW(data mean, 0.01, diag(data variance) / 16, d + 2).
    #[value(alias = "default")]
    Data,
    /// NIW(0, 4.5, I, d + 1), thesis section 5.3.
    Thesis,
}

impl PriorKind {
    /// Builds the base measure for these points.
    pub fn build(self, data: &[f64], d: usize, weights: Option<&[f64]>) -> Result<BaseMeasure> {
        Ok(match self {
            PriorKind::Learned => NiwHyperprior::from_data(data, d, weights)?.into(),
            PriorKind::Data => NiwPrior::from_data(data, d, weights)?.into(),
            PriorKind::Thesis => NiwPrior::thesis(d)?.into(),
        })
    }
    /// Its name in files.
    pub fn name(self) -> &'static str {
        match self {
            PriorKind::Learned => "learned",
            PriorKind::Data => "data",
            PriorKind::Thesis => "thesis",
        }
    }
}

/// Parses "a,b" into a Gamma(shape, rate) prior.
pub fn parse_gamma(s: &str) -> std::result::Result<(f64, f64), String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [a, b] = parts.as_slice() else {
        return Err(format!(
            "expected SHAPE,RATE (two numbers separated by a comma), got {s:?}"
        ));
    };
    let parse = |v: &str, what: &str| -> std::result::Result<f64, String> {
        let x: f64 = v
            .parse()
            .map_err(|_| format!("the {what} {v:?} is not a number"))?;
        if !(x.is_finite() && x > 0.0) {
            return Err(format!("the {what} must be a finite number > 0, got {v}"));
        }
        Ok(x)
    };
    Ok((parse(a, "shape")?, parse(b, "rate")?))
}

/// The concentration setting from --alpha / --alpha-prior.
pub fn concentration(alpha: Option<f64>, alpha_prior: Option<(f64, f64)>) -> Result<Concentration> {
    let c = match (alpha, alpha_prior) {
        (Some(a), _) => Concentration::Fixed(a),
        (None, Some((shape, rate))) => Concentration::GammaPrior {
            shape,
            rate,
            initial: shape / rate,
        },
        (None, None) => Concentration::default(),
    };
    c.validate().context("--alpha / --alpha-prior")?;
    Ok(c)
}
