//! `infimix init`, `ask`, `tell` and `status`: drive any algorithm from
//! another program (a simulator, a script, a lab) through a state file.
//!
//! ```sh
//! infimix init --state run.json --dim 2 --lower -6,-6 --upper 6,6 --seed 1
//! infimix ask --state run.json --output x.csv     # one point per row
//! ./my-simulator x.csv > r.csv                    # one reward per line (maximised)
//! infimix tell --state run.json --rewards r.csv
//! infimix status --state run.json --json
//! ```
//!
//! Every command reads the state file, does one step and writes it back
//! atomically ([`infimix_io::state`]); a failed step leaves the file exactly as
//! it was. A step holds the state file's lock from the read to the write
//! ([`infimix_io::lock`]), so steps of two processes on one run take turns: a
//! second process waits for the first (up to --wait seconds), then reads what
//! the first one wrote.

use super::Context;
use anyhow::{Context as _, Result, anyhow, bail};
use clap::Parser;
use infimix::persist::StateFile;
use infimix::problems::Bounds;
use infimix::problems::registry::{PROBLEM_NAMES, by_name};
use infimix::search::ask_tell::{AskTell, StopReason};
use infimix::search::config::{BoundsConfig, DEFAULT_BUDGET, RunConfig, RunSpec};
use infimix::search::session::Session;
use infimix_io::csv::{csv_row, parse_rewards};
use infimix_io::lock::{DEFAULT_WAIT, LockedFile};
use infimix_io::state::{lock_state, read_state};
use infimix_io::write::{check_distinct, check_output};
use serde::Serialize;
use std::io::Read as _;
use std::path::{Path, PathBuf};

/// Arguments of `infimix init`.
#[derive(Debug, Parser)]
#[command(
    about = "Create an ask/tell run in a state file",
    long_about = "Create a run whose points are asked with `infimix ask` and whose rewards \
(maximised) are told with `infimix tell`, from any program. The search box comes from \
--lower/--upper, or from --problem (a built-in problem's box), or from the run file's \
[bounds] or problem. Flags override the run file (--config).\n\n\
Example:\n  infimix init --state run.json --dim 2 --lower -6,-6 --upper 6,6 --seed 1 --budget 20000"
)]
pub struct InitArgs {
    /// The state file to create.
    #[arg(long, value_name = "FILE")]
    pub state: PathBuf,
    /// The number of parameters (optional when --lower and --upper give them all;
    /// with --dim, a single --lower or --upper value applies to every coordinate).
    #[arg(long)]
    pub dim: Option<usize>,
    /// Lower bounds, comma-separated (e.g. -6,-6).
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_name = "L1,..,LD"
    )]
    pub lower: Option<Vec<f64>>,
    /// Upper bounds, comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        allow_hyphen_values = true,
        value_name = "U1,..,UD"
    )]
    pub upper: Option<Vec<f64>>,
    #[command(flatten)]
    pub run: super::RunArgs,
    /// Replace an existing state file.
    #[arg(long)]
    pub force: bool,
    #[command(flatten)]
    pub lock: LockArgs,
}

/// How a step waits for another process that drives the same run.
#[derive(Debug, Clone, clap::Args)]
pub struct LockArgs {
    /// Wait up to SECONDS for another infimix process that holds the state file
    /// (one process at a time changes a run; the others take turns), then fail.
    #[arg(long, value_name = "SECONDS", default_value_t = DEFAULT_WAIT.as_secs_f64())]
    pub wait: f64,
}

impl LockArgs {
    /// The wait, checked.
    fn duration(&self) -> Result<std::time::Duration> {
        std::time::Duration::try_from_secs_f64(self.wait)
            .map_err(|_| anyhow!("--wait {} must be a number of seconds >= 0", self.wait))
    }
}

