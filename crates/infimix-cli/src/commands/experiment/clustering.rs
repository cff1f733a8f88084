//! `infimix experiment clustering-2d` and `clustering-4d`: the clustering
//! experiments of the thesis (sections 5.1, 5.3, 6.1, 6.2).
//!
//! Data (thesis Table 5.1): unit-covariance Gaussian clusters.
//! - 2-D: six clusters with means (-5, 5), (-5, -5), (5, 5), (5, -5), (15, -5),
//!   (15, 5); n = 100 in total, split 17, 17, 17, 17, 16, 16.
//! - 4-D: four clusters with means (-5, 5, -2, 2), (-5, -5, -2, -2), (5, 5, 2, 2),
//!   (5, -5, 2, -2); n = 200, 50 each.
//!
//! Each repeat draws a new data set (shuffled, so that the sampler's visiting
//! order carries no information) and runs the collapsed Gibbs sampler twice on
//! it: with the thesis prior NIW(0, 4.5, I, d + 1) and with infimix's default
//! prior (set from the data). Repeat r draws its data from ChaCha8 seeded with
//! `seed` on stream 2r and runs both fits from stream 2r + 1 (common random
//! numbers); one stream per task, so results do not depend on the number of
//! threads.

use super::Context;
use crate::commands::cluster::{
    PriorKind, SamplerArgs, SamplerVariant, check_plot_extension, concentration, parse_gamma,
};
use crate::fit::run_chain;
use crate::progress;
use anyhow::{Context as _, Result, bail};
use infimix::dpmm::concentration::Concentration;
use infimix::dpmm::gibbs::{Estimate, GibbsParams, GibbsSampler, Init, Variant};
use infimix::metrics::clustering::ari;
use infimix_io::csv::{self as io, Points};
use infimix_io::figures::{self as plot, Band, Panel, TraceFigure};
use infimix_io::report::Report;
use infimix_io::write;
use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;
use rand::seq::SliceRandom;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Arguments of the clustering experiments.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Number of repeats; each draws a new data set and fits it with both priors.
    #[arg(long, value_name = "R", default_value_t = 100)]
    pub repeats: usize,

    /// Gibbs sweeps per fit (the thesis converges in fewer than 20).
    #[arg(long, value_name = "N", default_value_t = 50)]
    pub sweeps: usize,

    /// Base seed; repeat r draws its data from ChaCha8 seeded with it on stream 2r
    /// and runs its fits from stream 2r + 1.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,

    /// Output directory (created if missing). [default: out/clustering-2d or
    /// out/clustering-4d]
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,

    /// Fix the concentration alpha (> 0) instead of learning it.
    #[arg(long, value_name = "A", conflicts_with = "alpha_prior")]
    pub alpha: Option<f64>,

    /// Learn alpha under a Gamma(shape a, rate b) prior, starting from a / b.
    /// [default: 1,1]
    #[arg(long, value_name = "A,B", value_parser = parse_gamma)]
    pub alpha_prior: Option<(f64, f64)>,

    #[command(flatten)]
    pub sampler: SamplerArgs,

    /// Continue after a crash or a kill: the repeats already saved in
    /// OUT/checkpoint.cbor (written after every repeat) are not run again, and
    /// the results are those of an uninterrupted experiment.
    #[arg(long)]
    pub resume: bool,
}

/// Which experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Problem {
    /// Thesis 5.1.1.
    TwoD,
    /// Thesis 5.1.2.
    FourD,
}

impl Problem {
    fn name(self) -> &'static str {
        match self {
            Problem::TwoD => "clustering-2d",
            Problem::FourD => "clustering-4d",
        }
    }
    /// True means (thesis Table 5.1).
    fn means(self) -> Vec<Vec<f64>> {
        match self {
            Problem::TwoD => vec![
                vec![-5.0, 5.0],
                vec![-5.0, -5.0],
                vec![5.0, 5.0],
                vec![5.0, -5.0],
                vec![15.0, -5.0],
                vec![15.0, 5.0],
            ],
            Problem::FourD => vec![
                vec![-5.0, 5.0, -2.0, 2.0],
                vec![-5.0, -5.0, -2.0, -2.0],
                vec![5.0, 5.0, 2.0, 2.0],
                vec![5.0, -5.0, 2.0, -2.0],
            ],
        }
    }
    /// Points per cluster.
    fn sizes(self) -> Vec<usize> {
        match self {
            Problem::TwoD => vec![17, 17, 17, 17, 16, 16],
            Problem::FourD => vec![50; 4],
        }
    }
}

