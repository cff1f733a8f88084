//! Saved runs: the state files of ask/tell runs and `solve` checkpoints (and
//! the pickles of the Python `Optimizer`), as text.
//!
//! A state file is a JSON object:
//!
//! ```json
//! {
//!  "format": "infimix-state",
//!  "version": 3,
//!  "infimix_version": "0.1.0",
//!  "config": { "seed": 0, "algorithm": { "name": "dp-reps", ... }, ... },
//!  "bounds": { "lower": [...], "upper": [...] },
//!  "session": { "algorithm": { "dp-reps": { ... } }, "evaluations": 0, ... }
//! }
//! ```
//!
//! # A schema of its own
//!
//! What a file holds is defined by the saved forms (`*Saved` types: the
//! session's [`SessionSaved`] here, and each algorithm's next to it, e.g.
//! [`crate::search::algorithms::dp_reps::DpRepsSaved`]), not by the
//! algorithms' in-memory layout: renaming a private field changes no file.
//! A saved form holds what a run cannot recompute from its hyperparameters and
//! its box (derived values are recomputed when it is read), and reading it
//! back checks every size, index, box and count, so that a damaged or
//! hand-edited file is an error, never a panic or an inconsistent run. Every
//! finite f64 is written with the shortest representation that reads back to
//! the same bits (serde_json's `float_roundtrip`), so a restored run continues
//! bit for bit; the few values that may be infinite or NaN are written as
//! strings ([`crate::saved::float`]).
//!
//! # Versions
//!
//! `format` and `version` are read first, so that a foreign file or one of
//! another version gets a message that says so. Version 1 (infimix 0.1.0's
//! first releases: the in-memory layout, flat hyperparameters, the seed inside
//! them) is converted to version 2 when it is read ([`v1`]), and version 2
//! (whose `dp-reps` defaults in 6 dimensions and more were others) to version
//! 3 ([`v2`]); both continue to the same result. Files are always written as
//! the current version.

pub mod v1;
pub mod v2;

use crate::error::{Error, Result};
use crate::problems::Bounds;
use crate::saved::float::Float;
use crate::saved::{check_count, check_points};
use crate::search::algorithms::dp_reps::DpRepsSaved;
use crate::search::algorithms::dp_reps_thesis::DpRepsThesisSaved;
use crate::search::algorithms::hireps::HiRepsParams;
use crate::search::algorithms::ladips::LadipsParams;
use crate::search::algorithms::options::OptionSearchSaved;
use crate::search::algorithms::reps::RepsSaved;
use crate::search::ask_tell::{AskTell, IterationDiagnostics, StopReason};
use crate::search::config::RunConfig;
use crate::search::registry::Algorithm;
use crate::search::session::{Evaluated, Pending, RunOptions, Session};
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// The value of the `format` key of every state file.
pub const FORMAT: &str = "infimix-state";

/// The version of the state files this infimix writes.
pub const VERSION: u32 = 3;

/// A saved run: its configuration, its search box and the session.
///
/// # Example
///
/// A run saved after one iteration and restored continues as if it had never
/// stopped:
///
/// ```
/// use infimix::prelude::*;
///
/// let config = RunConfig { seed: 5, ..RunConfig::default() };
/// let bounds = Bounds::cube(2, -6.0, 6.0)?;
/// let mut session = config.new_session(bounds.clone())?;
/// let peak = |x: &[f64]| -(x[0] - 1.0).powi(2) - x[1].powi(2);
/// let batch = session.ask()?;
/// session.tell(&batch.iter().map(|x| peak(x)).collect::<Vec<_>>())?;
///
/// let text = StateFile::new(config, bounds, session.clone()).to_text()?;
/// let mut restored = StateFile::from_text(text.as_bytes(), "run.json")?.session;
/// assert_eq!(restored.ask()?, session.ask()?);
/// # Ok::<(), infimix::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct StateFile {
    /// The effective configuration of the run (budget resolved, seed set).
    pub config: RunConfig,
    /// The search box.
    pub bounds: Bounds,
    /// The run.
    pub session: Session,
}

/// The file's top level, as written.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Envelope {
    format: String,
    version: u32,
    infimix_version: String,
    config: RunConfig,
    bounds: Bounds,
    session: SessionSaved,
}

impl StateFile {
    /// A state file of `session`.
    pub fn new(config: RunConfig, bounds: Bounds, session: Session) -> Self {
        StateFile {
            config,
            bounds,
            session,
        }
    }

