//! Run configurations: the problem (or the search box), the algorithm and its
//! hyperparameters, the budget and the seed of one run, resolved once from
//! layers of settings ("flags over the run file over the defaults") into one
//! checked [`RunConfig`].
//!
//! A layer is a [`RunSpec`], where everything is optional: a TOML run file
//! read as a tree ([`RunSpec::from_tree`]; `infimix solve --config run.toml`,
//! `infimix init --config run.toml`), the flags of a command, or the arguments
//! of the Python `Optimizer`. [`RunSpec::over`] lays one over another and
//! [`RunSpec::resolve`] fills in the defaults:
//!
//! ```toml
//! problem = "himmelblau"   # a built-in problem; solve's default is "himmelblau"
//! seed = 0                 # default 0; the same seed gives the same run
//! budget = 50000           # most evaluations; default: the problem's CEC 2013 MaxFEs, else 50 000
//! max_iterations = 1000    # most iterations (tells); default none
//! target = -1e-8           # stop once a reward >= target is evaluated; default none
//! full_budget = false      # spend the whole budget even when the algorithm says it converged
//! archive_size = 10        # best distinct evaluated points kept; default 10
//!
//! [bounds]                 # the search box (instead of, or inside, the problem's); default none
//! lower = [-6.0, -6.0]
//! upper = [6.0, 6.0]
//!
//! [algorithm]              # default: dp-reps with its defaults
//! name = "dp-reps"         # any name of `infimix solve --help`, presets included
//! epsilon = 1.0            # ... and any of that algorithm's hyperparameters
//!
//! [algorithm.exploration]  # grouped hyperparameters are tables of their own
//! samples = 400
//! ```
//!
//! The `[algorithm]` table starts from the defaults of the algorithm or preset
//! its `name` gives, and its keys replace those defaults one by one (a table
//! such as `[algorithm.exploration]` key by key). A key the algorithm does not
//! have is an error that names it and, when the key exists elsewhere, where it
//! belongs. The seed is given once, at the top level. The hyperparameters and
//! their defaults are documented on each algorithm's params type
//! ([`crate::search::algorithms::dp_reps::DpRepsParams`], ...; the groups they
//! share in [`crate::search::params`]); `infimix solve --print-config` prints
//! them all.

use crate::error::{Error, Result};
use crate::problems::Bounds;
use crate::problems::registry::default_budget;
use crate::search::registry::AlgorithmParams;
use crate::search::session::{RunOptions, Session};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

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

impl From<&Bounds> for BoundsConfig {
    fn from(b: &Bounds) -> Self {
        BoundsConfig {
            lower: b.lower.clone(),
            upper: b.upper.clone(),
        }
    }
}