const PRIORS: [PriorKind; 2] = [PriorKind::Thesis, PriorKind::Default];
/// A cluster "counts" when it holds more than this fraction of the data (thesis 6.1).
const BIG: f64 = 0.05;

/// One repeat's data.
struct DataSet {
    points: Points,
    truth: Vec<usize>,
    sample_means: Vec<Vec<f64>>,
}

fn draw_data(problem: Problem, rng: &mut ChaCha8Rng) -> DataSet {
    let means = problem.means();
    let sizes = problem.sizes();
    let d = means[0].len();
    let mut rows: Vec<(usize, Vec<f64>)> = Vec::new();
    for (j, (mu, &m)) in means.iter().zip(&sizes).enumerate() {
        for _ in 0..m {
            let x: Vec<f64> = mu
                .iter()
                .map(|&c| {
                    let z: f64 = StandardNormal.sample(rng);
                    c + z
                })
                .collect();
            rows.push((j, x));
        }
    }
    rows.shuffle(rng);
    let n = rows.len();
    let mut sample_means = vec![vec![0.0; d]; means.len()];
    for (j, x) in &rows {
        for (s, v) in sample_means[*j].iter_mut().zip(x) {
            *s += v;
        }
    }
    for (s, &m) in sample_means.iter_mut().zip(&sizes) {
        for v in s.iter_mut() {
            *v /= m as f64;
        }
    }
    DataSet {
        truth: rows.iter().map(|r| r.0).collect(),
        points: Points {
            n,
            d,
            data: rows.iter().flat_map(|r| r.1.iter().copied()).collect(),
            header: None,
        },
        sample_means,
    }
}

/// One fit of one repeat.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct FitRecord {
    repeat: usize,
    final_ari: f64,
    clusters: usize,
    big_clusters: usize,
    right_k: bool,
    chosen_sweep: usize,
    alpha: f64,
    /// Per true cluster: the fitted component holding most of its points.
    matched: Vec<usize>,
    /// Per true cluster: that component's mean.
    recovered: Vec<Vec<f64>>,
    /// max over clusters of |recovered - sample mean|, per coordinate.
    max_err_sample: Vec<f64>,
    /// max over clusters of |recovered - true mean|, per coordinate.
    max_err_true: Vec<f64>,
    /// What the figures need and summary.json leaves out.
    #[serde(skip)]
    detail: FitDetail,
}

/// The traces of a fit and its chosen state, for the figures.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
struct FitDetail {
    /// Per sweep: ARI of the current state.
    ari_trace: Vec<f64>,
    /// Per sweep: occupied clusters.
    k_trace: Vec<f64>,
    /// Per sweep: clusters with more than 5% of the points.
    big_trace: Vec<f64>,
    /// Labels and mixture of the chosen state, for the scatter.
    labels: Vec<usize>,
    mixture: Option<infimix::dpmm::mixture::Mixture>,
}

/// A fit as saved in the checkpoint: the record with its detail.
#[derive(Debug, Serialize, Deserialize)]
struct SavedFit {
    record: FitRecord,
    detail: FitDetail,
}

impl SavedFit {
    fn new(mut record: FitRecord) -> Self {
        let detail = std::mem::take(&mut record.detail);
        SavedFit { record, detail }
    }
    fn into_record(self) -> FitRecord {
        FitRecord {
            detail: self.detail,
            ..self.record
        }
    }
}

struct RepeatResult {
    data: DataSet,
    fits: Vec<FitRecord>,
}

