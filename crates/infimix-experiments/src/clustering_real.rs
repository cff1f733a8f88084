//! `infimix experiment clustering-real`: the DP mixture with the defaults of
//! `infimix cluster` (the learned prior, [`infimix::niw::NiwHyperprior`]) on
//! real data sets, against the peers a user would otherwise run.
//!
//! The data and the peers' results come from `benchmarks/compare/clustering_real.py`
//! (scikit-learn's bundled data sets, raw and standardised, and the clusterings of
//! scikit-learn's `BayesianGaussianMixture`, `GaussianMixture` with K by BIC, and
//! R's mclust): a directory of `NAME.csv` (points) with `NAME.labels` (classes)
//! and `peers.json`. Any directory of such pairs works; without `peers.json` the
//! peer columns are empty. Each data set is fitted by Gibbs sampling and by
//! variational inference, once per seed, exactly as `infimix cluster --method M
//! --seed S` fits it.

use crate::{Checkpoint, Reporter, at_least_one, create_out, md_table, median, run_resumable};
use anyhow::{Context as _, Result, bail};
use clap::Parser;
use infimix::dpmm::gibbs::{GibbsFitParams, fit_gibbs};
use infimix::dpmm::vi::{ViParams, fit_vi};
use infimix::metrics::clustering::{ari, nmi};
use infimix::niw::NiwHyperprior;
use infimix_io::csv::{Points, read_points};
use infimix_io::figures::{self as plot, Band, Panel, TraceFigure, colour};
use infimix_io::report::Report;
use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `infimix experiment clustering-real`.
#[derive(Debug, Clone, Parser)]
#[command(
    about = "The DP mixture with its defaults on real data sets, against scikit-learn and mclust",
    long_about = "Fit every NAME.csv of --data (with its classes in NAME.labels) by Gibbs \
sampling and by variational inference with the defaults of `infimix cluster`, once per seed, \
and tabulate the median ARI, NMI, clusters and seconds next to the peers in DATA/peers.json. \
The data and the peers come from `python benchmarks/compare/clustering_real.py --data DIR` \
(scikit-learn's iris, wine, breast cancer and digits, raw and standardised).\n\nExample:\n  \
python benchmarks/compare/clustering_real.py --data /tmp/real\n  infimix experiment \
clustering-real --data /tmp/real"
)]
pub struct Args {
    /// The directory of NAME.csv and NAME.labels pairs (and optionally peers.json).
    #[arg(long, value_name = "DIR")]
    pub data: PathBuf,
    /// Seeds 0..N of each fit.
    #[arg(long, default_value_t = 3)]
    pub seeds: u64,
    /// Only these data sets (comma-separated names, without .csv).
    #[arg(long, value_name = "NAMES")]
    pub sets: Option<String>,
    /// Output directory.
    #[arg(long, default_value = "out/clustering-real")]
    pub out: PathBuf,
    /// Run only the fits not saved in OUT/checkpoint.cbor.
    #[arg(long)]
    pub resume: bool,
}

/// One data set: its points and classes.
struct DataSet {
    name: String,
    points: Points,
    classes: Vec<usize>,
}

/// One fit.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Fit {
    ari: f64,
    nmi: f64,
    clusters: usize,
    seconds: f64,
}

/// A method's figures on one data set, over the seeds.
#[derive(Debug, Serialize)]
struct MethodRow {
    median_ari: f64,
    median_nmi: f64,
    median_clusters: f64,
    mean_seconds: f64,
    fits: Vec<Fit>,
}

/// One data set's row of the summary.
#[derive(Debug, Serialize)]
struct Row {
    data: String,
    n: usize,
    d: usize,
    classes: usize,
    gibbs: MethodRow,
    vi: MethodRow,
    /// The best peer's median ARI and its name.
    best_peer: Option<(String, f64)>,
}

const METHODS: [&str; 2] = ["gibbs", "vi"];

