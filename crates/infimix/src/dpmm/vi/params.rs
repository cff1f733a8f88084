//! The settings of variational inference and how its responsibilities start.

use crate::dpmm::concentration::Concentration;
use crate::error::{Error, Result, check_non_negative};
use serde::{Deserialize, Serialize};

/// How the responsibilities start.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ViInit {
    /// k-means++ seeding of T centres (weighted, in the metric of Psi_0^{-1}),
    /// `lloyd_iters` weighted Lloyd iterations, then hard assignment to the nearest
    /// centre; components numbered by decreasing weight.
    KMeansPlusPlus {
        /// Lloyd iterations after the seeding (0: seeding only).
        lloyd_iters: usize,
    },
    /// Responsibilities drawn per point from a flat Dirichlet(1, ..., 1).
    Random,
    /// Given responsibilities, n x T row-major; each row is renormalised to sum 1
    /// (rows must be finite, >= 0 and not all zero).
    Responsibilities(Vec<f64>),
}

impl Default for ViInit {
    fn default() -> Self {
        ViInit::KMeansPlusPlus { lloyd_iters: 10 }
    }
}

/// Settings of variational inference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ViParams {
    /// The truncation level T >= 1 (number of components of q).
    pub truncation: usize,
    /// The maximum number of iterations (>= 1).
    pub max_iter: usize,
    /// Relative tolerance on the ELBO change: stop when
    /// |L_t - L_{t-1}| <= tol |L_t| (>= 0; 0 runs `max_iter` iterations).
    pub tol: f64,
    /// alpha fixed, or a Gamma(shape, rate) prior with q(alpha) = Gamma updated
    /// variationally; `initial` is E\[alpha\] for the first stick update.
    pub concentration: Concentration,
    /// How the responsibilities start.
    pub init: ViInit,
    /// Components with N_k <= `prune_fraction` W (W the total weight) are left out
    /// of the fitted mixture; in [0, 1).
    pub prune_fraction: f64,
    /// Merge proposals per round (0: plain coordinate ascent, no moves). See
    /// [`ViState::merge_round`](super::ViState::merge_round).
    pub merge_trials: usize,
    /// Fits from this many starts (>= 1), one after the other from the same
    /// generator; the one of highest final ELBO is returned (scikit-learn's
    /// `n_init`). The first start is the fit that `n_init = 1` gives.
    pub n_init: usize,
}

impl Default for ViParams {
    fn default() -> Self {
        ViParams {
            truncation: 20,
            max_iter: 200,
            tol: 1e-6,
            concentration: Concentration::default(),
            init: ViInit::default(),
            prune_fraction: 1e-3,
            merge_trials: 10,
            n_init: 1,
        }
    }
}

impl ViParams {
    /// Checks the settings.
    pub fn validate(&self) -> Result<()> {
        if self.truncation == 0 {
            return Err(Error::param(
                "the truncation level T must be at least 1 (e.g. 20, or 5 x the expected number of clusters)",
            ));
        }
        if self.max_iter == 0 {
            return Err(Error::param("max_iter must be at least 1"));
        }
        if self.n_init == 0 {
            return Err(Error::param(
                "n_init must be at least 1 (the number of starts; 1 is one fit)",
            ));
        }
        check_non_negative("tol", self.tol)?;
        if !(self.prune_fraction >= 0.0 && self.prune_fraction < 1.0) {
            return Err(Error::param(format!(
                "prune_fraction = {} must be in [0, 1)",
                self.prune_fraction
            )));
        }
        self.concentration.validate()
    }
}
