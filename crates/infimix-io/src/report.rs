//! Self-contained HTML reports: one `report.html` with the figures embedded as
//! inline SVG, tables, the configuration, the version of infimix and the seed.
//! It needs no other file, no script and no network to be read.

use crate::figures::{self as plot, Band, Figure, Panel, TraceFigure, colour};
use anyhow::{Context as _, Result};
use infimix::search::ask_tell::IterationDiagnostics;
use std::fmt::Write as _;
use std::path::Path;

/// Escapes text for HTML.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// A figure rendered as an SVG document (through [`plot::save`], so it is
/// drawn exactly as the `.svg` files are).
pub fn svg_string(fig: &impl Figure) -> Result<String> {
    let dir = tempfile::tempdir().context("cannot create a temporary directory for a figure")?;
    let path = dir.path().join("figure.svg");
    plot::save(&path, fig)?;
    let s = std::fs::read_to_string(&path).context("cannot read back a rendered figure")?;
    // Inline SVG needs no XML declaration.
    Ok(match s.find("<svg") {
        Some(i) => s[i..].to_string(),
        None => s,
    })
}

/// An HTML report under construction.
pub struct Report {
    title: String,
    body: String,
}

impl Report {
    /// A report with a title; the first lines give infimix's version and the
    /// time of writing is left out on purpose (the same run gives the same file).
    pub fn new(title: &str) -> Self {
        let mut r = Report {
            title: title.to_string(),
            body: String::new(),
        };
        let _ = writeln!(r.body, "<h1>{}</h1>", escape(title));
        let _ = writeln!(
            r.body,
            "<p class=\"meta\">infimix {}</p>",
            env!("CARGO_PKG_VERSION")
        );
        r
    }

    /// A section heading.
    pub fn heading(&mut self, text: &str) {
        let _ = writeln!(self.body, "<h2>{}</h2>", escape(text));
    }

    /// A paragraph of text.
    pub fn paragraph(&mut self, text: &str) {
        let _ = writeln!(self.body, "<p>{}</p>", escape(text));
    }

    /// A two-column table of names and values.
    pub fn key_values(&mut self, rows: &[(&str, String)]) {
        let _ = writeln!(self.body, "<table class=\"kv\">");
        for (k, v) in rows {
            let _ = writeln!(
                self.body,
                "<tr><th>{}</th><td>{}</td></tr>",
                escape(k),
                escape(v)
            );
        }
        let _ = writeln!(self.body, "</table>");
    }

    /// A table with a header row.
    pub fn table(&mut self, header: &[&str], rows: &[Vec<String>]) {
        let _ = writeln!(self.body, "<table>\n<tr>");
        for h in header {
            let _ = write!(self.body, "<th>{}</th>", escape(h));
        }
        let _ = writeln!(self.body, "</tr>");
        for r in rows {
            let _ = write!(self.body, "<tr>");
            for c in r {
                let _ = write!(self.body, "<td>{}</td>", escape(c));
            }
            let _ = writeln!(self.body, "</tr>");
        }
        let _ = writeln!(self.body, "</table>");
    }

    /// Preformatted text (a configuration, a command line).
    pub fn code(&mut self, text: &str) {
        let _ = writeln!(self.body, "<pre>{}</pre>", escape(text));
    }

    /// A figure, embedded as inline SVG, with a caption.
    pub fn figure(&mut self, caption: &str, fig: &impl Figure) -> Result<()> {
        let svg = svg_string(fig)?;
        self.svg(caption, &svg);
        Ok(())
    }

    /// An SVG document already drawn (e.g. read back from a `.svg` file that
    /// [`plot::save`] wrote), embedded inline with a caption.
    pub fn svg(&mut self, caption: &str, svg: &str) {
        let svg = svg.find("<svg").map_or(svg, |i| &svg[i..]);
        let _ = writeln!(
            self.body,
            "<figure>{svg}<figcaption>{}</figcaption></figure>",
            escape(caption)
        );
    }

    /// The whole document.
    pub fn html(&self) -> String {
        format!(
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
<title>{}</title>\n<style>\n{STYLE}</style>\n</head>\n<body>\n{}</body>\n</html>\n",
            escape(&self.title),
            self.body
        )
    }

    /// Writes the report to `path` (atomically).
    pub fn write(&self, path: &Path) -> Result<()> {
        crate::write::write_bytes(path, self.html().as_bytes())
    }
}

const STYLE: &str = "body { font-family: sans-serif; max-width: 1000px; margin: 2em auto; \
padding: 0 1em; color: #222; }\n\
table { border-collapse: collapse; margin: 1em 0; font-size: 0.9em; }\n\
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }\n\
th { background: #f2f2f2; }\n\
table.kv th { text-align: left; }\n\
table.kv td { text-align: left; }\n\
pre { background: #f7f7f7; border: 1px solid #ddd; padding: 0.8em; overflow-x: auto; }\n\
figure { margin: 1.5em 0; }\n\
figure svg { max-width: 100%; height: auto; }\n\
figcaption { color: #555; font-size: 0.9em; }\n\
.meta { color: #666; }\n";

/// A single run's trace: mean and best reward, and the number of components,
/// per iteration (a band of zero width: one run).
pub fn trace_figure(title: &str, trace: &[IterationDiagnostics]) -> TraceFigure {
    let line = |label: &str, k: usize, v: Vec<f64>| Band {
        label: label.to_string(),
        colour: colour(k),
        median: v.clone(),
        q1: v.clone(),
        q3: v,
    };
    TraceFigure {
        title: title.to_string(),
        x_desc: "iteration".into(),
        panels: vec![
            Panel {
                y_desc: "reward".into(),
                bands: vec![
                    line(
                        "mean reward of the batch",
                        0,
                        trace.iter().map(|t| t.mean_reward).collect(),
                    ),
                    line(
                        "best reward of the batch",
                        1,
                        trace.iter().map(|t| t.best_reward).collect(),
                    ),
                ],
                reference: None,
                y_range: None,
            },
            Panel {
                y_desc: "components".into(),
                bands: vec![line(
                    "components",
                    2,
                    trace.iter().map(|t| t.components as f64).collect(),
                )],
                reference: None,
                y_range: None,
            },
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reports_are_self_contained_and_escaped() {
        let mut r = Report::new("a <b> & c");
        r.key_values(&[("seed", "3".into())]);
        r.table(&["x", "reward"], &[vec!["1".into(), "<2>".into()]]);
        r.code("problem = \"himmelblau\"");
        let trace: Vec<IterationDiagnostics> = (0..5)
            .map(|i| IterationDiagnostics {
                iteration: i + 1,
                evaluations: 10 * (i + 1),
                mean_reward: -(10.0 - i as f64),
                best_reward: -(5.0 - i as f64),
                components: 1 + i % 2,
                eta: None,
                kl: None,
                ess: None,
                extra: Vec::new(),
            })
            .collect();
        r.figure("trace", &trace_figure("t", &trace)).unwrap();
        let html = r.html();
        assert!(html.contains("a &lt;b&gt; &amp; c"));
        assert!(html.contains("&lt;2&gt;"));
        assert!(html.contains("<svg"));
        assert!(!html.contains("<?xml"));
        assert!(!html.contains("src=\"http"));
        assert!(!html.contains("<script"));
    }
}
