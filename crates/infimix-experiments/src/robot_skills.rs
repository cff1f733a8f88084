//! `infimix experiment robot-skills`: dp-reps against REPS and the mixture
//! baselines on robot-skill tasks with several solution classes: the planar
//! arm (`arm-reach`, `arm-reach:5`) and the point mass past obstacles
//! (`via-obstacle`, `via-obstacle:2`), many seeds each. Reports the classes
//! found, the best reward in each class, evaluations and wall time, and draws
//! the solutions of seed 0.

use crate::{Checkpoint, Reporter, at_least_one, create_out, run_resumable, thread_pool};
use anyhow::{Context as _, Result, anyhow, bail};
use clap::Parser;
use infimix::linalg::euclidean as dist;
use infimix::problems::Problem;
use infimix::problems::arm::ArmReach;
use infimix::problems::via_obstacle::ViaObstacle;
use infimix::search::registry::AlgorithmParams;
use infimix::search::session::{RunOptions, Unobserved, drive};
use infimix_io::figures::robot::{Path, RobotFigure, RobotPanel, Scene};
use infimix_io::report::Report;
use infimix_io::{csv, figures as plot, write};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::PathBuf;

/// Arguments of `infimix experiment robot-skills`.
#[derive(Debug, Parser)]
#[command(
    long_about = "dp-reps against reps, hireps and ladips on robot-skill tasks with \
several solution classes: arm-reach (2 links: elbow up / down), via-obstacle (10 DMP \
parameters, pass left / right) and via-obstacle:2 (20 parameters, four classes), and \
arm-reach:5 (a continuum of solutions). Writes summary.md, runs.json, runs.csv, report.html \
and one figure per task (seed 0) to --out; every finished run is saved to \
OUT/checkpoint.cbor, and --resume continues a killed experiment to the results of an \
uninterrupted one.\n\n\
Algorithms: any name of `infimix solve --help`, presets included (dp-reps-hd: more \
patient explorations for 10 to 20 dimensions, see docs/robot-skills.md). dp-reps and its \
presets report solutions within the task's report tolerance."
)]
pub struct Args {
    /// Seeds (runs) per task and algorithm.
    #[arg(long, default_value_t = 20)]
    pub seeds: u64,
    /// The algorithms, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "dp-reps,dp-reps-hd,reps,hireps,ladips"
    )]
    pub algos: Vec<String>,
    /// The tasks, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "arm-reach,via-obstacle,via-obstacle:2,arm-reach:5"
    )]
    pub tasks: Vec<String>,
    /// Output directory.
    #[arg(long, default_value = "out/robot-skills")]
    pub out: PathBuf,
    /// Worker threads (runs go in parallel, one run per thread; default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Continue after a crash or a kill: the runs already saved in
    /// OUT/checkpoint.cbor (written after every run) are not run again, and the
    /// results are those of an uninterrupted experiment.
    #[arg(long)]
    pub resume: bool,
}

/// A class counts as found when a reported solution in it is within this of the
/// class's best reward (via-obstacle), or within this distance of the closed form
/// (arm-reach with two links).
const FOUND_TOLERANCE: f64 = 1e-3;

/// One task of the experiment.
enum Task {
    Arm(ArmReach),
    Via(ViaObstacle),
}

impl Task {
    fn by_name(name: &str) -> Result<Self> {
        Ok(match name {
            "arm-reach" => Task::Arm(ArmReach::new(2)?),
            "via-obstacle" => Task::Via(ViaObstacle::one_obstacle()),
            "via-obstacle:2" => Task::Via(ViaObstacle::two_obstacles()),
            n => match n.strip_prefix("arm-reach:").and_then(|k| k.parse().ok()) {
                Some(k) if (1..=50).contains(&k) => Task::Arm(ArmReach::new(k)?),
                _ => bail!(
                    "unknown task '{n}'; choose among arm-reach, arm-reach:N, via-obstacle, \
                     via-obstacle:2"
                ),
            },
        })
    }

    fn problem(&self) -> &dyn Problem {
        match self {
            Task::Arm(a) => a,
            Task::Via(v) => v,
        }
    }

