//! `infimix cluster`: fit a Dirichlet-process mixture of Gaussians to the points
//! of a CSV file; write labels, the fitted model and a figure.

use super::Context;
use crate::progress;
use anyhow::{Context as _, Result, bail};
use clap::{Parser, ValueEnum};
use infimix::dpmm::concentration::Concentration;
use infimix::dpmm::gibbs::{Estimate, GibbsFitParams, GibbsParams, Init, fit_gibbs_observed};
use infimix::dpmm::mixture::Mixture;
use infimix::dpmm::vi::{ViParams, fit_vi};
use infimix::dpmm::{relative_weights, repeated_rows_warning, weight_scale_warning};
use infimix::niw::NiwPrior;
use infimix_experiments::args::{PriorKind, SamplerArgs, concentration, parse_gamma};
use infimix_io::csv::{self as io, Points};
use infimix_io::figures as plot;
use infimix_io::write;
use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;
use serde::Serialize;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

/// Arguments of `infimix cluster`.
#[derive(Debug, Parser)]
#[command(
    about = "Cluster the points of a CSV file with a Dirichlet-process mixture of Gaussians",
    long_about = "Cluster the points of a CSV file with a Dirichlet-process mixture of Gaussians \
(Normal-inverse-Wishart base measure). The number of clusters is inferred.\n\n\
The defaults work on data of any scale, and in any dimension the prior's cluster scale and \
shape are learned from the data (--prior learned), the concentration alpha under a \
Gamma(1, 1) prior, and Gibbs starts from a burn-in on 2000 random points. Weights are \
multiplicities; relative weights need --relative-weights. A column recorded on a lattice \
(integers such as grey levels or counts, fixed decimals, with repeated values) is fitted as \
the continuous values it rounds: uniform noise within one lattice step is added once, drawn \
from --seed, so that ties do not become clusters. Rows that repeat exactly (5% of the rows or \
more, outside lattice columns) get a warning: each repeat is another observation at one place, \
and clusters of repeats have no spread.\n\n\
Example:\n  infimix cluster --input data.csv --labels labels.csv --model model.json --plot clusters.png"
)]
pub struct Args {
    /// The points: a CSV file with one point per row and one numeric column per
    /// coordinate. A first line with no numeric fields is read as a header; blank lines
    /// and lines starting with '#' are skipped.
    #[arg(long, short, value_name = "FILE")]
    pub input: PathBuf,

    /// Where to write the labels: one integer per line, in input order; clusters are
    /// numbered 0, 1, ... by decreasing weight. Each point gets its most probable
    /// cluster of the fitted model (Gibbs: of the chosen state's mixture; VI: its
    /// largest responsibility).
    #[arg(long, short, value_name = "FILE")]
    pub labels: PathBuf,

    /// The inference method: collapsed Gibbs sampling with split-merge moves, or
    /// (truncated) variational inference.
    #[arg(long, value_enum, default_value_t = Method::Gibbs)]
    pub method: Method,

    /// Fix the concentration alpha of the Dirichlet process (> 0). Larger values
    /// favour more clusters. Without it alpha is learned (see --alpha-prior).
    #[arg(long, value_name = "A", conflicts_with = "alpha_prior")]
    pub alpha: Option<f64>,

    /// Learn alpha under a Gamma(shape a, rate b) prior, resampled every sweep
    /// (Escobar and West 1995), starting from its prior mean a / b. [default: 1,1]
    #[arg(long, value_name = "A,B", value_parser = parse_gamma)]
    pub alpha_prior: Option<(f64, f64)>,

    /// Number of Gibbs sweeps (each reseats every point once and makes split-merge
    /// proposals). (Gibbs only; VI uses --max-iter.)
    #[arg(long, value_name = "N", default_value_t = 100)]
    pub sweeps: usize,

    /// Stop the Gibbs chain after the sweep during which S seconds have passed
    /// since the fit began (its start included), even if fewer than --sweeps have
    /// run. The chain is the same for a seed, but where it stops depends on the
    /// machine: the summary and the model file say how many sweeps ran, and
    /// --sweeps with that number (and no --max-seconds) gives the same fit again.
    /// (Gibbs only; VI stops when it converges, see --tol, or at --max-iter.)
    #[arg(long, value_name = "S")]
    pub max_seconds: Option<f64>,