/// `infimix experiment clustering-real`.
pub fn run(args: &Args, reporter: &dyn Reporter) -> Result<()> {
    at_least_one("seeds", args.seeds)?;
    let sets = read_sets(&args.data, args.sets.as_deref())?;
    let peers = read_peers(&args.data)?;
    create_out(&args.out)?;
    let jobs: Vec<(usize, usize, u64)> = (0..sets.len())
        .flat_map(|s| (0..METHODS.len()).flat_map(move |m| (0..args.seeds).map(move |k| (s, m, k))))
        .collect();
    let names: Vec<&str> = sets.iter().map(|s| s.name.as_str()).collect();
    let checkpoint = Checkpoint {
        out: &args.out,
        resume: args.resume,
        kind: "experiment clustering-real",
        key: serde_json::json!({ "data": args.data, "sets": names, "seeds": args.seeds }),
    };
    let fits = run_resumable(checkpoint, &jobs, reporter, |&(s, m, seed)| {
        fit_one(&sets[s], METHODS[m], seed)
    })?;
    let rows: Vec<Row> = sets
        .iter()
        .enumerate()
        .map(|(s, set)| {
            let method = |m: usize| {
                let fits: Vec<Fit> = jobs
                    .iter()
                    .zip(&fits)
                    .filter(|((js, jm, _), _)| *js == s && *jm == m)
                    .map(|(_, f)| f.clone())
                    .collect();
                summarise(fits)
            };
            Row {
                data: set.name.clone(),
                n: set.points.n,
                d: set.points.d,
                classes: distinct(&set.classes),
                gibbs: method(0),
                vi: method(1),
                best_peer: peers.as_ref().and_then(|p| best_peer(p, &set.name)),
            }
        })
        .collect();
    write_outputs(args, &rows)
}

/// Fits one data set with `infimix cluster`'s defaults.
fn fit_one(set: &DataSet, method: &str, seed: u64) -> Result<Fit> {
    let p = &set.points;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let start = Instant::now();
    let prior = NiwHyperprior::from_data(&p.data, p.d, None)?;
    let labels = match method {
        "gibbs" => fit_gibbs(prior, &p.data, None, &GibbsFitParams::default(), &mut rng)?.labels,
        _ => fit_vi(prior, &p.data, None, &ViParams::default(), &mut rng)?.labels,
    };
    let seconds = start.elapsed().as_secs_f64();
    Ok(Fit {
        ari: ari(&set.classes, &labels)?,
        nmi: nmi(&set.classes, &labels)?,
        clusters: distinct(&labels),
        seconds,
    })
}

fn summarise(fits: Vec<Fit>) -> MethodRow {
    let col = |f: fn(&Fit) -> f64| median(fits.iter().map(f).collect()).unwrap_or(f64::NAN);
    MethodRow {
        median_ari: col(|f| f.ari),
        median_nmi: col(|f| f.nmi),
        median_clusters: col(|f| f.clusters as f64),
        mean_seconds: fits.iter().map(|f| f.seconds).sum::<f64>() / fits.len().max(1) as f64,
        fits,
    }
}

fn distinct(labels: &[usize]) -> usize {
    let mut v = labels.to_vec();
    v.sort_unstable();
    v.dedup();
    v.len()
}

/// The NAME.csv files of `dir` that have a NAME.labels beside them, sorted by
/// name (only `only`'s names when given).
fn read_sets(dir: &Path, only: Option<&str>) -> Result<Vec<DataSet>> {
    let entries = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read the data directory {}", dir.display()))?;
    let mut names = Vec::new();
    for e in entries {
        let path = e?.path();
        if path.extension().is_some_and(|x| x == "csv")
            && path.with_extension("labels").is_file()
            && let Some(stem) = path.file_stem().and_then(|s| s.to_str())
        {
            names.push(stem.to_string());
        }
    }
    names.sort();
    if let Some(only) = only {
        let wanted: Vec<&str> = only.split(',').map(str::trim).collect();
        for w in &wanted {
            if !names.iter().any(|n| n == w) {
                bail!("--sets: no {w}.csv with {w}.labels in {}", dir.display());
            }
        }
        names.retain(|n| wanted.contains(&n.as_str()));
    }
    if names.is_empty() {
        bail!(
            "{} has no NAME.csv with a NAME.labels beside it; write them with \
             `python benchmarks/compare/clustering_real.py --data {}`",
            dir.display(),
            dir.display()
        );
    }
    names
        .into_iter()
        .map(|name| {
            let points = read_points(&dir.join(format!("{name}.csv")))?;
            let classes = read_classes(&dir.join(format!("{name}.labels")), points.n)?;
            Ok(DataSet {
                name,
                points,
                classes,
            })
        })
        .collect()
}

/// One non-negative integer class per line (blank lines skipped), `n` of them.
fn read_classes(path: &Path, n: usize) -> Result<Vec<usize>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let classes = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .enumerate()
        .map(|(i, l)| {
            // numpy writes integer labels as "3" or, from float arrays, "3.0".
            let v: f64 = l
                .parse()
                .ok()
                .filter(|v: &f64| *v >= 0.0 && v.fract() == 0.0)
                .with_context(|| {
                    format!(
                        "{}: line {}: {l:?} is not a class (a non-negative integer)",
                        path.display(),
                        i + 1
                    )
                })?;
            Ok(v as usize)
        })
        .collect::<Result<Vec<_>>>()?;
    if classes.len() != n {
        bail!(
            "{} has {} classes for {n} points; give one per point",
            path.display(),
            classes.len()
        );
    }
    Ok(classes)
}

