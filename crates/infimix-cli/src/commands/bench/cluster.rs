//! `infimix bench cluster`: time a Dirichlet-process mixture fit on synthetic
//! data generated as in the DPMMSubClusters replication protocol (Dinari et al.
//! 2019): K cluster means drawn from N(0, 100 I), covariances from IW(d + 2, I),
//! equal cluster sizes. Prints one JSON line.

use crate::commands::Context;
use anyhow::{Result, bail};
use clap::{Parser, ValueEnum};
use infimix::dist::mvnormal::MvNormal;
use infimix::dist::wishart::InverseWishart;
use infimix::dpmm::gibbs::{GibbsParams, GibbsSampler, Init, SplitMergeParams};
use infimix::dpmm::vi::{ViParams, ViState};
use infimix::metrics::clustering::nmi;
use infimix::niw::NiwHyperprior;
use infimix_experiments::args::Moves;
use nalgebra::DMatrix;
use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Serialize;

/// The fitting method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// Collapsed Gibbs sampling with split-merge moves.
    Gibbs,
    /// Truncated variational inference.
    Vi,
}

/// How the Gibbs sampler starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Start {
    /// Burn in on a random subsample of 2000 points (20 sweeps), then seat the
    /// others sequentially (`Init::Subsample`, the default of `infimix cluster`).
    Subsample,
    /// One sequential pass over all points (`Init::Sequential`).
    Sequential,
}

/// Arguments of `infimix bench cluster`.
#[derive(Debug, Parser)]
#[command(
    long_about = "Time a Dirichlet-process mixture fit on synthetic data (DPMMSubClusters \
protocol: K means from N(0, 100 I), covariances from IW(d + 2, I), N / K points each). Data \
generation is not timed. Prints one JSON line: {\"seconds\", \"seconds_per_sweep\", \"nmi\", \
\"clusters\", ...} (for VI, a sweep is one iteration). Gibbs starts from a burn-in on 2000 random \
points (--init subsample) unless --init sequential.\n\nExample:\n  infimix bench cluster --n 10000 --d 2 --k 10"
)]
pub struct Args {
    /// Number of points N.
    #[arg(long, default_value_t = 10_000)]
    pub n: usize,
    /// Dimension d.
    #[arg(long, default_value_t = 2)]
    pub d: usize,
    /// Number of true clusters K.
    #[arg(long, default_value_t = 10)]
    pub k: usize,
    /// Gibbs (default) or VI.
    #[arg(long, value_enum, default_value_t = Method::Gibbs)]
    pub method: Method,
    /// Gibbs sweeps (or VI iterations).
    #[arg(long, default_value_t = 100)]
    pub sweeps: usize,
    /// Seed of the data and the fit.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Turn split-merge moves off (Gibbs).
    #[arg(long)]
    pub no_split_merge: bool,
    /// Which split-merge moves (Gibbs): `plain` or `targeted`, as for `infimix
    /// cluster --moves`.
    #[arg(long, value_enum, default_value_t = Moves::Plain, conflicts_with = "no_split_merge")]
    pub moves: Moves,
    /// Also write the generated data to this CSV file (no header; one point per
    /// row, d coordinates in 17 significant digits then the true label), so that
    /// another library can be timed on exactly the same points.
    #[arg(long, value_name = "FILE")]
    pub save_data: Option<std::path::PathBuf>,
    /// Split-merge proposals per sweep (Gibbs; default: the sampler's default).
    #[arg(long, value_name = "P")]
    pub proposals: Option<usize>,
    /// How the Gibbs sampler starts: `subsample` (the default) burns in on 2000
    /// random points for 20 sweeps, then seats the others one by one; `sequential`
    /// seats all points one by one. Both are timed.
    #[arg(long, value_enum, default_value_t = Start::Subsample)]
    pub init: Start,
    /// Worker threads for VI (default: all cores); the result does not depend on
    /// it. Gibbs sampling is sequential.
    #[arg(long)]
    pub threads: Option<usize>,
}

/// The printed result.
#[derive(Debug, Serialize)]
struct Out {
    /// The whole fit: initialisation and every sweep.
    seconds: f64,
    /// The sweeps alone (initialisation excluded), per sweep.
    seconds_per_sweep: f64,
    /// The initialisation (Gibbs: sequential seating; VI: k-means++).
    init_seconds: f64,
    /// NMI of the fitted labels (Gibbs: the sampled labels of the last state).
    nmi: f64,
    /// Gibbs: NMI of the argmax labels of the last state's mixture.
    #[serde(skip_serializing_if = "Option::is_none")]
    nmi_argmax: Option<f64>,
    clusters: usize,
    n: usize,
    d: usize,
    k: usize,
    method: &'static str,
    sweeps: usize,
    /// Gibbs: how the sampler started ("subsample" or "sequential").
    #[serde(skip_serializing_if = "Option::is_none")]
    init: Option<&'static str>,
}