    /// Seed of the random-number generator (ChaCha8); the same seed and inputs give
    /// the same outputs.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,

    /// Per-point weights (multiplicities): a file with one non-negative number per
    /// line, one line per input point, optional header. Weight 2 counts like a
    /// duplicated point; weight 0 ignores the point in the fit (it is still labelled).
    #[arg(long, value_name = "FILE")]
    pub weights: Option<PathBuf>,

    /// Read --weights as relative weights: rescaled to sum to the number of points
    /// with positive weight (only their ratios count). Without it, weights that sum
    /// to less than half the number of points get a warning.
    #[arg(long, requires = "weights")]
    pub relative_weights: bool,

    /// Where to write the fitted model as JSON: the components (weight, mean,
    /// covariance) and the settings of the run.
    #[arg(long, short, value_name = "FILE")]
    pub model: Option<PathBuf>,

    /// Where to draw the points coloured by cluster, with each component's 2-sigma
    /// ellipse (.png or .svg). For d > 2 the first two coordinates are drawn.
    #[arg(long, short, value_name = "FILE")]
    pub plot: Option<PathBuf>,

    /// The Normal-inverse-Wishart prior. `learned` (the default): the prior's
    /// scale is learned from the data, so that it is right in any dimension and on
    /// any scale: Psi_0 = c g diag(data variance) and nu_0 = d + 1 + g, with the
    /// cluster scale c, the shape tie g and the mean precision kappa_0 resampled
    /// every sweep under a log-uniform hyperprior (Gibbs) or set to their most
    /// likely values every iteration (VI); the model file gives the values reached.
    /// `data`: the fixed prior NIW(data mean, 0.01, diag(data variance) / 16, d + 2)
    /// (a cluster's spread a quarter of the data's; right in 2 dimensions, too small
    /// in 10 or more). `thesis`: NIW(0, 4.5, I, d + 1) as in the thesis (section
    /// 5.3), which assumes data of unit scale near the origin.
    #[arg(long, value_enum, default_value_t = PriorKind::Learned)]
    pub prior: PriorKind,

    /// Which state of the Gibbs chain to report: the visited state of highest joint
    /// density (a MAP partition) or the last one. (Gibbs only.)
    #[arg(long, value_enum, default_value_t = EstimateArg::MaxJoint)]
    pub estimate: EstimateArg,

    #[command(flatten)]
    pub sampler: SamplerArgs,

    /// Variational inference: the truncation level T, the most components the fit
    /// can use (keep it well above the number of clusters you expect). (VI only.)
    #[arg(long, value_name = "T", default_value_t = 20)]
    pub truncation: usize,

    /// Variational inference: the maximum number of iterations. (VI only.)
    #[arg(long, value_name = "N", default_value_t = 200)]
    pub max_iter: usize,

    /// Variational inference: stop when the ELBO's relative change is at most this
    /// (and no merge move helps). (VI only.)
    #[arg(long, value_name = "TOL", default_value_t = 1e-6)]
    pub tol: f64,

    /// Variational inference: fit from this many starts (k-means++ seedings drawn
    /// one after the other) and keep the one of highest ELBO; the first is the
    /// fit of --n-init 1. (VI only.)
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub n_init: usize,
}

/// Inference method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Collapsed Gibbs sampling with split-merge moves.
    Gibbs,
    /// Truncated variational inference (Blei and Jordan 2006).
    Vi,
}

/// Which state of the chain.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EstimateArg {
    /// The visited state of highest joint density.
    MaxJoint,
    /// The last state.
    Last,
}

impl From<EstimateArg> for Estimate {
    fn from(e: EstimateArg) -> Self {
        match e {
            EstimateArg::MaxJoint => Estimate::MaxJoint,
            EstimateArg::Last => Estimate::Last,
        }
    }
}

