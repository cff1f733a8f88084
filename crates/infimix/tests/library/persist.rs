//! State files (`persist`): every state of every algorithm round-trips,
//! foreign and damaged files are refused with a message naming the file, and
//! the committed version-1 files continue as the release that wrote them did.

use super::common;

use common::{every_name, small_budget};
use infimix::persist::StateFile;
use infimix::problems::Problem;
use infimix::problems::himmelblau::Himmelblau;
use infimix::search::ask_tell::AskTell;
use infimix::search::config::RunConfig;
use infimix::search::session::{FinalBatch, RunOptions, Session};
use serde::Deserialize;
use serde_json::{Value, json};

/// Himmelblau's reward -f, with exactly the arithmetic of
/// `examples/asktell_loop.sh` (and of `benchmarks/golden/v1_continue.py`).
fn himmelblau_reward(x: &[f64]) -> f64 {
    let a = x[0] * x[0] + x[1] - 11.0;
    let b = x[0] + x[1] * x[1] - 7.0;
    -(a * a + b * b)
}

/// A point and its reward, as `infimix status --json` showed them.
#[derive(Debug, Deserialize)]
struct Point {
    x: Vec<f64>,
    reward: f64,
}

/// The part of `infimix status --json` that `tests/data/v1` records.
#[derive(Debug, Deserialize)]
struct Status {
    algorithm: String,
    iteration: usize,
    evaluations: usize,
    finished: bool,
    stop_reasons: serde_json::Value,
    pending: Option<usize>,
    solutions: Vec<Point>,
    best: Option<Point>,
}

/// One file of `tests/data/v1` (see its README).
#[derive(Debug, Deserialize)]
struct Continued {
    file: String,
    batches: Vec<Vec<Vec<f64>>>,
    status: Status,
}

fn bits(points: &[Vec<f64>]) -> Vec<Vec<u64>> {
    points
        .iter()
        .map(|x| x.iter().map(|v| v.to_bits()).collect())
        .collect()
}

fn same_point(what: &str, got: (&[f64], f64), want: &Point) {
    assert_eq!(
        (bits(&[got.0.to_vec()]), got.1.to_bits()),
        (bits(std::slice::from_ref(&want.x)), want.reward.to_bits()),
        "{what}: got {:?} with reward {:e}, the release that wrote the file got {:?} with {:e}",
        got.0,
        got.1,
        want.x,
        want.reward
    );
}

const V1_SEEDS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../fuzz/seeds/state/");
const V1_CONTINUED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/v1/");

/// Each committed version-1 state file, read by today's code and continued
/// for the recorded number of tells, asks for the same batches, bit for bit,
/// and ends in the same status as with infimix 0.1.0 (commit 5cb6515).
#[test]
fn version_1_files_continue_as_the_release_that_wrote_them() {
    let mut names: Vec<String> = std::fs::read_dir(V1_CONTINUED)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.ends_with(".json"))
        .collect();
    names.sort();
    assert_eq!(names.len(), 7, "{names:?}");
    for name in &names {
        let expected: Continued =
            serde_json::from_slice(&std::fs::read(format!("{V1_CONTINUED}{name}")).unwrap())
                .unwrap();
        assert_eq!(&expected.file, name);
        let bytes = std::fs::read(format!("{V1_SEEDS}{name}")).unwrap();
        let in_memory = continued(&bytes, name, &expected, false);
        // Saved as the current version and read back after every ask and every tell, as
        // `infimix ask` and `infimix tell` do: the same run.
        let saved = continued(&bytes, name, &expected, true);
        assert!(
            saved.to_text().unwrap() == in_memory.to_text().unwrap(),
            "{name}: saving between the steps changed the run"
        );
    }
}