    fn budget(&self) -> usize {
        match self {
            Task::Arm(a) if a.dim() == 2 => 50_000,
            Task::Arm(_) => 100_000,
            Task::Via(v) if v.class_count() <= 2 => 200_000,
            Task::Via(_) => 400_000,
        }
    }

    /// dp-reps reports solutions within this of the best reward: the default
    /// 1e-3, except where the classes' best rewards differ by more.
    fn report_tolerance(&self) -> f64 {
        match self {
            Task::Via(v) => {
                let r: Vec<f64> = v.class_optima().iter().map(|o| o.reward).collect();
                let spread = r.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                    - r.iter().copied().fold(f64::INFINITY, f64::min);
                if spread > 1e-4 { 0.05 } else { 1e-3 }
            }
            Task::Arm(_) => 1e-3,
        }
    }

    /// The number of classes: elbow up/down, left/right of each obstacle, or the
    /// bend patterns of a redundant arm.
    fn class_count(&self) -> usize {
        match self {
            Task::Arm(a) => 1 << (a.dim().saturating_sub(1)),
            Task::Via(v) => v.class_count(),
        }
    }

    fn class_of(&self, x: &[f64]) -> usize {
        match self {
            Task::Arm(a) => a.bend_pattern(x),
            Task::Via(v) => v.class_of(x).unwrap_or(0),
        }
    }

    fn class_name(&self, c: usize) -> String {
        match self {
            Task::Arm(a) if a.dim() == 2 => {
                if c == 1 { "elbow up" } else { "elbow down" }.to_string()
            }
            Task::Arm(a) => (1..a.dim())
                .map(|i| if c >> (i - 1) & 1 == 1 { '-' } else { '+' })
                .collect(),
            Task::Via(v) => v.class_name(c),
        }
    }

    /// Whether classes have a reference to be found against (not the continuum).
    fn scored(&self) -> bool {
        match self {
            Task::Arm(a) => a.elbow_solutions().is_some(),
            Task::Via(_) => true,
        }
    }

    /// The reference of class `c`: the closed form (arm) or the class optimum.
    fn reference(&self, c: usize) -> Option<(Vec<f64>, f64)> {
        match self {
            Task::Arm(a) => {
                let [up, down] = a.elbow_solutions()?;
                let q = if c == 1 { up } else { down };
                let r = a.evaluate(&q);
                Some((q, r))
            }
            Task::Via(v) => v.class_optima().get(c).map(|o| (o.x.clone(), o.reward)),
        }
    }

    /// Whether solution `x` (reward `r`) finds class `c`'s reference.
    fn finds(&self, c: usize, x: &[f64], r: f64) -> bool {
        match (self, self.reference(c)) {
            (Task::Arm(_), Some((q, _))) => dist(x, &q) < FOUND_TOLERANCE,
            (Task::Via(_), Some((_, best))) => r >= best - FOUND_TOLERANCE,
            _ => false,
        }
    }

    fn paths(&self, sols: &[SolutionRecord]) -> Vec<Path> {
        sols.iter()
            .map(|s| Path {
                points: match self {
                    Task::Arm(a) => a.joint_positions(&s.x),
                    Task::Via(v) => v.trajectory(&s.x).unwrap_or_default(),
                },
                class: s.class,
            })
            .collect()
    }

    fn scene(&self) -> Scene {
        match self {
            Task::Arm(a) => Scene::Arm {
                target: a.target(),
                reach: a.links().iter().sum(),
            },
            Task::Via(v) => Scene::Obstacles {
                start: v.start(),
                goal: v.goal(),
                discs: v.obstacles().iter().map(|o| (o.centre, o.radius)).collect(),
            },
        }
    }
}

/// The algorithm `algo` as this experiment runs it: dp-reps (and its presets)
/// with the task's report tolerance, every other algorithm with its defaults.
fn algorithm(task: &Task, algo: &str) -> Result<AlgorithmParams> {
    let mut params: AlgorithmParams = algo.parse()?;
    if let AlgorithmParams::DpReps(p) = &mut params {
        p.report_tolerance = task.report_tolerance();
    }
    Ok(params)
}

