//! `infimix solve`: run a policy-search algorithm on a built-in problem and report
//! every solution it found.

use super::Context;
use crate::progress;
use anyhow::{Context as _, Result, bail};
use clap::Parser;
use infimix::linalg::euclidean;
use infimix::persist::StateFile;
use infimix::problems::Problem;
use infimix::problems::registry::{PROBLEM_NAMES, by_name};
use infimix::search::ask_tell::{AskTell, IterationDiagnostics, Solution, StopReason};
use infimix::search::config::RunConfig;
use infimix::search::registry;
use infimix::search::session::{ProblemEvaluator, Session, TellOutcome};
use infimix_io::csv;
use infimix_io::figures as plot;
use infimix_io::figures::landscape::{Landscape, Snapshot};
use infimix_io::lock::LockedFile;
use infimix_io::run_file::config_to_toml;
use infimix_io::write;
use serde::Serialize;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};

/// Arguments of `infimix solve`.
#[derive(Debug, Parser)]
#[command(
    about = "Find every good solution of a built-in problem",
    long_about = long_about()
)]
pub struct Args {
    #[command(flatten)]
    pub run: super::RunArgs,

    /// Write the run as JSON: solutions, evaluations, stop reasons and the
    /// per-iteration trace.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,

    /// Draw the landscape with the final search distribution and the solutions
    /// (2-D problems; .png or .svg).
    #[arg(long, value_name = "FILE")]
    pub plot: Option<PathBuf>,

    /// Worker threads for evaluating batches (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,

    /// Print the full effective configuration as a run file and exit.
    #[arg(long)]
    pub print_config: bool,

    /// Save the run's state to FILE after every iteration (atomically), so that
    /// `--resume` can continue it after a crash or a kill.
    #[arg(long, value_name = "FILE")]
    pub checkpoint: Option<PathBuf>,

    /// Continue the run saved in the --checkpoint file (start it if the file does
    /// not exist yet); the result is exactly that of an uninterrupted run.
    #[arg(long, requires = "checkpoint")]
    pub resume: bool,

    /// Write the solutions as CSV (x1..xd, reward), best first.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,

    /// Write a self-contained HTML report (figures embedded as SVG, tables, the
    /// configuration, version and seed).
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
}

/// One iteration of the trace, as written to JSON.
#[derive(Debug, Serialize)]
pub struct TraceRow {
    pub iteration: usize,
    pub evaluations: usize,
    pub mean_reward: f64,
    pub best_reward: f64,
    pub components: usize,
}

/// The JSON output of a run.
#[derive(Debug, Serialize)]
pub struct RunReport {
    pub version: &'static str,
    pub problem: String,
    pub algorithm: String,
    pub seed: u64,
    pub budget: usize,
    pub evaluations: usize,
    pub iterations: usize,
    pub stop_reasons: Vec<StopReason>,
    pub solutions: Vec<SolutionOut>,
    pub trace: Vec<TraceRow>,
}

/// A solution as written to JSON.
#[derive(Debug, Serialize)]
pub struct SolutionOut {
    pub x: Vec<f64>,
    pub reward: f64,
}

/// The long help: the problems and the algorithms of the registry.
fn long_about() -> String {
    format!(
        "Run a policy-search algorithm on a built-in problem and print the distinct solutions it \
found (rewards are maximised).\n\nProblems: {PROBLEM_NAMES} (cec2013:11..20 need --cec-data).\n\n\
Algorithms (--algo, or name = \"...\" in a run file's [algorithm] table):\n{}\n\
Example:\n  infimix solve --problem himmelblau --seed 1 --json run.json --plot run.png",
        registry::help()
    )
}

/// The distance from `x` to the nearest known optimum of `problem`, if it has any.
fn nearest_optimum(problem: &dyn Problem, x: &[f64]) -> Option<f64> {
    problem.known_optima().and_then(|o| {
        o.iter()
            .map(|o| euclidean(o, x))
            .min_by(|a, b| a.total_cmp(b))
    })
}

/// Prints the solutions as a table, with the nearest known optimum if any.
pub fn print_solutions(problem: &dyn Problem, solutions: &[Solution]) {
    println!("{} solution(s), best first:", solutions.len());
    for (i, s) in solutions.iter().enumerate() {
        let x: Vec<String> = s.x.iter().map(|v| format!("{v:>12.8}")).collect();
        match nearest_optimum(problem, &s.x) {
            Some(dist) => println!(
                "  {i:>3}  x = [{}]  reward = {:>13.6e}  distance to nearest optimum = {dist:.2e}",
                x.join(", "),
                s.reward
            ),
            None => println!(
                "  {i:>3}  x = [{}]  reward = {:>13.6e}",
                x.join(", "),
                s.reward
            ),
        }
    }
}

