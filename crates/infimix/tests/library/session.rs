//! Tests of the run loop (`search::session`): the budget rule, rewards
//! checked, the same run for any number of threads, a session driven by hand
//! and saved between its steps, the final-batch rule, and observers.

use super::common;

use common::Quadratic;
use infimix::Error;
use infimix::persist::StateFile;
use infimix::problems::himmelblau::Himmelblau;
use infimix::problems::{Bounds, Problem};
use infimix::search::algorithms::dp_reps_thesis::DpRepsThesisParams;
use infimix::search::algorithms::reps::RepsParams;
use infimix::search::ask_tell::{AskTell, StopReason};
use infimix::search::config::RunConfig;
use infimix::search::registry::{Algorithm, AlgorithmParams};
use infimix::search::session::{
    FinalBatch, ProblemEvaluator, RunOptions, RunResult, Session, TellOutcome, Unobserved, run,
    run_observed,
};
use std::ops::ControlFlow;

#[test]
fn the_budget_is_respected_exactly() {
    let problem = Quadratic::new(2);
    for (budget, final_batch) in [
        (95, FinalBatch::Truncate),
        (95, FinalBatch::Skip),
        (100, FinalBatch::Truncate),
        (7, FinalBatch::Truncate),
    ] {
        problem.reset_calls();
        let mut algo = RepsParams::default()
            .build(problem.bounds().clone(), 0)
            .unwrap();
        let opts = RunOptions {
            max_evaluations: Some(budget),
            final_batch,
            ..RunOptions::default()
        };
        let res = run(&mut algo, &problem, &opts).unwrap();
        let calls = problem.calls();
        assert_eq!(res.evaluations, calls);
        let full = budget / 20 * 20;
        assert_eq!(res.iterations, budget / 20);
        assert_eq!(algo.evaluations(), full);
        assert_eq!(
            calls,
            match final_batch {
                FinalBatch::Truncate => budget,
                FinalBatch::Skip => full,
            },
            "budget {budget}"
        );
        assert!(res.stop_reasons.contains(&StopReason::Budget));
        assert!(res.archive.len() <= 10 && !res.archive.is_empty());
        for w in res.archive.windows(2) {
            assert!(w[0].reward >= w[1].reward);
        }
    }
    // A budget of 0 evaluates nothing: it is refused before the run starts.
    problem.reset_calls();
    let mut algo = RepsParams::default()
        .build(problem.bounds().clone(), 0)
        .unwrap();
    let e = run(&mut algo, &problem, &RunOptions::budget(0)).unwrap_err();
    assert!(e.to_string().contains("max_evaluations"), "{e}");
    assert_eq!(problem.calls(), 0);
    // Iteration limit and target.
    let mut algo = RepsParams::default()
        .build(problem.bounds().clone(), 0)
        .unwrap();
    let opts = RunOptions {
        max_iterations: Some(3),
        ..RunOptions::default()
    };
    let res = run(&mut algo, &problem, &opts).unwrap();
    assert_eq!((res.iterations, res.evaluations), (3, 60));
    assert_eq!(res.stop_reasons, vec![StopReason::MaxIterations]);
    let mut algo = RepsParams::default()
        .build(problem.bounds().clone(), 0)
        .unwrap();
    let opts = RunOptions {
        max_iterations: Some(1000),
        target: Some(-1e-3),
        ..RunOptions::default()
    };
    let res = run(&mut algo, &problem, &opts).unwrap();
    assert!(res.stop_reasons.contains(&StopReason::TargetReached));
    assert!(res.best().unwrap().reward >= -1e-3);
    assert!(res.trace.last().unwrap().best_reward >= -1e-3);
    // No limit at all is an error.
    let mut algo = RepsParams::default()
        .build(problem.bounds().clone(), 0)
        .unwrap();
    assert!(run(&mut algo, &problem, &RunOptions::default()).is_err());
}

struct Nasty;
impl Problem for Nasty {
    fn name(&self) -> String {
        "nasty".into()
    }
    fn dim(&self) -> usize {
        1
    }
    fn bounds(&self) -> &Bounds {
        static B: std::sync::OnceLock<Bounds> = std::sync::OnceLock::new();
        B.get_or_init(|| Bounds::cube(1, -1.0, 1.0).unwrap())
    }
    fn evaluate(&self, x: &[f64]) -> f64 {
        if x[0] > 0.5 { f64::NAN } else { x[0] }
    }
}

#[test]
fn non_finite_rewards_are_reported() {
    let mut algo = RepsParams::default()
        .build(Nasty.bounds().clone(), 0)
        .unwrap();
    let opts = RunOptions {
        max_iterations: Some(10),
        ..RunOptions::default()
    };
    let msg = run(&mut algo, &Nasty, &opts).unwrap_err().to_string();
    assert!(
        msg.contains("NaN") && msg.contains("sample") && msg.contains("x = ["),
        "{msg}"
    );
    let wrong_dim = RepsParams::default().build(Bounds::cube(2, 0.0, 1.0).unwrap(), 0);
    assert!(run(&mut wrong_dim.unwrap(), &Nasty, &opts).is_err());
}