    /// The file's text: pretty-printed JSON (one space of indent) with a final
    /// newline.
    pub fn to_text(&self) -> Result<String> {
        let envelope = Envelope {
            format: FORMAT.to_string(),
            version: VERSION,
            infimix_version: env!("CARGO_PKG_VERSION").to_string(),
            config: self.config.clone(),
            bounds: self.bounds.clone(),
            session: SessionSaved::from(&self.session),
        };
        let mut buf = Vec::new();
        let fmt = serde_json::ser::PrettyFormatter::with_indent(b" ");
        let mut ser = serde_json::Serializer::with_formatter(&mut buf, fmt);
        envelope
            .serialize(&mut ser)
            .map_err(|e| Error::numerical(format!("cannot write the run's state: {e}")))?;
        buf.push(b'\n');
        String::from_utf8(buf).map_err(|e| Error::numerical(format!("state is not UTF-8: {e}")))
    }

    /// Reads a state file's bytes; `origin` names the file in errors. Never
    /// panics: a file that is not JSON, not an infimix state file, of another
    /// version, or damaged gets an error that says which.
    pub fn from_text(bytes: &[u8], origin: &str) -> Result<StateFile> {
        let text = std::str::from_utf8(bytes).map_err(|e| {
            Error::input(format!(
                "{origin} is not an infimix state file: it is not UTF-8 text ({e})"
            ))
        })?;
        let mut tree: Value = serde_json::from_str(text).map_err(|e| {
            Error::input(format!(
                "{origin} is not an infimix state file: it is not valid JSON ({e})"
            ))
        })?;
        let Some(top) = tree.as_object() else {
            return Err(Error::input(format!(
                "{origin} is not an infimix state file: it is not a JSON object"
            )));
        };
        if top.get("format").and_then(Value::as_str) != Some(FORMAT) {
            return Err(Error::input(format!(
                "{origin} is not an infimix state file (it has no \"format\": \"{FORMAT}\" \
                 entry); give the file written by `infimix init` or `infimix solve --checkpoint`"
            )));
        }
        let damaged = |e: &dyn std::fmt::Display| {
            Error::input(format!(
                "{origin}: the state file is damaged or was edited by hand ({e})"
            ))
        };
        match top.get("version").and_then(Value::as_u64) {
            Some(3) => {}
            Some(2) => v2::upgrade(&mut tree).map_err(|e| damaged(&e))?,
            Some(1) => v1::upgrade(&mut tree)
                .and_then(|()| v2::upgrade(&mut tree))
                .map_err(|e| damaged(&e))?,
            Some(v) => {
                return Err(Error::input(format!(
                    "{origin} has state format version {v}, but this infimix ({}) reads versions \
                     1 to {VERSION}; continue the run with the infimix that wrote it",
                    env!("CARGO_PKG_VERSION")
                )));
            }
            None => {
                return Err(Error::input(format!(
                    "{origin}: the state file has no valid \"version\" entry"
                )));
            }
        }
        let envelope: Envelope = serde_json::from_value(tree).map_err(|e| damaged(&e))?;
        let bounds = Bounds::new(envelope.bounds.lower, envelope.bounds.upper)
            .map_err(|e| damaged(&format!("bounds: {e}")))?;
        let session = envelope.session.restore().map_err(|e| damaged(&e))?;
        if session.algorithm().dim() != bounds.dim() {
            return Err(damaged(&"its bounds and its algorithm disagree"));
        }
        Ok(StateFile {
            config: envelope.config,
            bounds,
            session,
        })
    }
}

/// The saved form of a [`Session`] of a registry [`Algorithm`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SessionSaved {
    algorithm: AlgorithmSaved,
    options: RunOptions,
    evaluations: usize,
    iterations: usize,
    archive: Vec<Evaluated>,
    trace: Vec<DiagnosticsSaved>,
    stop_reasons: Vec<StopReason>,
    pending: Option<usize>,
}

/// The saved form of an [`Algorithm`], tagged by its name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
enum AlgorithmSaved {
    // Boxed: dp-reps's saved form is several times the others' size.
    #[serde(rename = "dp-reps")]
    DpReps(Box<DpRepsSaved>),
    #[serde(rename = "dp-reps-thesis")]
    DpRepsThesis(DpRepsThesisSaved),
    #[serde(rename = "reps")]
    Reps(RepsSaved),
    #[serde(rename = "hireps")]
    HiReps(OptionSearchSaved<HiRepsParams>),
    #[serde(rename = "ladips")]
    Ladips(OptionSearchSaved<LadipsParams>),
}

/// [`IterationDiagnostics`] with its floats, which may be NaN, as [`Float`]s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct DiagnosticsSaved {
    iteration: usize,
    evaluations: usize,
    mean_reward: Float,
    best_reward: Float,
    components: usize,
    eta: Option<Float>,
    kl: Option<Float>,
    ess: Option<Float>,
    extra: Vec<(String, Float)>,
}

