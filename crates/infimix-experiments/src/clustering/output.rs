//! What the clustering experiments write: figures, the report, the Markdown
//! summary and the repeats' CSV.

use super::data::{DataSet, Problem};
use super::fit::{FitRecord, PriorSummary, Quartiles, Summary};
use crate::args::PriorKind;
use anyhow::{Context as _, Result};
use infimix::dpmm::concentration::Concentration;
use infimix::dpmm::gibbs::Variant;
use infimix_io::csv::{self as io};
use infimix_io::figures::{self as plot, Band, Panel, TraceFigure};
use infimix_io::report::Report;
use std::fmt::Write as _;
use std::path::Path;

/// Draws the trace and the scatter of the median repeat of one prior, as PNG
/// files in `out` and as inline SVG in `report`.
#[allow(clippy::too_many_arguments)]
pub(super) fn draw_figures(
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
    let scatter = plot::cluster_scatter(
        &med_data.points,
        &med_fit.detail.labels,
        mixture,
        title,
        &markers,
    );
    plot::save(&out.join(format!("scatter-{}.png", kind.name())), &scatter)?;
    report.figure(
        "The median-ARI repeat: points coloured by cluster, 2-sigma ellipses of the components, \
         true means as crosses.",
        &scatter,
    )?;
    Ok(())
}

/// The report's title, settings, command line and summary table.
pub(super) fn report_head(s: &Summary) -> Result<Report> {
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
pub(super) fn report_prior(r: &mut Report, p: &PriorSummary) {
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

pub(super) fn write_repeats_csv(path: &Path, s: &Summary) -> Result<()> {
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

pub(super) fn fmt_vec(v: &[f64], prec: usize) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:.prec$}")).collect();
    format!("({})", parts.join(", "))
}

pub(super) fn markdown(s: &Summary) -> String {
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

pub(super) fn short_report(s: &Summary, out: &Path) -> String {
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