/// The version-1 file `bytes` continued for the recorded tells, checked
/// against the recorded batches and status; saved and read back between the
/// steps when `saves`.
fn continued(bytes: &[u8], name: &str, expected: &Continued, saves: bool) -> StateFile {
    let reread = |state: StateFile| {
        if saves {
            StateFile::from_text(state.to_text().unwrap().as_bytes(), name).unwrap()
        } else {
            state
        }
    };
    let mut state = StateFile::from_text(bytes, name).unwrap_or_else(|e| panic!("{name}: {e}"));
    for (step, batch) in expected.batches.iter().enumerate() {
        let asked = state.session.ask().unwrap();
        state = reread(state);
        assert!(
            bits(&asked) == bits(batch),
            "{name}: batch {step} differs: {} points, first {:?}; recorded {} points, first {:?}",
            asked.len(),
            asked.first(),
            batch.len(),
            batch.first()
        );
        let rewards: Vec<f64> = asked.iter().map(|x| himmelblau_reward(x)).collect();
        state.session.tell(&rewards).unwrap();
        state = reread(state);
    }
    let s = &state.session;
    let want = &expected.status;
    assert_eq!(s.algorithm().name(), want.algorithm, "{name}");
    assert_eq!(
        (
            s.iterations(),
            s.evaluations(),
            s.is_finished(),
            s.pending()
        ),
        (
            want.iteration,
            want.evaluations,
            want.finished,
            want.pending
        ),
        "{name}: iteration, evaluations, finished, pending"
    );
    assert_eq!(
        serde_json::to_value(s.stop_reasons()).unwrap(),
        want.stop_reasons,
        "{name}: stop reasons"
    );
    let solutions = s.solutions();
    assert_eq!(
        solutions.len(),
        want.solutions.len(),
        "{name}: solutions {solutions:?}"
    );
    for (i, (got, w)) in solutions.iter().zip(&want.solutions).enumerate() {
        same_point(&format!("{name}: solution {i}"), (&got.x, got.reward), w);
    }
    match (s.archive().first(), &want.best) {
        (Some(got), Some(w)) => same_point(&format!("{name}: best"), (&got.x, got.reward), w),
        (got, w) => assert!(got.is_none() && w.is_none(), "{name}: best {got:?}, {w:?}"),
    }
    state
}

/// The state file of `session`, read back from its text: the same file, which
/// writes the same text again.
fn round_trip(config: &RunConfig, session: &Session, what: &str) -> StateFile {
    let p = Himmelblau::new();
    let file = StateFile::new(config.clone(), p.bounds().clone(), session.clone());
    let text = file.to_text().unwrap();
    assert!(text.ends_with("}\n"), "{what}");
    let back = StateFile::from_text(text.as_bytes(), "state.json")
        .unwrap_or_else(|e| panic!("{what}: {e}\n{text}"));
    assert!(back == file, "{what}: the file read back differs");
    assert!(back.to_text().unwrap() == text, "{what}: the text differs");
    back
}

/// Drives `session` to its end, round-tripping its state file in every state:
/// fresh, with a batch pending (a partial one at the end of the budget), after
/// every tell, finished.
fn every_state_round_trips(config: &RunConfig, mut session: Session, what: &str) -> Session {
    let p = Himmelblau::new();
    round_trip(config, &session, &format!("{what}, fresh"));
    for step in 0.. {
        let batch = session.ask().unwrap();
        round_trip(config, &session, &format!("{what}, asked {step}"));
        if batch.is_empty() {
            break;
        }
        let r: Vec<f64> = batch.iter().map(|x| p.evaluate(x)).collect();
        session.tell(&r).unwrap();
        round_trip(config, &session, &format!("{what}, told {step}"));
    }
    assert!(session.is_finished(), "{what}");
    session
}