fn fit_one(
    problem: Problem,
    data: &DataSet,
    kind: PriorKind,
    params: &GibbsParams,
    sweeps: usize,
    repeat: usize,
    mut rng: ChaCha8Rng,
) -> Result<FitRecord> {
    let p = &data.points;
    let prior = kind.build(&p.data, p.d, None)?;
    let mut sampler = GibbsSampler::new(
        prior,
        &p.data,
        None,
        params.clone(),
        &Init::Sequential,
        &mut rng,
    )?;
    let (mut ari_trace, mut k_trace, mut big_trace) = (vec![], vec![], vec![]);
    let mut err = None;
    let chain = run_chain(
        &mut sampler,
        sweeps,
        Estimate::MaxJoint,
        &mut rng,
        |s, st| {
            let labels = s.labels();
            match ari(&data.truth, &labels) {
                Ok(a) => ari_trace.push(a),
                Err(e) => err = Some(e),
            }
            k_trace.push(st.clusters as f64);
            big_trace.push(count_big(&labels, st.clusters) as f64);
        },
    )?;
    if let Some(e) = err {
        return Err(e.into());
    }
    let final_ari = ari(&data.truth, &chain.labels)?;
    let weights = chain.mixture.weights();
    let big_clusters = weights.iter().filter(|&&w| w > BIG).count();
    let means = chain.mixture.means();
    let n_true = problem.means().len();
    // Majority label of each true cluster (ties: the smaller label).
    let k = weights.len();
    let mut counts = vec![vec![0usize; k]; n_true];
    for (&t, &l) in data.truth.iter().zip(&chain.labels) {
        counts[t][l] += 1;
    }
    let matched: Vec<usize> = counts
        .iter()
        .map(|c| {
            let mut best = 0;
            for (l, &v) in c.iter().enumerate() {
                if v > c[best] {
                    best = l;
                }
            }
            best
        })
        .collect();
    let recovered: Vec<Vec<f64>> = matched.iter().map(|&l| means[l].clone()).collect();
    let true_means = problem.means();
    let max_err = |refs: &[Vec<f64>]| -> Vec<f64> {
        (0..p.d)
            .map(|c| {
                recovered
                    .iter()
                    .zip(refs)
                    .map(|(r, s)| (r[c] - s[c]).abs())
                    .fold(0.0, f64::max)
            })
            .collect()
    };
    Ok(FitRecord {
        repeat,
        final_ari,
        clusters: k,
        big_clusters,
        right_k: big_clusters == n_true,
        chosen_sweep: chain.chosen_sweep,
        alpha: chain.alpha,
        max_err_sample: max_err(&data.sample_means),
        max_err_true: max_err(&true_means),
        matched,
        recovered,
        detail: FitDetail {
            ari_trace,
            k_trace,
            big_trace,
            labels: chain.labels,
            mixture: Some(chain.mixture),
        },
    })
}

fn count_big(labels: &[usize], k: usize) -> usize {
    let mut c = vec![0usize; k.max(labels.iter().max().map_or(0, |m| m + 1))];
    for &l in labels {
        c[l] += 1;
    }
    let n = labels.len() as f64;
    c.iter().filter(|&&m| m as f64 > BIG * n).count()
}

/// Quantile with linear interpolation between order statistics (type 7).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * q;
    let lo = h.floor() as usize;
    let hi = h.ceil() as usize;
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

fn sorted(v: impl IntoIterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = v.into_iter().collect();
    v.sort_by(f64::total_cmp);
    v
}

#[derive(Debug, Serialize)]
struct Quartiles {
    q1: Vec<f64>,
    median: Vec<f64>,
    q3: Vec<f64>,
}

fn per_sweep(fits: &[&FitRecord], f: impl Fn(&FitDetail) -> &Vec<f64>) -> Quartiles {
    let sweeps = fits.first().map_or(0, |r| f(&r.detail).len());
    let mut q = Quartiles {
        q1: vec![],
        median: vec![],
        q3: vec![],
    };
    for s in 0..sweeps {
        let v = sorted(fits.iter().map(|r| f(&r.detail)[s]));
        q.q1.push(quantile(&v, 0.25));
        q.median.push(quantile(&v, 0.5));
        q.q3.push(quantile(&v, 0.75));
    }
    q
}

#[derive(Debug, Serialize)]
struct MeanRow {
    cluster: usize,
    size: usize,
    true_mean: Vec<f64>,
    sample_mean: Vec<f64>,
    recovered_mean: Vec<f64>,
    component: usize,
}