/// One run's configuration, resolved: every key has its value (see the module
/// documentation for the keys and their defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunConfig {
    /// A built-in problem by name. `None` for a run on a box of its own.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub problem: Option<String>,
    /// The seed of the run. Default 0.
    pub seed: u64,
    /// The most evaluations (resolved: the problem's CEC 2013 MaxFEs, or
    /// [`DEFAULT_BUDGET`], when no layer sets it).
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
    /// The search box: the problem's when `None`.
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
    /// and iteration limit, a seed below 2^63, a finite target, an archive of
    /// at least one point, a valid box (and, when it is set, the
    /// hyperparameters and the sizes for its dimension,
    /// [`RunConfig::check_sizes`]).
    pub fn validate(&self) -> Result<()> {
        self.run_options(DEFAULT_BUDGET).validate()?;
        // A run file (TOML) holds signed 64-bit integers only.
        if self.seed > i64::MAX as u64 {
            return Err(Error::param(format!(
                "seed {} is above 2^63 - 1 = {}, the largest a run file can hold; choose a \
                 smaller seed",
                self.seed,
                i64::MAX
            )));
        }
        if let Some(b) = &self.bounds {
            let b = b
                .to_bounds()
                .map_err(|e| Error::param(format!("bounds: {e}")))?;
            self.algorithm.validate(b.dim())?;
            self.check_sizes(b.dim())?;
        }
        Ok(())
    }

    /// Checks, before anything is allocated, that a run in `d` dimensions can
    /// use its sizes: every batch size within the budget, and the memory the
    /// run needs within what the machine has ([`crate::sizes::check_run`];
    /// [`RunConfig::new_session`] calls it, so every run does).
    pub fn check_sizes(&self, d: usize) -> Result<()> {
        crate::sizes::check_run(
            &self.algorithm,
            d,
            self.budget_or(DEFAULT_BUDGET),
            self.archive_size,
            crate::sizes::available_memory(),
        )
    }

    /// The budget, with `default` when none is set.
    pub fn budget_or(&self, default: usize) -> usize {
        self.budget.unwrap_or(default)
    }

    /// The search box of the run: [`RunConfig::bounds`] when set (it must
    /// have the dimension of `problem_box` when there is one), else `problem_box`.
    pub fn search_box(&self, problem_box: Option<&Bounds>) -> Result<Bounds> {
        match (&self.bounds, problem_box) {
            (Some(b), p) => {
                let b = b
                    .to_bounds()
                    .map_err(|e| Error::param(format!("bounds: {e}")))?;
                if let Some(p) = p
                    && p.dim() != b.dim()
                {
                    return Err(Error::param(format!(
                        "bounds have {} dimensions but the problem has {}",
                        b.dim(),
                        p.dim()
                    )));
                }
                Ok(b)
            }
            (None, Some(p)) => Ok(p.clone()),
            (None, None) => Err(Error::param(
                "the run needs a search box: give bounds (lower and upper) or a problem",
            )),
        }
    }

    /// A new run of this configuration on `bounds`: the algorithm built with the
    /// run's seed, under [`RunConfig::run_options`] ([`DEFAULT_BUDGET`] when no
    /// budget is set).
    pub fn new_session(&self, bounds: Bounds) -> Result<Session> {
        let options = self.run_options(DEFAULT_BUDGET);
        options.validate()?;
        self.check_sizes(bounds.dim())?;
        let algo = self.algorithm.build(bounds, self.seed)?;
        Session::new(algo, options)
    }

    /// The run's options, with `default_budget` when no budget is set. The
    /// archive is at most the budget: it holds at most one point per
    /// evaluation, so any larger `archive_size` keeps every distinct point and
    /// gives the same run (see [`crate::sizes`]).
    pub fn run_options(&self, default_budget: usize) -> RunOptions {
        let budget = self.budget_or(default_budget);
        RunOptions {
            max_evaluations: Some(budget),
            max_iterations: self.max_iterations,
            target: self.target,
            archive_size: self.archive_size.min(budget),
            stop_on_algorithm: !self.full_budget,
            ..RunOptions::default()
        }
    }
}

/// One layer of settings of a run, everything optional: a run file, a
/// command's flags, a caller's arguments (see the module documentation).
///
/// # Example
///
/// A run file's settings (as a tree, here written as JSON) under a flag:
///
/// ```
/// use infimix::prelude::*;
///
/// let file = RunSpec::from_tree(serde_json::json!({
///     "problem": "cec2013:6",
///     "algorithm": { "name": "dp-reps", "exploration": { "samples": 400 } },
/// }))?;
/// let flags = RunSpec { seed: Some(3), ..RunSpec::default() };
/// let config = flags.over(file)?.resolve()?;
/// assert_eq!((config.seed, config.budget), (3, Some(200_000))); // the problem's MaxFEs
/// let AlgorithmParams::DpReps(p) = &config.algorithm else { unreachable!() };
/// assert_eq!(p.exploration.samples, Some(400));
/// // A key in the wrong place is named, with where it belongs.
/// let e = RunSpec::from_tree(serde_json::json!({ "algorithm": { "samples": 400 } }))?
///     .resolve()
///     .unwrap_err();
/// assert!(e.to_string().contains("[algorithm.exploration]"));
/// # Ok::<(), infimix::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunSpec {
    /// `problem`.
    pub problem: Option<String>,
    /// `seed`.
    pub seed: Option<u64>,
    /// `budget`.
    pub budget: Option<usize>,
    /// `max_iterations`.
    pub max_iterations: Option<usize>,
    /// `target`.
    pub target: Option<f64>,
    /// `full_budget`.
    pub full_budget: Option<bool>,
    /// `archive_size`.
    pub archive_size: Option<usize>,
    /// `[bounds]`.
    pub bounds: Option<BoundsConfig>,
    /// The algorithm's name (`[algorithm] name`, `--algo`): an algorithm or a preset.
    pub algorithm: Option<String>,
    /// The other keys of `[algorithm]`, as a tree (tables for the groups).
    pub hyperparameters: Map<String, Value>,
}

/// The top-level keys of a run file, as read.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileKeys {
    problem: Option<String>,
    seed: Option<u64>,
    budget: Option<usize>,
    max_iterations: Option<usize>,
    target: Option<f64>,
    full_budget: Option<bool>,
    archive_size: Option<usize>,
    bounds: Option<BoundsConfig>,
    algorithm: Option<Map<String, Value>>,
}