/// The prior as written in model files (Psi_0 as rows): the fitted state's
/// prior, and for a learned prior the hyperparameters it was reached at.
#[derive(Debug, Serialize)]
pub struct PriorInfo {
    pub kind: &'static str,
    pub mu_0: Vec<f64>,
    pub kappa_0: f64,
    pub psi_0: Vec<Vec<f64>>,
    pub nu_0: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hyperparameters: Option<Hyperparameters>,
}

/// The learned hyperparameters: E[Sigma] = c diag(data variance), nu_0 = d + 1 + g.
#[derive(Debug, Serialize)]
pub struct Hyperparameters {
    pub c: f64,
    pub g: f64,
    pub kappa_0: f64,
}

impl PriorInfo {
    pub fn new(kind: PriorKind, p: &NiwPrior, hyper: Option<(f64, f64, f64)>) -> Self {
        let d = p.dim();
        PriorInfo {
            kind: kind.name(),
            mu_0: p.mu_0().to_vec(),
            kappa_0: p.kappa_0(),
            psi_0: p.psi_0().chunks(d).map(<[f64]>::to_vec).collect(),
            nu_0: p.nu_0(),
            hyperparameters: hyper.map(|(c, g, kappa_0)| Hyperparameters { c, g, kappa_0 }),
        }
    }
}

/// One component as written in model files.
#[derive(Debug, Serialize)]
pub struct ComponentInfo {
    pub weight: f64,
    pub mean: Vec<f64>,
    pub covariance: Vec<Vec<f64>>,
}

/// The components of a mixture as written in model files.
pub fn components(m: &Mixture) -> Vec<ComponentInfo> {
    let d = m.dim();
    m.weights()
        .iter()
        .zip(m.means())
        .zip(m.covariances())
        .map(|((&weight, mean), cov)| ComponentInfo {
            weight,
            mean,
            covariance: (0..d)
                .map(|i| (0..d).map(|j| cov[(i, j)]).collect())
                .collect(),
        })
        .collect()
}

#[derive(Debug, Serialize)]
struct Settings {
    method: Method,
    concentration: Concentration,
    /// Gibbs: the sweeps that ran.
    #[serde(skip_serializing_if = "Option::is_none")]
    sweeps: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    max_seconds: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    estimate: Option<&'static str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    gibbs: Option<GibbsParams>,
    #[serde(skip_serializing_if = "Option::is_none")]
    vi: Option<ViSettings>,
    seed: u64,
    prior: PriorInfo,
    input: String,
    weights: Option<String>,
}

#[derive(Debug, Serialize)]
struct ViSettings {
    truncation: usize,
    max_iter: usize,
    tol: f64,
    n_init: usize,
}

/// What the fit reports besides the mixture.
#[derive(Debug, Serialize)]
#[serde(untagged)]
enum FitInfo {
    Gibbs {
        clusters: usize,
        /// alpha of the chosen state.
        alpha: f64,
        log_joint: f64,
        chosen_sweep: usize,
    },
    Vi {
        clusters: usize,
        /// `E[alpha]` under q at the end.
        alpha: f64,
        elbo: f64,
        converged: bool,
        iterations: usize,
    },
}

struct Outcome {
    mixture: Mixture,
    /// The prior of the reported state.
    prior: PriorInfo,
    labels: Vec<usize>,
    info: FitInfo,
    /// For the summary line.
    progress: String,
    /// Gibbs: the sweeps that ran (fewer than --sweeps after --max-seconds).
    sweeps_run: Option<usize>,
}

#[derive(Debug, Serialize)]
struct ModelFile {
    format: &'static str,
    version: &'static str,
    n: usize,
    d: usize,
    columns: Option<Vec<String>>,
    settings: Settings,
    fit: FitInfo,
    components: Vec<ComponentInfo>,
}

