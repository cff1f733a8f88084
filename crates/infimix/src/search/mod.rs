//! Policy search: the REPS dual and weights, search distributions, the
//! algorithms, one ask/tell interface they all implement, the registry of
//! algorithms by name, run configurations, and the run loop.

pub mod algorithms;
pub mod ask_tell;
pub mod config;
pub mod gaussian;
pub mod mixture_search;
pub mod params;
pub mod registry;
pub mod reps;
pub mod resample;
pub mod session;
