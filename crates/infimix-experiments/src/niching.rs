//! `infimix bench niching`: the CEC 2013 niching benchmark (Li, Engelbrecht and
//! Epitropakis 2013) with the official scoring.

use crate::{Checkpoint, Reporter, create_out, run_resumable, thread_pool};
use anyhow::{Context as _, Result, bail};
use clap::Parser;
use infimix::metrics::niching::{ACCURACY_LEVELS, peak_ratio, success_rate};
use infimix::problems::cec2013::{Cec2013, N_PROBLEMS};
use infimix::search::config::resolve_algorithm;
use infimix::search::registry::AlgorithmParams;
use infimix::search::session::{RunOptions, Unobserved, drive};
use infimix_io::figures::{self as plot, Band, Panel, TraceFigure, colour};
use infimix_io::report::Report;
use infimix_io::{csv, write};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Arguments of `infimix bench niching`.
#[derive(Debug, Clone, Parser)]
#[command(
    long_about = "Run the CEC 2013 niching benchmark: each (problem, run) pair is one \
run of the algorithm stopped at exactly the problem's MaxFEs evaluations (every evaluation \
counts); its final solutions are scored by the official procedure at the accuracy levels \
1e-1 .. 1e-5. Writes niching.md, niching.csv and niching.json to --out, next to the \
published results.\n\nExample:\n  infimix bench niching --algo dp-reps --problems 1-20 --runs 50 \
--cec-data DIR --out out/niching"
)]
pub struct Args {
    /// The algorithm or preset, with its default hyperparameters (the names of
    /// `infimix solve --help`: dp-reps, dp-reps-hd, reps, hireps:K, ...).
    #[arg(long, short, default_value = "dp-reps")]
    pub algo: String,
    /// A run file whose `[algorithm]` table (name and hyperparameters, see
    /// `infimix solve --print-config`) replaces --algo; its other keys are
    /// ignored (the benchmark sets budget and seeds).
    #[arg(long, value_name = "FILE", conflicts_with = "algo")]
    pub config: Option<PathBuf>,
    /// The problems: a list of numbers and ranges, e.g. 1-20 or 1-5,10.
    #[arg(long, default_value = "1-20")]
    pub problems: String,
    /// Runs per problem (the protocol asks for 50).
    #[arg(long, default_value_t = 50)]
    pub runs: usize,
    /// Worker threads (default: all cores); the results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Base seed: run r of every problem uses seed + r.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output directory.
    #[arg(long, default_value = "out/niching")]
    pub out: PathBuf,
    /// Directory of the CEC 2013 data files (problems 11..20). Default: the
    /// environment variable INFIMIX_CEC2013_DATA.
    #[arg(long, value_name = "DIR")]
    pub cec_data: Option<PathBuf>,
    /// Continue after a crash or a kill: the runs already saved in
    /// OUT/checkpoint.cbor (written after every run) are not run again, and the
    /// results are those of an uninterrupted benchmark.
    #[arg(long)]
    pub resume: bool,
    /// Stop each run when the algorithm reports it has converged instead of at
    /// MaxFEs (not the CEC 2013 protocol): the peak ratio its own stop reaches,
    /// and the evaluations it spends (the "evaluations" column), as `infimix
    /// solve` without --full-budget.
    #[arg(long)]
    pub algorithm_stop: bool,
}

/// Published mean peak ratios at epsilon = 1e-4 over the 20 problems (SPEC.md).
pub const PUBLISHED: &[(&str, f64)] = &[
    ("DE/nrand/1", 0.581),
    ("dADE/nrand/1", 0.712),
    ("NEA2", 0.801),
    ("NMMSO", 0.829),
    ("RS-CMSA", 0.855),
    ("HillVallEA", 0.885),
    ("HillVallEA19", 0.892),
    ("GaMeDE", 0.892),
    ("RS-CMSA-ESII", 0.907),
];

