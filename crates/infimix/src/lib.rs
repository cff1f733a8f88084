//! # infimix
//!
//! Policy search whose search distribution is an infinite (Dirichlet-process)
//! mixture of Gaussians, updated with Relative Entropy Policy Search (REPS)
//! weights and Bayesian inference, so that it finds and keeps *every* good
//! solution of a task instead of one.
//!
//! The notation follows the thesis "Infinite-Mixture Policies in Reinforcement
//! Learning" (Borg Ferreira, TU Darmstadt, 2018) and Murphy (2012), "Machine
//! Learning: A Probabilistic Perspective", section 4.6.3.
//!
//! ## Find every zero of Himmelblau's function
//!
//! ```
//! use infimix::prelude::*;
//! use infimix::problems::himmelblau::Himmelblau;
//!
//! let problem = Himmelblau::new();
//! // dp-reps with its defaults, seed 1; any field can be changed before `build`.
//! let mut algorithm = DpRepsParams::default().build(problem.bounds().clone(), 1)?;
//! let result = run(&mut algorithm, &problem, &RunOptions::budget(50_000))?;
//! // Rewards are maximised: the reward is minus Himmelblau's function.
//! let zeros = result.solutions.iter().filter(|s| s.reward > -1e-6).count();
//! assert_eq!(zeros, 4);
//! # Ok::<(), infimix::Error>(())
//! ```
//!
//! ## Cluster points without choosing the number of clusters
//!
//! ```
//! use infimix::dpmm::gibbs::{GibbsFitParams, fit_gibbs};
//! use infimix::niw::NiwHyperprior;
//! use rand::SeedableRng;
//! use rand_distr::{Distribution, StandardNormal};
//!
//! // Two Gaussian clusters in 2-D, 100 points each around (0, 0) and (5, 5),
//! // one point per row (flat).
//! let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(7);
//! let mut data = Vec::new();
//! for c in [0.0, 5.0] {
//!     for _ in 0..200 {
//!         let z: f64 = StandardNormal.sample(&mut rng);
//!         data.push(c + 0.5 * z);
//!     }
//! }
//! // The prior's scale is learned from the data (the command line's default).
//! let prior = NiwHyperprior::from_data(&data, 2, None)?;
//! let fit = fit_gibbs(prior, &data, None, &GibbsFitParams::default(), &mut rng)?;
//! assert_eq!(fit.mixture.n_components(), 2);
//! assert_ne!(fit.labels[0], fit.labels[199]);
//! # Ok::<(), infimix::Error>(())
//! ```
//!
//! More in `examples/` (`cargo run --example solve_himmelblau`, `fit_mixture`,
//! `ask_tell`) and in the modules: [`search`] (the run loop, the registry of
//! algorithms, run configurations), [`dpmm`] (Gibbs sampling and variational
//! inference), [`niw`] (the base measure), [`problems`], [`persist`] (state
//! files).
//!
//! Conventions: data is a list of points, each a slice of length `d`
//! (a `d x n` column-major matrix, the same bytes as a C-order numpy `(n, d)`
//! array); every stochastic function takes `&mut R: Rng`; sample weights are
//! real multiplicities.

// `!(x > 0.0)` is written on purpose throughout: unlike `x <= 0.0` it also
// rejects NaN, which is how every parameter check must fail on bad input.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Index loops mirror the subscripts of the formulas they implement
// (S_ij += w (x_i - m_i)(x_j - m_j)); iterator chains would hide them.
#![allow(clippy::needless_range_loop)]

// The crate's README (its page on crates.io) runs as a doc test, so that its
// example keeps compiling; nothing of this is in the library.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctest;

pub mod dist;
pub mod dpmm;
pub mod error;
pub mod linalg;
pub mod metrics;
pub mod niw;
pub mod persist;
pub mod problems;
pub mod saved;
pub mod search;
pub mod sizes;
pub mod special;

pub use error::{Error, Result};

/// The names most programs need: `use infimix::prelude::*;`.
pub mod prelude {
    pub use crate::error::{Error, Result};
    pub use crate::persist::StateFile;
    pub use crate::problems::{Bounds, Problem};
    pub use crate::search::algorithms::dp_reps::{DpReps, DpRepsParams};
    pub use crate::search::algorithms::dp_reps_thesis::{DpRepsThesis, DpRepsThesisParams};
    pub use crate::search::algorithms::hireps::{HiReps, HiRepsParams};
    pub use crate::search::algorithms::ladips::{Ladips, LadipsParams};
    pub use crate::search::algorithms::options::OptionRule;
    pub use crate::search::algorithms::reps::{Reps, RepsParams};
    pub use crate::search::ask_tell::{AskTell, IterationDiagnostics, Solution, StopReason};
    pub use crate::search::config::{RunConfig, RunSpec};
    pub use crate::search::registry::{Algorithm, AlgorithmParams};
    pub use crate::search::session::{
        Evaluate, FinalBatch, Observer, ProblemEvaluator, RunOptions, RunResult, Session,
        TellOutcome, run,
    };
}