#[test]
fn every_state_of_every_algorithm_round_trips() {
    let p = Himmelblau::new();
    for name in every_name() {
        let config = RunConfig {
            problem: Some("himmelblau".into()),
            seed: 11,
            budget: Some(small_budget(&name)),
            algorithm: name.parse().unwrap(),
            ..RunConfig::default()
        };
        let session = config.new_session(p.bounds().clone()).unwrap();
        every_state_round_trips(&config, session, &name);
        // Every run option saved, and the other ends of a run.
        for (options, end) in [
            (
                RunOptions {
                    max_evaluations: Some(small_budget(&name)),
                    max_iterations: Some(2),
                    target: Some(-1e-12),
                    archive_size: 3,
                    final_batch: FinalBatch::Skip,
                    stop_on_algorithm: false,
                    keep_trace: false,
                },
                "max_iterations",
            ),
            (
                RunOptions {
                    max_iterations: Some(50),
                    target: Some(-50.0),
                    ..RunOptions::default()
                },
                "target_reached",
            ),
        ] {
            let algo = config.algorithm.build(p.bounds().clone(), 12).unwrap();
            let s = Session::new(algo, options).unwrap();
            let s = every_state_round_trips(&config, s, &format!("{name}, {end}"));
            assert!(
                s.stop_reasons().iter().any(|r| r.key() == end),
                "{name}: {:?}",
                s.stop_reasons()
            );
        }
    }
}

/// A committed version-1 file read as the current version, and every state of
/// its continuation (with the v1 rewards), round-trip too.
#[test]
fn version_1_files_read_back_as_the_current_version() {
    for name in [
        "dp-reps.json",
        "dp-reps-1.json",
        "hireps.json",
        "ladips.json",
        "reps.json",
        "thesis.json",
        "thesis-1.json",
    ] {
        let bytes = std::fs::read(format!("{V1_SEEDS}{name}")).unwrap();
        let v1 = StateFile::from_text(&bytes, name).unwrap();
        let text = v1.to_text().unwrap();
        let tree: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(tree["version"], infimix::persist::VERSION, "{name}");
        let v2 = StateFile::from_text(text.as_bytes(), name).unwrap();
        assert!(v2 == v1, "{name}");
        assert!(v2.to_text().unwrap() == text, "{name}");
        // Two steps on, saved and read between each.
        let mut s = v2.session;
        for _ in 0..2 {
            let batch = s.ask().unwrap();
            s = round_trip(&v2.config, &s, name).session;
            s.tell(
                &batch
                    .iter()
                    .map(|x| himmelblau_reward(x))
                    .collect::<Vec<_>>(),
            )
            .unwrap();
            s = round_trip(&v2.config, &s, name).session;
        }
    }
}

/// A version-1 file holds its pending points, and a file is written back
/// without them (they are drawn again when it is read): so points that are not
/// the batch its state draws (here, a hand edit of one coordinate; the fuzzer
/// found an exploration size edited to 64 beside 200 points) are refused when
/// read, not accepted and then lost.
#[test]
fn a_pending_batch_that_the_state_does_not_draw_is_refused() {
    let bytes = std::fs::read(format!("{V1_SEEDS}dp-reps.json")).unwrap();
    assert!(StateFile::from_text(&bytes, "dp-reps.json").is_ok());
    let mut tree: Value = serde_json::from_slice(&bytes).unwrap();
    let x = &mut tree["session"]["algorithm"]["dp-reps"]["pending"]["points"][3][0];
    *x = json!(x.as_f64().unwrap() + 1e-9);
    let err = StateFile::from_text(tree.to_string().as_bytes(), "edited.json")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("edited.json") && err.contains("pending batch is not the one"),
        "{err}"
    );
}

