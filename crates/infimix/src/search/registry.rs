//! The algorithms and presets by name: one place that parses names
//! (`hireps:8`, `dp-reps-hd`), builds, describes and serialises every
//! algorithm, for the command line, run files, state files and Python.
//!
//! - [`AlgorithmParams`] is an algorithm's name and hyperparameters. It parses
//!   from a name ([`FromStr`]: `dp-reps`, `hireps:K`, a preset such as
//!   `dp-reps-hd`), prints as one ([`Display`]), and serialises tagged by
//!   its `name` key (`{name = "dp-reps", epsilon = 1.0, ...}` in a run file).
//! - A preset is a named value of an algorithm's hyperparameters: parsing its
//!   name gives that value, usable wherever a name is (`--algo dp-reps-hd`,
//!   `name = "dp-reps-hd"` in a run file, `Optimizer(algo="dp-reps-hd")`).
//! - [`Algorithm`] is a built algorithm, the complete state of one run of it;
//!   it implements [`AskTell`] by delegating to the algorithm it holds.
//! - [`ALGORITHMS`] lists every name with a one-line description, from which
//!   `--help` texts and the docs' list are written ([`help`]).
//!
//! Adding an algorithm: a variant of [`AlgorithmParams`] and of [`Algorithm`],
//! an entry of [`ALGORITHMS`], and its arms in the `match`es below (the
//! compiler lists the ones missing).
//!
//! [`Display`]: std::fmt::Display

use crate::error::{Error, Result};
use crate::problems::Bounds;
use crate::search::algorithms::dp_reps::{DpReps, DpRepsParams};
use crate::search::algorithms::dp_reps_thesis::{DpRepsThesis, DpRepsThesisParams};
use crate::search::algorithms::hireps::{HiReps, HiRepsParams};
use crate::search::algorithms::ladips::{Ladips, LadipsParams};
use crate::search::algorithms::options::OptionRule;
use crate::search::algorithms::options::{DEFAULT_OPTIONS, MAX_OPTIONS};
use crate::search::algorithms::reps::{Reps, RepsParams};
use crate::search::ask_tell::{AskTell, ComponentView, IterationDiagnostics, Solution, StopReason};
use serde::{Deserialize, Serialize};
use std::str::FromStr;

/// `match $value` on the variants of [`AlgorithmParams`] or [`Algorithm`] (both
/// have one per algorithm, of the same names), binding what the variant holds
/// to `$x` in `$body`.
macro_rules! each_variant {
    ($enum:ident, $value:expr, $x:ident => $body:expr) => {
        match $value {
            $enum::DpReps($x) => $body,
            $enum::DpRepsThesis($x) => $body,
            $enum::Reps($x) => $body,
            $enum::HiReps($x) => $body,
            $enum::Ladips($x) => $body,
        }
    };
}

/// One name `--algo` accepts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AlgorithmInfo {
    /// The name as written, with its argument if it takes one (`hireps:K`).
    pub form: &'static str,
    /// What it is, in one line.
    pub summary: &'static str,
}

/// Every algorithm and preset, the default first.
pub const ALGORITHMS: &[AlgorithmInfo] = &[
    AlgorithmInfo {
        form: "dp-reps",
        summary: "infinite-mixture REPS that finds and keeps every optimum (the default)",
    },
    AlgorithmInfo {
        form: "dp-reps-hd",
        summary: "dp-reps preset for 10 to 50 parameters: up to 8 empty explorations before it \
                  stops, each at most twice the base size",
    },
    AlgorithmInfo {
        form: "dp-reps-thesis",
        summary: "the thesis's infinite-mixture REPS, as written (for reproduction)",
    },
    AlgorithmInfo {
        form: "reps",
        summary: "REPS with one Gaussian (finds one optimum)",
    },
    AlgorithmInfo {
        form: "hireps:K",
        summary: "HiREPS, K Gaussian options with a gating (baseline; `hireps` is hireps:8)",
    },
    AlgorithmInfo {
        form: "ladips:K",
        summary: "layered (LaDiPS-style) search, one REPS per option (baseline; `ladips` is ladips:8)",
    },
];

/// The list of [`ALGORITHMS`] for help texts and docs: one line per name,
/// `  form  summary`.
pub fn help() -> String {
    let width = ALGORITHMS.iter().map(|a| a.form.len()).max().unwrap_or(0);
    ALGORITHMS
        .iter()
        .map(|a| format!("  {:<width$}  {}\n", a.form, a.summary))
        .collect()
}