impl From<&IterationDiagnostics> for DiagnosticsSaved {
    fn from(d: &IterationDiagnostics) -> Self {
        DiagnosticsSaved {
            iteration: d.iteration,
            evaluations: d.evaluations,
            mean_reward: Float(d.mean_reward),
            best_reward: Float(d.best_reward),
            components: d.components,
            eta: d.eta.map(Float),
            kl: d.kl.map(Float),
            ess: d.ess.map(Float),
            extra: d
                .extra
                .iter()
                .map(|(k, v)| (k.clone(), Float(*v)))
                .collect(),
        }
    }
}

impl From<DiagnosticsSaved> for IterationDiagnostics {
    fn from(d: DiagnosticsSaved) -> Self {
        IterationDiagnostics {
            iteration: d.iteration,
            evaluations: d.evaluations,
            mean_reward: d.mean_reward.0,
            best_reward: d.best_reward.0,
            components: d.components,
            eta: d.eta.map(|f| f.0),
            kl: d.kl.map(|f| f.0),
            ess: d.ess.map(|f| f.0),
            extra: d.extra.into_iter().map(|(k, v)| (k, v.0)).collect(),
        }
    }
}

impl From<&Algorithm> for AlgorithmSaved {
    fn from(a: &Algorithm) -> Self {
        match a {
            Algorithm::DpReps(a) => AlgorithmSaved::DpReps(Box::new(a.into())),
            Algorithm::DpRepsThesis(a) => AlgorithmSaved::DpRepsThesis(a.into()),
            Algorithm::Reps(a) => AlgorithmSaved::Reps(a.into()),
            Algorithm::HiReps(a) => AlgorithmSaved::HiReps(a.into()),
            Algorithm::Ladips(a) => AlgorithmSaved::Ladips(a.into()),
        }
    }
}

impl AlgorithmSaved {
    fn restore(self) -> Result<Algorithm> {
        Ok(match self {
            AlgorithmSaved::DpReps(a) => Algorithm::DpReps(a.restore()?),
            AlgorithmSaved::DpRepsThesis(a) => Algorithm::DpRepsThesis(a.restore()?),
            AlgorithmSaved::Reps(a) => Algorithm::Reps(a.restore()?),
            AlgorithmSaved::HiReps(a) => Algorithm::HiReps(a.restore()?),
            AlgorithmSaved::Ladips(a) => Algorithm::Ladips(a.restore()?),
        })
    }
}

impl From<&Session> for SessionSaved {
    fn from(s: &Session) -> Self {
        SessionSaved {
            algorithm: (&s.algorithm).into(),
            options: s.options.clone(),
            evaluations: s.evaluations,
            iterations: s.iterations,
            archive: s.archive.clone(),
            trace: s.trace.iter().map(DiagnosticsSaved::from).collect(),
            stop_reasons: s.stop_reasons.clone(),
            pending: s.pending(),
        }
    }
}

impl SessionSaved {
    /// The session, checked: valid options, counts of iterations and
    /// evaluations no run reaches refused, an archive of points of the
    /// algorithm's dimension within its size, a pending count no larger than
    /// the algorithm's batch.
    pub fn restore(self) -> Result<Session> {
        let algorithm = self.algorithm.restore()?;
        check_count("the run's evaluations", self.evaluations)?;
        check_count("the run's iterations", self.iterations)?;
        check_count("the algorithm's evaluations", algorithm.evaluations())?;
        check_count("the algorithm's iterations", algorithm.iteration())?;
        let mut s = Session::new(algorithm, self.options)?;
        let d = s.algorithm.dim();
        if self.archive.len() > s.options.archive_size {
            return Err(Error::input(
                "the archive holds more points than archive_size",
            ));
        }
        check_points(
            "the archive",
            &self.archive.iter().map(|e| e.x.clone()).collect::<Vec<_>>(),
            d,
        )?;
        // The pending points are the first n of the batch the algorithm holds.
        let pending = match self.pending {
            None => None,
            Some(n) => {
                let mut points = s.algorithm.clone().ask()?;
                if n == 0 || n > points.len() {
                    return Err(Error::input(format!(
                        "{n} points are pending but the algorithm's batch has {}",
                        points.len()
                    )));
                }
                let partial = n < points.len();
                points.truncate(n);
                Some(Pending { points, partial })
            }
        };
        s.evaluations = self.evaluations;
        s.iterations = self.iterations;
        s.archive = self.archive;
        s.trace = self.trace.into_iter().map(Into::into).collect();
        s.stop_reasons = self.stop_reasons;
        s.pending = pending;
        Ok(s)
    }
}