impl RunSpec {
    /// A run file's settings from its tree (a TOML document read as a JSON
    /// value). Unknown keys, a seed inside `[algorithm]` and values of the
    /// wrong type are errors that name the key.
    pub fn from_tree(tree: Value) -> Result<RunSpec> {
        let keys: FileKeys =
            serde_json::from_value(tree).map_err(|e| Error::param(e.to_string()))?;
        let mut hyperparameters = keys.algorithm.unwrap_or_default();
        if hyperparameters.contains_key("seed") {
            return Err(Error::param(
                "[algorithm] has a seed; set the seed once, at the top level (seed = N)",
            ));
        }
        let algorithm = match hyperparameters.remove("name") {
            None => None,
            Some(Value::String(s)) => Some(s),
            Some(other) => {
                return Err(Error::param(format!(
                    "[algorithm] name = {other}; give the algorithm's name as a string, e.g. name = \"dp-reps\""
                )));
            }
        };
        Ok(RunSpec {
            problem: keys.problem,
            seed: keys.seed,
            budget: keys.budget,
            max_iterations: keys.max_iterations,
            target: keys.target,
            full_budget: keys.full_budget,
            archive_size: keys.archive_size,
            bounds: keys.bounds,
            algorithm,
            hyperparameters,
        })
    }

    /// This layer over `lower`: every setting of `self` replaces the one of
    /// `lower`; the hyperparameters key by key. Two layers that name different
    /// algorithms are an error (which one was meant is not clear), unless the
    /// lower one has no hyperparameters.
    pub fn over(self, lower: RunSpec) -> Result<RunSpec> {
        let algorithm = match (self.algorithm, lower.algorithm) {
            (Some(a), Some(b)) if !lower.hyperparameters.is_empty() => {
                let (pa, pb) = (a.parse::<AlgorithmParams>()?, b.parse::<AlgorithmParams>()?);
                if pa.name() != pb.name() {
                    return Err(Error::param(format!(
                        "the algorithm {a} conflicts with the run file's [algorithm] name = \"{b}\" \
                         (whose hyperparameters are for {b}); give one"
                    )));
                }
                Some(a)
            }
            (a, b) => a.or(b),
        };
        let mut hyperparameters = Value::Object(lower.hyperparameters);
        merge_into(&mut hyperparameters, Value::Object(self.hyperparameters));
        let Value::Object(hyperparameters) = hyperparameters else {
            unreachable!("merging two objects gives an object")
        };
        Ok(RunSpec {
            problem: self.problem.or(lower.problem),
            seed: self.seed.or(lower.seed),
            budget: self.budget.or(lower.budget),
            max_iterations: self.max_iterations.or(lower.max_iterations),
            target: self.target.or(lower.target),
            full_budget: self.full_budget.or(lower.full_budget),
            archive_size: self.archive_size.or(lower.archive_size),
            bounds: self.bounds.or(lower.bounds),
            algorithm,
            hyperparameters,
        })
    }

    /// The configuration these settings give, with the defaults filled in: the
    /// algorithm (default `dp-reps`) with its hyperparameters resolved, the
    /// budget resolved from the problem, everything checked.
    pub fn resolve(self) -> Result<RunConfig> {
        let name = self.algorithm.as_deref().unwrap_or("dp-reps");
        let algorithm = resolve_algorithm(name, self.hyperparameters)?;
        let budget = self.budget.unwrap_or_else(|| match &self.problem {
            Some(p) => default_budget(p),
            None => DEFAULT_BUDGET,
        });
        let config = RunConfig {
            problem: self.problem,
            seed: self.seed.unwrap_or(0),
            budget: Some(budget),
            max_iterations: self.max_iterations,
            target: self.target,
            full_budget: self.full_budget.unwrap_or(false),
            archive_size: self
                .archive_size
                .unwrap_or(RunOptions::default().archive_size),
            bounds: self.bounds,
            algorithm,
        };
        config.validate()?;
        Ok(config)
    }
}

/// The hyperparameters of the algorithm or preset `name` with the keys of
/// `table` over its defaults (see the module documentation).
pub fn resolve_algorithm(name: &str, table: Map<String, Value>) -> Result<AlgorithmParams> {
    let base = name.parse::<AlgorithmParams>()?;
    let mut tree = serde_json::to_value(&base)
        .map_err(|e| Error::numerical(format!("cannot write the defaults of {name}: {e}")))?;
    check_keys(
        &tree,
        &Value::Object(table.clone()),
        &mut Vec::new(),
        &tree,
        name,
    )?;
    merge_into(&mut tree, Value::Object(table));
    serde_json::from_value(tree).map_err(|e| Error::param(format!("[algorithm] of {name}: {e}")))
}

