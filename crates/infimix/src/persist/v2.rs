//! Version 2 of the state files, converted to version 3 when read.
//!
//! Version 3 changed two defaults of `dp-reps` in 6 dimensions and more: the
//! population `population = null` resolves to (`max(20, (d + 3) min(2 d,
//! 10))` instead of `max(20, 2 d (d + 3))`), and exploration rounds ranked by
//! novelty (`exploration.novelty_from_dim = 6`, `novelty_period = 2`; version 2
//! files written before those keys existed leave them out, which now means
//! the new defaults). [`upgrade`] writes version 2's meaning into the file's
//! `dp-reps` hyperparameters (the run's and the configuration's), so that a
//! version-2 run continues to the same result.

use serde_json::{Map, Value, json};

fn bad(what: &str) -> String {
    format!("version 2 state: {what}")
}

/// Version 2's default population, `max(20, 2 d (d + 3))`. Written out, not
/// `RepsParams::default_population`, though that is the same formula today:
/// what a version-2 file means must not move if reps's default does (as
/// `v1` keeps version 1's defaults as literals).
fn v2_population(d: usize) -> usize {
    d.saturating_mul(d.saturating_add(3))
        .saturating_mul(2)
        .max(20)
}

/// Writes version 2's meaning of a `dp-reps` hyperparameter table into it.
fn dp_reps_params(params: &mut Map<String, Value>, d: usize) -> Result<(), String> {
    if params.get("population").is_none_or(Value::is_null) {
        params.insert("population".into(), json!(v2_population(d)));
    }
    let exploration = params
        .entry("exploration")
        .or_insert_with(|| json!({}))
        .as_object_mut()
        .ok_or_else(|| bad("the dp-reps exploration is not an object"))?;
    exploration.entry("novelty_from_dim").or_insert(Value::Null);
    exploration.entry("novelty_period").or_insert(json!(1));
    Ok(())
}

/// Rewrites a version-2 state file's tree as version 3 (see the module
/// documentation).
pub fn upgrade(tree: &mut Value) -> Result<(), String> {
    let top = tree
        .as_object_mut()
        .ok_or_else(|| bad("the file is not an object"))?;
    top.insert("version".into(), json!(3));
    let d = top
        .get("bounds")
        .and_then(|b| b.get("lower"))
        .and_then(Value::as_array)
        .map(Vec::len)
        .ok_or_else(|| bad("'bounds.lower' is missing"))?;
    if let Some(a) = top
        .get_mut("config")
        .and_then(|c| c.get_mut("algorithm"))
        .and_then(Value::as_object_mut)
        && matches!(
            a.get("name").and_then(Value::as_str),
            Some("dp-reps" | "dp-reps-hd")
        )
    {
        dp_reps_params(a, d)?;
    }
    if let Some(params) = top
        .get_mut("session")
        .and_then(|s| s.get_mut("algorithm"))
        .and_then(|a| a.get_mut("dp-reps"))
        .and_then(|a| a.get_mut("params"))
    {
        let params = params
            .as_object_mut()
            .ok_or_else(|| bad("the dp-reps params are not an object"))?;
        dp_reps_params(params, d)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_version_2_dp_reps_file_keeps_its_population_and_ranking() {
        let (lower, upper) = (vec![0.0; 10], vec![1.0; 10]);
        let mut tree = json!({
            "version": 2,
            "bounds": {"lower": lower, "upper": upper},
            "config": {"algorithm": {"name": "dp-reps", "population": null,
                                     "exploration": {"samples": null}}},
            "session": {"algorithm": {"dp-reps": {"params": {
                "population": 50, "exploration": {"novelty_from_dim": 8}}}}},
        });
        upgrade(&mut tree).unwrap();
        assert_eq!(tree["version"], json!(3));
        let c = &tree["config"]["algorithm"];
        assert_eq!(c["population"], json!(260));
        assert_eq!(c["exploration"]["novelty_from_dim"], Value::Null);
        assert_eq!(c["exploration"]["novelty_period"], json!(1));
        let s = &tree["session"]["algorithm"]["dp-reps"]["params"];
        // What a file states is kept.
        assert_eq!(s["population"], json!(50));
        assert_eq!(s["exploration"]["novelty_from_dim"], json!(8));
        assert_eq!(s["exploration"]["novelty_period"], json!(1));
    }
}
