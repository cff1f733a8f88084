//! The saved form of a `dp-reps` run in state files (see [`crate::persist`]):
//! what the run cannot recompute from its hyperparameters and box, with every
//! index and size checked when it is read back.

use super::basins::BasinModel;
use super::explore::{Candidate, HillValleyTest};
use super::subpolicy::{SubPolicy, Suspect};
use super::{Batch, DpReps, DpRepsParams, Group};
use crate::error::{Error, Result};
use crate::problems::Bounds;
use crate::saved::check_points;
use crate::search::ask_tell::AskTell;
use crate::search::ask_tell::Solution;
use crate::search::gaussian::{GaussianSaved, GaussianSearch};
use serde::{Deserialize, Serialize};

/// The saved form of a [`DpReps`] run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DpRepsSaved {
    params: DpRepsParams,
    seed: u64,
    bounds: Bounds,
    sub_policies: Vec<SubPolicySaved>,
    archive: Vec<Solution>,
    candidates: Vec<CandidateSaved>,
    /// The points of a pending batch: only in files written before `asked`
    /// (new files leave it out, see `asked`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pending: Option<BatchSaved>,
    /// Whether a batch is pending. Its points are not written: they are a
    /// function of the rest of the state (the batch of iteration t is drawn
    /// from stream 2 t of the seed), and the run asks them again when it is
    /// read, the same points bit for bit. (Written out, a pending batch of
    /// `--dim 100` was 42 MB: 20 600 samples per live sub-policy.)
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    asked: bool,
    iteration: usize,
    evaluations: usize,
    explorations: usize,
    empty_explorations: usize,
    round_spawned: usize,
    /// The round's candidate for probation (absent in files written before
    /// probation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    rejected: Option<Box<SubPolicySaved>>,
    /// The found basins' models (absent in files written before them).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    basins: Vec<BasinSaved>,
}

/// A found basin's model: its top, the top's reward and the converged
/// sub-policy's Gaussian.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct BasinSaved {
    top: Vec<f64>,
    reward: f64,
    shape: GaussianSaved,
}

/// A live sub-policy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SubPolicySaved {
    distribution: GaussianSaved,
    best_x: Vec<f64>,
    best_reward: f64,
    last_improved: usize,
    spread: Option<f64>,
    /// Set while on probation (absent in files written before probation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    suspect: Option<SuspectSaved>,
}

/// A sub-policy's probation: its reference, and the repeated test once scheduled.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SuspectSaved {
    reference: Vec<f64>,
    reference_reward: f64,
    start: f64,
    /// The anchor's novelty (absent in files written before basin models).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    novelty: Option<f64>,
    retest: Option<RetestSaved>,
    cleared: bool,
}

/// A scheduled repeat of a probation's hill-valley test: the reward floor and
/// the probes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RetestSaved {
    floor: f64,
    probes: Vec<Vec<f64>>,
}

/// A candidate sub-policy and its hill-valley tests.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CandidateSaved {
    sub_policy: SubPolicySaved,
    tests: Vec<TestSaved>,
    passed: usize,
    /// The anchor's novelty (absent in files written before basin models).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    novelty: Option<f64>,
}

/// One hill-valley test: the reference's reward and the probe points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TestSaved {
    reference_reward: f64,
    /// The reference when it is a found solution (absent in files written
    /// before probation, which then never puts the candidate on probation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    reference: Option<Vec<f64>>,
    probes: Vec<Vec<f64>>,
}

/// A pending batch: the points and what each part of them is for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct BatchSaved {
    points: Vec<Vec<f64>>,
    parts: Vec<PartSaved>,
}

/// A part of a pending batch: `len` points from `start`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
enum PartSaved {
    /// An exploration batch.
    Explore { start: usize, len: usize },
    /// The samples of sub-policy `index`.
    SubPolicy {
        index: usize,
        start: usize,
        len: usize,
    },
    /// The hill-valley probes of candidate `index`.
    Probe {
        index: usize,
        start: usize,
        len: usize,
    },
    /// The repeated hill-valley probes of sub-policy `index`, on probation.
    Retest {
        index: usize,
        start: usize,
        len: usize,
    },
}

