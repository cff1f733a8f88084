//! Version 1 of the state files, converted to version 2 when read.
//!
//! Version 1 wrote the algorithms' in-memory layout: flat hyperparameters with
//! the seed among them, derived values (box widths, resolved defaults) beside
//! the state, and the budget rule as `evaluate_partial_batch`. [`upgrade`]
//! rewrites such a file's tree into the version-2 schema; nothing of the run
//! is lost, and the run continues to the same result. [`renamed`] also tells
//! the readers of run files where a version-1 hyperparameter has gone.

use serde_json::{Map, Value, json};

/// Where the flat hyperparameters of version 1 are in version 2: `(algorithm,
/// old key, new path)`; a path with a dot is a group (`exploration.samples` is
/// `samples` of `[algorithm.exploration]`). Keys not listed (here or, for
/// `hireps` and `ladips`, in [`RENAMED_OPTIONS`]) kept their name.
#[rustfmt::skip]
const RENAMED: &[(&str, &str, &str)] = &[
    ("dp-reps", "explore_epsilon", "exploration.epsilon"),
    ("dp-reps", "explore_min_ess", "exploration.min_ess"),
    ("dp-reps", "samples_per_component", "population"),
    ("dp-reps", "explore_samples", "exploration.samples"),
    ("dp-reps", "gibbs_sweeps", "mixture.sweeps"),
    ("dp-reps", "explore_sweeps", "exploration.sweeps"),
    ("dp-reps", "concentration", "mixture.concentration"),
    ("dp-reps", "min_particles", "mixture.min_particles"),
    ("dp-reps", "std_tolerance", "convergence.std_tolerance"),
    ("dp-reps", "reward_tolerance", "convergence.reward_tolerance"),
    ("dp-reps", "std_floor", "retirement.std_floor"),
    ("dp-reps", "stall_iterations", "retirement.stall_iterations"),
    ("dp-reps", "local_gap_ratio", "retirement.local_gap_ratio"),
    ("dp-reps", "max_components", "max_sub_policies"),
    ("dp-reps", "neighbour_fraction", "exploration.neighbour_fraction"),
    ("dp-reps", "difference_fraction", "exploration.difference_fraction"),
    ("dp-reps", "hill_valley_references", "exploration.hill_valley_references"),
    ("dp-reps", "explore_anchors", "exploration.anchors"),
    ("dp-reps", "explore_doublings", "exploration.doublings"),
    ("dp-reps", "stop_after_empty_explorations", "exploration.stop_after_empty"),
    ("reps", "initial_mean", "start.mean"),
    ("reps", "initial_std", "start.std"),
    ("reps", "std_tolerance", "convergence.std_tolerance"),
    ("reps", "reward_tolerance", "convergence.reward_tolerance"),
    ("ladips", "gating_epsilon", "gating.epsilon"),
    ("ladips", "gating_floor", "gating.floor"),
];

/// The renames of the mixture searches `hireps` and `ladips`, which share
/// their options and convergence test: `(old key, new path)`.
const RENAMED_OPTIONS: &[(&str, &str)] = &[
    ("options", "options.k"),
    ("samples_per_option", "options.population"),
    ("initial_means", "options.means"),
    ("initial_std", "options.std"),
    ("min_option_ess", "options.min_ess"),
    ("std_tolerance", "convergence.std_tolerance"),
    ("reward_tolerance", "convergence.reward_tolerance"),
    ("ridge", "options.ridge"),
    ("max_resamples", "options.max_resamples"),
    ("duplicate_radius", "options.duplicate_radius"),
];

/// Version-1 hyperparameters that no longer exist, with the only value they
/// may have had for a file to be read (the value that meant "off").
const REMOVED: &[(&str, &str, f64)] = &[
    ("dp-reps", "taboo_fraction", 0.0),
    ("dp-reps", "explore_prior_scale", 1.0),
];