#[test]
fn same_result_with_one_and_two_threads() {
    let problem = Quadratic::new(3);
    let opts = RunOptions::budget(3000);
    let go = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut algo = RepsParams::default()
                .build(problem.bounds().clone(), 9)
                .unwrap();
            run(&mut algo, &problem, &opts).unwrap()
        })
    };
    let a = go(1);
    let b = go(2);
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
    // Evaluated serially, by a session of its own.
    let algo = RepsParams::default()
        .build(problem.bounds().clone(), 9)
        .unwrap();
    let mut s = Session::new(algo, opts).unwrap();
    s.run(&mut ProblemEvaluator::serial(&problem), &mut Unobserved)
        .unwrap();
    let c = s.result(&problem.name());
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&c).unwrap()
    );
}

fn options(budget: usize, stop_on_algorithm: bool) -> RunOptions {
    RunOptions {
        max_evaluations: Some(budget),
        stop_on_algorithm,
        ..RunOptions::default()
    }
}

/// The session saved as a state file and read back, checked to be the same
/// (and to write the same text again).
fn saved_and_restored(s: &Session, config: &RunConfig, bounds: &Bounds) -> Session {
    let text = StateFile::new(config.clone(), bounds.clone(), s.clone())
        .to_text()
        .unwrap();
    let back = StateFile::from_text(text.as_bytes(), "session.json").unwrap();
    assert_eq!(back.session, *s, "the session read back is the one saved");
    assert_eq!(back.to_text().unwrap(), text);
    back.session
}

/// Drives a session of `name` from fresh by hand, saving it as a state file
/// and reading it back after every ask and every tell.
fn via_session(name: &str, seed: u64, opts: &RunOptions) -> RunResult {
    let p = Himmelblau::new();
    let bounds = p.bounds().clone();
    let config = RunConfig {
        seed,
        budget: opts.max_evaluations,
        algorithm: name.parse().unwrap(),
        ..RunConfig::default()
    };
    let algo = Algorithm::by_name(name, bounds.clone(), seed).unwrap();
    let mut s = Session::new(algo, opts.clone()).unwrap();
    loop {
        let batch = s.ask().unwrap();
        s = saved_and_restored(&s, &config, &bounds);
        assert_eq!(s.ask().unwrap(), batch, "asking again gives the same batch");
        if batch.is_empty() {
            break;
        }
        let r: Vec<f64> = batch.iter().map(|x| p.evaluate(x)).collect();
        s.tell(&r).unwrap();
        s = saved_and_restored(&s, &config, &bounds);
    }
    s.result(&p.name())
}

#[test]
fn a_session_driven_by_hand_and_saved_between_steps_matches_run() {
    let p = Himmelblau::new();
    for (name, budget, stop) in [
        ("reps", 1_030, true),
        ("reps", 5_000, true),
        ("dp-reps", 2_345, false),
        ("dp-reps", 50_000, true),
    ] {
        let opts = options(budget, stop);
        let mut algo = Algorithm::by_name(name, p.bounds().clone(), 3).unwrap();
        let expected = run(&mut algo, &p, &opts).unwrap();
        let got = via_session(name, 3, &opts);
        assert_eq!(got, expected, "{name}, budget {budget}");
    }
}

#[test]
fn final_batch_skip_stops_before_it() {
    let p = Himmelblau::new();
    for stop in [true, false] {
        let opts = RunOptions {
            final_batch: FinalBatch::Skip,
            ..options(1_030, stop)
        };
        let mut algo = Algorithm::by_name("reps", p.bounds().clone(), 1).unwrap();
        let expected = run(&mut algo, &p, &opts).unwrap();
        if !stop {
            // 51 batches of 20 fit; the 52nd is not handed out.
            assert_eq!((expected.evaluations, expected.iterations), (1_020, 51));
            assert_eq!(expected.stop_reasons, vec![StopReason::Budget]);
        }
        assert_eq!(via_session("reps", 1, &opts), expected);
    }
    let opts = RunOptions {
        max_iterations: Some(4),
        target: Some(-1e-3),
        ..options(100_000, true)
    };
    let mut algo = Algorithm::by_name("reps", p.bounds().clone(), 1).unwrap();
    let expected = run(&mut algo, &p, &opts).unwrap();
    assert_eq!(via_session("reps", 1, &opts), expected);
}