/// Parses "1-5,10" into problem numbers.
pub fn parse_problems(s: &str) -> Result<Vec<usize>> {
    let mut out = Vec::new();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (a, b) = match part.split_once('-') {
            Some((a, b)) => (a.trim(), b.trim()),
            None => (part, part),
        };
        let a: usize = a
            .parse()
            .with_context(|| format!("--problems: '{part}' is not a number or range"))?;
        let b: usize = b
            .parse()
            .with_context(|| format!("--problems: '{part}' is not a number or range"))?;
        if a > b {
            bail!("--problems: the range '{part}' runs backwards; write {b}-{a}");
        }
        if a < 1 || b > N_PROBLEMS {
            bail!("--problems: '{part}' must lie within 1-{N_PROBLEMS}");
        }
        out.extend(a..=b);
    }
    out.sort();
    out.dedup();
    if out.is_empty() {
        bail!("--problems is empty; give e.g. 1-20");
    }
    Ok(out)
}

/// The CEC 2013 problems numbered `numbers` (`cec_data`: the data files'
/// directory, for problems 11 to 20).
pub fn cec_problems(numbers: &[usize], cec_data: Option<&std::path::Path>) -> Result<Vec<Cec2013>> {
    numbers
        .iter()
        .map(|&p| Cec2013::new(p, cec_data).with_context(|| format!("CEC 2013 problem {p}")))
        .collect()
}

/// One scored run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunScore {
    pub problem: usize,
    pub run: usize,
    pub evaluations: usize,
    pub solutions: usize,
    /// Global optima found at each accuracy level.
    pub found: Vec<usize>,
    /// Which known global optima were found at 1e-4, in the order of the
    /// data files (for the composition functions, of their components;
    /// `Cec2013::known_optima_found`). Empty in checkpoints written before it.
    #[serde(default)]
    pub optima: Vec<bool>,
    pub seconds: f64,
}

/// The scores of one problem.
#[derive(Debug, Clone, Serialize)]
pub struct ProblemScore {
    pub problem: usize,
    pub n_global_optima: usize,
    pub peak_ratio: Vec<f64>,
    pub success_rate: Vec<f64>,
    pub mean_evaluations: f64,
    pub mean_seconds: f64,
    /// For each known global optimum (component order for the composition
    /// functions), the runs that found it at 1e-4.
    pub runs_per_optimum: Vec<usize>,
}

