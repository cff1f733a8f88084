//! The registry of algorithms: every name parses and prints back, bad names
//! are explained, and every algorithm and preset keeps the ask/tell contract
//! under the run loop (the conformance test): asking again gives the same
//! batch, a bad tell changes nothing, a run saved as a state file after every
//! step continues to exactly the result of the run never saved, and the seed
//! decides the run.

use super::common;

use common::{every_name, small_budget};
use infimix::Error;
use infimix::persist::StateFile;
use infimix::problems::himmelblau::Himmelblau;
use infimix::problems::{Bounds, Problem};
use infimix::search::ask_tell::{AskTell, StopReason};
use infimix::search::config::RunConfig;
use infimix::search::registry::{ALGORITHMS, Algorithm, AlgorithmParams, help};
use infimix::search::session::{ProblemEvaluator, RunOptions, RunResult, Session, Unobserved};

/// The configuration of a short run of `name` on Himmelblau.
fn config(name: &str, seed: u64) -> RunConfig {
    RunConfig {
        problem: Some("himmelblau".into()),
        seed,
        budget: Some(small_budget(name)),
        algorithm: name.parse().unwrap(),
        ..RunConfig::default()
    }
}

fn bounds() -> Bounds {
    Himmelblau::new().bounds().clone()
}

fn text(config: &RunConfig, s: &Session) -> String {
    StateFile::new(config.clone(), bounds(), s.clone())
        .to_text()
        .unwrap()
}

/// The run of `config` never saved nor interrupted: its result and final state file.
fn uninterrupted(config: &RunConfig) -> (RunResult, String) {
    let p = Himmelblau::new();
    let mut s = config.new_session(bounds()).unwrap();
    s.run(&mut ProblemEvaluator::serial(&p), &mut Unobserved)
        .unwrap();
    (s.result(&p.name()), text(config, &s))
}

/// The session saved as a state file and read back (checked to be the same
/// and to write the same text).
fn saved_and_restored(config: &RunConfig, s: &Session, what: &str) -> Session {
    let t = text(config, s);
    let back = StateFile::from_text(t.as_bytes(), "run.json").unwrap();
    assert!(back.session == *s, "{what}: the session read back differs");
    assert!(back.to_text().unwrap() == t, "{what}: the text differs");
    back.session
}

/// Bad tells of the pending batch of `n` points: each is an invalid-input
/// error (the NaN and the infinity name their sample) and leaves the session
/// exactly as it was.
fn bad_tells_change_nothing(s: &mut Session, batch: &[Vec<f64>], what: &str) {
    let p = Himmelblau::new();
    let n = batch.len();
    let good: Vec<f64> = batch.iter().map(|x| p.evaluate(x)).collect();
    let before = s.clone();
    let mut tries: Vec<(Vec<f64>, Option<String>)> = vec![
        (good[..n - 1].to_vec(), None),
        ([good.clone(), vec![0.0]].concat(), None),
        (Vec::new(), None),
    ];
    let mut nan = good.clone();
    nan[n / 2] = f64::NAN;
    tries.push((nan, Some(format!("sample {}", n / 2))));
    let mut inf = good.clone();
    inf[n - 1] = f64::INFINITY;
    tries.push((inf, Some(format!("sample {}", n - 1))));
    for (rewards, needle) in tries {
        let e = s.tell(&rewards).unwrap_err();
        assert!(matches!(e, Error::InvalidInput(_)), "{what}: {e}");
        if let Some(needle) = needle {
            assert!(e.to_string().contains(&needle), "{what}: {e}");
        }
        assert!(*s == before, "{what}: a bad tell changed the session");
    }
}