/// The effective configuration of a `solve`: the flags over the run file over
/// the defaults (the problem defaults to himmelblau).
fn effective_config(args: &Args) -> Result<RunConfig> {
    let mut spec = args.run.spec()?;
    spec.problem.get_or_insert_with(|| "himmelblau".to_string());
    let what = match (&args.run.config, &args.run.algo) {
        (Some(p), _) => format!("the run file {}", p.display()),
        (None, Some(a)) => format!("--algo {a}"),
        (None, None) => "the run".to_string(),
    };
    spec.resolve().with_context(|| what)
}

pub fn run(ctx: &Context, args: Args) -> Result<()> {
    let config = effective_config(&args)?;
    if args.print_config {
        print!(
            "# infimix {} run file: `infimix solve --config FILE`. Keys left out take their\n\
             # documented defaults (some depend on the dimension).\n{}",
            env!("CARGO_PKG_VERSION"),
            config_to_toml(&config)?
        );
        return Ok(());
    }
    let problem_name = config.problem.clone().unwrap_or_default();
    let algo_name = args
        .run
        .algo
        .clone()
        .unwrap_or_else(|| config.algorithm.name().to_string());
    let problem = by_name(&problem_name, args.run.cec_data.as_deref())
        .with_context(|| format!("--problem {problem_name} (choose one of: {PROBLEM_NAMES})"))?;
    let bounds = config.search_box(Some(problem.bounds()))?;
    check_solve_outputs(&args, bounds.dim())?;
    let budget = config.budget_or(infimix::search::config::DEFAULT_BUDGET);
    let pool = infimix_experiments::thread_pool(args.threads)?;
    let (mut session, mut checkpoint) = match &args.checkpoint {
        Some(path) => {
            let (session, lock) = open_checkpoint(path, args.resume, &config, &bounds)?;
            (session, Some(lock))
        }
        None => (
            config
                .new_session(bounds.clone())
                .with_context(|| format!("algorithm {algo_name}"))?,
            None,
        ),
    };
    let bar = progress::bar(budget as u64, "evaluations", ctx.quiet);
    bar.set_position(session.evaluations() as u64);
    let started = std::time::Instant::now();
    // After every tell: the progress bar, and the checkpoint when asked for.
    let mut observer = |s: &Session, _: &TellOutcome| -> infimix::Result<ControlFlow<()>> {
        bar.set_position(s.evaluations() as u64);
        if let Some(lock) = checkpoint.as_mut() {
            let state = StateFile::new(config.clone(), bounds.clone(), s.clone());
            state
                .to_text()
                .map_err(anyhow::Error::from)
                .and_then(|text| lock.write(text.as_bytes()))
                .map_err(|e| infimix::Error::input(format!("{e:#}")))?;
        }
        Ok(ControlFlow::Continue(()))
    };
    pool.install(|| {
        session.run(
            &mut ProblemEvaluator::parallel(problem.as_ref()),
            &mut observer,
        )
    })
    .with_context(|| format!("running {algo_name} on {problem_name}"))?;
    bar.finish_and_clear();
    let result = &session.result(&problem.name());
    let components = session.algorithm().components();
    let seconds = started.elapsed().as_secs_f64();
    println!(
        "{} on {}: {} evaluations, {} iterations in {:.2} s, stopped: {:?}",
        algo_name,
        problem_name,
        result.evaluations,
        result.iterations,
        seconds,
        result.stop_reasons
    );
    print_solutions(problem.as_ref(), &result.solutions);
    let report = RunReport {
        version: env!("CARGO_PKG_VERSION"),
        problem: problem_name.clone(),
        algorithm: algo_name.clone(),
        seed: config.seed,
        budget,
        evaluations: result.evaluations,
        iterations: result.iterations,
        stop_reasons: result.stop_reasons.clone(),
        solutions: result
            .solutions
            .iter()
            .map(|s| SolutionOut {
                x: s.x.clone(),
                reward: s.reward,
            })
            .collect(),
        trace: result
            .trace
            .iter()
            .map(|t| TraceRow {
                iteration: t.iteration,
                evaluations: t.evaluations,
                mean_reward: t.mean_reward,
                best_reward: t.best_reward,
                components: t.components,
            })
            .collect(),
    };
    if let Some(path) = &args.json {
        write::write_json(path, &report)?;
    }
    if let Some(path) = &args.csv {
        let d = problem.dim();
        let mut header: Vec<String> = (1..=d).map(|j| format!("x{j}")).collect();
        header.push("reward".into());
        let header: Vec<&str> = header.iter().map(String::as_str).collect();
        let rows: Vec<Vec<String>> = result
            .solutions
            .iter()
            .map(|s| {
                s.x.iter()
                    .chain(std::iter::once(&s.reward))
                    .map(|v| format!("{v:.16e}"))
                    .collect()
            })
            .collect();
        csv::write_csv(path, &header, &rows)?;
    }
    let landscape = |title: String| Landscape {
        title,
        problem: problem.as_ref(),
        snapshots: vec![Snapshot {
            title: format!("after {} evaluations", result.evaluations),
            samples: Vec::new(),
            components: components.clone(),
            solutions: result.solutions.iter().map(|s| [s.x[0], s.x[1]]).collect(),
        }],
    };
    let title = format!(
        "{} on {} (seed {}): {} solutions",
        algo_name,
        problem_name,
        config.seed,
        result.solutions.len()
    );
    if let Some(path) = &args.plot {
        plot::save(path, &landscape(title.clone()))?;
    }
    if let Some(path) = &args.report {
        write_report(
            path,
            &config,
            &report,
            seconds,
            problem.as_ref(),
            |r| {
                if problem.dim() == 2 {
                    r.figure(
                    "The reward landscape, the final search distribution (2-sigma ellipses) and the solutions.",
                    &landscape(title.clone()),
                )?;
                }
                Ok(())
            },
            &result.trace,
        )?;
    }
    Ok(())
}