/// `infimix bench niching`.
pub fn run(args: &Args, reporter: &dyn Reporter) -> Result<()> {
    let (params, algo) = match &args.config {
        Some(path) => {
            let spec = infimix_io::run_file::read_run_file(path)?;
            if spec.algorithm.is_none() && spec.hyperparameters.is_empty() {
                bail!(
                    "{}: the run file has no [algorithm] table; add one (see `infimix solve --print-config`) or use --algo",
                    path.display()
                );
            }
            let name = spec.algorithm.unwrap_or_else(|| "dp-reps".into());
            let params = resolve_algorithm(&name, spec.hyperparameters)
                .with_context(|| path.display().to_string())?;
            (params, name)
        }
        None => {
            let params: AlgorithmParams = args
                .algo
                .parse()
                .with_context(|| format!("--algo {}", args.algo))?;
            (params, args.algo.clone())
        }
    };
    crate::at_least_one("runs", args.runs as u64)?;
    let pool = thread_pool(args.threads)?;
    let problems = parse_problems(&args.problems)?;
    let instances = cec_problems(&problems, args.cec_data.as_deref())?;
    let jobs: Vec<(usize, usize)> = (0..instances.len())
        .flat_map(|i| (0..args.runs).map(move |r| (i, r)))
        .collect();
    create_out(&args.out)?;
    // Every finished run is saved, so that --resume skips it.
    let key = serde_json::json!({
        "algorithm": algo,
        "params": params,
        "problems": problems,
        "runs": args.runs,
        "seed": args.seed,
        "algorithm_stop": args.algorithm_stop,
    });
    let started = std::time::Instant::now();
    let scores: Vec<RunScore> = pool.install(|| {
        run_resumable(
            Checkpoint {
                out: &args.out,
                resume: args.resume,
                kind: "bench niching",
                key,
            },
            &jobs,
            reporter,
            |&(i, r)| {
                score_run(
                    &instances[i],
                    &params,
                    args.seed + r as u64,
                    r,
                    args.algorithm_stop,
                )
            },
        )
    })?;
    let args = &Args {
        algo,
        ..args.clone()
    };
    let wall = started.elapsed().as_secs_f64();
    let mut table = Vec::new();
    for (i, inst) in instances.iter().enumerate() {
        let mine: Vec<&RunScore> = scores
            .iter()
            .filter(|s| s.problem == inst.problem())
            .collect();
        let n = inst.n_global_optima();
        let mut pr = Vec::new();
        let mut sr = Vec::new();
        for l in 0..ACCURACY_LEVELS.len() {
            let f: Vec<usize> = mine.iter().map(|s| s.found[l]).collect();
            pr.push(peak_ratio(&f, n)?);
            sr.push(success_rate(&f, n)?);
        }
        table.push(ProblemScore {
            problem: problems[i],
            n_global_optima: n,
            peak_ratio: pr,
            success_rate: sr,
            mean_evaluations: mine.iter().map(|s| s.evaluations as f64).sum::<f64>()
                / mine.len() as f64,
            mean_seconds: mine.iter().map(|s| s.seconds).sum::<f64>() / mine.len() as f64,
            runs_per_optimum: (0..mine.iter().map(|s| s.optima.len()).max().unwrap_or(0))
                .map(|j| {
                    mine.iter()
                        .filter(|s| s.optima.get(j) == Some(&true))
                        .count()
                })
                .collect(),
        });
    }
    let md = markdown(args, &table, wall);
    write::write_bytes(&args.out.join("niching.md"), md.as_bytes())?;
    let mut rows = Vec::new();
    for t in &table {
        for (l, eps) in ACCURACY_LEVELS.iter().enumerate() {
            rows.push(vec![
                t.problem.to_string(),
                format!("{eps:e}"),
                format!("{:.6}", t.peak_ratio[l]),
                format!("{:.6}", t.success_rate[l]),
            ]);
        }
    }
    csv::write_csv(
        &args.out.join("niching.csv"),
        &["problem", "epsilon", "peak_ratio", "success_rate"],
        &rows,
    )?;
    #[derive(Serialize)]
    struct Out<'a> {
        algorithm: &'a str,
        runs: usize,
        seed: u64,
        wall_seconds: f64,
        accuracy_levels: &'a [f64],
        problems: &'a [ProblemScore],
        runs_detail: &'a [RunScore],
    }
    write::write_json(
        &args.out.join("niching.json"),
        &Out {
            algorithm: &args.algo,
            runs: args.runs,
            seed: args.seed,
            wall_seconds: wall,
            accuracy_levels: &ACCURACY_LEVELS,
            problems: &table,
            runs_detail: &scores,
        },
    )?;
    write_report(args, &table, &scores, wall)?;
    print!("{md}");
    Ok(())
}

/// The peak ratio of every problem at each accuracy level, as a figure.
fn pr_figure(args: &Args, table: &[ProblemScore]) -> TraceFigure {
    TraceFigure {
        title: format!(
            "CEC 2013 niching, {}: peak ratio per problem ({} runs)",
            args.algo, args.runs
        ),
        x_desc: format!("problem ({})", args.problems),
        panels: vec![Panel {
            y_desc: "peak ratio".into(),
            bands: ACCURACY_LEVELS
                .iter()
                .enumerate()
                .map(|(l, eps)| {
                    let v: Vec<f64> = table.iter().map(|t| t.peak_ratio[l]).collect();
                    Band {
                        label: format!("accuracy {eps:e}"),
                        colour: colour(l),
                        median: v.clone(),
                        q1: v.clone(),
                        q3: v,
                    }
                })
                .collect(),
            reference: Some((1.0, "every optimum".into())),
            y_range: Some((0.0, 1.05)),
        }],
    }
}

