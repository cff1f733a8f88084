//! The Himmelblau experiments: the thesis's runs (sections 5.2 and 6.3) and
//! infimix's `dp-reps` over many seeds and rotated variants.

use crate::{Checkpoint, Reporter, at_least_one, create_out, run_resumable};
use anyhow::Result;
use clap::Parser;
use infimix::linalg::euclidean as dist;
use infimix::metrics::niching::optima_reached;
use infimix::problems::Problem;
use infimix::problems::himmelblau::{Himmelblau, HimmelblauVariant};
use infimix::search::algorithms::dp_reps::DpRepsParams;
use infimix::search::algorithms::dp_reps_thesis::DpRepsThesisParams;
use infimix::search::ask_tell::Solution;
use infimix::search::session::{FinalBatch, RunOptions, TellOutcome, drive};
use infimix_io::figures::{self as plot, Band, Panel, TraceFigure, colour};
use infimix_io::report::Report;
use infimix_io::write;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::path::PathBuf;

/// Arguments of `infimix experiment himmelblau-thesis`.
#[derive(Debug, Parser)]
pub struct ThesisArgs {
    /// Seeds per alpha_0 (and for dp-reps) in the summary.
    #[arg(long, default_value_t = 20)]
    pub seeds: u64,
    /// Iterations of each thesis run (the thesis: 100).
    #[arg(long, default_value_t = 100)]
    pub iterations: usize,
    /// Samples per iteration of each thesis run (the thesis: 500).
    #[arg(long, default_value_t = 500)]
    pub samples: usize,
    /// Gibbs sweeps per iteration of each thesis run (the thesis: 150).
    #[arg(long, default_value_t = 150)]
    pub sweeps: usize,
    /// Evaluation budget of each dp-reps run (the CEC 2013 budget for Himmelblau).
    #[arg(long, default_value_t = 50_000)]
    pub budget: usize,
    /// Output directory.
    #[arg(long, default_value = "out/himmelblau-thesis")]
    pub out: PathBuf,
    /// Continue after a crash or a kill: the runs already saved in
    /// OUT/checkpoint.cbor (written after every run) are not run again, and the
    /// results are those of an uninterrupted experiment.
    #[arg(long)]
    pub resume: bool,
}

/// Arguments of `infimix experiment himmelblau`.
#[derive(Debug, Parser)]
pub struct DpArgs {
    /// Seeds (runs) per problem.
    #[arg(long, default_value_t = 50)]
    pub seeds: u64,
    /// Evaluation budget of each run (the CEC 2013 budget for Himmelblau).
    #[arg(long, default_value_t = 50_000)]
    pub budget: usize,
    /// Output directory.
    #[arg(long, default_value = "out/himmelblau")]
    pub out: PathBuf,
    /// Continue after a crash or a kill: the runs already saved in
    /// OUT/checkpoint.cbor (written after every run) are not run again, and the
    /// results are those of an uninterrupted experiment.
    #[arg(long)]
    pub resume: bool,
}

/// One run of the thesis protocol: per-iteration mean reward and components, and
/// the final sub-policy means.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct ThesisRun {
    mean_reward: Vec<f64>,
    components: Vec<f64>,
    solutions: Vec<Solution>,
}

fn thesis_run(args: &ThesisArgs, alpha_0: f64, seed: u64) -> Result<ThesisRun> {
    let p = Himmelblau::new();
    let params = DpRepsThesisParams {
        alpha_0,
        iterations: args.iterations,
        samples: args.samples,
        sweeps: args.sweeps,
        ..Default::default()
    };
    let a = params.build(p.bounds().clone(), seed)?;
    let options = RunOptions {
        max_iterations: Some(args.iterations),
        ..RunOptions::default()
    };
    let session = drive(a, &p, options, &mut infimix::search::session::Unobserved)?;
    Ok(ThesisRun {
        mean_reward: session.trace().iter().map(|d| d.mean_reward).collect(),
        components: session
            .trace()
            .iter()
            .map(|d| d.components as f64)
            .collect(),
        solutions: session.solutions(),
    })
}

