//! One module per command. Each exposes its clap arguments and a `run` function.

pub mod asktell;
pub mod bench;
pub mod cluster;
pub mod eval;
pub mod experiment;
pub mod solve;

use infimix::search::config::RunSpec;
use infimix_io::run_file::read_run_file;
use std::path::PathBuf;

/// The flags that set a run, shared by `solve` and `init`: each is a layer
/// over the run file (`--config`), which is a layer over the defaults.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// A built-in problem (its search box and default budget). `solve`'s default:
    /// the run file's, else himmelblau.
    #[arg(long, short)]
    pub problem: Option<String>,

    /// The algorithm or preset (see `infimix solve --help`). Default: the run
    /// file's, else dp-reps.
    #[arg(long, short)]
    pub algo: Option<String>,

    /// Seed of the run; the same seed gives the same result, whatever --threads.
    /// Default: the run file's, else 0.
    #[arg(long, short)]
    pub seed: Option<u64>,

    /// The most evaluations of the objective (every evaluation counts). Default:
    /// the run file's, else the problem's CEC 2013 MaxFEs (50 000 for
    /// himmelblau, camel and a box of your own).
    #[arg(long, short)]
    pub budget: Option<usize>,

    /// Spend the whole budget even when the algorithm reports it has converged
    /// (the CEC 2013 protocol).
    #[arg(long)]
    pub full_budget: bool,

    /// A TOML run file: problem or [bounds], algorithm and its hyperparameters,
    /// budget, seed (see `infimix solve --print-config` for every key). Flags
    /// override it.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,

    /// Directory of the CEC 2013 data files (CF*_M_D*.dat), needed by cec2013:11
    /// to cec2013:20. Default: the environment variable INFIMIX_CEC2013_DATA.
    #[arg(long, value_name = "DIR")]
    pub cec_data: Option<PathBuf>,
}

impl RunArgs {
    /// These flags over the run file: the settings of the run, before defaults.
    pub fn spec(&self) -> anyhow::Result<RunSpec> {
        let file = match &self.config {
            Some(p) => read_run_file(p)?,
            None => RunSpec::default(),
        };
        let flags = RunSpec {
            problem: self.problem.clone(),
            seed: self.seed,
            budget: self.budget,
            full_budget: self.full_budget.then_some(true),
            algorithm: self.algo.clone(),
            ..RunSpec::default()
        };
        Ok(flags.over(file)?)
    }
}

/// Settings shared by every command.
#[derive(Debug, Clone, Copy)]
pub struct Context {
    /// Hide progress bars.
    pub quiet: bool,
}

impl Context {
    /// The progress bars of the experiments.
    pub fn bars(&self) -> crate::progress::Bars {
        crate::progress::Bars { quiet: self.quiet }
    }
}