/// Checks every output of a `solve` before the run, so that a bad path is
/// reported before the work rather than after it.
fn check_solve_outputs(args: &Args, dim: usize) -> Result<()> {
    if args.plot.is_some() && dim != 2 {
        bail!("--plot draws 2-D problems only; this search box has {dim} dimensions");
    }
    write::check_outputs(
        &[
            ("--json", args.json.as_deref()),
            ("--csv", args.csv.as_deref()),
            ("--plot", args.plot.as_deref()),
            ("--report", args.report.as_deref()),
            ("--checkpoint", args.checkpoint.as_deref()),
        ],
        &[("--plot", infimix_io::figures::FIGURE_EXTENSIONS)],
        &[("--config", args.run.config.as_deref())],
    )
}

/// Opens the checkpoint of a run under its lock (held for the whole run):
/// continues it with `--resume` (after checking it belongs to this run),
/// starts a new one otherwise (refusing to replace an existing file without
/// `--resume`).
fn open_checkpoint(
    path: &Path,
    resume: bool,
    config: &RunConfig,
    bounds: &infimix::problems::Bounds,
) -> Result<(Session, LockedFile)> {
    let mut lock = LockedFile::acquire(path, "the checkpoint", std::time::Duration::ZERO)?;
    if let Some(bytes) = lock.read()? {
        if !resume {
            bail!(
                "the checkpoint {} exists; pass --resume to continue that run, or remove the file to start anew",
                path.display()
            );
        }
        let state = StateFile::from_text(&bytes, &path.display().to_string())?;
        if state.config != *config {
            let mine = config_to_toml(config)?;
            let theirs = config_to_toml(&state.config)?;
            bail!(
                "the checkpoint {} holds another run; resume it with the same configuration or remove it.\n\
                 The checkpoint's run:\n{theirs}\nThis command's run:\n{mine}",
                path.display()
            );
        }
        if state.bounds != *bounds {
            bail!(
                "the checkpoint {} was written for another search box; remove it to start anew",
                path.display()
            );
        }
        return Ok((state.session, lock));
    }
    let session = config
        .new_session(bounds.clone())
        .with_context(|| format!("algorithm {}", config.algorithm.name()))?;
    Ok((session, lock))
}

/// Writes the HTML report of a run.
fn write_report(
    path: &Path,
    config: &RunConfig,
    run: &RunReport,
    seconds: f64,
    problem: &dyn Problem,
    figures: impl FnOnce(&mut infimix_io::report::Report) -> Result<()>,
    trace: &[IterationDiagnostics],
) -> Result<()> {
    use infimix_io::report::{Report, trace_figure};
    let mut r = Report::new(&format!(
        "infimix solve: {} on {}",
        run.algorithm, run.problem
    ));
    r.key_values(&[
        ("problem", run.problem.clone()),
        ("algorithm", run.algorithm.clone()),
        ("seed", run.seed.to_string()),
        ("budget", run.budget.to_string()),
        ("evaluations", run.evaluations.to_string()),
        ("iterations", run.iterations.to_string()),
        ("stopped", StopReason::describe_all(&run.stop_reasons)),
        ("wall time", format!("{seconds:.2} s")),
    ]);
    r.heading("Solutions");
    let optima = problem.known_optima();
    let d = problem.dim();
    let mut header: Vec<String> = (1..=d).map(|j| format!("x{j}")).collect();
    header.push("reward".into());
    if optima.is_some() {
        header.push("distance to the nearest optimum".into());
    }
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    let rows: Vec<Vec<String>> = run
        .solutions
        .iter()
        .map(|s| {
            let mut row: Vec<String> = s.x.iter().map(|v| format!("{v:.8}")).collect();
            row.push(format!("{:.6e}", s.reward));
            if let Some(near) = nearest_optimum(problem, &s.x) {
                row.push(format!("{near:.2e}"));
            }
            row
        })
        .collect();
    r.table(&header, &rows);
    r.heading("Figures");
    figures(&mut r)?;
    if !trace.is_empty() {
        r.figure(
            "Per iteration: the mean and best reward of the batch, and the number of components.",
            &trace_figure(
                &format!("{} on {} (seed {})", run.algorithm, run.problem, run.seed),
                trace,
            ),
        )?;
    }
    r.heading("Configuration");
    r.paragraph("The run file of this run (infimix solve --config FILE reruns it):");
    r.code(&config_to_toml(config)?);
    r.write(path)
}
