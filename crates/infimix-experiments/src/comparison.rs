//! `infimix experiment comparison`: the baselines (`reps`, `hireps`, `ladips`)
//! against the infinite-mixture methods (`dp-reps-thesis`, `dp-reps`) in one
//! harness, on Himmelblau (many seeds: optima found, evaluations needed to find
//! them all) and on CEC 2013 niching problems (peak ratio), written to
//! `comparison.md` with a figure of the optima found against evaluations.
//!
//! Scoring is the same for every algorithm: the points an algorithm reports
//! ([`AskTell::solutions`](infimix::search::ask_tell::AskTell::solutions)) are re-evaluated by the scorer (not counted in the
//! budget), as the CEC 2013 reference code `how_many_goptima` does, so that an
//! algorithm that reports a mean with an estimated reward is scored on the
//! mean's true reward.

use crate::{Checkpoint, Reporter, create_out, run_resumable, thread_pool};
use anyhow::{Context as _, Result, anyhow, bail};
use clap::Parser;
use infimix::metrics::niching::{ACCURACY_LEVELS, optima_reached, peak_ratio, success_rate};
use infimix::problems::Problem;
use infimix::problems::cec2013::Cec2013;
use infimix::problems::himmelblau::Himmelblau;
use infimix::search::ask_tell::Solution;
use infimix::search::registry::{Algorithm, AlgorithmParams};
use infimix::search::session::{FinalBatch, RunOptions, Session, TellOutcome, Unobserved, drive};
use infimix_io::figures::{self as plot, Figure, colour};
use infimix_io::report::Report;
use infimix_io::{csv, write};
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::path::PathBuf;

/// The algorithms compared by default.
pub const DEFAULT_ALGORITHMS: &str =
    "reps,hireps:4,hireps:8,hireps:16,ladips:4,ladips:8,ladips:16,dp-reps-thesis,dp-reps";

/// Arguments of `infimix experiment comparison`.
#[derive(Debug, Parser)]
#[command(
    long_about = "Compare the baselines (reps, hireps, ladips) with dp-reps-thesis and dp-reps \
in one harness: Himmelblau over --seeds seeds (optima found at |f| <= 1e-4 within 0.1, \
evaluations needed to find all four, --budget evaluations) and CEC 2013 problems --problems \
over --runs runs each (peak ratio at 1e-4, each run to the problem's MaxFEs in whole batches). Writes \
comparison.md, comparison.json, report.html, CSV files and figures/comparison-himmelblau.png \
under --out.\n\n\
Every finished run is saved to OUT/checkpoint.cbor; --resume continues a killed \
experiment to the results of an uninterrupted one.\n\n\
Example:\n  infimix experiment comparison --runs 10 --out docs"
)]
pub struct Args {
    /// The algorithms, comma separated (hireps:K and ladips:K set K).
    #[arg(long, default_value = DEFAULT_ALGORITHMS)]
    pub algos: String,
    /// Himmelblau seeds per algorithm.
    #[arg(long, default_value_t = 50)]
    pub seeds: u64,
    /// Evaluation budget of each Himmelblau run.
    #[arg(long, default_value_t = 50_000)]
    pub budget: usize,
    /// CEC 2013 problems: numbers and ranges, e.g. 1-10; "none" skips them.
    #[arg(long, default_value = "1-10")]
    pub problems: String,
    /// Runs per CEC 2013 problem and algorithm (the protocol asks for 50).
    #[arg(long, default_value_t = 50)]
    pub runs: usize,
    /// Worker threads (default: all cores); the results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Directory of the CEC 2013 data files (needed for problems 11..20).
    #[arg(long, value_name = "DIR")]
    pub cec_data: Option<PathBuf>,
    /// Output directory: comparison.md, comparison.json, report.html,
    /// himmelblau.csv, cec2013.csv, figures/comparison-*.png.
    #[arg(long, default_value = "out/comparison")]
    pub out: PathBuf,
    /// Continue after a crash or a kill: the runs already saved in
    /// OUT/checkpoint.cbor (written after every run) are not run again, and the
    /// results are those of an uninterrupted experiment.
    #[arg(long)]
    pub resume: bool,
}

