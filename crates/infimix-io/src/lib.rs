//! The files of infimix: everything it reads from or writes to the outside,
//! so that the library stays free of files and terminals and every front end
//! (the `infimix` command line, the experiments, the fuzz targets) reads and
//! writes them the same way.
//!
//! - [`mod@write`]: atomic (and, for state files, durable) replacement of outputs,
//!   in-place writes to devices, FIFOs and standard output, checks of output
//!   paths before the work;
//! - [`lock`]: the advisory lock of a state file for a read-modify-write step;
//! - [`state`]: state files of ask/tell runs and checkpoints on disk, and the
//!   checkpoints of commands made of many runs;
//! - [`run_file`]: TOML run files;
//! - [`csv`]: points, weights, rewards and labels;
//! - [`figures`]: PNG and SVG figures (plotters, with an embedded font);
//! - [`report`]: self-contained HTML reports with the figures inline;
//! - [`fuzz`]: the checks of the fuzz targets, one per reader of outside input.

pub mod csv;
pub mod figures;
pub mod fuzz;
pub mod lock;
pub mod report;
pub mod run_file;
pub mod state;
pub mod write;