/// DIR/peers.json when it exists.
fn read_peers(dir: &Path) -> Result<Option<serde_json::Value>> {
    let path = dir.join("peers.json");
    if !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("cannot read {}", path.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{} is not JSON", path.display()))?;
    Ok(v.get("peers").cloned())
}

/// The best peer's ARI on one data set: the median over seeds of scikit-learn's
/// BGMM and GMM-BIC, and mclust's single fit.
fn best_peer(peers: &serde_json::Value, name: &str) -> Option<(String, f64)> {
    let row = peers.get(name)?;
    let mut best: Option<(String, f64)> = None;
    let mut consider = |label: &str, v: Option<f64>| {
        if let Some(v) = v
            && best.as_ref().is_none_or(|b| v > b.1)
        {
            best = Some((label.to_string(), v));
        }
    };
    for (key, label) in [("bgmm", "BGMM"), ("gmm_bic", "GMM-BIC")] {
        let aris: Vec<f64> = row
            .get(key)
            .and_then(|r| r.as_array())
            .map(|a| a.iter().filter_map(|f| f.get("ari")?.as_f64()).collect())
            .unwrap_or_default();
        consider(label, median(aris));
    }
    consider(
        "mclust",
        row.get("mclust").and_then(|m| m.get("ari")?.as_f64()),
    );
    best
}

fn write_outputs(args: &Args, rows: &[Row]) -> Result<()> {
    let header = [
        "data",
        "n x d (classes)",
        "Gibbs ARI",
        "Gibbs NMI",
        "Gibbs clusters",
        "Gibbs s",
        "VI ARI",
        "VI NMI",
        "VI clusters",
        "VI s",
        "best peer ARI",
    ];
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let m = |x: &MethodRow| {
                vec![
                    format!("{:.3}", x.median_ari),
                    format!("{:.3}", x.median_nmi),
                    format!("{}", x.median_clusters),
                    format!("{:.2}", x.mean_seconds),
                ]
            };
            let mut row = vec![r.data.clone(), format!("{} x {} ({})", r.n, r.d, r.classes)];
            row.extend(m(&r.gibbs));
            row.extend(m(&r.vi));
            row.push(
                r.best_peer
                    .as_ref()
                    .map_or_else(String::new, |(who, v)| format!("{v:.3} ({who})")),
            );
            row
        })
        .collect();
    let mut md = String::new();
    let intro = format!(
        "# clustering-real\n\nThe DP mixture with the defaults of `infimix cluster` (learned prior), \
         median over seeds 0-{} of each fit; ARI and NMI against the classes. Peers from {}.\n\n\
         Reproduce with:\n\n```\ninfimix experiment clustering-real --data {} --seeds {}\n```\n\n",
        args.seeds - 1,
        args.data.join("peers.json").display(),
        args.data.display(),
        args.seeds
    );
    md.push_str(&intro);
    md_table(&mut md, &header, &table)?;
    infimix_io::write::write_bytes(&args.out.join("summary.md"), md.as_bytes())?;
    infimix_io::write::write_json(&args.out.join("summary.json"), &rows)?;
    let fig = ari_figure(rows);
    plot::save(&args.out.join("ari.png"), &fig)?;
    let mut r = Report::new("DP mixture on real data");
    r.paragraph(&intro.replace('`', ""));
    r.table(&header, &table);
    r.figure("ARI per data set", &fig)?;
    r.write(&args.out.join("report.html"))?;
    print!("{md}");
    Ok(())
}

/// The median ARI of each method and the best peer, per data set.
fn ari_figure(rows: &[Row]) -> TraceFigure {
    let line = |label: &str, k: usize, v: Vec<f64>| Band {
        label: label.into(),
        colour: colour(k),
        median: v.clone(),
        q1: v.clone(),
        q3: v,
    };
    let mut bands = vec![
        line(
            "Gibbs",
            0,
            rows.iter().map(|r| r.gibbs.median_ari).collect(),
        ),
        line("VI", 1, rows.iter().map(|r| r.vi.median_ari).collect()),
    ];
    if rows.iter().all(|r| r.best_peer.is_some()) {
        let v = rows
            .iter()
            .map(|r| r.best_peer.as_ref().map_or(0.0, |p| p.1))
            .collect();
        bands.push(line("best peer", 2, v));
    }
    TraceFigure {
        title: "DP mixture, defaults: ARI per data set".into(),
        x_desc: format!(
            "data set ({})",
            rows.iter()
                .map(|r| r.data.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ),
        panels: vec![Panel {
            y_desc: "ARI".into(),
            bands,
            reference: None,
            y_range: Some((0.0, 1.05)),
        }],
    }
}