/// Runs `infimix cluster`.
pub fn run(ctx: &Context, args: Args) -> Result<()> {
    // Validate everything before any work, and write nothing until all is done.
    let conc = concentration(args.alpha, args.alpha_prior)?;
    if args.sweeps == 0 {
        bail!("--sweeps must be at least 1");
    }
    if let Some(limit) = args.max_seconds {
        if !(limit.is_finite() && limit > 0.0) {
            bail!("--max-seconds {limit}: give a positive number of seconds");
        }
        if args.method == Method::Vi {
            bail!(
                "--max-seconds stops a Gibbs chain; variational inference stops when it \
                 converges (--tol) or at --max-iter: leave --max-seconds out, or use --method gibbs"
            );
        }
    }
    if args.method == Method::Gibbs && args.n_init != 1 {
        bail!(
            "--n-init {} is the number of starts of variational inference: add --method vi \
             (a Gibbs chain starts once; for several chains run several --seed values)",
            args.n_init
        );
    }
    write::check_outputs(
        &[
            ("--labels", Some(&args.labels)),
            ("--model", args.model.as_deref()),
            ("--plot", args.plot.as_deref()),
        ],
        &[("--plot", infimix_io::figures::FIGURE_EXTENSIONS)],
        &[
            ("--input", Some(&args.input)),
            ("--weights", args.weights.as_deref()),
        ],
    )?;
    let points = io::read_points(&args.input)?;
    let weights = match &args.weights {
        Some(w) => Some(io::read_weights(w, points.n, &args.input)?),
        None => None,
    };
    let weights = weights.map(|w| {
        if args.relative_weights {
            relative_weights(&w)
        } else {
            w
        }
    });
    if let Some(msg) = weights.as_deref().and_then(weight_scale_warning) {
        eprintln!("warning: {msg}");
    }
    if let Some(msg) = repeated_rows_warning(&points.data, points.d, weights.as_deref()) {
        eprintln!("warning: {msg}");
    }
    // The d x d matrices of the prior and the clusters, before any is allocated.
    let clusters = match args.method {
        Method::Gibbs => points.n.min(3),
        Method::Vi => args.truncation,
    };
    infimix::sizes::check_mixture_memory(
        points.n,
        points.d,
        clusters,
        infimix::sizes::available_memory(),
    )
    .with_context(|| format!("cannot cluster {}", args.input.display()))?;
    let prior = args
        .prior
        .build(&points.data, points.d, weights.as_deref())
        .with_context(|| format!("cannot set the prior from {}", args.input.display()))?;

    let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
    let fit = match args.method {
        Method::Gibbs => {
            let params = GibbsFitParams {
                sampler: args.sampler.params(conc),
                init: Init::default(),
                sweeps: args.sweeps,
                estimate: args.estimate.into(),
            };
            let bar = progress::bar(args.sweeps as u64, "gibbs", ctx.quiet);
            let started = std::time::Instant::now();
            let r = fit_gibbs_observed(
                prior,
                &points.data,
                weights.as_deref(),
                &params,
                &mut rng,
                |_, st| {
                    bar.set_message(format!("K = {}", st.clusters));
                    bar.inc(1);
                    match args.max_seconds {
                        Some(limit) if started.elapsed().as_secs_f64() >= limit => {
                            ControlFlow::Break(())
                        }
                        _ => ControlFlow::Continue(()),
                    }
                },
            );
            bar.finish_and_clear();
            let r = r.with_context(|| format!("cannot cluster {}", args.input.display()))?;
            let ran = r.trace.len();
            let stopped = if ran < args.sweeps {
                format!(
                    "; stopped by --max-seconds after {ran} sweeps (--sweeps {ran} without \
                     --max-seconds gives this fit again)"
                )
            } else {
                String::new()
            };
            Outcome {
                prior: PriorInfo::new(args.prior, &r.prior, r.hyperparameters),
                info: FitInfo::Gibbs {
                    clusters: r.mixture.n_components(),
                    alpha: r.alpha,
                    log_joint: r.log_joint,
                    chosen_sweep: r.chosen_sweep,
                },
                progress: format!("Gibbs, state of sweep {} of {ran}{stopped}", r.chosen_sweep),
                sweeps_run: Some(ran),
                mixture: r.mixture,
                labels: r.labels,
            }
        }
        Method::Vi => {
            let params = ViParams {
                truncation: args.truncation,
                max_iter: args.max_iter,
                tol: args.tol,
                concentration: conc,
                n_init: args.n_init,
                ..ViParams::default()
            };
            params
                .validate()
                .context("--truncation / --max-iter / --tol / --n-init")?;
            let spinner = progress::spinner("vi", ctx.quiet);
            let r = fit_vi(prior, &points.data, weights.as_deref(), &params, &mut rng);
            spinner.finish_and_clear();
            let r = r.with_context(|| format!("cannot cluster {}", args.input.display()))?;
            Outcome {
                prior: PriorInfo::new(args.prior, &r.prior, r.hyperparameters),
                info: FitInfo::Vi {
                    clusters: r.mixture.n_components(),
                    alpha: r.alpha,
                    elbo: r.elbo.last().copied().unwrap_or(f64::NAN),
                    converged: r.converged,
                    iterations: r.n_iter,
                },
                progress: format!(
                    "variational inference, {} iterations ({})",
                    r.n_iter,
                    if r.converged {
                        "converged"
                    } else {
                        "not converged: raise --max-iter"
                    }
                ),
                sweeps_run: None,
                mixture: r.mixture,
                labels: r.labels,
            }
        }
    };

    // Outputs, each written atomically.
    io::write_labels(&args.labels, &fit.labels)?;
    if let Some(path) = &args.model {
        let model = ModelFile {
            format: "infimix-mixture",
            version: env!("CARGO_PKG_VERSION"),
            n: points.n,
            d: points.d,
            columns: points.header.clone(),
            settings: Settings {
                method: args.method,
                concentration: conc,
                sweeps: fit.sweeps_run,
                max_seconds: args.max_seconds,
                estimate: (args.method == Method::Gibbs).then_some(match args.estimate {
                    EstimateArg::MaxJoint => "max_joint",
                    EstimateArg::Last => "last",
                }),
                gibbs: (args.method == Method::Gibbs).then(|| args.sampler.params(conc)),
                vi: (args.method == Method::Vi).then_some(ViSettings {
                    truncation: args.truncation,
                    max_iter: args.max_iter,
                    tol: args.tol,
                    n_init: args.n_init,
                }),
                seed: args.seed,
                prior: fit.prior,
                input: args.input.display().to_string(),
                weights: args.weights.as_ref().map(|w| w.display().to_string()),
            },
            fit: fit.info,
            components: components(&fit.mixture),
        };
        write::write_json(path, &model)?;
    }
    if let Some(path) = &args.plot {
        let title = format!(
            "{}: {} clusters ({})",
            file_name(&args.input),
            fit.mixture.n_components(),
            match args.method {
                Method::Gibbs => "Gibbs",
                Method::Vi => "VI",
            }
        );
        plot::save(
            path,
            &plot::cluster_scatter(&points, &fit.labels, &fit.mixture, title, &[]),
        )?;
    }
    print_summary(&points, &fit.mixture, &fit.labels, &fit.progress);
    Ok(())
}