/// The defaults of version 1's flat hyperparameters (infimix 0.1.0 at commit
/// 5cb6515), by their version-1 names. Version-1 hyperparameters were read with
/// `#[serde(default)]`, so a key a file leaves out (files written before the key
/// existed do) meant this value: [`upgrade`] writes it in before regrouping, so
/// that a version-1 file keeps its meaning whatever version 2's defaults are,
/// and a group of version 2 is never left half filled (`convergence` with a
/// `std_tolerance` and no `reward_tolerance`, which version 2 cannot read).
fn v1_defaults(algorithm: &str) -> Option<Value> {
    let options = json!({
        "options": 8,
        "epsilon": 0.5,
        "kappa": 0.9,
        "samples_per_option": null,
        "initial_means": null,
        "initial_std": null,
        "min_option_ess": null,
        "std_tolerance": 1e-8,
        "reward_tolerance": 0.0,
        "ridge": 1e-10,
        "max_resamples": 20,
        "duplicate_radius": 1e-3,
    });
    Some(match algorithm {
        "dp-reps" => json!({
            "epsilon": 1.0,
            "explore_epsilon": 1.5,
            "explore_min_ess": 0.25,
            "samples_per_component": null,
            "explore_samples": null,
            "gibbs_sweeps": 5,
            "explore_sweeps": 30,
            "explore_prior_scale": 1.0,
            "concentration": {"gamma_prior": {"shape": 1.0, "rate": 1.0, "initial": 1.0}},
            "min_particles": null,
            "std_tolerance": 1e-4,
            "reward_tolerance": 1e-6,
            "std_floor": 1e-13,
            "stall_iterations": 30,
            "local_gap_ratio": 3.0,
            "max_components": 64,
            "duplicate_radius": 1e-3,
            "report_tolerance": 1e-3,
            "ridge": 1e-10,
            "max_resamples": 20,
            "taboo_fraction": 0.0,
            "neighbour_fraction": 0.5,
            "difference_fraction": 0.5,
            "hill_valley_references": 3,
            "explore_anchors": 8,
            "explore_doublings": 5,
            "stop_after_empty_explorations": 3,
        }),
        "reps" => json!({
            "epsilon": 0.5,
            "population": null,
            "initial_mean": null,
            "initial_std": null,
            "std_tolerance": 1e-8,
            "reward_tolerance": 0.0,
            "ridge": 1e-10,
            "max_resamples": 20,
        }),
        "hireps" => options,
        "ladips" => {
            let mut o = options;
            o["gating_epsilon"] = json!(0.1);
            o["gating_floor"] = json!(0.5);
            o
        }
        "dp-reps-thesis" => json!({
            "alpha_0": 10.0,
            "epsilon": 0.1,
            "samples": 500,
            "sweeps": 150,
            "iterations": 100,
            "min_solution_weight": 0.05,
            "max_resamples": 20,
        }),
        _ => return None,
    })
}

/// Hyperparameters of version 2 that version 1 did not have, with the values
/// version 1's code fixed them at, by their version-2 paths.
fn v1_fixed(algorithm: &str) -> Vec<(String, Value)> {
    match algorithm {
        "dp-reps" => vec![
            // Probes at 1/4, 1/2 and 3/4 of each hill-valley segment.
            ("exploration.hill_valley_probes".into(), json!(3)),
            // The jitter of a difference proposal, as a fraction of its step.
            ("exploration.difference_jitter".into(), json!(0.05)),
        ],
        _ => Vec::new(),
    }
}

/// Where the version-1 hyperparameter `key` of `algorithm` is now, if it moved.
pub fn renamed(algorithm: &str, key: &str) -> Option<&'static str> {
    let shared: &[(&str, &str)] = match algorithm {
        "hireps" | "ladips" => RENAMED_OPTIONS,
        _ => &[],
    };
    RENAMED
        .iter()
        .filter(|(a, _, _)| *a == algorithm)
        .map(|&(_, k, p)| (k, p))
        .chain(shared.iter().copied())
        .find(|(k, _)| *k == key)
        .map(|(_, p)| p)
}