/// One Himmelblau run.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct HimmelblauRun {
    algorithm: String,
    seed: u64,
    /// Optima found at the end.
    found: usize,
    /// Evaluations when all four were first found.
    evaluations_to_all: Option<usize>,
    /// Evaluations used (the run ends at the budget or when the algorithm stops).
    evaluations: usize,
    /// (evaluations, optima found) after every iteration where the count changed.
    trace: Vec<(usize, usize)>,
    seconds: f64,
    /// The error that ended the run early, if any (the run then counts as
    /// finding nothing).
    error: Option<String>,
}

/// One CEC 2013 run.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct CecRun {
    algorithm: String,
    problem: usize,
    run: usize,
    evaluations: usize,
    /// Global optima found at each accuracy level.
    found: Vec<usize>,
    seconds: f64,
    /// The error that ended the run early, if any (it then counts as finding nothing).
    error: Option<String>,
}

/// Himmelblau optima with a reported point within 0.1 whose true |f| <= 1e-4
/// (the reported points evaluated again: baselines report estimates).
fn himmelblau_found(p: &Himmelblau, optima: &[Vec<f64>], sols: &[Solution]) -> usize {
    let evaluated: Vec<Solution> = sols
        .iter()
        .map(|s| Solution {
            reward: p.evaluate(&s.x),
            ..s.clone()
        })
        .collect();
    optima_reached(optima, &evaluated, 0.1, -1e-4)
}

/// The options of a comparison run: `budget` evaluations in whole batches,
/// stopping when the algorithm does if `stop_on_algorithm`.
fn options(budget: usize, stop_on_algorithm: bool) -> RunOptions {
    RunOptions {
        final_batch: FinalBatch::Skip,
        stop_on_algorithm,
        keep_trace: false,
        ..RunOptions::budget(budget)
    }
}

fn himmelblau_run(algo: &str, seed: u64, budget: usize) -> Result<HimmelblauRun> {
    let t = std::time::Instant::now();
    let p = Himmelblau::new();
    let optima = p.known_optima().unwrap_or_default();
    let a = Algorithm::by_name(algo, p.bounds().clone(), seed)?;
    let mut trace = vec![(0usize, 0usize)];
    let mut at = None;
    let session = drive(
        a,
        &p,
        options(budget, true),
        &mut |s: &Session, _: &TellOutcome| {
            let f = himmelblau_found(&p, &optima, &s.solutions());
            if trace.last().is_some_and(|&(_, g)| g != f) {
                trace.push((s.evaluations(), f));
            }
            if at.is_none() && f == optima.len() {
                at = Some(s.evaluations());
            }
            Ok(ControlFlow::Continue(()))
        },
    )
    .with_context(|| format!("{algo} on himmelblau, seed {seed}"))?;
    Ok(HimmelblauRun {
        algorithm: algo.to_string(),
        seed,
        found: himmelblau_found(&p, &optima, &session.solutions()),
        evaluations_to_all: at,
        evaluations: session.evaluations(),
        trace,
        seconds: t.elapsed().as_secs_f64(),
        error: None,
    })
}

fn cec_run(algo: &str, p: &Cec2013, run: usize) -> Result<CecRun> {
    let t = std::time::Instant::now();
    let a = Algorithm::by_name(algo, p.bounds().clone(), run as u64)?;
    let session = drive(a, p, options(p.max_fes(), false), &mut Unobserved)
        .with_context(|| format!("{algo} on cec2013:{}, run {run}", p.problem()))?;
    let points: Vec<Vec<f64>> = session.solutions().into_iter().map(|s| s.x).collect();
    Ok(CecRun {
        algorithm: algo.to_string(),
        problem: p.problem(),
        run,
        evaluations: session.evaluations(),
        found: p.optima_found(&points)?,
        seconds: t.elapsed().as_secs_f64(),
        error: None,
    })
}

/// Mean optima found at each evaluation of `grid`, over the runs (a run keeps
/// its last count after it stopped).
fn mean_curve(runs: &[&HimmelblauRun], grid: &[usize]) -> Vec<f64> {
    grid.iter()
        .map(|&e| {
            runs.iter()
                .map(|r| {
                    r.trace
                        .iter()
                        .take_while(|(ev, _)| *ev <= e)
                        .last()
                        .map_or(0, |&(_, f)| f) as f64
                })
                .sum::<f64>()
                / runs.len().max(1) as f64
        })
        .collect()
}

/// Lines of y against x, one per algorithm.
struct LineFigure {
    title: String,
    x_desc: String,
    y_desc: String,
    x_max: f64,
    y_max: f64,
    series: Vec<(String, Vec<(f64, f64)>)>,
}