/// A reported solution, evaluated and classified.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct SolutionRecord {
    x: Vec<f64>,
    /// The reward at `x` (evaluated again for scoring; not counted in the budget).
    reward: f64,
    class: usize,
}

/// One run.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct RunRecord {
    task: String,
    algorithm: String,
    seed: u64,
    evaluations: usize,
    iterations: usize,
    seconds: f64,
    stop_reasons: Vec<String>,
    solutions: Vec<SolutionRecord>,
    /// Per class: whether it was found (see `FOUND_TOLERANCE`).
    found: Vec<bool>,
    /// Per class: the best reward among the reported solutions in it.
    best_reward: Vec<Option<f64>>,
    /// Reported solutions that find no class (worse than `FOUND_TOLERANCE`).
    poor: usize,
}

fn one_run(task: &Task, task_name: &str, algo: &str, seed: u64) -> Result<RunRecord> {
    let p = task.problem();
    let t = std::time::Instant::now();
    let a = algorithm(task, algo)?.build(p.bounds().clone(), seed)?;
    let opts = RunOptions {
        keep_trace: false,
        ..RunOptions::budget(task.budget())
    };
    let r = drive(a, p, opts, &mut Unobserved)
        .with_context(|| format!("{algo} on {task_name}"))?
        .result(&p.name());
    let seconds = t.elapsed().as_secs_f64();
    let solutions: Vec<SolutionRecord> = r
        .solutions
        .iter()
        .map(|s| SolutionRecord {
            reward: p.evaluate(&s.x),
            class: task.class_of(&s.x),
            x: s.x.clone(),
        })
        .collect();
    let k = task.class_count();
    let mut found = vec![false; k];
    let mut best_reward = vec![None::<f64>; k];
    let mut poor = 0;
    for s in &solutions {
        let b = &mut best_reward[s.class];
        *b = Some(b.map_or(s.reward, |v| v.max(s.reward)));
        if task.scored() {
            if task.finds(s.class, &s.x, s.reward) {
                found[s.class] = true;
            } else {
                poor += 1;
            }
        }
    }
    Ok(RunRecord {
        task: task_name.to_string(),
        algorithm: algo.to_string(),
        seed,
        evaluations: r.evaluations,
        iterations: r.iterations,
        seconds,
        stop_reasons: r.stop_reasons.iter().map(|s| format!("{s:?}")).collect(),
        solutions,
        found,
        best_reward,
        poor,
    })
}