/// The error text for a tree that is not what version 1 wrote.
fn bad(what: &str) -> String {
    format!("version 1 state: {what}")
}

fn object<'a>(v: &'a mut Value, what: &str) -> Result<&'a mut Map<String, Value>, String> {
    v.as_object_mut()
        .ok_or_else(|| bad(&format!("{what} is not an object")))
}

fn take(m: &mut Map<String, Value>, key: &str) -> Result<Value, String> {
    m.remove(key)
        .ok_or_else(|| bad(&format!("'{key}' is missing")))
}

/// Rewrites a version-1 state file's tree as version 2 (see the module
/// documentation).
pub fn upgrade(tree: &mut Value) -> Result<(), String> {
    let top = object(tree, "the file")?;
    top.insert("version".into(), json!(2));
    let config = object(
        top.get_mut("config")
            .ok_or_else(|| bad("'config' is missing"))?,
        "config",
    )?;
    if let Some(a) = config.get_mut("algorithm") {
        let a = object(a, "config.algorithm")?;
        let name = a
            .get("name")
            .and_then(Value::as_str)
            .ok_or_else(|| bad("config.algorithm has no name"))?
            .to_string();
        a.remove("name");
        a.remove("seed");
        let params = std::mem::take(a);
        *a = regroup(&name, params)?;
        a.insert("name".into(), json!(name));
    }
    let session = object(
        top.get_mut("session")
            .ok_or_else(|| bad("'session' is missing"))?,
        "session",
    )?;
    let options = object(
        session
            .get_mut("options")
            .ok_or_else(|| bad("'options' is missing"))?,
        "session.options",
    )?;
    options.remove("parallel");
    let partial = options
        .remove("evaluate_partial_batch")
        .and_then(|v| v.as_bool())
        .unwrap_or(true);
    options.insert(
        "final_batch".into(),
        json!(if partial { "truncate" } else { "skip" }),
    );
    let algorithm = object(
        session
            .get_mut("algorithm")
            .ok_or_else(|| bad("'algorithm' is missing"))?,
        "session.algorithm",
    )?;
    let (name, state) = algorithm
        .iter_mut()
        .next()
        .ok_or_else(|| bad("session.algorithm is empty"))?;
    let name = name.clone();
    let old = object(state, "the algorithm's state")?;
    *state = Value::Object(match name.as_str() {
        "reps" => reps(old)?,
        "dp-reps" => dp_reps(old)?,
        "dp-reps-thesis" => thesis(old)?,
        "hireps" | "ladips" => options_search(&name, old)?,
        other => return Err(bad(&format!("unknown algorithm '{other}'"))),
    });
    Ok(())
}

/// Version-1 flat hyperparameters (without `name`) as version-2 groups.
fn regroup(algorithm: &str, mut flat: Map<String, Value>) -> Result<Map<String, Value>, String> {
    if let Some(Value::Object(defaults)) = v1_defaults(algorithm) {
        for (k, v) in defaults {
            flat.entry(k).or_insert(v);
        }
    }
    let mut out = Map::new();
    for (k, v) in flat.into_iter().chain(v1_fixed(algorithm)) {
        if k == "seed" {
            continue;
        }
        if let Some((_, _, keep)) = REMOVED.iter().find(|(a, r, _)| *a == algorithm && *r == k) {
            if v.as_f64() != Some(*keep) {
                return Err(bad(&format!(
                    "{algorithm}'s {k} = {v} is no longer an option (only {keep} can be read)"
                )));
            }
            continue;
        }
        let path = renamed(algorithm, &k).unwrap_or(&k);
        match path.split_once('.') {
            None => {
                out.insert(path.to_string(), v);
            }
            Some((group, key)) => {
                let g = out
                    .entry(group.to_string())
                    .or_insert_with(|| Value::Object(Map::new()));
                if let Value::Object(g) = g {
                    g.insert(key.to_string(), v);
                }
            }
        }
    }
    Ok(out)
}

