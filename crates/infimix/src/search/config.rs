//! Run files: the problem (or the search box), the algorithm and its
//! hyperparameters, the budget and the seed of one run, as one checked
//! configuration.
//!
//! The command line reads it from TOML (`infimix solve --config run.toml`,
//! `infimix init --config run.toml`); the library only defines it and checks
//! it. Unknown keys are errors that name the key (`deny_unknown_fields`, here
//! and in every algorithm's params). Every key has a default:
//!
//! ```toml
//! problem = "himmelblau"   # a built-in problem; default "himmelblau" for solve
//! seed = 0                 # default 0; the same seed gives the same run
//! budget = 50000           # most evaluations; default: the problem's CEC 2013 MaxFEs, else 50 000
//! max_iterations = 1000    # most iterations (tells); default none
//! target = -1e-8           # stop once a reward >= target is evaluated; default none
//! full_budget = false      # spend the whole budget even when the algorithm says it converged
//! archive_size = 10        # best distinct evaluated points kept; default 10
//!
//! [bounds]                 # the search box, for init (instead of a problem's); default none
//! lower = [-6.0, -6.0]
//! upper = [6.0, 6.0]
//!
//! [algorithm]              # default: dp-reps with its defaults
//! name = "dp-reps"         # dp-reps, dp-reps-thesis, reps, ...
//! epsilon = 1.0            # ... and any of that algorithm's hyperparameters
//! ```
//!
//! The algorithm's hyperparameters and their defaults are documented on its
//! params type ([`crate::search::dp_reps::DpRepsParams`],
//! [`crate::search::dp_reps_thesis::DpRepsThesisParams`],
//! [`crate::search::reps_algo::RepsParams`], ...). The seed is set once, at the
//! top level; it is copied into the algorithm's params ([`RunConfig::algorithm_params`]).

use crate::error::{Error, Result};
use crate::problems::Bounds;
use crate::search::driver::RunOptions;
use crate::search::state::{AlgorithmParams, Session};
use serde::{Deserialize, Serialize};

/// The default budget of a run that names no problem.
pub const DEFAULT_BUDGET: usize = 50_000;

/// A search box in a run file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundsConfig {
    /// The lower bound of each coordinate.
    pub lower: Vec<f64>,
    /// The upper bound of each coordinate (same length, each above its lower bound).
    pub upper: Vec<f64>,
}

impl BoundsConfig {
    /// The checked box.
    pub fn to_bounds(&self) -> Result<Bounds> {
        Bounds::new(self.lower.clone(), self.upper.clone())
    }
}

/// One run's configuration (see the module documentation for the keys and
/// their defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunConfig {
    /// A built-in problem by name. Default `None` (`solve` then runs `himmelblau`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub problem: Option<String>,
    /// The seed of the run. Default 0.
    pub seed: u64,
    /// The most evaluations. Default `None`: the problem's CEC 2013 MaxFEs, or
    /// [`DEFAULT_BUDGET`] when the run names no problem.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub budget: Option<usize>,
    /// The most iterations. Default `None` (no limit).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_iterations: Option<usize>,
    /// Stop once a reward `>= target` was evaluated. Default `None`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target: Option<f64>,
    /// Spend the whole budget even when the algorithm reports a stop reason
    /// (the CEC 2013 protocol). Default `false`.
    pub full_budget: bool,
    /// The number of best distinct evaluated points kept. Default 10.
    pub archive_size: usize,
    /// The search box, when the run names no problem (for `init`). Default `None`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bounds: Option<BoundsConfig>,
    /// The algorithm and its hyperparameters. Default `dp-reps` with its defaults.
    pub algorithm: AlgorithmParams,
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            problem: None,
            seed: 0,
            budget: None,
            max_iterations: None,
            target: None,
            full_budget: false,
            archive_size: RunOptions::default().archive_size,
            bounds: None,
            algorithm: AlgorithmParams::default(),
        }
    }
}

