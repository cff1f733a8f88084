//! TOML run files: read into a [`RunSpec`] (the library resolves it, with the
//! keys of [`infimix::search::config`]), and a resolved configuration written
//! back as a run file.

use anyhow::{Context as _, Result, anyhow};
use infimix::search::config::{RunConfig, RunSpec};
use std::path::Path;

/// Reads a TOML run file (see [`parse_run_file`]).
pub fn read_run_file(path: &Path) -> Result<RunSpec> {
    let bytes = std::fs::read(path)
        .with_context(|| format!("cannot read the run file {}", path.display()))?;
    parse_run_file(&bytes, &path.display().to_string())
}

/// Parses a TOML run file; errors (TOML syntax with its line, unknown or
/// misplaced keys, values of the wrong type) name `origin`.
pub fn parse_run_file(bytes: &[u8], origin: &str) -> Result<RunSpec> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| anyhow!("{origin}: a run file must be UTF-8 text ({e})"))?;
    let table: toml::Table = toml::from_str(text).map_err(|e| anyhow!("{origin}: {e}"))?;
    let tree = serde_json::to_value(table).map_err(|e| anyhow!("{origin}: {e}"))?;
    RunSpec::from_tree(tree).map_err(|e| anyhow!("{origin}: {e}"))
}

/// The configuration as a TOML run file that reads back to the same
/// configuration.
pub fn config_to_toml(config: &RunConfig) -> Result<String> {
    let table = toml::Table::try_from(config).context("cannot write the configuration")?;
    toml::to_string(&table).context("cannot write the configuration")
}