#[derive(Debug, Serialize)]
struct PriorSummary {
    prior: &'static str,
    prior_description: String,
    median_ari: f64,
    ari_q1: f64,
    ari_q3: f64,
    min_ari: f64,
    mean_ari: f64,
    /// Repeats in which the number of clusters holding more than 5% of the points
    /// equals the truth.
    right_k: usize,
    repeats: usize,
    /// Histogram of that number: (clusters, repeats).
    big_clusters_histogram: Vec<(usize, usize)>,
    median_total_clusters: f64,
    median_repeat: usize,
    median_repeat_ari: f64,
    median_repeat_means: Vec<MeanRow>,
    /// In the median repeat: max over clusters of |recovered - sample mean|, per coordinate.
    median_repeat_max_err_sample: Vec<f64>,
    /// In the median repeat: max over clusters of |recovered - true mean|, per coordinate.
    median_repeat_max_err_true: Vec<f64>,
    /// Over all repeats: median of max_c max_j |recovered - sample mean|.
    median_over_repeats_max_err_sample: f64,
    per_sweep_ari: Quartiles,
    per_sweep_clusters: Quartiles,
    per_sweep_big_clusters: Quartiles,
    fits: Vec<FitRecord>,
}

#[derive(Debug, Serialize)]
struct Summary {
    experiment: &'static str,
    version: &'static str,
    command: String,
    n: usize,
    d: usize,
    true_means: Vec<Vec<f64>>,
    cluster_sizes: Vec<usize>,
    repeats: usize,
    sweeps: usize,
    seed: u64,
    concentration: Concentration,
    gibbs: GibbsParams,
    estimate: &'static str,
    rng: &'static str,
    priors: Vec<PriorSummary>,
}