/// The names of [`ALGORITHMS`] as a comma-separated list, for error messages.
pub fn names() -> String {
    ALGORITHMS
        .iter()
        .map(|a| a.form)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The hyperparameters of one algorithm, tagged by its name (the `name` key);
/// every hyperparameter has a default (see each params type). See the module
/// documentation.
///
/// # Example
///
/// ```
/// use infimix::prelude::*;
///
/// let hireps: AlgorithmParams = "hireps:4".parse()?;
/// assert_eq!(hireps.to_string(), "hireps:4");
/// // A preset is a value of its algorithm's hyperparameters.
/// let AlgorithmParams::DpReps(hd) = "dp-reps-hd".parse()? else { unreachable!() };
/// assert_eq!(hd.exploration.stop_after_empty, Some(8));
/// let algorithm = hireps.build(Bounds::cube(3, 0.0, 1.0)?, 42)?;
/// assert_eq!(algorithm.name(), "hireps");
/// # Ok::<(), infimix::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "name")]
#[non_exhaustive]
pub enum AlgorithmParams {
    /// `dp-reps`: infinite-mixture REPS ([`crate::search::algorithms::dp_reps`]).
    #[serde(rename = "dp-reps")]
    DpReps(DpRepsParams),
    /// `dp-reps-thesis`: the thesis's algorithm ([`crate::search::algorithms::dp_reps_thesis`]).
    #[serde(rename = "dp-reps-thesis")]
    DpRepsThesis(DpRepsThesisParams),
    /// `reps`: REPS with one Gaussian ([`crate::search::algorithms::reps`]).
    #[serde(rename = "reps")]
    Reps(RepsParams),
    /// `hireps`: HiREPS, K Gaussian options with gating ([`crate::search::algorithms::hireps`]).
    #[serde(rename = "hireps")]
    HiReps(HiRepsParams),
    /// `ladips`: layered search, one REPS per option ([`crate::search::algorithms::ladips`]).
    #[serde(rename = "ladips")]
    Ladips(LadipsParams),
}

impl Default for AlgorithmParams {
    /// `dp-reps` with its defaults.
    fn default() -> Self {
        AlgorithmParams::DpReps(DpRepsParams::default())
    }
}

impl FromStr for AlgorithmParams {
    type Err = Error;

    /// The hyperparameters named by `name`: an algorithm with its defaults,
    /// `hireps:K` / `ladips:K` with K options, or a preset (see [`ALGORITHMS`]).
    fn from_str(name: &str) -> Result<Self> {
        let (base, arg) = match name.split_once(':') {
            Some((b, a)) => (b, Some(a)),
            None => (name, None),
        };
        let no_arg = |p: AlgorithmParams| match arg {
            None => Ok(p),
            Some(_) => Err(Error::param(format!(
                "'{name}': {base} takes no ':' argument; choose one of: {}",
                names()
            ))),
        };
        match base {
            "dp-reps" => no_arg(AlgorithmParams::DpReps(DpRepsParams::default())),
            "dp-reps-hd" => no_arg(AlgorithmParams::DpReps(DpRepsParams::high_dimensional())),
            "dp-reps-thesis" => no_arg(AlgorithmParams::DpRepsThesis(Default::default())),
            "reps" => no_arg(AlgorithmParams::Reps(Default::default())),
            "hireps" => {
                let mut p = HiRepsParams::default();
                p.options.k = parse_options(name, arg)?;
                Ok(AlgorithmParams::HiReps(p))
            }
            "ladips" => {
                let mut p = LadipsParams::default();
                p.options.k = parse_options(name, arg)?;
                Ok(AlgorithmParams::Ladips(p))
            }
            _ => Err(Error::param(format!(
                "unknown algorithm '{name}'; choose one of: {}",
                names()
            ))),
        }
    }
}

/// The number of options K of `hireps:K` / `ladips:K` (the default without `:K`).
fn parse_options(name: &str, arg: Option<&str>) -> Result<usize> {
    let Some(k) = arg else {
        return Ok(DEFAULT_OPTIONS);
    };
    let base = name.split(':').next().unwrap_or(name);
    match k.trim().parse::<usize>() {
        Ok(k) if (1..=MAX_OPTIONS).contains(&k) => Ok(k),
        _ => Err(Error::param(format!(
            "'{name}': the number of options K of {base}:K must be an integer 1..={MAX_OPTIONS}, \
             e.g. {base}:8"
        ))),
    }
}

impl std::fmt::Display for AlgorithmParams {
    /// The name, with the number of options for `hireps:K` and `ladips:K`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AlgorithmParams::HiReps(p) => write!(f, "hireps:{}", p.options.k),
            AlgorithmParams::Ladips(p) => write!(f, "ladips:{}", p.options.k),
            other => f.write_str(other.name()),
        }
    }
}