/// A run of `experiment himmelblau-thesis`: the thesis's algorithm at one
/// alpha_0, or dp-reps.
#[derive(Debug, Clone, Copy)]
enum ThesisJob {
    Thesis { alpha_0: f64, seed: u64 },
    DpReps { seed: u64 },
}

/// The result of a [`ThesisJob`].
#[derive(Debug, Clone, Serialize, Deserialize)]
enum ThesisJobRun {
    Thesis(ThesisRun),
    DpReps(DpRun),
}

fn quantiles(runs: &[Vec<f64>]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let len = runs.iter().map(|r| r.len()).min().unwrap_or(0);
    let q = |v: &mut Vec<f64>, f: f64| {
        v.sort_by(|a, b| a.total_cmp(b));
        v[((v.len() - 1) as f64 * f).round() as usize]
    };
    let mut out = (Vec::new(), Vec::new(), Vec::new());
    for t in 0..len {
        let mut col: Vec<f64> = runs.iter().map(|r| r[t]).collect();
        out.0.push(q(&mut col, 0.5));
        out.1.push(q(&mut col, 0.25));
        out.2.push(q(&mut col, 0.75));
    }
    out
}

#[derive(Serialize)]
struct ThesisSummary {
    alpha_0: f64,
    seeds: u64,
    /// Runs that found 0, 1, 2, 3, 4 zeros (a sub-policy mean within 0.1).
    zeros_found_histogram: [usize; 5],
    mean_zeros_found: f64,
}

/// The alpha_0 of the thesis's runs (sections 6.3.1 to 6.3.3).
const THESIS_ALPHAS: [f64; 3] = [10.0, 15.0, 11.0];