impl SubPolicySaved {
    fn of(s: &SubPolicy) -> Self {
        SubPolicySaved {
            distribution: s.dist.saved(),
            best_x: s.best_x.clone(),
            best_reward: s.best_reward,
            last_improved: s.last_improved,
            spread: s.spread,
            suspect: s.suspect.as_ref().map(|p| SuspectSaved {
                reference: p.reference.clone(),
                reference_reward: p.reference_reward,
                start: p.start,
                novelty: p.novelty,
                retest: p.retest.as_ref().map(|(floor, probes)| RetestSaved {
                    floor: *floor,
                    probes: probes.clone(),
                }),
                cleared: p.cleared,
            }),
        }
    }

    fn restore(self, a: &DpReps) -> Result<SubPolicy> {
        let d = a.bounds.dim();
        check_points(
            "dp-reps: a best sample",
            std::slice::from_ref(&self.best_x),
            d,
        )?;
        let suspect = match self.suspect {
            None => None,
            Some(p) => {
                check_points(
                    "dp-reps: a probation reference",
                    std::slice::from_ref(&p.reference),
                    d,
                )?;
                let retest = match p.retest {
                    Some(r) => {
                        check_points("dp-reps: probation probes", &r.probes, d)?;
                        Some((r.floor, r.probes))
                    }
                    None => None,
                };
                Some(Suspect {
                    reference: p.reference,
                    reference_reward: p.reference_reward,
                    start: p.start,
                    novelty: p.novelty,
                    retest,
                    cleared: p.cleared,
                })
            }
        };
        Ok(SubPolicy {
            dist: GaussianSearch::restore(
                self.distribution,
                a.bounds.clone(),
                a.params.max_resamples,
            )?,
            best_x: self.best_x,
            best_reward: self.best_reward,
            last_improved: self.last_improved,
            spread: self.spread,
            suspect,
        })
    }
}

impl From<&DpReps> for DpRepsSaved {
    fn from(a: &DpReps) -> Self {
        DpRepsSaved {
            params: a.params.clone(),
            seed: a.seed,
            bounds: a.bounds.clone(),
            sub_policies: a.sub_policies.iter().map(SubPolicySaved::of).collect(),
            archive: a.archive.clone(),
            candidates: a
                .candidates
                .iter()
                .map(|c| CandidateSaved {
                    sub_policy: SubPolicySaved::of(&c.comp),
                    tests: c
                        .tests
                        .iter()
                        .map(|t| TestSaved {
                            reference_reward: t.reward,
                            reference: t.solution.clone(),
                            probes: t.probes.clone(),
                        })
                        .collect(),
                    passed: c.passed,
                    novelty: c.novelty,
                })
                .collect(),
            pending: None,
            asked: a.pending.is_some(),
            iteration: a.iteration,
            evaluations: a.evaluations,
            explorations: a.explorations,
            empty_explorations: a.empty_explorations,
            round_spawned: a.round_spawned,
            rejected: a.rejected.as_ref().map(|s| Box::new(SubPolicySaved::of(s))),
            basins: a
                .basins
                .iter()
                .map(|b| BasinSaved {
                    top: b.top.clone(),
                    reward: b.reward,
                    shape: b.shape.saved(),
                })
                .collect(),
        }
    }
}