/// Lays `upper` over `base`: objects key by key, anything else replaced. An
/// object of one key over an object of one other key is replaced whole (a
/// choice between variants, such as `concentration = { fixed = 2.0 }` over the
/// default Gamma prior).
fn merge_into(base: &mut Value, upper: Value) {
    match (base, upper) {
        (Value::Object(b), Value::Object(u)) if !is_variant_switch(b, &u) => {
            for (k, v) in u {
                match b.get_mut(&k) {
                    Some(slot) => merge_into(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, u) => *slot = u,
    }
}

fn is_variant_switch(base: &Map<String, Value>, upper: &Map<String, Value>) -> bool {
    base.len() == 1 && upper.len() == 1 && base.keys().next() != upper.keys().next()
}

/// The error for the first key of `user` that the defaults `base` do not have
/// at the same place (`path`), naming where the key belongs when it exists
/// elsewhere in `root`.
fn check_keys(
    base: &Value,
    user: &Value,
    path: &mut Vec<String>,
    root: &Value,
    name: &str,
) -> Result<()> {
    let (Value::Object(b), Value::Object(u)) = (base, user) else {
        return Ok(());
    };
    if is_variant_switch(b, u) {
        return Ok(());
    }
    for (k, v) in u {
        path.push(k.clone());
        match b.get(k) {
            Some(bv) => check_keys(bv, v, path, root, name)?,
            None => {
                let here = table_name(&path[..path.len() - 1]);
                let mut found = Vec::new();
                find_key(root, k, &mut Vec::new(), &mut found);
                let hint = if !found.is_empty() {
                    let places: Vec<String> = found.iter().map(|p| table_name(p)).collect();
                    format!("; it belongs in {}", places.join(" or "))
                } else if let Some(new) = crate::persist::v1::renamed(name_of(root), k) {
                    format!(
                        "; infimix 0.1 called it so, it is now {new} (a dot is a table: [algorithm.group] key)"
                    )
                } else {
                    let mut keys: Vec<&str> = b.keys().map(String::as_str).collect();
                    keys.sort_unstable();
                    format!("; the keys of {here} are: {}", keys.join(", "))
                };
                return Err(Error::param(format!(
                    "{here} has no key '{k}' for {name}{hint}"
                )));
            }
        }
        path.pop();
    }
    Ok(())
}

/// The `name` of the defaults tree of an algorithm.
fn name_of(root: &Value) -> &str {
    root.get("name").and_then(Value::as_str).unwrap_or("")
}

/// `[algorithm]`, `[algorithm.exploration]`, ... for a path of keys.
fn table_name(path: &[String]) -> String {
    if path.is_empty() {
        "[algorithm]".to_string()
    } else {
        format!("[algorithm.{}]", path.join("."))
    }
}

/// The paths of the tables of `tree` that have the key `key`.
fn find_key(tree: &Value, key: &str, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    if let Value::Object(m) = tree {
        if m.contains_key(key) {
            out.push(path.clone());
        }
        for (k, v) in m {
            path.push(k.clone());
            find_key(v, key, path, out);
            path.pop();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn spec(tree: Value) -> Result<RunSpec> {
        RunSpec::from_tree(tree)
    }

    #[test]
    fn defaults_resolve_and_roundtrip() {
        let c = RunSpec::default().resolve().unwrap();
        assert_eq!(c.algorithm.name(), "dp-reps");
        assert_eq!(c.budget, Some(DEFAULT_BUDGET));
        let o = c.run_options(123);
        assert_eq!(o.max_evaluations, Some(DEFAULT_BUDGET));
        assert!(o.stop_on_algorithm);
        let text = serde_json::to_string(&c).unwrap();
        let back: RunConfig = serde_json::from_str(&text).unwrap();
        assert_eq!(back, c);
        let cec = RunSpec {
            problem: Some("cec2013:6".into()),
            ..RunSpec::default()
        };
        assert_eq!(cec.resolve().unwrap().budget, Some(200_000));
    }

    #[test]
    fn hyperparameters_start_from_the_named_defaults() {
        let s = spec(
            json!({"seed": 4, "algorithm": {"name": "dp-reps-hd", "epsilon": 0.7,
            "exploration": {"samples": 400}}}),
        )
        .unwrap();
        let c = s.resolve().unwrap();
        assert_eq!(c.seed, 4);
        let AlgorithmParams::DpReps(p) = &c.algorithm else {
            panic!("{:?}", c.algorithm)
        };
        assert_eq!(p.epsilon, 0.7);
        assert_eq!(p.exploration.samples, Some(400));
        // The preset's own values stay where the table says nothing.
        assert_eq!(p.exploration.stop_after_empty, Some(8));
        // A variant of an enum replaces the default one.
        let c = spec(json!({"algorithm": {"mixture": {"concentration": {"fixed": 2.0}}}}))
            .unwrap()
            .resolve()
            .unwrap();
        let AlgorithmParams::DpReps(p) = &c.algorithm else {
            panic!()
        };
        assert_eq!(
            p.mixture.concentration,
            crate::dpmm::concentration::Concentration::Fixed(2.0)
        );
    }

    #[test]
    fn unknown_and_misplaced_keys_are_named() {
        for (tree, needles) in [
            (json!({"budjet": 3}), vec!["budjet"]),
            (
                json!({"algorithm": {"name": "reps", "epsilonn": 0.3}}),
                vec!["no key 'epsilonn'", "epsilon", "population"],
            ),
            (
                json!({"algorithm": {"std_tolerance": 1e-6}}),
                vec!["no key 'std_tolerance'", "[algorithm.convergence]"],
            ),
            // dp-reps has sweeps in two groups: both are named.
            (
                json!({"algorithm": {"sweeps": 3}}),
                vec![
                    "no key 'sweeps'",
                    "belongs in [algorithm.",
                    "[algorithm.exploration]",
                    " or ",
                    "[algorithm.mixture]",
                ],
            ),
            (
                json!({"algorithm": {"exploration": {"sample": 3}}}),
                vec!["[algorithm.exploration] has no key 'sample'"],
            ),
            (
                json!({"algorithm": {"name": "reps", "seed": 4}}),
                vec!["top level"],
            ),
            (
                json!({"algorithm": {"name": "nope"}}),
                vec!["unknown algorithm 'nope'"],
            ),
            (json!({"seed": "x"}), vec!["invalid type"]),
            (json!({"seed": 1u64 << 63}), vec!["above 2^63 - 1"]),
            (
                json!({"bounds": {"lower": [0.0], "upper": [1.0]},
                       "algorithm": {"name": "dp-reps", "mixture": {"min_particles": 100_000}}}),
                vec![
                    "mixture.min_particles = 100000 needs",
                    "lower mixture.min_particles",
                ],
            ),
            (
                json!({"bounds": {"lower": [0.0], "upper": [1.0]},
                       "algorithm": {"name": "reps", "epsilon": 1e300}}),
                vec!["epsilon = 1e300 is at least ln(N)"],
            ),
            (json!({"budget": 0}), vec!["budget"]),
            (json!({"algorithm": {"name": 3}}), vec!["as a string"]),
        ] {
            let e = spec(tree.clone())
                .and_then(RunSpec::resolve)
                .unwrap_err()
                .to_string();
            for n in needles {
                assert!(e.contains(n), "{tree}: {e}");
            }
        }
    }

    #[test]
    fn upper_layers_win_and_conflicting_algorithms_are_refused() {
        let file =
            spec(json!({"seed": 2, "budget": 500, "algorithm": {"name": "reps", "epsilon": 0.3}}))
                .unwrap();
        let flags = RunSpec {
            seed: Some(9),
            ..RunSpec::default()
        };
        let c = flags.over(file.clone()).unwrap().resolve().unwrap();
        assert_eq!((c.seed, c.budget), (9, Some(500)));
        let AlgorithmParams::Reps(p) = &c.algorithm else {
            panic!()
        };
        assert_eq!(p.epsilon, 0.3);
        let other = RunSpec {
            algorithm: Some("dp-reps".into()),
            ..RunSpec::default()
        };
        let e = other.over(file).unwrap_err().to_string();
        assert!(e.contains("conflicts"), "{e}");
    }

    #[test]
    fn bad_values_are_explained() {
        for (s, needle) in [
            (
                RunSpec {
                    target: Some(f64::NAN),
                    ..Default::default()
                },
                "target",
            ),
            (
                RunSpec {
                    bounds: Some(BoundsConfig {
                        lower: vec![1.0],
                        upper: vec![0.0],
                    }),
                    ..Default::default()
                },
                "bounds",
            ),
            (
                RunSpec {
                    max_iterations: Some(0),
                    ..Default::default()
                },
                "max_iterations",
            ),
        ] {
            let e = s.resolve().unwrap_err().to_string();
            assert!(e.contains(needle), "{e}");
        }
    }
}
