//! The search algorithms, each an [`AskTell`](super::ask_tell::AskTell) state
//! machine built from its checked hyperparameters, a box and a seed (through
//! [`super::registry`] by name).

pub mod dp_reps;
pub mod dp_reps_thesis;
pub mod hireps;
pub mod ladips;
pub mod options;
pub mod reps;