/// `infimix experiment himmelblau-thesis`.
pub fn run_thesis(args: &ThesisArgs, reporter: &dyn Reporter) -> Result<()> {
    at_least_one("seeds", args.seeds)?;
    create_out(&args.out)?;
    let zeros = Himmelblau::new().known_optima().unwrap_or_default();
    let alphas = THESIS_ALPHAS;
    let n = args.seeds as usize;
    // Every alpha_0's seeds, then dp-reps's.
    let jobs: Vec<ThesisJob> = alphas
        .iter()
        .flat_map(|&alpha_0| (0..args.seeds).map(move |seed| ThesisJob::Thesis { alpha_0, seed }))
        .chain((0..args.seeds).map(|seed| ThesisJob::DpReps { seed }))
        .collect();
    let key = serde_json::json!({
        "seeds": args.seeds,
        "iterations": args.iterations,
        "samples": args.samples,
        "sweeps": args.sweeps,
        "budget": args.budget,
    });
    let all = run_resumable(
        Checkpoint {
            out: &args.out,
            resume: args.resume,
            kind: "experiment himmelblau-thesis",
            key,
        },
        &jobs,
        reporter,
        |job| match *job {
            ThesisJob::Thesis { alpha_0, seed } => {
                thesis_run(args, alpha_0, seed).map(ThesisJobRun::Thesis)
            }
            ThesisJob::DpReps { seed } => {
                dp_run(&Himmelblau::new(), seed, args.budget).map(ThesisJobRun::DpReps)
            }
        },
    )?;
    let (mut runs, mut dp) = (Vec::new(), Vec::new());
    for r in all {
        match r {
            ThesisJobRun::Thesis(t) => runs.push(t),
            ThesisJobRun::DpReps(d) => dp.push(d),
        }
    }
    let command = format!(
        "infimix experiment himmelblau-thesis --seeds {} --iterations {} --samples {} --sweeps {} --budget {}",
        args.seeds, args.iterations, args.samples, args.sweeps, args.budget
    );
    let protocol = format!(
        "Protocol: {} iterations of {} samples, one global REPS dual with epsilon = 0.1, {} uncollapsed \
Gibbs sweeps per iteration with the REPS weights in the component posteriors only, prior NIW(0, 4.5, I, 3), \
fixed alpha_0 (the thesis: 100 iterations, 500 samples, 150 sweeps). dp-reps: default hyperparameters, \
{} evaluations per run. Seeds 0 to {}.",
        args.iterations,
        args.samples,
        args.sweeps,
        args.budget,
        args.seeds - 1
    );
    let mut md = String::new();
    writeln!(
        md,
        "# The thesis's infinite-mixture REPS on Himmelblau (sections 5.2, 6.3)\n"
    )?;
    writeln!(md, "{protocol} Command: `{command}`.\n")?;
    let mut summaries = Vec::new();
    let mut report = Report::new("The thesis's infinite-mixture REPS on Himmelblau");
    report.key_values(&[
        ("seeds per alpha_0", format!("0 .. {}", args.seeds - 1)),
        ("alpha_0", format!("{alphas:?}")),
        ("iterations", args.iterations.to_string()),
        ("samples per iteration", args.samples.to_string()),
        ("Gibbs sweeps per iteration", args.sweeps.to_string()),
        ("dp-reps budget per run", args.budget.to_string()),
    ]);
    report.paragraph(&protocol);
    report.code(&command);
    let mut csv_rows = Vec::new();
    for (ai, &alpha) in alphas.iter().enumerate() {
        let mine = &runs[ai * n..(ai + 1) * n];
        let rewards: Vec<Vec<f64>> = mine.iter().map(|r| r.mean_reward.clone()).collect();
        let comps: Vec<Vec<f64>> = mine.iter().map(|r| r.components.clone()).collect();
        let (m1, a1, b1) = quantiles(&rewards);
        let (m2, a2, b2) = quantiles(&comps);
        let fig = TraceFigure {
            x_desc: "iteration".into(),
            title: format!(
                "dp-reps-thesis, alpha_0 = {alpha}: median and quartiles over {} seeds (x: iteration)",
                args.seeds
            ),
            panels: vec![
                Panel {
                    y_desc: "average reward".into(),
                    bands: vec![Band {
                        label: "average reward".into(),
                        colour: colour(0),
                        median: m1,
                        q1: a1,
                        q3: b1,
                    }],
                    reference: Some((0.0, "optimum".into())),
                    y_range: None,
                },
                Panel {
                    y_desc: "mixture components".into(),
                    bands: vec![Band {
                        label: "components".into(),
                        colour: colour(1),
                        median: m2,
                        q1: a2,
                        q3: b2,
                    }],
                    reference: Some((4.0, "zeros".into())),
                    y_range: None,
                },
            ],
        };
        plot::save(&args.out.join(format!("thesis-alpha{alpha}.png")), &fig)?;
        writeln!(
            md,
            "## alpha_0 = {alpha}\n\n![trace](thesis-alpha{alpha}.png)\n"
        )?;
        writeln!(
            md,
            "Final sub-policy means of seed 0 (weight >= 5%), against the zeros (like Tables 6.2 to 6.4):\n"
        )?;
        writeln!(
            md,
            "| zero | nearest sub-policy mean | distance |\n|---|---|---|"
        )?;
        let mut table = Vec::new();
        for z in &zeros {
            let near = mine[0]
                .solutions
                .iter()
                .min_by(|a, b| dist(&a.x, z).total_cmp(&dist(&b.x, z)));
            let zero = format!("({:.4}, {:.4})", z[0], z[1]);
            let row = match near {
                Some(s) => vec![
                    zero,
                    format!("({:.4}, {:.4})", s.x[0], s.x[1]),
                    format!("{:.3}", dist(&s.x, z)),
                ],
                None => vec![zero, "none".into(), String::new()],
            };
            writeln!(md, "| {} | {} | {} |", row[0], row[1], row[2])?;
            table.push(row);
        }
        let mut hist = [0usize; 5];
        for (seed, r) in mine.iter().enumerate() {
            let k = optima_reached(&zeros, &r.solutions, 0.1, f64::NEG_INFINITY);
            hist[k] += 1;
            csv_rows.push(csv_row(
                &format!("dp-reps-thesis, alpha_0 = {alpha}"),
                seed,
                k,
                r,
            ));
        }
        let mean = mean_found(&hist, args.seeds);
        writeln!(
            md,
            "\nOver {} seeds, zeros found within 0.1 (runs with 0/1/2/3/4): {hist:?}, mean {mean:.2}.\n",
            args.seeds
        )?;
        report.heading(&format!("alpha_0 = {alpha}"));
        report.figure(
            &format!(
                "Average reward and mixture components per iteration: median and quartiles over {} seeds.",
                args.seeds
            ),
            &fig,
        )?;
        report.paragraph(
            "Final sub-policy means of seed 0 (weight >= 5%), against the zeros (like Tables 6.2 to 6.4):",
        );
        report.table(&["zero", "nearest sub-policy mean", "distance"], &table);
        report.paragraph(&format!(
            "Over {} seeds, zeros found within 0.1 (runs with 0/1/2/3/4): {hist:?}, mean {mean:.2}.",
            args.seeds
        ));
        summaries.push(ThesisSummary {
            alpha_0: alpha,
            seeds: args.seeds,
            zeros_found_histogram: hist,
            mean_zeros_found: mean,
        });
    }
    // dp-reps on the same problem and seeds, for comparison.
    let mut hist = [0usize; 5];
    for r in &dp {
        hist[r.found] += 1;
        csv_rows.push(vec![
            "dp-reps".into(),
            r.seed.to_string(),
            r.found.to_string(),
            String::new(),
            String::new(),
            r.solutions.to_string(),
            r.evaluations.to_string(),
        ]);
    }
    let mean = mean_found(&hist, args.seeds);
    writeln!(md, "## dp-reps (infimix's default) on the same seeds\n")?;
    writeln!(
        md,
        "Zeros found to |f| <= 1e-4 within 0.1 (runs with 0/1/2/3/4): {hist:?}, mean {mean:.2}.\n"
    )?;
    writeln!(
        md,
        "| algorithm | runs with 0 / 1 / 2 / 3 / 4 zeros | mean zeros found |\n|---|---|---|"
    )?;
    let mut rows = Vec::new();
    for s in &summaries {
        let row = vec![
            format!("dp-reps-thesis, alpha_0 = {}", s.alpha_0),
            format!("{:?}", s.zeros_found_histogram),
            format!("{:.2}", s.mean_zeros_found),
        ];
        writeln!(md, "| {} | {} | {} |", row[0], row[1], row[2])?;
        rows.push(row);
    }
    writeln!(md, "| dp-reps | {hist:?} | {mean:.2} |")?;
    rows.push(vec![
        "dp-reps".into(),
        format!("{hist:?}"),
        format!("{mean:.2}"),
    ]);
    report.heading("dp-reps (infimix's default) on the same seeds");
    report.paragraph(
        "Zeros found: the thesis's runs within 0.1 by a sub-policy mean; dp-reps's by a reported \
solution within 0.1 with |f| <= 1e-4.",
    );
    report.table(
        &[
            "algorithm",
            "runs with 0 / 1 / 2 / 3 / 4 zeros",
            "mean zeros found",
        ],
        &rows,
    );
    write::write_bytes(&args.out.join("summary.md"), md.as_bytes())?;
    write::write_json(&args.out.join("summary.json"), &summaries)?;
    infimix_io::csv::write_csv(
        &args.out.join("runs.csv"),
        &[
            "algorithm",
            "seed",
            "zeros_found",
            "final_mean_reward",
            "final_components",
            "solutions",
            "evaluations",
        ],
        &csv_rows,
    )?;
    report.write(&args.out.join("report.html"))?;
    print!("{md}");
    Ok(())
}