/// `infimix experiment robot-skills`.
pub fn run(args: &Args, reporter: &dyn Reporter) -> Result<()> {
    at_least_one("seeds", args.seeds)?;
    for a in &args.algos {
        a.parse::<AlgorithmParams>()
            .map_err(|e| anyhow!("--algos: {e}"))?;
    }
    let tasks: Vec<(String, Task)> = args
        .tasks
        .iter()
        .map(|n| Task::by_name(n).map(|t| (n.clone(), t)))
        .collect::<Result<_>>()?;
    let pool = thread_pool(args.threads)?;
    create_out(&args.out)?;
    // Compute the class references once, before the runs share the tasks.
    for (_, t) in &tasks {
        t.report_tolerance();
    }
    let jobs: Vec<(usize, &str, u64)> = (0..tasks.len())
        .flat_map(|ti| {
            args.algos
                .iter()
                .flat_map(move |a| (0..args.seeds).map(move |s| (ti, a.as_str(), s)))
        })
        .collect();
    let key = serde_json::json!({
        "seeds": args.seeds,
        "algos": args.algos,
        "tasks": args.tasks,
    });
    let runs: Vec<RunRecord> = pool.install(|| {
        run_resumable(
            Checkpoint {
                out: &args.out,
                resume: args.resume,
                kind: "experiment robot-skills",
                key,
            },
            &jobs,
            reporter,
            |&(ti, algo, seed)| {
                let (name, task) = &tasks[ti];
                one_run(task, name, algo, seed)
            },
        )
    })?;

    let mut md = String::new();
    let title = "Robot-skill tasks: every solution class";
    let command = format!(
        "infimix experiment robot-skills --seeds {} --algos {} --tasks {}",
        args.seeds,
        args.algos.join(","),
        args.tasks.join(",")
    );
    let protocol = format!(
        "Budgets: arm-reach 50 000, arm-reach:N 100 000, via-obstacle 200 000, via-obstacle:2 \
         400 000 evaluations; a run also stops when its algorithm reports a stop reason. \
         A class is found when a reported solution lies in it within {FOUND_TOLERANCE:e} of the \
         class's best reward (via-obstacle) or of the closed form in joint space (arm-reach); \
         a reported solution that finds no class is poor. Best rewards are medians over the \
         runs that reported a solution in the class. \
         Times are wall-clock seconds of one run on one thread."
    );
    writeln!(md, "# {title}\n")?;
    writeln!(md, "Command: `{command}`. {protocol}\n")?;
    let mut report = Report::new(title);
    report.key_values(&[
        (
            "seeds per task and algorithm",
            format!("0 .. {}", args.seeds - 1),
        ),
        ("algorithms", args.algos.join(", ")),
        ("tasks", args.tasks.join(", ")),
    ]);
    report.code(&command);
    report.paragraph(&protocol);
    for (name, task) in &tasks {
        let p = task.problem();
        let k = task.class_count();
        let heading = format!("{name} ({} parameters)", p.dim());
        writeln!(md, "## {heading}\n")?;
        report.heading(&heading);
        let mut header: Vec<String>;
        if task.scored() {
            let refs: Vec<String> = (0..k)
                .map(|c| {
                    let r = task.reference(c).map_or(f64::NAN, |(_, r)| r);
                    format!("{} {:.5}", task.class_name(c), r)
                })
                .collect();
            let line = format!("Reference reward per class: {}.", refs.join(", "));
            writeln!(md, "{line}\n")?;
            report.paragraph(&line);
            header = vec![
                "algorithm".into(),
                format!("runs with all {k} classes"),
                "mean classes found".into(),
            ];
            header.extend((0..k).map(|c| format!("best reward, {}", task.class_name(c))));
            header.extend(
                [
                    "median evaluations",
                    "median seconds",
                    "median solutions reported (poor)",
                ]
                .map(String::from),
            );
        } else {
            let line = format!(
                "A continuum of solutions; classes are the {k} sign patterns of joints 2..{}.",
                p.dim()
            );
            writeln!(md, "{line}\n")?;
            report.paragraph(&line);
            header = [
                "algorithm",
                "median solutions reported",
                "median sign patterns covered",
                "median best reward",
                "median worst reported reward",
                "median evaluations",
                "median seconds",
            ]
            .map(String::from)
            .to_vec();
        }
        let mut rows = Vec::new();
        for algo in &args.algos {
            let mine: Vec<&RunRecord> = runs
                .iter()
                .filter(|r| r.task == *name && r.algorithm == *algo)
                .collect();
            let evals =
                crate::median(mine.iter().map(|r| r.evaluations as f64).collect()).unwrap_or(0.0);
            let secs = crate::median(mine.iter().map(|r| r.seconds).collect()).unwrap_or(0.0);
            let nsol = crate::median(mine.iter().map(|r| r.solutions.len() as f64).collect())
                .unwrap_or(0.0);
            let npoor = crate::median(mine.iter().map(|r| r.poor as f64).collect()).unwrap_or(0.0);
            if task.scored() {
                let all = mine.iter().filter(|r| r.found.iter().all(|f| *f)).count();
                let mean = mine
                    .iter()
                    .map(|r| r.found.iter().filter(|f| **f).count() as f64)
                    .sum::<f64>()
                    / mine.len().max(1) as f64;
                let mut row = vec![
                    algo.clone(),
                    format!("{all} / {}", mine.len()),
                    format!("{mean:.2}"),
                ];
                row.extend((0..k).map(|c| {
                    let v: Vec<f64> = mine.iter().filter_map(|r| r.best_reward[c]).collect();
                    let n = v.len();
                    match crate::median(v) {
                        Some(m) => format!("{m:.5} ({n} runs)"),
                        None => "none".to_string(),
                    }
                }));
                row.extend([
                    format!("{evals:.0}"),
                    format!("{secs:.2}"),
                    format!("{nsol:.0} ({npoor:.0})"),
                ]);
                rows.push(row);
            } else {
                let patterns = crate::median(
                    mine.iter()
                        .map(|r| {
                            let mut c: Vec<usize> = r.solutions.iter().map(|s| s.class).collect();
                            c.sort_unstable();
                            c.dedup();
                            c.len() as f64
                        })
                        .collect(),
                )
                .unwrap_or(0.0);
                let best = crate::median(
                    mine.iter()
                        .filter_map(|r| r.solutions.iter().map(|s| s.reward).reduce(f64::max))
                        .collect(),
                );
                let worst = crate::median(
                    mine.iter()
                        .filter_map(|r| r.solutions.iter().map(|s| s.reward).reduce(f64::min))
                        .collect(),
                );
                let f = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2e}"));
                rows.push(vec![
                    algo.clone(),
                    format!("{nsol:.0}"),
                    format!("{patterns:.0}"),
                    f(best),
                    f(worst),
                    format!("{evals:.0}"),
                    format!("{secs:.2}"),
                ]);
            }
        }
        let header: Vec<&str> = header.iter().map(String::as_str).collect();
        crate::md_table(&mut md, &header, &rows)?;
        report.table(&header, &rows);
        // The figure: the solutions of seed 0, one panel per algorithm.
        let panels: Vec<RobotPanel> = args
            .algos
            .iter()
            .filter_map(|algo| {
                runs.iter()
                    .find(|r| r.task == *name && r.algorithm == *algo && r.seed == 0)
            })
            .map(|r| {
                let mut classes: Vec<usize> = r.solutions.iter().map(|s| s.class).collect();
                classes.sort_unstable();
                classes.dedup();
                RobotPanel {
                    title: format!(
                        "{}: {} solutions, {} classes",
                        r.algorithm,
                        r.solutions.len(),
                        classes.len()
                    ),
                    paths: task.paths(&r.solutions),
                }
            })
            .collect();
        let fig = RobotFigure {
            title: format!("{name}: the solutions of seed 0"),
            scene: task.scene(),
            class_names: (0..k).map(|c| task.class_name(c)).collect(),
            panels,
        };
        let file = format!("robot-{}.png", name.replace(':', "-"));
        plot::save(&args.out.join(&file), &fig)?;
        writeln!(md, "\n![{name}]({file})\n")?;
        report.figure(
            &format!(
                "{name}: the solutions reported by each algorithm in seed 0, coloured by class."
            ),
            &fig,
        )?;
    }
    write::write_bytes(&args.out.join("summary.md"), md.as_bytes())?;
    write::write_json(&args.out.join("runs.json"), &runs)?;
    write_runs_csv(&args.out.join("runs.csv"), &tasks, &runs)?;
    report.write(&args.out.join("report.html"))?;
    print!("{md}");
    Ok(())
}

