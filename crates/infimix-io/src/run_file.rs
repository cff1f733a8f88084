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
    let text = toml::to_string(&table).context("cannot write the configuration")?;
    Ok(compact_floats(&text))
}

/// Rewrites the floats of TOML `text` that are written with more than 24
/// characters (the toml crate writes every float without an exponent, so
/// `1e-300` takes 300 digits) in exponent form, which reads back to the same
/// value (Rust's `{:e}` is the shortest round-trip form). Quoted strings are
/// left as they are.
fn compact_floats(text: &str) -> String {
    const LONG: usize = 24;
    let mut out = String::with_capacity(text.len());
    let mut chars = text.char_indices().peekable();
    let mut prev: Option<char> = None;
    while let Some((i, c)) = chars.next() {
        match c {
            '"' | '\'' => {
                // A string: copy it up to its closing quote (basic strings
                // escape with a backslash).
                out.push(c);
                let mut escaped = false;
                for (_, d) in chars.by_ref() {
                    out.push(d);
                    if c == '"' && d == '\\' && !escaped {
                        escaped = true;
                        continue;
                    }
                    if d == c && !escaped {
                        break;
                    }
                    escaped = false;
                }
                prev = Some(c);
            }
            '0'..='9' | '-' | '+'
                if !prev.is_some_and(|p| p.is_alphanumeric() || "_.-+".contains(p)) =>
            {
                let mut end = i + c.len_utf8();
                while let Some(&(j, d)) = chars.peek() {
                    if d.is_ascii_digit() || "._eE+-".contains(d) {
                        end = j + d.len_utf8();
                        chars.next();
                    } else {
                        break;
                    }
                }
                let token = &text[i..end];
                let value = token.replace('_', "").parse::<f64>();
                match value {
                    Ok(v)
                        if token.len() > LONG && token.parse::<i64>().is_err() && v.is_finite() =>
                    {
                        out.push_str(&format!("{v:e}"));
                    }
                    _ => out.push_str(token),
                }
                prev = token.chars().last();
            }
            _ => {
                out.push(c);
                prev = Some(c);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_floats_are_written_with_an_exponent_and_read_back() {
        let tiny = format!("{}", 1e-300);
        // As the toml crate writes them.
        let huge = format!("{}.0", 1.5e300);
        let text = format!(
            "a = {tiny}\nb = [{huge}, 0.5, -{tiny}]\nc = \"x = {tiny}\"\nd = 'y {huge}'\ne = 7\n"
        );
        let out = compact_floats(&text);
        assert_eq!(
            out,
            format!(
                "a = 1e-300\nb = [1.5e300, 0.5, -1e-300]\nc = \"x = {tiny}\"\nd = 'y {huge}'\ne = 7\n"
            )
        );
        let back: toml::Table = toml::from_str(&out).unwrap();
        assert_eq!(back["a"].as_float(), Some(1e-300));
        assert_eq!(back["b"][0].as_float(), Some(1.5e300));
        assert_eq!(back["b"][2].as_float(), Some(-1e-300));
    }
}