/// The mean number of zeros found, from the histogram over `seeds` runs.
fn mean_found(hist: &[usize; 5], seeds: u64) -> f64 {
    hist.iter()
        .enumerate()
        .map(|(k, c)| (k * c) as f64)
        .sum::<f64>()
        / seeds as f64
}

/// A row of runs.csv for a thesis run.
fn csv_row(algorithm: &str, seed: usize, found: usize, r: &ThesisRun) -> Vec<String> {
    vec![
        algorithm.to_string(),
        seed.to_string(),
        found.to_string(),
        r.mean_reward
            .last()
            .map_or(String::new(), |v| format!("{v:.6}")),
        r.components.last().map_or(String::new(), |v| v.to_string()),
        r.solutions.len().to_string(),
        String::new(),
    ]
}

/// One dp-reps run scored against the known optima.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct DpRun {
    seed: u64,
    found: usize,
    /// Evaluations when all optima were first reported.
    evaluations_to_all: Option<usize>,
    evaluations: usize,
    solutions: usize,
    /// Solutions that repeat an optimum another solution already reports.
    duplicates: usize,
    /// Solutions more than 1e-2 worse than the optimum.
    false_modes: usize,
    seconds: f64,
}

fn dp_run(p: &dyn Problem, seed: u64, budget: usize) -> Result<DpRun> {
    let t = std::time::Instant::now();
    let optima = p.known_optima().unwrap_or_default();
    let best = p.best_value().unwrap_or(0.0);
    let a = DpRepsParams::default().build(p.bounds().clone(), seed)?;
    let options = RunOptions {
        final_batch: FinalBatch::Skip,
        ..RunOptions::budget(budget)
    };
    let mut at = None;
    let session = drive(
        a,
        p,
        options,
        &mut |s: &infimix::search::session::Session<_>, _: &TellOutcome| {
            if at.is_none()
                && optima_reached(&optima, &s.solutions(), 0.1, best - 1e-4) == optima.len()
            {
                at = Some(s.evaluations());
            }
            Ok(ControlFlow::Continue(()))
        },
    )?;
    let sols = session.solutions();
    let mut duplicates = 0;
    for o in &optima {
        let near = sols.iter().filter(|s| dist(&s.x, o) < 0.1).count();
        duplicates += near.saturating_sub(1);
    }
    Ok(DpRun {
        seed,
        found: optima_reached(&optima, &sols, 0.1, best - 1e-4),
        evaluations_to_all: at,
        evaluations: session.evaluations(),
        solutions: sols.len(),
        duplicates,
        false_modes: sols.iter().filter(|s| s.reward < best - 1e-2).count(),
        seconds: t.elapsed().as_secs_f64(),
    })
}