/// Runs one of the clustering experiments.
pub fn run(ctx: &Context, problem: Problem, args: Args) -> Result<()> {
    if args.repeats == 0 {
        bail!("--repeats must be at least 1");
    }
    if args.sweeps == 0 {
        bail!("--sweeps must be at least 1");
    }
    let conc = concentration(args.alpha, args.alpha_prior)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("out").join(problem.name()));
    std::fs::create_dir_all(&out)
        .with_context(|| format!("cannot create the output directory {}", out.display()))?;
    for f in ["trace-thesis.png", "scatter-thesis.png"] {
        check_plot_extension(&out.join(f))?;
    }

    let params = args.sampler.params(conc);
    params.validate()?;
    let bar = progress::Bar(progress::bar(
        args.repeats as u64,
        problem.name(),
        ctx.quiet,
    ));
    let stream = |s: u64| {
        let mut rng = ChaCha8Rng::seed_from_u64(args.seed);
        rng.set_stream(s);
        rng
    };
    let key = serde_json::json!({
        "repeats": args.repeats,
        "sweeps": args.sweeps,
        "seed": args.seed,
        "concentration": conc,
        "gibbs": params,
    });
    let jobs: Vec<usize> = (0..args.repeats).collect();
    let saved: Vec<Vec<SavedFit>> = infimix_experiments::run_resumable(
        &out.join("checkpoint.cbor"),
        args.resume,
        &format!("experiment {}", problem.name()),
        key,
        &jobs,
        &bar,
        |&r| -> Result<Vec<SavedFit>> {
            let data = draw_data(problem, &mut stream(2 * r as u64));
            PRIORS
                .iter()
                .map(|&kind| {
                    let rng = stream(2 * r as u64 + 1);
                    fit_one(problem, &data, kind, &params, args.sweeps, r, rng).map(SavedFit::new)
                })
                .collect::<Result<Vec<_>>>()
                .with_context(|| format!("repeat {r}"))
        },
    )?;
    infimix_experiments::Progress::finish(&bar);
    // The data sets are drawn again (cheap, and the same from the same stream).
    let results: Vec<RepeatResult> = saved
        .into_par_iter()
        .enumerate()
        .map(|(r, fits)| RepeatResult {
            data: draw_data(problem, &mut stream(2 * r as u64)),
            fits: fits.into_iter().map(SavedFit::into_record).collect(),
        })
        .collect();

    let means = problem.means();
    let sizes = problem.sizes();
    let d = means[0].len();
    let n: usize = sizes.iter().sum();
    let mut summaries = Vec::new();
    for (pi, &kind) in PRIORS.iter().enumerate() {
        let fits: Vec<&FitRecord> = results.iter().map(|r| &r.fits[pi]).collect();
        let aris = sorted(fits.iter().map(|f| f.final_ari));
        // The median-ARI repeat: sort by (ARI, repeat), take the lower median.
        let mut order: Vec<usize> = (0..fits.len()).collect();
        order.sort_by(|&a, &b| {
            fits[a]
                .final_ari
                .total_cmp(&fits[b].final_ari)
                .then(a.cmp(&b))
        });
        let med = order[(order.len() - 1) / 2];
        let med_fit = fits[med];
        let med_data = &results[med].data;
        let mut hist = std::collections::BTreeMap::new();
        for f in &fits {
            *hist.entry(f.big_clusters).or_insert(0usize) += 1;
        }
        let rows: Vec<MeanRow> = (0..means.len())
            .map(|j| MeanRow {
                cluster: j,
                size: sizes[j],
                true_mean: means[j].clone(),
                sample_mean: med_data.sample_means[j].clone(),
                recovered_mean: med_fit.recovered[j].clone(),
                component: med_fit.matched[j],
            })
            .collect();
        let prior_description = match kind {
            PriorKind::Thesis => format!("NIW(0, 4.5, I, {}) (thesis 5.3)", d + 1),
            PriorKind::Default => format!(
                "NiwPrior::from_data: NIW(data mean, 0.01, diag(data variance) / 16, {})",
                d + 2
            ),
        };
        let s = PriorSummary {
            prior: kind.name(),
            prior_description,
            median_ari: quantile(&aris, 0.5),
            ari_q1: quantile(&aris, 0.25),
            ari_q3: quantile(&aris, 0.75),
            min_ari: aris[0],
            mean_ari: aris.iter().sum::<f64>() / aris.len() as f64,
            right_k: fits.iter().filter(|f| f.right_k).count(),
            repeats: fits.len(),
            big_clusters_histogram: hist.into_iter().collect(),
            median_total_clusters: quantile(&sorted(fits.iter().map(|f| f.clusters as f64)), 0.5),
            median_repeat: med,
            median_repeat_ari: med_fit.final_ari,
            median_repeat_means: rows,
            median_repeat_max_err_sample: med_fit.max_err_sample.clone(),
            median_repeat_max_err_true: med_fit.max_err_true.clone(),
            median_over_repeats_max_err_sample: quantile(
                &sorted(
                    fits.iter()
                        .map(|f| f.max_err_sample.iter().copied().fold(0.0, f64::max)),
                ),
                0.5,
            ),
            per_sweep_ari: per_sweep(&fits, |f| &f.ari_trace),
            per_sweep_clusters: per_sweep(&fits, |f| &f.k_trace),
            per_sweep_big_clusters: per_sweep(&fits, |f| &f.big_trace),
            fits: fits.iter().map(|&f| f.clone()).collect(),
        };
        summaries.push(s);
    }

    let summary = Summary {
        experiment: problem.name(),
        version: env!("CARGO_PKG_VERSION"),
        command: command_line(problem, &args),
        n,
        d,
        true_means: means,
        cluster_sizes: sizes,
        repeats: args.repeats,
        sweeps: args.sweeps,
        seed: args.seed,
        concentration: conc,
        gibbs: params,
        estimate: "max_joint: the visited state of highest joint density",
        rng: "ChaCha8::seed_from_u64(seed); repeat r: data from stream 2r, both fits from stream 2r + 1",
        priors: summaries,
    };
    write_repeats_csv(&out.join("repeats.csv"), &summary)?;
    write::write_json(&out.join("summary.json"), &summary)?;
    let md = markdown(&summary);
    write::write_bytes(&out.join("summary.md"), md.as_bytes())?;
    let mut report = report_head(&summary)?;
    for (pi, (&kind, s)) in PRIORS.iter().zip(&summary.priors).enumerate() {
        let med = &results[s.median_repeat];
        report_prior(&mut report, s);
        let (fit, data) = (&med.fits[pi], &med.data);
        draw_figures(&out, problem, kind, s, fit, data, args.repeats, &mut report)?;
    }
    report.write(&out.join("report.html"))?;
    print!("{}", short_report(&summary, &out));
    Ok(())
}