impl AlgorithmParams {
    /// The algorithm's name (the `name` key; `hireps` for any K).
    pub fn name(&self) -> &'static str {
        match self {
            AlgorithmParams::DpReps(_) => "dp-reps",
            AlgorithmParams::DpRepsThesis(_) => "dp-reps-thesis",
            AlgorithmParams::Reps(_) => "reps",
            AlgorithmParams::HiReps(_) => "hireps",
            AlgorithmParams::Ladips(_) => "ladips",
        }
    }

    /// Checks the hyperparameters for a search box of dimension `d` (the
    /// defaults that depend on it resolved), as [`AlgorithmParams::build`] does.
    pub fn validate(&self, d: usize) -> Result<()> {
        each_variant!(AlgorithmParams, self, p => p.validate(d).map(|_| ()))
    }

    /// The algorithm with these hyperparameters on `bounds`, its random numbers
    /// drawn from `seed` (the hyperparameters are validated here).
    pub fn build(&self, bounds: Bounds, seed: u64) -> Result<Algorithm> {
        Ok(match self {
            AlgorithmParams::DpReps(p) => Algorithm::DpReps(p.build(bounds, seed)?),
            AlgorithmParams::DpRepsThesis(p) => Algorithm::DpRepsThesis(p.build(bounds, seed)?),
            AlgorithmParams::Reps(p) => Algorithm::Reps(p.build(bounds, seed)?),
            AlgorithmParams::HiReps(p) => Algorithm::HiReps(p.build(bounds, seed)?),
            AlgorithmParams::Ladips(p) => Algorithm::Ladips(p.build(bounds, seed)?),
        })
    }
}

/// A built algorithm: the complete state of one run of it (saved in state
/// files through [`crate::persist`]). It implements [`AskTell`] by delegating
/// to the algorithm it holds.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Algorithm {
    /// `dp-reps`.
    DpReps(DpReps),
    /// `dp-reps-thesis`.
    DpRepsThesis(DpRepsThesis),
    /// `reps`.
    Reps(Reps),
    /// `hireps`.
    HiReps(HiReps),
    /// `ladips`.
    Ladips(Ladips),
}

impl Algorithm {
    /// The algorithm named `name` (as [`AlgorithmParams::from_str`] reads it)
    /// with its default hyperparameters, on `bounds`, seeded by `seed`.
    pub fn by_name(name: &str, bounds: Bounds, seed: u64) -> Result<Self> {
        name.parse::<AlgorithmParams>()?.build(bounds, seed)
    }

    fn inner(&self) -> &dyn AskTell {
        each_variant!(Algorithm, self, a => a)
    }

    fn inner_mut(&mut self) -> &mut dyn AskTell {
        each_variant!(Algorithm, self, a => a)
    }
}

impl AskTell for Algorithm {
    fn name(&self) -> &'static str {
        self.inner().name()
    }
    fn dim(&self) -> usize {
        self.inner().dim()
    }
    fn ask(&mut self) -> Result<Vec<Vec<f64>>> {
        self.inner_mut().ask()
    }
    fn tell(&mut self, rewards: &[f64]) -> Result<IterationDiagnostics> {
        self.inner_mut().tell(rewards)
    }
    fn solutions(&self) -> Vec<Solution> {
        self.inner().solutions()
    }
    fn stop_reasons(&self) -> Vec<StopReason> {
        self.inner().stop_reasons()
    }
    fn iteration(&self) -> usize {
        self.inner().iteration()
    }
    fn evaluations(&self) -> usize {
        self.inner().evaluations()
    }
    fn components(&self) -> Vec<ComponentView> {
        self.inner().components()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_listed_name_parses_builds_and_prints_back() {
        let bounds = Bounds::cube(2, -1.0, 1.0).unwrap();
        for info in ALGORITHMS {
            let name = info.form.replace(":K", ":3");
            let p: AlgorithmParams = name.parse().unwrap();
            let a = p.build(bounds.clone(), 7).unwrap();
            assert_eq!(a.name(), p.name());
            if info.form.ends_with(":K") {
                assert_eq!(p.to_string(), name);
                let plain: AlgorithmParams = info.form.trim_end_matches(":K").parse().unwrap();
                assert_eq!(
                    plain.to_string(),
                    format!("{}:{DEFAULT_OPTIONS}", plain.name())
                );
            }
        }
        assert!(help().lines().count() == ALGORITHMS.len());
    }

    #[test]
    fn bad_names_are_explained() {
        for (name, needle) in [
            ("nope", "unknown algorithm 'nope'"),
            ("reps:4", "takes no ':' argument"),
            ("hireps:0", "1..=4096"),
            ("ladips:x", "e.g. ladips:8"),
            ("hireps:99999", "1..=4096"),
        ] {
            let e = name.parse::<AlgorithmParams>().unwrap_err().to_string();
            assert!(e.contains(needle), "{name}: {e}");
        }
    }

    #[test]
    fn the_preset_is_dp_reps_with_other_values() {
        let hd: AlgorithmParams = "dp-reps-hd".parse().unwrap();
        assert_eq!(hd.name(), "dp-reps");
        assert_ne!(hd, AlgorithmParams::default());
    }
}