/// The conformance test of one registry name (see the module documentation).
fn conformance(name: &str) {
    let p = Himmelblau::new();
    let config = config(name, 5);
    let (expected, expected_text) = uninterrupted(&config);
    // The run ends with a final batch that does not fit (see small_budget).
    assert!(expected.iterations >= 2, "{name}: {expected:?}");
    assert_eq!(expected.evaluations, small_budget(name), "{name}");
    assert_eq!(expected.stop_reasons, [StopReason::Budget], "{name}");
    let mut s = config.new_session(bounds()).unwrap();
    let mut steps = 0;
    loop {
        let what = format!("{name}, step {steps}");
        let batch = s.ask().unwrap();
        assert_eq!(s.ask().unwrap(), batch, "{what}: asking again");
        s = saved_and_restored(&config, &s, &format!("{what}, after ask"));
        assert_eq!(s.ask().unwrap(), batch, "{what}: asking again after a save");
        if batch.is_empty() {
            break;
        }
        bad_tells_change_nothing(&mut s, &batch, &what);
        let rewards: Vec<f64> = batch.iter().map(|x| p.evaluate(x)).collect();
        s.tell(&rewards).unwrap();
        s = saved_and_restored(&config, &s, &format!("{what}, after tell"));
        steps += 1;
    }
    // Finished: asking gives nothing, telling is refused and changes nothing.
    let before = s.clone();
    assert!(s.tell(&[0.0]).is_err());
    assert!(
        s == before,
        "{name}: a tell after the end changed the session"
    );
    assert!(
        s.result(&p.name()) == expected,
        "{name}: the saved run's result differs"
    );
    assert!(
        text(&config, &s) == expected_text,
        "{name}: the saved run's final text differs"
    );
    // The seed decides the run.
    let (again, again_text) = uninterrupted(&config);
    assert!(
        again == expected && again_text == expected_text,
        "{name}: the same seed, another run"
    );
    let (other, _) = uninterrupted(&RunConfig { seed: 6, ..config });
    assert!(other != expected, "{name}: another seed, the same run");
    assert_ne!(
        other.archive, expected.archive,
        "{name}: another seed, the same points"
    );
}

#[test]
fn every_algorithm_keeps_the_contract_under_the_run_loop() {
    for name in every_name() {
        conformance(&name);
    }
}

#[test]
fn every_name_parses_builds_and_prints_back() {
    let b = bounds();
    for info in ALGORITHMS {
        let name = info.form.replace(":K", ":3");
        let params: AlgorithmParams = name.parse().unwrap();
        let mut a = params.build(b.clone(), 7).unwrap();
        assert_eq!(a.name(), params.name(), "{name}");
        assert!(name.starts_with(params.name()), "{name}");
        assert_eq!(
            a,
            Algorithm::by_name(&name, b.clone(), 7).unwrap(),
            "{name}"
        );
        assert!(!a.ask().unwrap().is_empty(), "{name}");
        // Display gives the algorithm's name, with K for hireps:K and ladips:K.
        let shown = params.to_string();
        if info.form.ends_with(":K") {
            assert_eq!(shown, name);
            assert_eq!(shown.parse::<AlgorithmParams>().unwrap(), params);
        } else {
            assert_eq!(shown, params.name(), "{name}");
        }
        // The saved algorithm is tagged by its name and keeps the seed.
        let s = Session::new(a, RunOptions::budget(10)).unwrap();
        let saved: serde_json::Value = serde_json::from_str(
            &StateFile::new(config(&name, 7), b.clone(), s)
                .to_text()
                .unwrap(),
        )
        .unwrap();
        let algorithm = saved["session"]["algorithm"].as_object().unwrap();
        assert_eq!(
            algorithm.keys().collect::<Vec<_>>(),
            [params.name()],
            "{name}"
        );
        assert_eq!(algorithm[params.name()]["seed"], 7, "{name}");
    }
    assert_eq!(help().lines().count(), ALGORITHMS.len());
    assert_eq!(
        "hireps".parse::<AlgorithmParams>().unwrap().to_string(),
        "hireps:8"
    );
    match "hireps:4".parse::<AlgorithmParams>().unwrap() {
        AlgorithmParams::HiReps(p) => assert_eq!(p.options.k, 4),
        other => panic!("{other:?}"),
    }
    match "ladips:5".parse::<AlgorithmParams>().unwrap() {
        AlgorithmParams::Ladips(p) => assert_eq!(p.options.k, 5),
        other => panic!("{other:?}"),
    }
}

#[test]
fn bad_names_are_explained() {
    for (name, needles) in [
        (
            "cma",
            vec!["unknown algorithm 'cma'", "dp-reps", "hireps:K"],
        ),
        ("", vec!["unknown algorithm ''"]),
        ("HiREPS", vec!["unknown algorithm 'HiREPS'"]),
        ("reps:4", vec!["takes no ':' argument"]),
        ("dp-reps-hd:2", vec!["takes no ':' argument"]),
        ("hireps:0", vec!["K", "1..=4096"]),
        ("hireps:", vec!["K", "e.g. hireps:8"]),
        ("ladips:x", vec!["K", "e.g. ladips:8"]),
        ("ladips:-2", vec!["K"]),
        ("hireps:99999", vec!["1..=4096"]),
    ] {
        let e = name.parse::<AlgorithmParams>().unwrap_err();
        assert!(matches!(e, Error::InvalidParameter(_)), "{name}: {e}");
        let e = e.to_string();
        for n in needles {
            assert!(e.contains(n), "{name}: {e}");
        }
        assert!(Algorithm::by_name(name, bounds(), 0).is_err());
    }
}