impl DpRepsSaved {
    /// The run, checked against its hyperparameters and box: every point of
    /// the box's dimension, every part of the pending batch within it and
    /// naming a sub-policy or candidate that exists.
    pub fn restore(self) -> Result<DpReps> {
        let d = self.bounds.dim();
        let mut a = DpReps::new(self.params.validate(d)?, self.bounds, self.seed)?;
        a.sub_policies = self
            .sub_policies
            .into_iter()
            .map(|s| s.restore(&a))
            .collect::<Result<_>>()?;
        check_points(
            "dp-reps: the archive",
            &self.archive.iter().map(|s| s.x.clone()).collect::<Vec<_>>(),
            d,
        )?;
        a.archive = self.archive;
        let mut candidates = Vec::with_capacity(self.candidates.len());
        for c in self.candidates {
            if c.passed >= c.tests.len() {
                return Err(Error::input(
                    "dp-reps: a candidate has passed all its hill-valley tests but is still a candidate",
                ));
            }
            for t in &c.tests {
                check_points("dp-reps: hill-valley probes", &t.probes, d)?;
                if let Some(y) = &t.reference {
                    check_points(
                        "dp-reps: a hill-valley reference",
                        std::slice::from_ref(y),
                        d,
                    )?;
                }
            }
            candidates.push(Candidate {
                comp: c.sub_policy.restore(&a)?,
                tests: c
                    .tests
                    .into_iter()
                    .map(|t| HillValleyTest {
                        reward: t.reference_reward,
                        solution: t.reference,
                        probes: t.probes,
                    })
                    .collect(),
                passed: c.passed,
                novelty: c.novelty,
            });
        }
        a.candidates = candidates;
        if let Some(b) = self.pending {
            check_points("dp-reps: the pending batch", &b.points, d)?;
            let mut groups = Vec::with_capacity(b.parts.len());
            for p in b.parts {
                let (g, start, len) = match p {
                    PartSaved::Explore { start, len } => (Group::Explore, start, len),
                    PartSaved::SubPolicy { index, start, len } if index < a.sub_policies.len() => {
                        (Group::SubPolicy(index), start, len)
                    }
                    PartSaved::Probe { index, start, len } if index < a.candidates.len() => {
                        (Group::Probe(index), start, len)
                    }
                    PartSaved::Retest { index, start, len }
                        if a.sub_policies.get(index).is_some_and(|s| {
                            s.suspect.as_ref().is_some_and(|p| p.retest.is_some())
                        }) =>
                    {
                        (Group::Retest(index), start, len)
                    }
                    _ => {
                        return Err(Error::input(
                            "dp-reps: a part of the pending batch names a sub-policy or candidate that does not exist",
                        ));
                    }
                };
                if start
                    .checked_add(len)
                    .is_none_or(|end| end > b.points.len())
                {
                    return Err(Error::input(
                        "dp-reps: a part of the pending batch lies outside its points",
                    ));
                }
                groups.push((g, start, len));
            }
            a.pending = Some(Batch {
                points: b.points,
                groups,
            });
        }
        for (what, n) in [
            ("explorations", self.explorations),
            ("empty_explorations", self.empty_explorations),
            ("round_spawned", self.round_spawned),
        ] {
            crate::saved::check_count(&format!("dp-reps: {what}"), n)?;
        }
        a.iteration = self.iteration;
        a.evaluations = self.evaluations;
        a.explorations = self.explorations;
        a.empty_explorations = self.empty_explorations;
        a.round_spawned = self.round_spawned;
        a.rejected = match self.rejected {
            Some(s) => Some(Box::new(s.restore(&a)?)),
            None => None,
        };
        check_points(
            "dp-reps: the basins' tops",
            &self
                .basins
                .iter()
                .map(|b| b.top.clone())
                .collect::<Vec<_>>(),
            d,
        )?;
        crate::error::check_finite(
            "dp-reps: the basins' rewards",
            &self.basins.iter().map(|b| b.reward).collect::<Vec<_>>(),
        )?;
        a.basins = self
            .basins
            .into_iter()
            .map(|b| {
                Ok(BasinModel {
                    top: b.top,
                    reward: b.reward,
                    shape: GaussianSearch::restore(
                        b.shape,
                        a.bounds.clone(),
                        a.params.max_resamples,
                    )?,
                })
            })
            .collect::<Result<_>>()?;
        if let Some(pending) = &a.pending {
            // A file written before `asked` holds its pending points; they must
            // be the batch its state draws, since the file is written back with
            // the mark alone and the batch drawn again when that is read.
            let mut fresh = a.clone();
            fresh.pending = None;
            fresh.ask()?;
            if fresh.pending.as_ref() != Some(pending) {
                return Err(Error::input(
                    "dp-reps: the pending batch is not the one the state draws (was the file edited?)",
                ));
            }
        }
        if self.asked {
            if a.pending.is_some() {
                return Err(Error::input(
                    "dp-reps: the state has both a pending batch and the mark to ask it again",
                ));
            }
            // The batch asked before the state was written, drawn again.
            a.ask()?;
        }
        Ok(a)
    }
}