fn command_line(problem: Problem, args: &Args) -> String {
    let mut s = format!(
        "infimix experiment {} --repeats {} --sweeps {} --seed {}",
        problem.name(),
        args.repeats,
        args.sweeps,
        args.seed
    );
    if let Some(o) = &args.out {
        write!(s, " --out {}", o.display()).ok();
    }
    if let Some(a) = args.alpha {
        write!(s, " --alpha {a}").ok();
    }
    if let Some((a, b)) = args.alpha_prior {
        write!(s, " --alpha-prior {a},{b}").ok();
    }
    if args.sampler.sampler == SamplerVariant::Uncollapsed {
        s.push_str(" --sampler uncollapsed");
    }
    if args.sampler.no_split_merge {
        s.push_str(" --no-split-merge");
    }
    s
}

/// Draws the trace and the scatter of the median repeat of one prior, as PNG
/// files in `out` and as inline SVG in `report`.
#[allow(clippy::too_many_arguments)]
fn draw_figures(
    out: &Path,
    problem: Problem,
    kind: PriorKind,
    s: &PriorSummary,
    med_fit: &FitRecord,
    med_data: &DataSet,
    repeats: usize,
    report: &mut Report,
) -> Result<()> {
    let n_true = problem.means().len() as f64;
    let band = |label: &str, colour, q: &Quartiles| Band {
        label: label.to_string(),
        colour,
        median: q.median.clone(),
        q1: q.q1.clone(),
        q3: q.q3.clone(),
    };
    let fig = TraceFigure {
        x_desc: "sweep".into(),
        title: format!(
            "{}: {} prior, {} repeats",
            problem.name(),
            kind.name(),
            repeats
        ),
        panels: vec![
            Panel {
                y_desc: "adjusted Rand index".into(),
                bands: vec![band("ARI", plot::colour(0), &s.per_sweep_ari)],
                reference: None,
                y_range: Some((
                    s.per_sweep_ari
                        .q1
                        .iter()
                        .copied()
                        .fold(1.0, f64::min)
                        .min(0.9)
                        - 0.02,
                    1.02,
                )),
            },
            Panel {
                y_desc: "number of clusters".into(),
                bands: vec![
                    band("all clusters", plot::colour(1), &s.per_sweep_clusters),
                    band(
                        "clusters with > 5% of the points",
                        plot::colour(2),
                        &s.per_sweep_big_clusters,
                    ),
                ],
                reference: Some((n_true, format!("true number ({n_true})"))),
                y_range: None,
            },
        ],
    };
    plot::save(&out.join(format!("trace-{}.png", kind.name())), &fig)?;
    report.figure(
        "Adjusted Rand index and number of clusters per sweep: median and quartiles over the repeats.",
        &fig,
    )?;
    let markers: Vec<[f64; 2]> = problem.means().iter().map(|m| [m[0], m[1]]).collect();
    let title = format!(
        "{}, {} prior: repeat {} (median ARI {:.3})",
        problem.name(),
        kind.name(),
        med_fit.repeat,
        med_fit.final_ari
    );
    let mixture = med_fit.detail.mixture.as_ref().ok_or_else(|| {
        anyhow::anyhow!(
            "repeat {} has no fitted mixture (a damaged checkpoint?); run without --resume",
            med_fit.repeat
        )
    })?;
    let scatter = |path: &Path| {
        crate::commands::cluster::draw_clusters(
            path,
            &med_data.points,
            &med_fit.detail.labels,
            mixture,
            title.clone(),
            &markers,
        )
    };
    scatter(&out.join(format!("scatter-{}.png", kind.name())))?;
    let dir = tempfile::tempdir().context("cannot create a temporary directory for a figure")?;
    let svg = dir.path().join("scatter.svg");
    scatter(&svg)?;
    let text = std::fs::read_to_string(&svg).context("cannot read back a rendered figure")?;
    report.svg(
        "The median-ARI repeat: points coloured by cluster, 2-sigma ellipses of the components, \
         true means as crosses.",
        &text,
    );
    Ok(())
}