/// A 10-D dp-reps file as version 2 wrote it (the population left to its
/// default, no novelty keys) continues as the same run with version 2's
/// defaults written out: version 3's defaults in 6 dimensions and more (a
/// smaller population, novelty-ranked rounds) do not reach it.
#[test]
fn version_2_files_keep_the_defaults_they_were_written_with() {
    use infimix::problems::funnels::Funnels;
    let p = Funnels::new(10, 4, 1).unwrap();
    let config = RunConfig::default();
    let session = config.new_session(p.bounds().clone()).unwrap();
    let text = StateFile::new(config, p.bounds().clone(), session)
        .to_text()
        .unwrap();
    let tree: Value = serde_json::from_str(&text).unwrap();
    let with = |edit: &dyn Fn(&mut Value)| {
        let mut t = tree.clone();
        edit(&mut t["config"]["algorithm"]);
        edit(&mut t["session"]["algorithm"]["dp-reps"]["params"]);
        t
    };
    let explicit = with(&|a| {
        a["population"] = json!(260);
        a["exploration"]["novelty_from_dim"] = Value::Null;
        a["exploration"]["novelty_period"] = json!(1);
    });
    let mut written_by_v2 = with(&|a| {
        a["population"] = Value::Null;
        let e = a["exploration"].as_object_mut().unwrap();
        e.remove("novelty_from_dim");
        e.remove("novelty_period");
    });
    written_by_v2["version"] = json!(2);
    let run = |t: &Value| {
        let mut s = StateFile::from_text(t.to_string().as_bytes(), "v2.json")
            .unwrap()
            .session;
        let mut sizes = Vec::new();
        for _ in 0..4 {
            let batch = s.ask().unwrap();
            sizes.push(batch.len());
            s.tell(&batch.iter().map(|x| p.evaluate(x)).collect::<Vec<_>>())
                .unwrap();
        }
        (sizes, s)
    };
    let (sizes, want) = run(&explicit);
    let (got_sizes, mut got) = run(&written_by_v2);
    assert_eq!(got_sizes, sizes);
    assert!(
        got.ask().unwrap() == want.clone().ask().unwrap(),
        "the version-2 file continued differently"
    );
    // And today's defaults are not version 2's: the edit above matters.
    assert_ne!(explicit, tree);
}

/// Values JSON has no numbers for (a NaN of a diagnostic, an infinite best
/// reward) are written as strings and read back as they were.
#[test]
fn non_finite_values_are_written_as_strings() {
    let p = Himmelblau::new();
    let config = RunConfig {
        algorithm: "hireps:3".parse().unwrap(),
        ..RunConfig::default()
    };
    let mut s = config.new_session(p.bounds().clone()).unwrap();
    // Before its first tell an option has drawn nothing: its best reward is -infinity.
    let batch = s.ask().unwrap();
    let text = round_trip(&config, &s, "hireps").to_text().unwrap();
    assert!(text.contains("\"best_reward\": \"-Infinity\""), "{text}");
    s.tell(&batch.iter().map(|x| p.evaluate(x)).collect::<Vec<_>>())
        .unwrap();
    let text = StateFile::new(config, p.bounds().clone(), s)
        .to_text()
        .unwrap();
    let mut tree: Value = serde_json::from_str(&text).unwrap();
    let extra = &mut tree["session"]["trace"][0]["extra"];
    extra[0][1] = json!("NaN");
    extra[1][1] = json!("Infinity");
    let edited = serde_json::to_string_pretty(&tree).unwrap();
    let back = StateFile::from_text(edited.as_bytes(), "edited.json").unwrap();
    let d = &back.session.trace()[0];
    assert!(
        d.extra[0].1.is_nan() && d.extra[1].1 == f64::INFINITY,
        "{d:?}"
    );
    let again = back.to_text().unwrap();
    assert!(again.contains("\"NaN\"") && again.contains("\"Infinity\""));
    assert_eq!(
        serde_json::from_str::<Value>(&again).unwrap(),
        tree,
        "the edited file is written back as it was read"
    );
}

/// The text of a state file of `name` on Himmelblau after `tells` tells and
/// one more ask (a batch pending), as a JSON tree.
fn state_tree(name: &str, tells: usize) -> Value {
    state_tree_and_batch(name, tells).0
}