/// Writes OUT/report.html (self-contained) and OUT/niching.png.
fn write_report(args: &Args, table: &[ProblemScore], scores: &[RunScore], wall: f64) -> Result<()> {
    let fig = pr_figure(args, table);
    plot::save(&args.out.join("niching.png"), &fig)?;
    let mut r = Report::new(&format!("CEC 2013 niching benchmark: {}", args.algo));
    r.key_values(&[
        ("algorithm", args.algo.clone()),
        ("problems", args.problems.clone()),
        ("runs per problem", args.runs.to_string()),
        ("base seed (run r uses seed + r)", args.seed.to_string()),
        ("wall time", format!("{wall:.1} s")),
    ]);
    r.code(&command_line(args));
    r.heading("Peak ratio and success rate");
    let mut header = vec!["problem".to_string(), "optima".to_string()];
    for eps in ACCURACY_LEVELS {
        header.push(format!("PR {eps:e}"));
        header.push(format!("SR {eps:e}"));
    }
    header.push("evaluations / run".into());
    header.push("s / run".into());
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    let rows: Vec<Vec<String>> = table
        .iter()
        .map(|t| {
            let mut row = vec![t.problem.to_string(), t.n_global_optima.to_string()];
            for l in 0..ACCURACY_LEVELS.len() {
                row.push(format!("{:.3}", t.peak_ratio[l]));
                row.push(format!("{:.3}", t.success_rate[l]));
            }
            row.push(format!("{:.0}", t.mean_evaluations));
            row.push(format!("{:.2}", t.mean_seconds));
            row
        })
        .collect();
    r.table(&header, &rows);
    r.figure("Peak ratio of each problem at each accuracy level.", &fig)?;
    r.heading("Published mean peak ratios at 1e-4 (20 problems)");
    let rows: Vec<Vec<String>> = PUBLISHED
        .iter()
        .map(|(m, v)| vec![m.to_string(), format!("{v:.3}")])
        .collect();
    r.table(&["method", "mean PR at 1e-4"], &rows);
    r.heading("Runs");
    let rows: Vec<Vec<String>> = scores
        .iter()
        .map(|s| {
            vec![
                s.problem.to_string(),
                s.run.to_string(),
                (args.seed + s.run as u64).to_string(),
                s.evaluations.to_string(),
                s.solutions.to_string(),
                format!("{:?}", s.found),
                format!("{:.2}", s.seconds),
            ]
        })
        .collect();
    r.table(
        &[
            "problem",
            "run",
            "seed",
            "evaluations",
            "solutions",
            "optima found per level",
            "seconds",
        ],
        &rows,
    );
    r.write(&args.out.join("report.html"))
}

/// The command that reruns this benchmark.
fn command_line(args: &Args) -> String {
    let algo = match &args.config {
        Some(path) => format!("--config {}", path.display()),
        None => format!("--algo {}", args.algo),
    };
    format!(
        "infimix bench niching {algo} --problems {} --runs {} --seed {}{}",
        args.problems,
        args.runs,
        args.seed,
        if args.algorithm_stop {
            " --algorithm-stop"
        } else {
            ""
        }
    )
}

fn score_run(
    p: &Cec2013,
    params: &AlgorithmParams,
    seed: u64,
    run_index: usize,
    algorithm_stop: bool,
) -> Result<RunScore> {
    use infimix::problems::Problem;
    let t = std::time::Instant::now();
    let a = params.build(p.bounds().clone(), seed)?;
    let options = RunOptions {
        stop_on_algorithm: algorithm_stop,
        keep_trace: false,
        ..RunOptions::budget(p.max_fes())
    };
    let session = drive(a, p, options, &mut Unobserved)
        .with_context(|| format!("{} on cec2013:{}", params.name(), p.problem()))?;
    let points: Vec<Vec<f64>> = session.solutions().into_iter().map(|s| s.x).collect();
    let (found, optima) = p.run_score(&points, 1e-4)?;
    Ok(RunScore {
        problem: p.problem(),
        run: run_index,
        evaluations: session.evaluations(),
        solutions: points.len(),
        found,
        optima,
        seconds: t.elapsed().as_secs_f64(),
    })
}