/// The report's title, settings, command line and summary table.
fn report_head(s: &Summary) -> Result<Report> {
    let k = s.true_means.len();
    let mut r = Report::new(&format!(
        "{}: Dirichlet-process mixture clustering (thesis 5.1, 6.{})",
        s.experiment,
        if s.d == 2 { 1 } else { 2 }
    ));
    r.key_values(&[
        ("points", format!("{} in {} dimensions", s.n, s.d)),
        ("true means", format!("{:?}", s.true_means)),
        ("cluster sizes", format!("{:?}", s.cluster_sizes)),
        ("repeats", s.repeats.to_string()),
        ("Gibbs sweeps per fit", s.sweeps.to_string()),
        ("seed", s.seed.to_string()),
        ("random numbers", s.rng.to_string()),
        ("reported state", s.estimate.to_string()),
    ]);
    r.code(&s.command);
    r.paragraph("Sampler settings:");
    r.code(
        &serde_json::to_string_pretty(&serde_json::json!({
            "concentration": s.concentration,
            "gibbs": s.gibbs,
        }))
        .context("cannot write the settings")?,
    );
    let rows: Vec<Vec<String>> = s
        .priors
        .iter()
        .map(|p| {
            vec![
                p.prior.to_string(),
                format!("{:.4} ({:.4}-{:.4})", p.median_ari, p.ari_q1, p.ari_q3),
                format!("{:.4}", p.min_ari),
                format!("{} / {}", p.right_k, p.repeats),
                p.median_total_clusters.to_string(),
                fmt_vec(&p.median_repeat_max_err_sample, 3),
            ]
        })
        .collect();
    r.table(
        &[
            "prior",
            "median ARI (IQR)",
            "min ARI",
            &format!("repeats with {k} clusters > 5%"),
            "median all clusters",
            "max abs(recovered - sample mean) per coordinate, median repeat",
        ],
        &rows,
    );
    Ok(r)
}

/// One prior's section of the report (the figures follow).
fn report_prior(r: &mut Report, p: &PriorSummary) {
    r.heading(&format!("Prior {}: {}", p.prior, p.prior_description));
    r.paragraph(&format!(
        "Number of clusters with more than 5% of the points (clusters: repeats): {}. \
         Median over repeats of the largest abs(recovered - sample mean): {:.4}.",
        p.big_clusters_histogram
            .iter()
            .map(|(c, n)| format!("{c}: {n}"))
            .collect::<Vec<_>>()
            .join(", "),
        p.median_over_repeats_max_err_sample
    ));
    r.paragraph(&format!(
        "Means in the median-ARI repeat (repeat {}, ARI {:.4}):",
        p.median_repeat, p.median_repeat_ari
    ));
    let rows: Vec<Vec<String>> = p
        .median_repeat_means
        .iter()
        .map(|m| {
            vec![
                m.cluster.to_string(),
                m.size.to_string(),
                fmt_vec(&m.true_mean, 0),
                fmt_vec(&m.sample_mean, 4),
                fmt_vec(&m.recovered_mean, 4),
                m.component.to_string(),
            ]
        })
        .collect();
    r.table(
        &[
            "cluster",
            "points",
            "true mean",
            "sample mean",
            "recovered mean",
            "component",
        ],
        &rows,
    );
}

fn write_repeats_csv(path: &Path, s: &Summary) -> Result<()> {
    let mut rows = Vec::new();
    for p in &s.priors {
        for f in &p.fits {
            rows.push(vec![
                p.prior.to_string(),
                f.repeat.to_string(),
                format!("{:.6}", f.final_ari),
                f.clusters.to_string(),
                f.big_clusters.to_string(),
                f.right_k.to_string(),
                f.chosen_sweep.to_string(),
                format!("{:.6}", f.alpha),
                format!(
                    "{:.6}",
                    f.max_err_sample.iter().copied().fold(0.0, f64::max)
                ),
            ]);
        }
    }
    io::write_csv(
        path,
        &[
            "prior",
            "repeat",
            "final_ari",
            "clusters",
            "clusters_over_5pct",
            "right_k",
            "chosen_sweep",
            "alpha",
            "max_abs_err_vs_sample_mean",
        ],
        &rows,
    )
}

fn fmt_vec(v: &[f64], prec: usize) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:.prec$}")).collect();
    format!("({})", parts.join(", "))
}