/// [`state_tree`] in the form of the files written before the pending batch
/// was left out (`asked`): its points in `pending`, with the parts of
/// `dp-reps`'s batch (one exploration, or one sub-policy's samples) and
/// `hireps`'s labels (all option 0), so that their checks are tested.
fn legacy_tree(name: &str, tells: usize) -> Value {
    let (mut tree, batch) = state_tree_and_batch(name, tells);
    let key = name.split(':').next().unwrap();
    let a = &mut tree["session"]["algorithm"][key];
    let n = batch.len();
    assert_eq!(a["asked"], json!(true), "{name}");
    a.as_object_mut().unwrap().remove("asked");
    a["pending"] = match key {
        "dp-reps" if tells == 0 => {
            json!({"points": batch, "parts": [{"explore": {"start": 0, "len": n}}]})
        }
        "dp-reps" => json!({"points": batch, "parts": [
            {"sub_policy": {"index": 0, "start": 0, "len": n}}]}),
        "hireps" => json!({"points": batch, "labels": vec![0; n]}),
        _ => json!(batch),
    };
    tree
}

fn state_tree_and_batch(name: &str, tells: usize) -> (Value, Vec<Vec<f64>>) {
    let p = Himmelblau::new();
    let config = RunConfig {
        algorithm: name.parse().unwrap(),
        ..RunConfig::default()
    };
    let mut s = config.new_session(p.bounds().clone()).unwrap();
    for _ in 0..tells {
        let batch = s.ask().unwrap();
        s.tell(&batch.iter().map(|x| p.evaluate(x)).collect::<Vec<_>>())
            .unwrap();
    }
    let batch = s.ask().unwrap();
    let text = StateFile::new(config, p.bounds().clone(), s)
        .to_text()
        .unwrap();
    (serde_json::from_str(&text).unwrap(), batch)
}

/// The error of reading `bytes` as the state file `origin`; it must name the
/// file and contain `needle`.
fn refused(bytes: &[u8], origin: &str, needle: &str) {
    let e = StateFile::from_text(bytes, origin)
        .map(|_| ())
        .expect_err(&format!("{origin} was read"));
    let msg = e.to_string();
    assert!(
        msg.contains(origin),
        "{origin}: the error does not name the file: {msg}"
    );
    assert!(msg.contains(needle), "{origin}: {msg}");
}

fn edited(tree: &Value, edit: impl FnOnce(&mut Value)) -> Vec<u8> {
    let mut t = tree.clone();
    edit(&mut t);
    serde_json::to_vec_pretty(&t).unwrap()
}

#[test]
fn foreign_files_are_refused_and_named() {
    for (bytes, origin, needle) in [
        (&b""[..], "empty.json", "not valid JSON"),
        (&b"\xff\xfe"[..], "utf16.json", "not UTF-8"),
        (&b"[1, 2]"[..], "array.json", "not a JSON object"),
        (&b"3"[..], "number.json", "not a JSON object"),
        (
            &br#"{"a": 1}"#[..],
            "other.json",
            "not an infimix state file",
        ),
        (
            &br#"{"format": "infimix-state"}"#[..],
            "noversion.json",
            "version",
        ),
    ] {
        refused(bytes, origin, needle);
    }
    let tree = state_tree("reps", 1);
    refused(
        &edited(&tree, |t| t["version"] = json!(99)),
        "v99.json",
        "version 99",
    );
    let text = serde_json::to_vec_pretty(&tree).unwrap();
    for cut in [1, text.len() / 3, text.len() / 2, text.len() - 2] {
        refused(
            &text[..cut],
            &format!("truncated-{cut}.json"),
            "not valid JSON",
        );
    }
    refused(
        &edited(&tree, |t| t["session"]["evaluations"] = json!(-1)),
        "negative.json",
        "damaged",
    );
}