impl Figure for LineFigure {
    fn size(&self) -> (u32, u32) {
        (1000, 560)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing failed: {e:?}");
        root.fill(&WHITE).map_err(e)?;
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 20))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(56)
            .build_cartesian_2d(0f64..self.x_max, 0f64..self.y_max)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(self.x_desc.as_str())
            .y_desc(self.y_desc.as_str())
            .x_label_formatter(&|x| format!("{x:.0}"))
            .label_style(("sans-serif", 15))
            .light_line_style(TRANSPARENT)
            .bold_line_style(RGBColor(225, 225, 225))
            .draw()
            .map_err(e)?;
        for (k, (label, pts)) in self.series.iter().enumerate() {
            let c = colour(k);
            let style = if k >= 10 {
                c.stroke_width(1)
            } else {
                c.stroke_width(2)
            };
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), style))
                .map_err(e)?
                .label(label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(e)?;
        Ok(())
    }
}

fn parse_algos(s: &str) -> Result<Vec<String>> {
    let algos: Vec<String> = s
        .split(',')
        .map(str::trim)
        .filter(|a| !a.is_empty())
        .map(String::from)
        .collect();
    if algos.is_empty() {
        bail!("--algos is empty; give e.g. {DEFAULT_ALGORITHMS}");
    }
    for a in &algos {
        a.parse::<AlgorithmParams>()
            .map_err(|e| anyhow!("--algos: {e}"))?;
    }
    Ok(algos)
}

fn median(v: &mut [usize]) -> Option<usize> {
    v.sort_unstable();
    v.get(v.len() / 2).copied()
}

/// `infimix experiment comparison`.
pub fn run(args: &Args, reporter: &dyn Reporter) -> Result<()> {
    let algos = parse_algos(&args.algos)?;
    let problems = if args.problems.trim() == "none" {
        Vec::new()
    } else {
        crate::niching::parse_problems(&args.problems)?
    };
    if args.seeds == 0 && problems.is_empty() {
        bail!("nothing to run: --seeds 0 and --problems none");
    }
    if !problems.is_empty() && args.runs == 0 {
        bail!("--runs must be at least 1 (or --problems none)");
    }
    let pool = thread_pool(args.threads)?;
    let instances = crate::niching::cec_problems(&problems, args.cec_data.as_deref())?;
    create_out(&args.out.join("figures"))?;
    let started = std::time::Instant::now();

    // Himmelblau's runs, then CEC 2013's; a failed run is recorded as such.
    let jobs: Vec<Job> = (0..algos.len())
        .flat_map(|a| (0..args.seeds).map(move |s| Job::Himmelblau(a, s)))
        .chain((0..algos.len()).flat_map(|a| {
            (0..instances.len()).flat_map(move |i| (0..args.runs).map(move |r| Job::Cec(a, i, r)))
        }))
        .collect();
    let key = serde_json::json!({
        "algorithms": algos,
        "seeds": args.seeds,
        "budget": args.budget,
        "problems": problems,
        "runs": args.runs,
    });
    let all = pool.install(|| {
        run_resumable(
            Checkpoint {
                out: &args.out,
                resume: args.resume,
                kind: "experiment comparison",
                key,
            },
            &jobs,
            reporter,
            |&job| -> Result<JobRun> {
                Ok(match job {
                    Job::Himmelblau(a, s) => JobRun::Himmelblau(
                        himmelblau_run(&algos[a], s, args.budget).unwrap_or_else(|e| {
                            HimmelblauRun {
                                algorithm: algos[a].clone(),
                                seed: s,
                                found: 0,
                                evaluations_to_all: None,
                                evaluations: 0,
                                trace: vec![(0, 0)],
                                seconds: 0.0,
                                error: Some(format!("{e:#}")),
                            }
                        }),
                    ),
                    Job::Cec(a, i, r) => {
                        JobRun::Cec(cec_run(&algos[a], &instances[i], r).unwrap_or_else(|e| {
                            CecRun {
                                algorithm: algos[a].clone(),
                                problem: instances[i].problem(),
                                run: r,
                                evaluations: 0,
                                found: vec![0; ACCURACY_LEVELS.len()],
                                seconds: 0.0,
                                error: Some(format!("{e:#}")),
                            }
                        }))
                    }
                })
            },
        )
    })?;
    let wall = started.elapsed().as_secs_f64();
    let (mut hb, mut cec) = (Vec::new(), Vec::new());
    for r in all {
        match r {
            JobRun::Himmelblau(h) => hb.push(h),
            JobRun::Cec(c) => cec.push(c),
        }
    }

    // The figure.
    let grid: Vec<usize> = (0..=200).map(|i| i * args.budget / 200).collect();
    let series = algos
        .iter()
        .map(|a| {
            let mine: Vec<&HimmelblauRun> = hb.iter().filter(|r| &r.algorithm == a).collect();
            let ys = mean_curve(&mine, &grid);
            (
                a.clone(),
                grid.iter()
                    .zip(ys)
                    .map(|(&x, y)| (x as f64, y))
                    .collect::<Vec<_>>(),
            )
        })
        .collect();
    let fig = LineFigure {
        title: format!(
            "Himmelblau: optima found (|f| <= 1e-4 within 0.1), mean over {} seeds",
            args.seeds
        ),
        x_desc: "evaluations".into(),
        y_desc: "optima found (of 4)".into(),
        x_max: args.budget as f64,
        y_max: 4.2,
        series,
    };
    if args.seeds > 0 {
        plot::save(&args.out.join("figures/comparison-himmelblau.png"), &fig)?;
    }
    let (md, html) = report(args, &algos, &instances, &hb, &cec, wall, &pool, &fig)?;
    write::write_bytes(&args.out.join("comparison.md"), md.as_bytes())?;
    html.write(&args.out.join("report.html"))?;
    write_csvs(args, &hb, &cec)?;
    #[derive(Serialize)]
    struct Out<'a> {
        algorithms: &'a [String],
        seeds: u64,
        budget: usize,
        runs: usize,
        problems: &'a [usize],
        accuracy_levels: &'a [f64],
        wall_seconds: f64,
        himmelblau: &'a [HimmelblauRun],
        cec2013: &'a [CecRun],
    }
    write::write_json(
        &args.out.join("comparison.json"),
        &Out {
            algorithms: &algos,
            seeds: args.seeds,
            budget: args.budget,
            runs: args.runs,
            problems: &problems,
            accuracy_levels: &ACCURACY_LEVELS,
            wall_seconds: wall,
            himmelblau: &hb,
            cec2013: &cec,
        },
    )?;
    print!("{md}");
    Ok(())
}