fn markdown(args: &Args, table: &[ProblemScore], wall: f64) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# CEC 2013 niching benchmark: {}\n", args.algo);
    let _ = writeln!(
        md,
        "{} runs per problem, each stopped at {}; base seed {}; wall time {:.1} s on {} threads.\n\
Command: `{}`.\n",
        args.runs,
        if args.algorithm_stop {
            "the algorithm's own stop, at most MaxFEs evaluations"
        } else {
            "exactly MaxFEs evaluations"
        },
        args.seed,
        wall,
        rayon::current_num_threads().min(args.threads.unwrap_or(usize::MAX)),
        command_line(args)
    );
    let _ = write!(md, "| problem | optima |");
    for eps in ACCURACY_LEVELS {
        let _ = write!(md, " PR {eps:e} | SR {eps:e} |");
    }
    let _ = writeln!(md, " evaluations / run | s / run |");
    let _ = writeln!(
        md,
        "|---|---|{}---|---|",
        "---|---|".repeat(ACCURACY_LEVELS.len())
    );
    for t in table {
        let _ = write!(md, "| {} | {} |", t.problem, t.n_global_optima);
        for l in 0..ACCURACY_LEVELS.len() {
            let _ = write!(md, " {:.3} | {:.3} |", t.peak_ratio[l], t.success_rate[l]);
        }
        let _ = writeln!(md, " {:.0} | {:.2} |", t.mean_evaluations, t.mean_seconds);
    }
    let k = table.len() as f64;
    let _ = write!(md, "| mean | |");
    for l in 0..ACCURACY_LEVELS.len() {
        let pr = table.iter().map(|t| t.peak_ratio[l]).sum::<f64>() / k;
        let sr = table.iter().map(|t| t.success_rate[l]).sum::<f64>() / k;
        let _ = write!(md, " {pr:.3} | {sr:.3} |");
    }
    let _ = writeln!(md, " | |\n");
    let mean_1e4 = table.iter().map(|t| t.peak_ratio[3]).sum::<f64>() / k;
    let all_levels = table
        .iter()
        .map(|t| t.peak_ratio.iter().sum::<f64>() / 5.0)
        .sum::<f64>()
        / k;
    let _ = writeln!(
        md,
        "Mean peak ratio at epsilon = 1e-4: **{mean_1e4:.3}**; over all five levels: {all_levels:.3} ({} problems).\n",
        table.len()
    );
    let composed: Vec<&ProblemScore> = table
        .iter()
        .filter(|t| t.problem >= 11 && !t.runs_per_optimum.is_empty())
        .collect();
    if !composed.is_empty() {
        let _ = writeln!(
            md,
            "Runs that found each component's optimum at 1e-4 (the composition functions; components in the order of the data files, `../shared/cec2013/SPEC.md`):\n"
        );
        let _ = writeln!(md, "| problem | runs per component |\n|---|---|");
        for t in composed {
            let counts: Vec<String> = t.runs_per_optimum.iter().map(|c| c.to_string()).collect();
            let _ = writeln!(md, "| {} | {} |", t.problem, counts.join(", "));
        }
        let _ = writeln!(md);
    }
    let _ = writeln!(
        md,
        "Published mean peak ratios at epsilon = 1e-4 over the 20 problems:\n"
    );
    let _ = writeln!(md, "| method | mean PR at 1e-4 |\n|---|---|");
    for (m, v) in PUBLISHED {
        let _ = writeln!(md, "| {m} | {v:.3} |");
    }
    let _ = writeln!(
        md,
        "| **infimix {}** ({} problems) | **{mean_1e4:.3}** |",
        args.algo,
        table.len()
    );
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn problem_lists_parse() {
        assert_eq!(parse_problems("1-3,10").unwrap(), vec![1, 2, 3, 10]);
        assert_eq!(parse_problems("5").unwrap(), vec![5]);
        assert!(parse_problems("0-3").is_err());
        assert!(parse_problems("3-21").is_err());
        assert!(parse_problems("a").is_err());
        assert!(parse_problems("").is_err());
    }
}