/// Damage that only the checks of the saved forms can catch (the JSON is
/// well formed and of the right types) is an error, never a panic.
#[test]
fn damaged_files_are_refused_without_panicking() {
    let reps = state_tree("reps", 1);
    let legacy_reps = legacy_tree("reps", 1);
    let dp = legacy_tree("dp-reps", 0);
    let dp2 = state_tree("dp-reps", 3);
    let legacy_dp2 = legacy_tree("dp-reps", 3);
    let hi = state_tree("hireps:3", 1);
    let legacy_hi = legacy_tree("hireps:3", 1);
    // Files of the legacy form are read, and ask the same batch.
    for (tree, name) in [
        (&legacy_reps, "reps"),
        (&dp, "dp-reps"),
        (&legacy_hi, "hireps:3"),
    ] {
        let tells = if name == "dp-reps" { 0 } else { 1 };
        let bytes = serde_json::to_vec(tree).unwrap();
        let mut legacy = StateFile::from_text(&bytes, "legacy.json").unwrap().session;
        assert_eq!(
            legacy.ask().unwrap(),
            state_tree_and_batch(name, tells).1,
            "{name}"
        );
    }
    let thesis = state_tree("dp-reps-thesis", 1);
    let cases: Vec<(Vec<u8>, &str, &str)> = vec![
        // A part of the pending batch pointing outside its points.
        (
            edited(&dp, |t| {
                let parts = &mut t["session"]["algorithm"]["dp-reps"]["pending"]["parts"];
                parts[0]["explore"]["len"] = json!(201);
            }),
            "part-outside.json",
            "outside its points",
        ),
        (
            edited(&dp, |t| {
                let parts = &mut t["session"]["algorithm"]["dp-reps"]["pending"]["parts"];
                parts[0]["explore"]["start"] = json!(usize::MAX);
            }),
            "part-overflow.json",
            "outside its points",
        ),
        // A sub-policy that does not exist.
        (
            edited(&dp, |t| {
                let parts = &mut t["session"]["algorithm"]["dp-reps"]["pending"]["parts"];
                parts[0] = json!({"sub_policy": {"index": 3, "start": 0, "len": 200}});
            }),
            "no-sub-policy.json",
            "does not exist",
        ),
        (
            edited(&legacy_dp2, |t| {
                let a = &mut t["session"]["algorithm"]["dp-reps"];
                a["sub_policies"] = json!([]);
            }),
            "sub-policies-gone.json",
            "does not exist",
        ),
        (
            edited(&legacy_hi, |t| {
                t["session"]["algorithm"]["hireps"]["pending"]["labels"][0] = json!(3);
            }),
            "no-option.json",
            "labels",
        ),
        (
            edited(&thesis, |t| {
                t["session"]["algorithm"]["dp-reps-thesis"]["pending"]["labels"][0] = json!(999);
            }),
            "no-component.json",
            "labels",
        ),
        // A Gaussian factor with a zero on its diagonal.
        (
            edited(&reps, |t| {
                t["session"]["algorithm"]["reps"]["distribution"]["factor"][3] = json!(0.0);
            }),
            "zero-diagonal.json",
            "diagonal",
        ),
        (
            edited(&hi, |t| {
                t["session"]["algorithm"]["hireps"]["options"][1]["distribution"]["factor"][0] =
                    json!(0.0);
            }),
            "zero-diagonal-option.json",
            "diagonal",
        ),
        (
            edited(&thesis, |t| {
                let m = &mut t["session"]["algorithm"]["dp-reps-thesis"]["mixture"];
                m["cholesky"][0][0][0] = json!(0.0);
            }),
            "zero-diagonal-mixture.json",
            "diagonal",
        ),
        // Points of the wrong dimension.
        (
            edited(&legacy_reps, |t| {
                t["session"]["algorithm"]["reps"]["pending"][4] = json!([0.1, 0.2, 0.3]);
            }),
            "3d-point.json",
            "point 4 has 3 values, not 2",
        ),
        (
            edited(&reps, |t| {
                t["session"]["archive"][0]["x"] = json!([0.1]);
            }),
            "1d-archive.json",
            "has 1 values, not 2",
        ),
        (
            edited(&dp2, |t| {
                let a = &mut t["session"]["algorithm"]["dp-reps"];
                a["sub_policies"][0]["best_x"] = json!([0.1, 0.2, 0.3]);
            }),
            "3d-best.json",
            "has 3 values, not 2",
        ),
        (
            edited(&reps, |t| {
                t["session"]["algorithm"]["reps"]["distribution"]["mean"] = json!([0.0]);
            }),
            "1d-mean.json",
            "dimension",
        ),
        (
            edited(&thesis, |t| {
                let m = &mut t["session"]["algorithm"]["dp-reps-thesis"]["mixture"];
                m["means"][0] = json!([0.0, 0.0, 0.0]);
            }),
            "3d-mixture-mean.json",
            "damaged",
        ),
        // An algorithm's own box inverted (the state file's box is fine).
        (
            edited(&dp2, |t| {
                t["session"]["algorithm"]["dp-reps"]["bounds"]["lower"][0] = json!(1e6);
            }),
            "inverted-box.json",
            "bound 0 is empty",
        ),
        (
            edited(&thesis, |t| {
                t["session"]["algorithm"]["dp-reps-thesis"]["bounds"]["upper"][1] = json!(-1e300);
            }),
            "inverted-box-thesis.json",
            "bound 1 is empty",
        ),
        // Counts no run reaches (counting on from them would overflow).
        (
            edited(&reps, |t| {
                t["session"]["algorithm"]["reps"]["evaluations"] = json!(usize::MAX);
            }),
            "evaluations-max.json",
            "the algorithm's evaluations",
        ),
        (
            edited(&hi, |t| {
                t["session"]["algorithm"]["hireps"]["iteration"] = json!(usize::MAX);
            }),
            "iteration-max.json",
            "the algorithm's iterations",
        ),
        (
            edited(&dp2, |t| {
                t["session"]["algorithm"]["dp-reps"]["explorations"] = json!(usize::MAX);
            }),
            "explorations-max.json",
            "explorations",
        ),
        // More points pending than the algorithm's batch.
        (
            edited(&reps, |t| t["session"]["pending"] = json!(21)),
            "pending.json",
            "pending",
        ),
    ];
    for (bytes, origin, needle) in &cases {
        refused(bytes, origin, needle);
    }
}