/// `infimix experiment himmelblau`: dp-reps over many seeds on Himmelblau and on
/// as many rotated and shifted variants.
pub fn run_dp(args: &DpArgs, reporter: &dyn Reporter) -> Result<()> {
    at_least_one("seeds", args.seeds)?;
    create_out(&args.out)?;
    let n = args.seeds;
    // Himmelblau's seeds, then the variants'.
    let jobs: Vec<(bool, u64)> = (0..n)
        .map(|s| (false, s))
        .chain((0..n).map(|s| (true, s)))
        .collect();
    let runs: Vec<DpRun> = run_resumable(
        Checkpoint {
            out: &args.out,
            resume: args.resume,
            kind: "experiment himmelblau",
            key: serde_json::json!({ "seeds": n, "budget": args.budget }),
        },
        &jobs,
        reporter,
        |&(variant, s)| {
            if variant {
                dp_run(&HimmelblauVariant::from_seed(s), s, args.budget)
            } else {
                dp_run(&Himmelblau::new(), s, args.budget)
            }
        },
    )?;
    let mut md = String::new();
    writeln!(md, "# dp-reps on Himmelblau: every zero, every seed\n")?;
    writeln!(
        md,
        "Command: `infimix experiment himmelblau --seeds {n} --budget {}`. A zero is found when a reported solution lies within 0.1 of it with |f| <= 1e-4.\n",
        args.budget
    )?;
    writeln!(
        md,
        "| problem | runs with all 4 zeros | median evaluations to all 4 | max evaluations to all 4 | duplicates | false modes | median seconds per run |\n|---|---|---|---|---|---|---|"
    )?;
    for (name, part) in [
        ("himmelblau", &runs[..n as usize]),
        (
            "rotated and shifted variants (seed = run)",
            &runs[n as usize..],
        ),
    ] {
        let all = part.iter().filter(|r| r.found == 4).count();
        let mut evals: Vec<usize> = part.iter().filter_map(|r| r.evaluations_to_all).collect();
        evals.sort();
        let mut secs: Vec<f64> = part.iter().map(|r| r.seconds).collect();
        secs.sort_by(|a, b| a.total_cmp(b));
        writeln!(
            md,
            "| {name} | {all} / {n} | {} | {} | {} | {} | {:.3} |",
            evals
                .get(evals.len() / 2)
                .map_or("-".into(), |v| v.to_string()),
            evals.last().map_or("-".into(), |v| v.to_string()),
            part.iter().map(|r| r.duplicates).sum::<usize>(),
            part.iter().map(|r| r.false_modes).sum::<usize>(),
            secs.get(secs.len() / 2).copied().unwrap_or(0.0)
        )?;
    }
    write::write_bytes(&args.out.join("summary.md"), md.as_bytes())?;
    write::write_json(&args.out.join("runs.json"), &runs)?;
    write_dp_report(args, &runs)?;
    print!("{md}");
    Ok(())
}