/// Synthetic data: (points row-major, true labels).
pub fn generate(n: usize, d: usize, k: usize, seed: u64) -> Result<(Vec<f64>, Vec<usize>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(1);
    let iw = InverseWishart::new(d as f64 + 2.0, &DMatrix::identity(d, d))?;
    let mut comps = Vec::with_capacity(k);
    for _ in 0..k {
        let mean: Vec<f64> = (0..d)
            .map(|_| {
                let z: f64 = StandardNormal.sample(&mut rng);
                10.0 * z
            })
            .collect();
        let cov = iw.sample(&mut rng);
        comps.push(MvNormal::new(mean, &cov)?);
    }
    let mut data = Vec::with_capacity(n * d);
    let mut labels = Vec::with_capacity(n);
    for i in 0..n {
        let c = i % k;
        data.extend(comps[c].sample(&mut rng));
        labels.push(c);
    }
    Ok((data, labels))
}

/// Writes the points and their true labels as CSV rows `x_1,...,x_d,label`.
fn save_data(path: &std::path::Path, data: &[f64], truth: &[usize], d: usize) -> Result<()> {
    use std::fmt::Write as _;
    let mut out = String::with_capacity(truth.len() * (d * 24 + 4));
    for (x, label) in data.chunks(d).zip(truth) {
        for v in x {
            let _ = write!(out, "{v:.17e},");
        }
        let _ = writeln!(out, "{label}");
    }
    std::fs::write(path, out)
        .map_err(|e| anyhow::anyhow!("cannot write --save-data {}: {e}", path.display()))
}

pub fn run(_ctx: &Context, args: Args) -> Result<()> {
    if args.n == 0 || args.d == 0 || args.k == 0 || args.sweeps == 0 {
        bail!("--n, --d, --k and --sweeps must be at least 1");
    }
    if args.k > args.n {
        bail!(
            "--k = {} clusters need at least as many points (--n = {})",
            args.k,
            args.n
        );
    }
    let (data, truth) = generate(args.n, args.d, args.k, args.seed)?;
    if let Some(path) = &args.save_data {
        save_data(path, &data, &truth, args.d)?;
    }
    // The prior of `infimix cluster`: learned.
    let prior = NiwHyperprior::from_data(&data, args.d, None)?;
    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    rng.set_stream(2);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()?;
    let start = std::time::Instant::now();
    let mut done = args.sweeps;
    let mut init_seconds = 0.0;
    let mut mixture = None;
    let (labels, clusters) = pool.install(|| -> Result<(Vec<usize>, usize)> {
        Ok(match args.method {
            Method::Gibbs => {
                let mut params = GibbsParams::default();
                if args.moves == Moves::Targeted {
                    params.split_merge = SplitMergeParams::targeted();
                }
                if args.no_split_merge {
                    params.split_merge.enabled = false;
                }
                if let Some(p) = args.proposals {
                    params.split_merge.proposals_per_sweep = p;
                }
                let init = match args.init {
                    Start::Subsample => Init::default(),
                    Start::Sequential => Init::Sequential,
                };
                let mut s = GibbsSampler::new(prior, &data, None, params, &init, &mut rng)?;
                init_seconds = start.elapsed().as_secs_f64();
                for _ in 0..args.sweeps {
                    s.sweep(&mut rng)?;
                }
                // The fitted mixture of the last state, for the argmax labels below
                // (not timed: the state is the fit).
                mixture = Some((s.mixture()?, start.elapsed()));
                (s.labels(), s.clusters())
            }
            Method::Vi => {
                let params = ViParams {
                    truncation: (5 * args.k).max(2),
                    max_iter: args.sweeps,
                    ..ViParams::default()
                };
                let s = ViState::new(prior, &data, None, &params, &mut rng)?;
                init_seconds = start.elapsed().as_secs_f64();
                // The library's fit: coordinate ascent with merge rounds
                // (`infimix::dpmm::vi::fit_vi`); accepted merges count as iterations.
                let fit = s.fit()?;
                done = fit.n_iter;
                let k = fit.mixture.n_components();
                (fit.labels, k)
            }
        })
    })?;
    let seconds = match &mixture {
        Some((_, t)) => t.as_secs_f64(),
        None => start.elapsed().as_secs_f64(),
    };
    // Gibbs: also the NMI of the argmax labels of the last state's mixture (each
    // point to its most probable component, as scikit-learn's `predict` labels);
    // `nmi` is that of the sampled labels themselves.
    let nmi_argmax = match &mixture {
        Some((m, _)) => {
            let am: Vec<usize> = data.chunks(args.d).map(|x| m.predict(x)).collect();
            Some(nmi(&am, &truth)?)
        }
        None => None,
    };
    let out = Out {
        seconds,
        seconds_per_sweep: (seconds - init_seconds) / done as f64,
        init_seconds,
        nmi: nmi(&labels, &truth)?,
        nmi_argmax,
        clusters,
        n: args.n,
        d: args.d,
        k: args.k,
        method: match args.method {
            Method::Gibbs => "gibbs",
            Method::Vi => "vi",
        },
        sweeps: done,
        init: match (args.method, args.init) {
            (Method::Vi, _) => None,
            (Method::Gibbs, Start::Subsample) => Some("subsample"),
            (Method::Gibbs, Start::Sequential) => Some("sequential"),
        },
    };
    println!("{}", serde_json::to_string(&out)?);
    Ok(())
}