/// The seed of version-1 hyperparameters, and the hyperparameters regrouped.
fn params_and_seed(
    algorithm: &str,
    old: &mut Map<String, Value>,
) -> Result<(Value, Value), String> {
    let mut params = take(old, "params")?;
    let p = object(&mut params, "params")?;
    let seed = p.remove("seed").unwrap_or(json!(0));
    let flat = std::mem::take(p);
    Ok((Value::Object(regroup(algorithm, flat)?), seed))
}

/// A version-1 `GaussianSearch` (`mean`, `cov`, `chol: {d, l}`, `bounds`,
/// `max_resamples`) as its saved form, and its box.
fn gaussian(mut dist: Value) -> Result<(Value, Value), String> {
    let g = object(&mut dist, "a Gaussian")?;
    let mut chol = take(g, "chol")?;
    let factor = take(object(&mut chol, "a Cholesky factor")?, "l")?;
    Ok((
        json!({"mean": take(g, "mean")?, "cov": take(g, "cov")?, "factor": factor}),
        take(g, "bounds")?,
    ))
}

fn reps(old: &mut Map<String, Value>) -> Result<Map<String, Value>, String> {
    let (params, seed) = params_and_seed("reps", old)?;
    let (distribution, bounds) = gaussian(take(old, "dist")?)?;
    assemble(
        old,
        [
            ("params", params),
            ("seed", seed),
            ("bounds", bounds),
            ("distribution", distribution),
        ],
        &["pending", "iteration", "evaluations", "last"],
    )
}

fn sub_policy(mut c: Value) -> Result<Value, String> {
    let c = object(&mut c, "a sub-policy")?;
    let (distribution, _) = gaussian(take(c, "dist")?)?;
    let spread = c.remove("spread").unwrap_or(Value::Null);
    Ok(Value::Object(assemble(
        c,
        [("distribution", distribution), ("spread", spread)],
        &["best_x", "best_reward", "last_improved"],
    )?))
}

fn dp_reps(old: &mut Map<String, Value>) -> Result<Map<String, Value>, String> {
    let (params, seed) = params_and_seed("dp-reps", old)?;
    let array = |v: Value, what: &str| match v {
        Value::Array(a) => Ok(a),
        _ => Err(bad(&format!("{what} is not an array"))),
    };
    let sub_policies = array(take(old, "components")?, "components")?
        .into_iter()
        .map(sub_policy)
        .collect::<Result<Vec<_>, _>>()?;
    let mut candidates = Vec::new();
    for mut c in array(take(old, "candidates")?, "candidates")? {
        let c = object(&mut c, "a candidate")?;
        let tests = array(take(c, "tests")?, "tests")?
            .into_iter()
            .map(|t| match t {
                Value::Array(mut pair) if pair.len() == 2 => {
                    let probes = pair.pop().unwrap_or(Value::Null);
                    let reward = pair.pop().unwrap_or(Value::Null);
                    Ok(json!({"reference_reward": reward, "probes": probes}))
                }
                _ => Err(bad("a hill-valley test is not [reward, probes]")),
            })
            .collect::<Result<Vec<_>, _>>()?;
        candidates.push(json!({
            "sub_policy": sub_policy(take(c, "comp")?)?,
            "tests": tests,
            "passed": c.remove("passed").unwrap_or(json!(0)),
        }));
    }
    let pending = match take(old, "pending")? {
        Value::Null => Value::Null,
        mut b => {
            let b = object(&mut b, "the pending batch")?;
            let parts = array(take(b, "groups")?, "groups")?
                .into_iter()
                .map(|g| {
                    let Value::Array(g) = g else {
                        return Err(bad("a part of the batch is not [group, start, len]"));
                    };
                    let [group, start, len] = <[Value; 3]>::try_from(g)
                        .map_err(|_| bad("a part of the batch is not [group, start, len]"))?;
                    Ok(match group {
                        Value::String(s) if s == "Explore" => {
                            json!({"explore": {"start": start, "len": len}})
                        }
                        Value::Object(m) => match m.into_iter().next() {
                            Some((k, index)) if k == "Component" => {
                                json!({"sub_policy": {"index": index, "start": start, "len": len}})
                            }
                            Some((k, index)) if k == "Probe" => {
                                json!({"probe": {"index": index, "start": start, "len": len}})
                            }
                            _ => return Err(bad("a part of the batch has an unknown group")),
                        },
                        _ => return Err(bad("a part of the batch has an unknown group")),
                    })
                })
                .collect::<Result<Vec<_>, _>>()?;
            json!({"points": take(b, "points")?, "parts": parts})
        }
    };
    let round_spawned = old.remove("round_spawned").unwrap_or(json!(0));
    assemble(
        old,
        [
            ("params", params),
            ("seed", seed),
            ("sub_policies", Value::Array(sub_policies)),
            ("candidates", Value::Array(candidates)),
            ("pending", pending),
            ("round_spawned", round_spawned),
        ],
        &[
            "bounds",
            "archive",
            "iteration",
            "evaluations",
            "explorations",
            "empty_explorations",
        ],
    )
}