/// A run of the comparison: (algorithm, seed) on Himmelblau or (algorithm,
/// problem, run) on CEC 2013, indices into the lists of the command line.
#[derive(Debug, Clone, Copy)]
enum Job {
    Himmelblau(usize, u64),
    Cec(usize, usize, usize),
}

/// The result of a [`Job`].
#[derive(Debug, Clone, Serialize, Deserialize)]
enum JobRun {
    Himmelblau(HimmelblauRun),
    Cec(CecRun),
}

/// OUT/himmelblau.csv and OUT/cec2013.csv: one row per run.
fn write_csvs(args: &Args, hb: &[HimmelblauRun], cec: &[CecRun]) -> Result<()> {
    let opt = |v: Option<usize>| v.map_or(String::new(), |v| v.to_string());
    let rows: Vec<Vec<String>> = hb
        .iter()
        .map(|r| {
            vec![
                r.algorithm.clone(),
                r.seed.to_string(),
                r.found.to_string(),
                opt(r.evaluations_to_all),
                r.evaluations.to_string(),
                format!("{:.3}", r.seconds),
                r.error.clone().unwrap_or_default(),
            ]
        })
        .collect();
    csv::write_csv(
        &args.out.join("himmelblau.csv"),
        &[
            "algorithm",
            "seed",
            "optima_found",
            "evaluations_to_all",
            "evaluations",
            "seconds",
            "error",
        ],
        &rows,
    )?;
    let levels: Vec<String> = ACCURACY_LEVELS
        .iter()
        .map(|e| format!("found_at_{e:e}"))
        .collect();
    let mut header = vec!["algorithm", "problem", "run", "evaluations"];
    header.extend(levels.iter().map(String::as_str));
    header.extend(["seconds", "error"]);
    let rows: Vec<Vec<String>> = cec
        .iter()
        .map(|r| {
            let mut row = vec![
                r.algorithm.clone(),
                r.problem.to_string(),
                r.run.to_string(),
                r.evaluations.to_string(),
            ];
            row.extend(r.found.iter().map(|f| f.to_string()));
            row.push(format!("{:.3}", r.seconds));
            row.push(r.error.clone().unwrap_or_default());
            row
        })
        .collect();
    csv::write_csv(&args.out.join("cec2013.csv"), &header, &rows)
}