/// OUT/runs.csv: one row per run, the classes found as a list of names.
fn write_runs_csv(
    path: &std::path::Path,
    tasks: &[(String, Task)],
    runs: &[RunRecord],
) -> Result<()> {
    let rows: Vec<Vec<String>> = runs
        .iter()
        .map(|r| {
            let found: Vec<String> = tasks
                .iter()
                .find(|(n, _)| *n == r.task)
                .map(|(_, t)| {
                    (0..r.found.len())
                        .filter(|&c| r.found[c])
                        .map(|c| t.class_name(c))
                        .collect()
                })
                .unwrap_or_default();
            vec![
                r.task.clone(),
                r.algorithm.clone(),
                r.seed.to_string(),
                r.evaluations.to_string(),
                r.iterations.to_string(),
                r.solutions.len().to_string(),
                r.found.iter().filter(|f| **f).count().to_string(),
                found.join(" / "),
                r.poor.to_string(),
                format!("{:.3}", r.seconds),
                r.stop_reasons.join(" "),
            ]
        })
        .collect();
    csv::write_csv(
        path,
        &[
            "task",
            "algorithm",
            "seed",
            "evaluations",
            "iterations",
            "solutions",
            "classes_found",
            "classes",
            "poor",
            "seconds",
            "stop_reasons",
        ],
        &rows,
    )
}