fn thesis(old: &mut Map<String, Value>) -> Result<Map<String, Value>, String> {
    let (params, seed) = params_and_seed("dp-reps-thesis", old)?;
    let mixture = match take(old, "search")? {
        Value::Null => Value::Null,
        mut s => take(object(&mut s, "the search distribution")?, "mixture")?,
    };
    let pending = match take(old, "pending")? {
        Value::Array(pair) if pair.len() == 2 => {
            let [labels, points] = <[Value; 2]>::try_from(pair)
                .map_err(|_| bad("the pending batch is not [labels, points]"))?;
            json!({"labels": labels, "points": points})
        }
        Value::Null => Value::Null,
        _ => return Err(bad("the pending batch is not [labels, points]")),
    };
    assemble(
        old,
        [
            ("params", params),
            ("seed", seed),
            ("mixture", mixture),
            ("pending", pending),
        ],
        &["bounds", "component_rewards", "iteration", "evaluations"],
    )
}

fn options_search(name: &str, old: &mut Map<String, Value>) -> Result<Map<String, Value>, String> {
    let (params, seed) = params_and_seed(name, old)?;
    let mut mixture = take(old, "mixture")?;
    let m = object(&mut mixture, "the mixture")?;
    let options = match take(m, "options")? {
        Value::Array(a) => a,
        _ => return Err(bad("the options are not an array")),
    };
    let options = options
        .into_iter()
        .map(|mut o| {
            let o = object(&mut o, "an option")?;
            let (distribution, _) = gaussian(take(o, "dist")?)?;
            let m = assemble(
                o,
                [("distribution", distribution)],
                &["best_x", "best_reward"],
            )?;
            Ok(Value::Object(m))
        })
        .collect::<Result<Vec<_>, String>>()?;
    let flat = match take(old, "last")? {
        Value::Null => Value::Null,
        mut l => take(object(&mut l, "the last update")?, "flat")?,
    };
    let mut state = assemble(
        m,
        [
            ("params", params),
            ("seed", seed),
            ("options", Value::Array(options)),
            ("flat", flat),
        ],
        &["bounds", "gating"],
    )?;
    state.extend(assemble(old, [], &["pending", "iteration", "evaluations"])?);
    Ok(state)
}

/// A version-2 object: the fields `built` from version-1 ones, and each key of
/// `kept` taken from `old` as it is.
fn assemble<const B: usize>(
    old: &mut Map<String, Value>,
    built: [(&str, Value); B],
    kept: &[&str],
) -> Result<Map<String, Value>, String> {
    let mut m: Map<String, Value> = built.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
    for &k in kept {
        m.insert(k.to_string(), take(old, k)?);
    }
    Ok(m)
}