/// Arguments of `infimix ask`.
#[derive(Debug, Parser)]
#[command(
    about = "Write the next batch of points of an ask/tell run",
    long_about = "Write the next batch of points to evaluate: one point per row, comma-separated, \
no header, 17 significant digits. Asking again before `infimix tell` writes the same batch. \
When the run has finished it writes no rows (and says why on standard error) and exits 0.\n\n\
Example:\n  infimix ask --state run.json --output x.csv"
)]
pub struct AskArgs {
    /// The state file (from `infimix init`).
    #[arg(long, value_name = "FILE")]
    pub state: PathBuf,
    /// Where to write the points (default, or "-": standard output). A FIFO or a
    /// device is written in place.
    #[arg(long, short, value_name = "FILE")]
    pub output: Option<PathBuf>,
    #[command(flatten)]
    pub lock: LockArgs,
}

/// Arguments of `infimix tell`.
#[derive(Debug, Parser)]
#[command(
    about = "Tell the rewards of the last batch of an ask/tell run",
    long_about = "Read one reward (maximised) per line, in the order of the points of the last \
`infimix ask`, and advance the run. A wrong number of rewards, a non-number, NaN or infinity is \
an error naming the line, and the state file is left exactly as it was.\n\n\
Example:\n  infimix tell --state run.json --rewards r.csv"
)]
pub struct TellArgs {
    /// The state file.
    #[arg(long, value_name = "FILE")]
    pub state: PathBuf,
    /// The rewards, one per line ("-" for standard input).
    #[arg(long, short, value_name = "FILE")]
    pub rewards: PathBuf,
    #[command(flatten)]
    pub lock: LockArgs,
}

