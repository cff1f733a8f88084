//! One module per command. Each exposes its clap arguments and a `run` function.

pub mod asktell;
pub mod bench;
pub mod cluster;
pub mod eval;
pub mod experiment;
pub mod solve;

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
