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

use crate::args::{Moves, PriorKind, SamplerArgs, SamplerVariant, concentration, parse_gamma};
use crate::{Checkpoint, Reporter, at_least_one, create_out, run_resumable};
use anyhow::{Context as _, Result, bail};
pub use data::Problem;
use data::{PRIORS, draw_data};
use fit::{
    FitRecord, MeanRow, PriorSummary, RepeatResult, SavedFit, Summary, fit_one, per_sweep,
    quantile, sorted,
};
use infimix_io::write;
use output::{draw_figures, markdown, report_head, report_prior, short_report, write_repeats_csv};
use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;
use rayon::prelude::*;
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

mod data;
mod fit;
mod output;

/// Runs one of the clustering experiments.
pub fn run(problem: Problem, args: &Args, reporter: &dyn Reporter) -> Result<()> {
    at_least_one("repeats", args.repeats as u64)?;
    if args.sweeps == 0 {
        bail!("--sweeps must be at least 1");
    }
    let conc = concentration(args.alpha, args.alpha_prior)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("out").join(problem.name()));
    create_out(&out)?;

    let params = args.sampler.params(conc);
    params.validate()?;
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
    let saved: Vec<Vec<SavedFit>> = run_resumable(
        Checkpoint {
            out: &out,
            resume: args.resume,
            kind: &format!("experiment {}", problem.name()),
            key,
        },
        &jobs,
        reporter,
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
            PriorKind::Data => format!(
                "NiwPrior::from_data: NIW(data mean, 0.01, diag(data variance) / 16, {})",
                d + 2
            ),
            PriorKind::Learned => {
                "NiwHyperprior::from_data: Psi_0 = c g diag(data variance), nu_0 = d + 1 + g, \
                 (c, g, kappa_0) resampled on grids"
                    .to_string()
            }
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
        command: command_line(problem, args),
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
    if args.sampler.moves == Moves::Targeted {
        s.push_str(" --moves targeted");
    }
    s
}
