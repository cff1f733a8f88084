//! State files (`persist`): every state of every algorithm round-trips,
//! foreign and damaged files are refused with a message naming the file, and
//! the committed version-1 files continue as the release that wrote them did.

use infimix::persist::StateFile;
use serde::Deserialize;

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
        let mut state =
            StateFile::from_text(&bytes, name).unwrap_or_else(|e| panic!("{name}: {e}"));
        let s = &mut state.session;
        for (step, batch) in expected.batches.iter().enumerate() {
            let asked = s.ask().unwrap();
            assert!(
                bits(&asked) == bits(batch),
                "{name}: batch {step} differs: {} points, first {:?}; recorded {} points, first {:?}",
                asked.len(),
                asked.first(),
                batch.len(),
                batch.first()
            );
            let rewards: Vec<f64> = asked.iter().map(|x| himmelblau_reward(x)).collect();
            s.tell(&rewards).unwrap();
        }
        let want = &expected.status;
        use infimix::search::ask_tell::AskTell;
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
    }
}
