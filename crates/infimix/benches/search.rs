//! Speed of the policy-search hot paths (issue 7): solving the REPS dual for a
//! batch of rewards, and one `dp-reps` iteration (ask, evaluate, tell) on CEC 2013
//! problem 4 (Himmelblau), whose objective costs nanoseconds, so the iteration
//! time is dp-reps's own overhead.
//!
//! Run with `cargo bench -p infimix --bench search`; see docs/performance.md.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use infimix::problems::Problem;
use infimix::problems::cec2013::Cec2013;
use infimix::search::ask_tell::AskTell;
use infimix::search::registry::Algorithm;
use infimix::search::reps::solve_reps;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use std::hint::black_box;
use std::time::Duration;

fn bench_reps_dual(c: &mut Criterion) {
    let mut group = c.benchmark_group("reps dual (epsilon = 0.5)");
    group
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500));
    for n in [100, 1_000, 10_000] {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let rewards: Vec<f64> = (0..n)
            .map(|_| -10.0 * rng.random::<f64>().powi(2))
            .collect();
        group.bench_with_input(BenchmarkId::new("n", n), &n, |b, _| {
            b.iter(|| black_box(solve_reps(black_box(&rewards), 0.5).unwrap()))
        });
    }
    group.finish();
}

fn bench_dp_reps(c: &mut Criterion) {
    let problem = Cec2013::new(4, None).unwrap();
    let mut group = c.benchmark_group("dp-reps iteration, CEC 2013 problem 4");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_millis(500));
    let mut algo = Algorithm::by_name("dp-reps", problem.bounds().clone(), 1).unwrap();
    // Past the first iterations, so that the mixture has found its components.
    let step = |algo: &mut Algorithm| {
        let xs = algo.ask().unwrap();
        let r: Vec<f64> = xs.iter().map(|x| problem.evaluate(x)).collect();
        if xs.is_empty() {
            return 0;
        }
        algo.tell(&r).unwrap();
        xs.len()
    };
    for _ in 0..10 {
        step(&mut algo);
    }
    let batch = step(&mut algo);
    group.bench_function(format!("ask + evaluate + tell (batch of {batch})"), |b| {
        b.iter(|| black_box(step(&mut algo)))
    });
    group.finish();
}

criterion_group!(benches, bench_reps_dual, bench_dp_reps);
criterion_main!(benches);