/// A pending batch is not written (`asked` marks it): it is a function of
/// the rest of the state, asked again, the same points, when the file is read.
/// A `--dim 100` run's state after its first ask is so a few hundred kB, where
/// the 10 000 points of its exploration batch took 30 MB.
#[test]
fn pending_batches_are_asked_again_not_written() {
    for name in ["dp-reps", "reps", "hireps:3", "ladips:3"] {
        for tells in [0, 1, 3] {
            let (tree, batch) = state_tree_and_batch(name, tells);
            let a = &tree["session"]["algorithm"][name.split(':').next().unwrap()];
            assert!(a.get("pending").is_none(), "{name} {tells}");
            assert_eq!(a["asked"], json!(true), "{name} {tells}");
            let bytes = serde_json::to_vec(&tree).unwrap();
            let mut s = StateFile::from_text(&bytes, "run.json").unwrap().session;
            assert_eq!(s.ask().unwrap(), batch, "{name} {tells}");
        }
    }
    let bounds = infimix::problems::Bounds::cube(100, -5.0, 5.0).unwrap();
    for name in ["dp-reps", "reps"] {
        let config = RunConfig {
            algorithm: name.parse().unwrap(),
            budget: Some(1_000_000),
            ..RunConfig::default()
        };
        let mut s = config.new_session(bounds.clone()).unwrap();
        let batch = s.ask().unwrap();
        let text = StateFile::new(config, bounds.clone(), s).to_text().unwrap();
        assert!(text.len() < 1_000_000, "{name}: {} bytes", text.len());
        let mut back = StateFile::from_text(text.as_bytes(), "run.json")
            .unwrap()
            .session;
        assert_eq!(back.ask().unwrap(), batch, "{name}");
    }
}