impl RunConfig {
    /// Checks the values that do not depend on the problem: a positive budget
    /// and iteration limit, a finite target, an archive of at least one point,
    /// a valid box, and no seed inside the algorithm's params that differs
    /// from the top-level one.
    pub fn validate(&self) -> Result<()> {
        if self.budget == Some(0) {
            return Err(Error::param("budget must be at least 1"));
        }
        if self.max_iterations == Some(0) {
            return Err(Error::param("max_iterations must be at least 1"));
        }
        if let Some(t) = self.target
            && !t.is_finite()
        {
            return Err(Error::param(format!(
                "target = {t} must be a finite number"
            )));
        }
        if self.archive_size == 0 {
            return Err(Error::param("archive_size must be at least 1"));
        }
        if let Some(b) = &self.bounds {
            b.to_bounds()
                .map_err(|e| Error::param(format!("bounds: {e}")))?;
        }
        let s = self.algorithm.seed();
        if s != 0 && s != self.seed {
            return Err(Error::param(format!(
                "the seed is set at the top level (seed = {}); remove seed = {s} from [algorithm]",
                self.seed
            )));
        }
        Ok(())
    }

    /// The algorithm's params with the run's seed.
    pub fn algorithm_params(&self) -> AlgorithmParams {
        let mut p = self.algorithm.clone();
        p.set_seed(self.seed);
        p
    }

    /// The budget, with `default` when none is set.
    pub fn budget_or(&self, default: usize) -> usize {
        self.budget.unwrap_or(default)
    }

    /// A new ask/tell run of this configuration on `bounds`: the algorithm built
    /// from [`RunConfig::algorithm_params`], under [`RunConfig::run_options`] with
    /// [`DEFAULT_BUDGET`] when no budget is set (as `infimix init` and the Python
    /// `infimix.Optimizer` start a run).
    pub fn new_session(&self, bounds: Bounds) -> Result<Session> {
        let algo = self.algorithm_params().build(bounds)?;
        Session::new(algo, self.run_options(DEFAULT_BUDGET))
    }

    /// The driver's options for this run, with `default_budget` when no budget is set.
    pub fn run_options(&self, default_budget: usize) -> RunOptions {
        RunOptions {
            max_evaluations: Some(self.budget_or(default_budget)),
            max_iterations: self.max_iterations,
            target: self.target,
            archive_size: self.archive_size,
            stop_on_algorithm: !self.full_budget,
            ..RunOptions::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_and_json_roundtrip() {
        let c = RunConfig::default();
        c.validate().unwrap();
        assert_eq!(c.algorithm.name(), "dp-reps");
        let o = c.run_options(123);
        assert_eq!(o.max_evaluations, Some(123));
        assert!(o.stop_on_algorithm);
        let text = serde_json::to_string(&c).unwrap();
        let back: RunConfig = serde_json::from_str(&text).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn unknown_keys_are_named() {
        let e = serde_json::from_str::<RunConfig>(r#"{"budjet": 3}"#)
            .unwrap_err()
            .to_string();
        assert!(e.contains("budjet"), "{e}");
        let e = serde_json::from_str::<RunConfig>(
            r#"{"algorithm": {"name": "reps", "epsilonn": 0.3}}"#,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("epsilonn"), "{e}");
        let c: RunConfig =
            serde_json::from_str(r#"{"seed": 4, "algorithm": {"name": "reps", "epsilon": 0.3}}"#)
                .unwrap();
        assert_eq!(c.algorithm_params().seed(), 4);
        assert_eq!(c.algorithm_params().name(), "reps");
    }

    #[test]
    fn bad_values_are_explained() {
        for (c, needle) in [
            (
                RunConfig {
                    budget: Some(0),
                    ..Default::default()
                },
                "budget",
            ),
            (
                RunConfig {
                    target: Some(f64::NAN),
                    ..Default::default()
                },
                "target",
            ),
            (
                RunConfig {
                    bounds: Some(BoundsConfig {
                        lower: vec![1.0],
                        upper: vec![0.0],
                    }),
                    ..Default::default()
                },
                "bounds",
            ),
        ] {
            let e = c.validate().unwrap_err().to_string();
            assert!(e.contains(needle), "{e}");
        }
        let mut c = RunConfig {
            seed: 2,
            ..Default::default()
        };
        c.algorithm.set_seed(5);
        assert!(c.validate().unwrap_err().to_string().contains("seed"));
    }
}