fn file_name(p: &Path) -> String {
    p.file_name().map_or_else(
        || p.display().to_string(),
        |f| f.to_string_lossy().into_owned(),
    )
}

fn fmt_vec(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:.4}")).collect();
    format!("({})", parts.join(", "))
}

fn print_summary(points: &Points, m: &Mixture, labels: &[usize], how: &str) {
    let k = m.n_components();
    let big = m.weights().iter().filter(|&&w| w > 0.05).count();
    println!(
        "{} points in {} dimensions: {} clusters ({} with more than 5% of the weight); {how}",
        points.n, points.d, k, big
    );
    let mut counts = vec![0usize; k];
    for &l in labels {
        if l < k {
            counts[l] += 1;
        }
    }
    println!("{:>8}  {:>8}  {:>8}  mean", "cluster", "weight", "points");
    const SHOWN: usize = 20;
    for (j, (w, mean)) in m.weights().iter().zip(m.means()).enumerate().take(SHOWN) {
        println!("{j:>8}  {w:>8.4}  {:>8}  {}", counts[j], fmt_vec(&mean));
    }
    if k > SHOWN {
        let rest: f64 = m.weights()[SHOWN..].iter().sum();
        println!(
            "   ... and {} more clusters with total weight {rest:.4}",
            k - SHOWN
        );
    }
}
