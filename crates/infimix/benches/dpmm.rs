//! Speed of the hot paths of the DP-mixture fits (issue 7): the NIW posterior
//! predictive, one collapsed Gibbs sweep with the default split-merge proposals
//! (n = 1e3, 1e4, 1e5; d = 2, 8; K = 10), one variational iteration (T = 50).
//!
//! Run with `cargo bench -p infimix --bench dpmm`; how to read the output is in
//! docs/performance.md. Sample sizes and measurement times are kept small so that
//! `cargo bench` finishes in a few minutes on two cores.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use infimix::dpmm::gibbs::{GibbsParams, GibbsSampler, Init};
use infimix::dpmm::mixture::Mixture;
use infimix::dpmm::vi::{ViParams, ViState};
use infimix::niw::{ClusterCache, NiwPrior};
use nalgebra::DMatrix;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use std::hint::black_box;
use std::time::Duration;

/// n points in d dimensions from K = 10 unit-covariance Gaussians whose means are
/// 8 apart along a zig-zag (well separated, every cluster near two others).
fn data(n: usize, d: usize) -> Vec<f64> {
    let means: Vec<Vec<f64>> = (0..10)
        .map(|c| {
            (0..d)
                .map(|j| match j {
                    0 => 8.0 * (c % 4) as f64,
                    1 => 8.0 * (c / 4) as f64,
                    _ => 4.0 * ((c + j) % 2) as f64,
                })
                .collect()
        })
        .collect();
    let mix = Mixture::new(vec![1.0; 10], means, vec![DMatrix::identity(d, d); 10]).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(2026);
    (0..n).flat_map(|_| mix.sample(&mut rng).1).collect()
}

fn bench_predictive(c: &mut Criterion) {
    let mut group = c.benchmark_group("niw predictive log density");
    group
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(500));
    for d in [2, 5, 20] {
        let x = data(200, d);
        let prior = NiwPrior::from_data(&x, d, None).unwrap();
        let mut cache = ClusterCache::empty(&prior);
        let (mut diff, mut work) = (vec![0.0; d], vec![0.0; d]);
        for p in x.chunks(d).take(100) {
            cache.add(p, 1.0, &mut diff, &mut work);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let y: Vec<f64> = (0..d).map(|_| rng.random::<f64>()).collect();
        group.bench_with_input(BenchmarkId::new("d", d), &d, |b, _| {
            b.iter(|| black_box(cache.log_predictive(black_box(&y), &mut diff, &mut work)))
        });
    }
    group.finish();
}

fn bench_gibbs(c: &mut Criterion) {
    let mut group = c.benchmark_group("gibbs sweep (collapsed, split-merge, K=10)");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_millis(500));
    for d in [2, 8] {
        for n in [1_000, 10_000, 100_000] {
            let x = data(n, d);
            let prior = NiwPrior::from_data(&x, d, None).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            let mut gibbs = GibbsSampler::new(
                prior,
                &x,
                None,
                GibbsParams::default(),
                &Init::Sequential,
                &mut rng,
            )
            .unwrap();
            // Burn in, then time single sweeps of the chain.
            for _ in 0..5 {
                gibbs.sweep(&mut rng).unwrap();
            }
            group.bench_function(BenchmarkId::new(format!("d={d}"), n), |b| {
                b.iter(|| black_box(gibbs.sweep(&mut rng).unwrap()))
            });
        }
    }
    group.finish();
}

fn bench_vi(c: &mut Criterion) {
    let mut group = c.benchmark_group("vi iteration (T=50)");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_millis(500));
    for n in [10_000, 100_000] {
        let x = data(n, 2);
        let prior = NiwPrior::from_data(&x, 2, None).unwrap();
        let params = ViParams {
            truncation: 50,
            ..ViParams::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut vi = ViState::new(prior, &x, None, &params, &mut rng).unwrap();
        for _ in 0..5 {
            vi.step().unwrap();
        }
        group.bench_function(BenchmarkId::new("d=2", n), |b| {
            b.iter(|| black_box(vi.step().unwrap()))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_predictive, bench_gibbs, bench_vi);
criterion_main!(benches);