/// Writes OUT/report.html (self-contained) and OUT/evaluations.png: per run,
/// sorted, the evaluations dp-reps needed to report all four zeros.
fn write_dp_report(args: &DpArgs, runs: &[DpRun]) -> Result<()> {
    let n = args.seeds as usize;
    let sorted = |part: &[DpRun]| -> Vec<f64> {
        let mut v: Vec<f64> = part
            .iter()
            .map(|r| {
                r.evaluations_to_all
                    .map_or(args.budget as f64, |e| e as f64)
            })
            .collect();
        v.sort_by(|a, b| a.total_cmp(b));
        v
    };
    let band = |label: &str, k: usize, v: Vec<f64>| Band {
        label: label.into(),
        colour: colour(k),
        median: v.clone(),
        q1: v.clone(),
        q3: v,
    };
    let fig = TraceFigure {
        title: format!(
            "dp-reps: evaluations to report all four zeros, {n} seeds (budget {} when not all found)",
            args.budget
        ),
        x_desc: "run, sorted by evaluations".into(),
        panels: vec![Panel {
            y_desc: "evaluations".into(),
            bands: vec![
                band("himmelblau", 0, sorted(&runs[..n])),
                band("rotated and shifted variants", 1, sorted(&runs[n..])),
            ],
            reference: None,
            y_range: None,
        }],
    };
    plot::save(&args.out.join("evaluations.png"), &fig)?;
    let mut r = Report::new("dp-reps on Himmelblau: every zero, every seed");
    r.key_values(&[
        ("algorithm", "dp-reps (default hyperparameters)".into()),
        (
            "seeds (runs per problem)",
            format!("0 .. {}", n.saturating_sub(1)),
        ),
        ("budget per run", args.budget.to_string()),
    ]);
    r.code(&format!(
        "infimix experiment himmelblau --seeds {} --budget {}",
        args.seeds, args.budget
    ));
    r.figure(
        "Evaluations until all four zeros were reported (|f| <= 1e-4 within 0.1), per run, sorted.",
        &fig,
    )?;
    r.heading("Runs");
    let rows: Vec<Vec<String>> = runs
        .iter()
        .enumerate()
        .map(|(i, x)| {
            vec![
                if i < n {
                    "himmelblau".into()
                } else {
                    format!("variant {}", x.seed)
                },
                x.seed.to_string(),
                x.found.to_string(),
                x.evaluations_to_all.map_or("-".into(), |e| e.to_string()),
                x.evaluations.to_string(),
                x.solutions.to_string(),
                x.duplicates.to_string(),
                x.false_modes.to_string(),
                format!("{:.3}", x.seconds),
            ]
        })
        .collect();
    r.table(
        &[
            "problem",
            "seed",
            "zeros found",
            "evaluations to all",
            "evaluations",
            "solutions",
            "duplicates",
            "false modes",
            "seconds",
        ],
        &rows,
    );
    r.write(&args.out.join("report.html"))
}