#[test]
fn bad_tells_leave_the_session_unchanged() {
    let p = Himmelblau::new();
    let algo = Algorithm::by_name("dp-reps", p.bounds().clone(), 0).unwrap();
    let mut s = Session::new(algo, options(10_000, true)).unwrap();
    let e = s.tell(&[1.0]).unwrap_err().to_string();
    assert!(e.contains("ask"), "{e}");
    let batch = s.ask().unwrap();
    let before = s.clone();
    let mut r: Vec<f64> = batch.iter().map(|x| p.evaluate(x)).collect();
    assert!(s.tell(&r[1..]).is_err());
    r[5] = f64::NAN;
    let e = s.tell(&r).unwrap_err().to_string();
    assert!(e.contains("sample 5"), "{e}");
    assert_eq!(s, before);
}

/// An observer that breaks the run stops it with `StopReason::Requested`,
/// after the tell it saw.
#[test]
fn an_observer_that_stops_the_run_gives_requested() {
    let p = Himmelblau::new();
    let mut algo = Algorithm::by_name("reps", p.bounds().clone(), 2).unwrap();
    let mut seen = Vec::new();
    let res = run_observed(
        &mut algo,
        &p,
        &RunOptions::budget(10_000),
        &mut |s: &Session<&mut dyn AskTell>, step: &TellOutcome| {
            assert!(matches!(step, TellOutcome::Iteration(_)));
            seen.push(s.iterations());
            Ok(if s.iterations() == 3 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            })
        },
    )
    .unwrap();
    assert_eq!(seen, vec![1, 2, 3]);
    assert_eq!(res.stop_reasons, vec![StopReason::Requested]);
    assert_eq!((res.iterations, res.evaluations), (3, 60));
    assert_eq!(algo.iteration(), 3);
}

/// An observer's error ends the run with that error and leaves the session
/// as it was after the tell: it continues to the run's own end.
#[test]
fn an_observer_that_fails_ends_the_run_with_its_error() {
    let p = Himmelblau::new();
    let opts = RunOptions::budget(2_000);
    let mut algo = Algorithm::by_name("reps", p.bounds().clone(), 2).unwrap();
    let expected = run(&mut algo, &p, &opts).unwrap();
    let algo = Algorithm::by_name("reps", p.bounds().clone(), 2).unwrap();
    let mut s = Session::new(algo, opts).unwrap();
    let e = s
        .run(
            &mut ProblemEvaluator::serial(&p),
            &mut |s: &Session, _: &TellOutcome| {
                if s.iterations() == 2 {
                    Err(Error::input("the checkpoint disk is full"))
                } else {
                    Ok(ControlFlow::Continue(()))
                }
            },
        )
        .unwrap_err();
    assert!(e.to_string().contains("the checkpoint disk is full"), "{e}");
    assert_eq!((s.iterations(), s.evaluations()), (2, 40));
    assert!(!s.is_finished() && s.pending().is_none());
    s.run(&mut ProblemEvaluator::serial(&p), &mut Unobserved)
        .unwrap();
    assert_eq!(s.result(&p.name()), expected);
}

/// A `dp-reps-thesis` session stepped `iterations` times (all of them if None).
fn drive(s: &mut Session, iterations: Option<usize>) {
    let p = Himmelblau::new();
    let mut done = 0;
    while iterations.is_none_or(|k| done < k) {
        let batch = s.ask().unwrap();
        if batch.is_empty() {
            break;
        }
        let r: Vec<f64> = batch.iter().map(|x| p.evaluate(x)).collect();
        s.tell(&r).unwrap();
        done += 1;
    }
}

/// The state after k iterations, saved as a state file and read back,
/// continues bit for bit as the run that was never saved: the thesis's fitted
/// mixture comes back with the same Cholesky factors.
#[test]
fn a_thesis_run_saved_and_restored_continues_bit_for_bit() {
    let p = Himmelblau::new();
    let bounds = p.bounds().clone();
    let params = AlgorithmParams::DpRepsThesis(DpRepsThesisParams {
        samples: 60,
        sweeps: 8,
        iterations: 7,
        ..Default::default()
    });
    let config = RunConfig {
        seed: 3,
        budget: Some(100_000),
        algorithm: params.clone(),
        ..RunConfig::default()
    };
    let session = || {
        let algo = params.build(bounds.clone(), 3).unwrap();
        Session::new(algo, RunOptions::budget(100_000)).unwrap()
    };
    let mut reference = session();
    drive(&mut reference, None);
    for k in [1, 3] {
        let mut s = session();
        drive(&mut s, Some(k));
        let mut restored = saved_and_restored(&s, &config, &bounds);
        drive(&mut restored, None);
        assert_eq!(restored, reference, "resumed after {k} iterations");
        assert_eq!(
            restored.result("himmelblau"),
            reference.result("himmelblau")
        );
    }
    assert!(!reference.result("himmelblau").solutions.is_empty());
}