/// Arguments of `infimix status`.
#[derive(Debug, Parser)]
#[command(
    about = "Show the progress and solutions of an ask/tell run or a solve checkpoint",
    long_about = "Print the iteration, the evaluations, whether the run has finished and why, and \
the current solutions. With --json, print them as JSON: {\"iteration\", \"evaluations\", \
\"finished\", \"stop_reasons\", \"solutions\": [{\"x\": [...], \"reward\": r}], ...}."
)]
pub struct StatusArgs {
    /// The state file.
    #[arg(long, value_name = "FILE")]
    pub state: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Splits "a" or "a,b,c" values into `d` bounds.
fn expand(values: &[f64], d: usize, what: &str) -> Result<Vec<f64>> {
    match values.len() {
        1 => Ok(vec![values[0]; d]),
        n if n == d => Ok(values.to_vec()),
        n => bail!("--{what} has {n} values but --dim is {d}; give one value or one per dimension"),
    }
}

/// The effective configuration and box of `init`: flags over the run file
/// over the defaults. The box: --lower/--upper, else the run file's [bounds],
/// else the problem's.
pub fn init_config(args: &InitArgs) -> Result<(RunConfig, Bounds)> {
    // The sizes for --dim before a box of that many values is allocated.
    if let Some(d) = args.dim
        && let Ok(config) = args.run.spec().and_then(|s| Ok(s.resolve()?))
    {
        config.check_sizes(d)?;
    }
    let bounds_flags = match (&args.lower, &args.upper) {
        (Some(lo), Some(hi)) => {
            let d = args.dim.unwrap_or(lo.len().max(hi.len()));
            let b = Bounds::new(expand(lo, d, "lower")?, expand(hi, d, "upper")?)
                .map_err(|e| anyhow!("--lower/--upper: {e}"))?;
            Some(BoundsConfig::from(&b))
        }
        (None, None) => None,
        _ => bail!("give both --lower and --upper"),
    };
    let flags = RunSpec {
        bounds: bounds_flags,
        ..RunSpec::default()
    };
    let mut config = flags.over(args.run.spec()?)?.resolve()?;
    let problem_box = match &config.problem {
        Some(name) => Some(
            by_name(name, args.run.cec_data.as_deref())
                .with_context(|| format!("problem {name} (choose one of: {PROBLEM_NAMES})"))?
                .bounds()
                .clone(),
        ),
        None => None,
    };
    let bounds = match (&config.bounds, problem_box) {
        (Some(b), _) => b.to_bounds()?,
        (None, Some(b)) => b,
        (None, None) => bail!(
            "give the search box: --lower and --upper (with --dim), or --problem NAME, or \
             [bounds] in the run file"
        ),
    };
    if let Some(d) = args.dim
        && d != bounds.dim()
    {
        bail!("--dim is {d} but the bounds have {} values", bounds.dim());
    }
    config.bounds = Some(BoundsConfig::from(&bounds));
    config.validate()?;
    Ok((config, bounds))
}

/// Builds a fresh session for an effective configuration.
pub fn new_session(config: &RunConfig, bounds: &Bounds) -> Result<Session> {
    config
        .new_session(bounds.clone())
        .with_context(|| format!("algorithm {}", config.algorithm.name()))
}

pub fn run_init(_ctx: &Context, args: InitArgs) -> Result<()> {
    check_output(&args.state, "--state", None)?;
    let mut lock = LockedFile::acquire(&args.state, "the state file", args.lock.duration()?)?;
    if lock.exists() && !args.force {
        bail!(
            "{} exists; pass --force to replace it (the run in it is lost), or continue it with \
             `infimix ask --state {}`",
            args.state.display(),
            args.state.display()
        );
    }
    let (config, bounds) = init_config(&args)?;
    let session = new_session(&config, &bounds)?;
    let state = StateFile::new(config, bounds, session);
    lock.write(state.to_text()?.as_bytes())?;
    let c = &state.config;
    eprintln!(
        "created {}: {} in {} dimensions, seed {}, budget {}; next: infimix ask --state {}",
        args.state.display(),
        c.algorithm.name(),
        state.bounds.dim(),
        c.seed,
        c.budget.unwrap_or(DEFAULT_BUDGET),
        args.state.display()
    );
    Ok(())
}

/// Writes `state` back only if its text changed (so an idle step leaves the
/// file byte for byte as it was).
fn save_if_changed(lock: &mut LockedFile, old_text: &str, state: &StateFile) -> Result<()> {
    let text = state.to_text()?;
    if text != old_text {
        lock.write(text.as_bytes())?;
    }
    Ok(())
}

/// Locks and reads the state file; also returns its text as written now.
fn load(path: &Path, lock: &LockArgs) -> Result<(LockedFile, StateFile, String)> {
    let (lock, state) = lock_state(path, lock.duration()?)?;
    let text = state.to_text()?;
    Ok((lock, state, text))
}

pub fn run_ask(_ctx: &Context, args: AskArgs) -> Result<()> {
    if let Some(p) = &args.output {
        check_output(p, "--output", None)?;
        check_distinct(&[("--output", p)], &[("--state", &args.state)])?;
    }
    let (mut lock, mut state, text) = load(&args.state, &args.lock)?;
    let batch = state
        .session
        .ask()
        .with_context(|| format!("asking {} for its next batch", args.state.display()))?;
    save_if_changed(&mut lock, &text, &state)?;
    let mut out = String::with_capacity(batch.len() * 24 * state.bounds.dim());
    for x in &batch {
        out.push_str(&csv_row(x));
        out.push('\n');
    }
    if batch.is_empty() {
        eprintln!(
            "the run has finished ({}); {} evaluations in {} iterations",
            StopReason::describe_all(state.session.stop_reasons()),
            state.session.evaluations(),
            state.session.iterations()
        );
    }
    let output = args.output.as_deref().unwrap_or(Path::new("-"));
    infimix_io::write::write_bytes(output, out.as_bytes())
}

pub fn run_tell(_ctx: &Context, args: TellArgs) -> Result<()> {
    let (mut lock, mut state, text) = load(&args.state, &args.lock)?;
    let Some(n) = state.session.pending() else {
        if state.session.is_finished() {
            bail!(
                "{}: the run has finished ({}); there is no batch to tell",
                args.state.display(),
                StopReason::describe_all(state.session.stop_reasons())
            );
        }
        bail!(
            "{}: no batch is pending; run `infimix ask --state {}` first",
            args.state.display(),
            args.state.display()
        );
    };
    let (bytes, origin) = if args.rewards.as_os_str() == "-" {
        let mut b = Vec::new();
        std::io::stdin()
            .read_to_end(&mut b)
            .context("cannot read the rewards from standard input")?;
        (b, "standard input".to_string())
    } else {
        let b = std::fs::read(&args.rewards)
            .with_context(|| format!("cannot read {}", args.rewards.display()))?;
        (b, args.rewards.display().to_string())
    };
    let rewards = parse_rewards(&bytes, &origin, n)?;
    state
        .session
        .tell(&rewards)
        .with_context(|| format!("telling {}", args.state.display()))?;
    save_if_changed(&mut lock, &text, &state)?;
    Ok(())
}

/// A solution as shown by `status` (and written by `solve --json`).
#[derive(Debug, Serialize)]
pub struct SolutionOut {
    pub x: Vec<f64>,
    pub reward: f64,
}

/// The JSON of `infimix status`.
#[derive(Debug, Serialize)]
pub struct Status {
    pub algorithm: String,
    pub problem: Option<String>,
    pub seed: u64,
    pub dim: usize,
    pub budget: Option<usize>,
    pub iteration: usize,
    pub evaluations: usize,
    pub finished: bool,
    pub stop_reasons: Vec<StopReason>,
    /// The stop reasons in words (empty while the run goes on).
    pub why: String,
    /// The number of points asked and not told yet.
    pub pending: Option<usize>,
    pub solutions: Vec<SolutionOut>,
    /// The best evaluated point so far.
    pub best: Option<SolutionOut>,
}

/// The status of a state file.
pub fn status_of(state: &StateFile) -> Status {
    let s = &state.session;
    Status {
        algorithm: s.algorithm().name().to_string(),
        problem: state.config.problem.clone(),
        seed: state.config.seed,
        dim: state.bounds.dim(),
        budget: s.options().max_evaluations,
        iteration: s.iterations(),
        evaluations: s.evaluations(),
        finished: s.is_finished(),
        stop_reasons: s.stop_reasons().to_vec(),
        why: StopReason::describe_all(s.stop_reasons()),
        pending: s.pending(),
        solutions: s
            .solutions()
            .into_iter()
            .map(|s| SolutionOut {
                x: s.x,
                reward: s.reward,
            })
            .collect(),
        best: s.archive().first().map(|e| SolutionOut {
            x: e.x.clone(),
            reward: e.reward,
        }),
    }
}

pub fn run_status(_ctx: &Context, args: StatusArgs) -> Result<()> {
    let state = read_state(&args.state)?;
    let st = status_of(&state);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&st)?);
        return Ok(());
    }
    println!(
        "{}: {} in {} dimensions, seed {}{}",
        args.state.display(),
        st.algorithm,
        st.dim,
        st.seed,
        st.problem
            .as_ref()
            .map_or(String::new(), |p| format!(", problem {p}"))
    );
    println!(
        "iteration {}, {} evaluations{}",
        st.iteration,
        st.evaluations,
        st.budget
            .map_or(String::new(), |b| format!(" of a budget of {b}"))
    );
    if st.finished {
        println!("finished: {}", st.why);
    } else {
        match st.pending {
            Some(n) => println!("running: a batch of {n} points is waiting for its rewards"),
            None => println!("running: ask for the next batch"),
        }
    }
    if let Some(b) = &st.best {
        println!(
            "best evaluated: reward {:.6e} at [{}]",
            b.reward,
            b.x.iter()
                .map(|v| format!("{v:.8}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    println!("{} solution(s), best first:", st.solutions.len());
    for (i, s) in st.solutions.iter().enumerate() {
        println!(
            "  {i:>3}  x = [{}]  reward = {:>13.6e}",
            s.x.iter()
                .map(|v| format!("{v:>12.8}"))
                .collect::<Vec<_>>()
                .join(", "),
            s.reward
        );
    }
    Ok(())
}