/// comparison.md and report.html: the same tables.
#[allow(clippy::too_many_arguments)]
fn report(
    args: &Args,
    algos: &[String],
    instances: &[Cec2013],
    hb: &[HimmelblauRun],
    cec: &[CecRun],
    wall: f64,
    pool: &rayon::ThreadPool,
    fig: &LineFigure,
) -> Result<(String, Report)> {
    let mut html = Report::new("Baselines against the infinite mixture");
    let command = format!(
        "infimix experiment comparison --algos {} --seeds {} --budget {} --problems {} --runs {} --out {}",
        args.algos,
        args.seeds,
        args.budget,
        args.problems,
        args.runs,
        args.out.display()
    );
    // f64's `sum` of nothing is -0.0, which would print as "-0 s".
    let run_seconds = |v: &mut dyn Iterator<Item = f64>| v.fold(0.0, |a, b| a + b);
    let hb_seconds = run_seconds(&mut hb.iter().map(|r| r.seconds));
    let cec_seconds = run_seconds(&mut cec.iter().map(|r| r.seconds));
    let mut md = String::new();
    writeln!(md, "# Baselines against the infinite mixture\n")?;
    writeln!(
        md,
        "Generated by `{command}` ({} threads, wall time {wall:.0} s; the runs took {hb_seconds:.0} s \
on Himmelblau and {cec_seconds:.0} s on CEC 2013, summed over threads). Every algorithm \
runs with its defaults and the seed of the run; the scorer re-evaluates the points each \
algorithm reports (not counted in the budget), as the CEC 2013 reference code does.\n",
        pool.current_num_threads(),
    )?;
    html.key_values(&[
        ("algorithms", algos.join(", ")),
        ("Himmelblau seeds per algorithm", args.seeds.to_string()),
        ("Himmelblau budget per run", args.budget.to_string()),
        ("CEC 2013 problems", args.problems.clone()),
        (
            "CEC 2013 runs per problem (run r: seed r)",
            args.runs.to_string(),
        ),
        ("threads", pool.current_num_threads().to_string()),
        ("wall time of this invocation", format!("{wall:.0} s")),
    ]);
    html.code(&command);
    html.paragraph(
        "Every algorithm runs with its defaults and the seed of the run; the scorer re-evaluates the \
points each algorithm reports (not counted in the budget), as the CEC 2013 reference code does.",
    );
    if args.seeds > 0 {
        let intro = format!(
            "{} seeds per algorithm, at most {} evaluations per run; a run also ends when the \
algorithm reports its own stop reason (converged, flat rewards, iteration limit). A zero of \
Himmelblau is found when a reported point lies within 0.1 of it with |f| <= 1e-4.",
            args.seeds, args.budget
        );
        writeln!(md, "## Himmelblau\n\n{intro}\n")?;
        let header = [
            "algorithm",
            "mean optima found",
            "runs with >= 2",
            "runs with all 4",
            "median evaluations to all 4",
            "max evaluations to all 4",
            "mean evaluations used",
            "mean s / run",
        ];
        let mut rows = Vec::new();
        for a in algos {
            let mine: Vec<&HimmelblauRun> = hb.iter().filter(|r| &r.algorithm == a).collect();
            let n = mine.len().max(1) as f64;
            let mean = mine.iter().map(|r| r.found as f64).sum::<f64>() / n;
            let two = mine.iter().filter(|r| r.found >= 2).count();
            let all = mine.iter().filter(|r| r.found == 4).count();
            let mut ev: Vec<usize> = mine.iter().filter_map(|r| r.evaluations_to_all).collect();
            let max = ev.iter().max().copied();
            let med = median(&mut ev);
            rows.push(vec![
                a.clone(),
                format!("{mean:.2}"),
                format!("{two} / {}", mine.len()),
                format!("{all} / {}", mine.len()),
                med.map_or("-".into(), |v| v.to_string()),
                max.map_or("-".into(), |v| v.to_string()),
                format!(
                    "{:.0}",
                    mine.iter().map(|r| r.evaluations as f64).sum::<f64>() / n
                ),
                format!("{:.3}", mine.iter().map(|r| r.seconds).sum::<f64>() / n),
            ]);
        }
        super::md_table(&mut md, &header, &rows)?;
        let note = "\"runs with all 4\" counts runs that found all four at some point and still \
report them at the end; the evaluations to all 4 are over the runs that ever found all four.";
        writeln!(
            md,
            "\n{note}\n\n![optima found against evaluations](figures/comparison-himmelblau.png)\n"
        )?;
        html.heading("Himmelblau");
        html.paragraph(&intro);
        html.table(&header, &rows);
        html.paragraph(note);
        html.figure(
            "Optima found against evaluations, mean over the seeds, per algorithm.",
            fig,
        )?;
    }
    if !instances.is_empty() {
        let l4 = ACCURACY_LEVELS.iter().position(|&e| e == 1e-4).unwrap_or(3);
        let intro = format!(
            "{} runs per problem and algorithm (run r uses seed r), each up to the problem's \
MaxFEs in whole batches (a final batch that does not fit is not evaluated, so a run may end a \
few evaluations short; the algorithms' own stop rules are ignored, as the protocol asks; \
`dp-reps-thesis` ends after its 100 iterations). Peak ratio at accuracy 1e-4 (the benchmark's headline level), \
scored by the official procedure on the reported points.",
            args.runs
        );
        writeln!(md, "## CEC 2013 niching problems\n\n{intro}\n")?;
        let heads: Vec<String> = std::iter::once("algorithm".to_string())
            .chain(
                instances
                    .iter()
                    .map(|p| format!("P{} ({})", p.problem(), p.n_global_optima())),
            )
            .chain(["mean PR", "mean SR", "mean s / run"].map(String::from))
            .collect();
        let header: Vec<&str> = heads.iter().map(String::as_str).collect();
        let mut rows = Vec::new();
        for a in algos {
            let mut row = vec![a.clone()];
            let (mut prs, mut srs) = (Vec::new(), Vec::new());
            let mut secs = Vec::new();
            for p in instances {
                let mine: Vec<&CecRun> = cec
                    .iter()
                    .filter(|r| &r.algorithm == a && r.problem == p.problem())
                    .collect();
                let f: Vec<usize> = mine.iter().map(|r| r.found[l4]).collect();
                let pr = peak_ratio(&f, p.n_global_optima())?;
                let sr = success_rate(&f, p.n_global_optima())?;
                secs.extend(mine.iter().map(|r| r.seconds));
                prs.push(pr);
                srs.push(sr);
                row.push(format!("{pr:.3}"));
            }
            let k = prs.len() as f64;
            row.push(format!("**{:.3}**", prs.iter().sum::<f64>() / k));
            row.push(format!("{:.3}", srs.iter().sum::<f64>() / k));
            row.push(format!(
                "{:.2}",
                secs.iter().sum::<f64>() / secs.len().max(1) as f64
            ));
            rows.push(row);
        }
        super::md_table(&mut md, &header, &rows)?;
        let note = "Column headers give the problem and its number of global optima. The peak ratio \
of a problem is the mean fraction of its global optima found per run; SR is the fraction of \
runs that found all of them. The other accuracy levels are in comparison.json and cec2013.csv.";
        writeln!(md, "\n{note}\n")?;
        html.heading("CEC 2013 niching problems");
        html.paragraph(&intro);
        let plain: Vec<Vec<String>> = rows
            .iter()
            .map(|r| r.iter().map(|c| c.replace("**", "")).collect())
            .collect();
        html.table(&header, &plain);
        html.paragraph(note);
    }
    let failed: Vec<String> = hb
        .iter()
        .filter_map(|r| r.error.clone())
        .chain(cec.iter().filter_map(|r| r.error.clone()))
        .collect();
    if failed.is_empty() {
        writeln!(md, "Every run completed without error.")?;
        html.paragraph("Every run completed without error.");
    } else {
        let intro = format!(
            "{} runs ended with an error and count as finding nothing:",
            failed.len()
        );
        writeln!(md, "## Failed runs\n\n{intro}\n")?;
        for e in &failed {
            writeln!(md, "- {e}")?;
        }
        html.heading("Failed runs");
        html.paragraph(&intro);
        html.code(&failed.join("\n"));
    }
    Ok((md, html))
}