fn markdown(s: &Summary) -> String {
    let mut m = String::new();
    let k = s.true_means.len();
    writeln!(m, "# {}\n", s.experiment).ok();
    writeln!(
        m,
        "Thesis sections 5.1 and 6.{}: {k} unit-covariance Gaussian clusters in {} dimensions \
         (means of thesis Table 5.1), n = {} (cluster sizes {:?}); {} repeats, each a new data \
         set, {} Gibbs sweeps per fit ({} sampler, {}, alpha {}); the reported \
         state is the visited state of highest joint density.\n",
        if s.d == 2 { 1 } else { 2 },
        s.d,
        s.n,
        s.cluster_sizes,
        s.repeats,
        s.sweeps,
        match s.gibbs.variant {
            Variant::Collapsed => "collapsed",
            Variant::Uncollapsed => "uncollapsed",
        },
        if s.gibbs.split_merge.enabled {
            "split-merge moves"
        } else {
            "no split-merge moves"
        },
        match s.concentration {
            Concentration::Fixed(a) => format!("fixed at {a}"),
            Concentration::GammaPrior {
                shape,
                rate,
                initial,
            } => format!("~ Gamma({shape}, {rate}) learned, from {initial}"),
        }
    )
    .ok();
    writeln!(m, "Reproduce with:\n\n```\n{}\n```\n", s.command).ok();
    writeln!(
        m,
        "| prior | median ARI (IQR) | min ARI | repeats with {k} clusters > 5% | median all clusters | max abs(recovered - sample mean) per coordinate, median repeat |"
    )
    .ok();
    writeln!(m, "|---|---|---|---|---|---|").ok();
    for p in &s.priors {
        writeln!(
            m,
            "| {} | {:.4} ({:.4}-{:.4}) | {:.4} | {} / {} | {} | {} |",
            p.prior,
            p.median_ari,
            p.ari_q1,
            p.ari_q3,
            p.min_ari,
            p.right_k,
            p.repeats,
            p.median_total_clusters,
            fmt_vec(&p.median_repeat_max_err_sample, 3)
        )
        .ok();
    }
    for p in &s.priors {
        writeln!(m, "\n## Prior `{}`: {}\n", p.prior, p.prior_description).ok();
        writeln!(
            m,
            "Number of clusters with more than 5% of the points (clusters: repeats): {}\n",
            p.big_clusters_histogram
                .iter()
                .map(|(c, r)| format!("{c}: {r}"))
                .collect::<Vec<_>>()
                .join(", ")
        )
        .ok();
        writeln!(
            m,
            "Median over repeats of the largest abs(recovered - sample mean): {:.4}\n",
            p.median_over_repeats_max_err_sample
        )
        .ok();
        writeln!(
            m,
            "Means in the median-ARI repeat (repeat {}, ARI {:.4}); each true cluster is matched \
             to the fitted component holding most of its points:\n",
            p.median_repeat, p.median_repeat_ari
        )
        .ok();
        writeln!(
            m,
            "| cluster | points | true mean | sample mean | recovered mean | component | max abs(recovered - sample) |"
        )
        .ok();
        writeln!(m, "|---|---|---|---|---|---|---|").ok();
        for r in &p.median_repeat_means {
            let e = r
                .recovered_mean
                .iter()
                .zip(&r.sample_mean)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            writeln!(
                m,
                "| {} | {} | {} | {} | {} | {} | {:.4} |",
                r.cluster,
                r.size,
                fmt_vec(&r.true_mean, 0),
                fmt_vec(&r.sample_mean, 4),
                fmt_vec(&r.recovered_mean, 4),
                r.component,
                e
            )
            .ok();
        }
        writeln!(
            m,
            "\nPer coordinate, max over clusters: abs(recovered - sample mean) {}, abs(recovered - true mean) {}.\n",
            fmt_vec(&p.median_repeat_max_err_sample, 4),
            fmt_vec(&p.median_repeat_max_err_true, 4)
        )
        .ok();
        writeln!(
            m,
            "![ARI and clusters across sweeps](trace-{0}.png)\n\n![median-ARI repeat](scatter-{0}.png)",
            p.prior
        )
        .ok();
    }
    m
}

fn short_report(s: &Summary, out: &Path) -> String {
    let mut m = String::new();
    let k = s.true_means.len();
    writeln!(
        m,
        "{}: {} repeats, {} sweeps",
        s.experiment, s.repeats, s.sweeps
    )
    .ok();
    for p in &s.priors {
        writeln!(
            m,
            "  {:>8} prior: median ARI {:.4}, {k} clusters > 5% in {}/{} repeats, median-repeat max abs(mean - sample mean) {}",
            p.prior,
            p.median_ari,
            p.right_k,
            p.repeats,
            fmt_vec(&p.median_repeat_max_err_sample, 3)
        )
        .ok();
    }
    writeln!(m, "  results in {}", out.display()).ok();
    m
}
