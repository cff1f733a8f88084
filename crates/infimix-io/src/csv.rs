//! CSV files: points and weights read (from files or bytes) with line-numbered
//! errors, rewards read one per line, points and labels written (atomically,
//! [`crate::write`]).

use crate::write::write_bytes;
use anyhow::{Context as _, Result, anyhow, bail};
use std::io::Read;
use std::path::Path;

/// Points read from a CSV file: n rows of d numbers.
#[derive(Debug, Clone)]
pub struct Points {
    /// Number of points.
    pub n: usize,
    /// Dimension.
    pub d: usize,
    /// Row-major n x d: point i at `data[i * d..(i + 1) * d]`.
    pub data: Vec<f64>,
    /// Column names, when the file has a header line.
    pub header: Option<Vec<String>>,
}

impl Points {
    /// Point i.
    pub fn point(&self, i: usize) -> &[f64] {
        &self.data[i * self.d..(i + 1) * self.d]
    }
}

fn reader<R: Read>(input: R) -> csv::Reader<R> {
    csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(input)
}

fn open(path: &Path) -> Result<csv::Reader<std::fs::File>> {
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    Ok(reader(file))
}

/// Parses one field; `None` when it is not a number at all.
fn parse_number(field: &str) -> Option<f64> {
    field.parse::<f64>().ok()
}

/// Reads the next record that is not blank into `record` and returns its line;
/// `None` at the end of the file. A malformed line is an error naming it.
fn next_record<R: Read>(
    rdr: &mut csv::Reader<R>,
    record: &mut csv::StringRecord,
    origin: &str,
) -> Result<Option<u64>> {
    loop {
        match rdr.read_record(record) {
            Ok(false) => return Ok(None),
            Ok(true) if is_blank(record) => {}
            Ok(true) => return Ok(Some(line_of(record, 0))),
            Err(e) => {
                let line = e.position().map_or(0, |p| p.line());
                return Err(anyhow!("{origin}: line {line}: {e}"));
            }
        }
    }
}

fn is_blank(record: &csv::StringRecord) -> bool {
    record.iter().all(|f| f.is_empty())
}

fn line_of(record: &csv::StringRecord, fallback: u64) -> u64 {
    record.position().map_or(fallback, |p| p.line())
}

/// Checks one parsed value; the error names the line and column.
fn check_value(origin: &str, line: u64, col: usize, field: &str) -> Result<f64> {
    match parse_number(field) {
        None => bail!(
            "{origin}: line {line}, column {}: {field:?} is not a number (every data row must hold numbers only)",
            col + 1
        ),
        Some(v) if !v.is_finite() => bail!(
            "{origin}: line {line}, column {}: {field} is not a finite number; remove or replace NaN and infinite values",
            col + 1
        ),
        Some(v) => Ok(v),
    }
}

/// Reads a CSV file of points: one point per row, comma-separated numbers, an
/// optional header line. The first non-blank line is a header when none of its
/// fields is a number; a first line that mixes numbers and text is an error (a
/// typo in the first data row must not silently drop a point). Blank lines and
/// lines starting with `#` are skipped. Errors name the file, line and column:
/// ragged rows, text in a data row, NaN or infinite values, no data rows.
pub fn read_points(path: &Path) -> Result<Points> {
    points_from(open(path)?, &path.display().to_string())
}

/// Reads points (as [`read_points`] does) from `bytes`; `origin` names them in
/// errors.
pub fn parse_points(bytes: &[u8], origin: &str) -> Result<Points> {
    points_from(reader(bytes), origin)
}

fn points_from<R: Read>(mut rdr: csv::Reader<R>, origin: &str) -> Result<Points> {
    let mut header: Option<Vec<String>> = None;
    let mut d: Option<(usize, u64)> = None;
    let mut data = Vec::new();
    let mut n = 0usize;
    let mut first = true;
    let mut record = csv::StringRecord::new();
    while let Some(line) = next_record(&mut rdr, &mut record, origin)? {
        if first {
            first = false;
            let numeric = record.iter().filter(|f| parse_number(f).is_some()).count();
            if numeric == 0 {
                header = Some(record.iter().map(str::to_string).collect());
                d = Some((record.len(), line));
                continue;
            }
            if numeric < record.len() {
                let (col, field) = record
                    .iter()
                    .enumerate()
                    .find(|(_, f)| parse_number(f).is_none())
                    .expect("a non-numeric field");
                bail!(
                    "{origin}: line {line}, column {}: {field:?} is not a number; a header line must have no numeric fields, and data rows must hold numbers only",
                    col + 1
                );
            }
        }
        match d {
            None => d = Some((record.len(), line)),
            Some((dim, first_line)) if dim != record.len() => {
                let what = if header.is_some() && n == 0 {
                    format!("the header on line {first_line} has {dim}")
                } else {
                    format!("line {first_line} has {dim}")
                };
                bail!(
                    "{origin}: line {line} has {} fields but {what}; every row needs the same number of columns",
                    record.len()
                );
            }
            Some(_) => {}
        }
        for (col, field) in record.iter().enumerate() {
            data.push(check_value(origin, line, col, field)?);
        }
        n += 1;
    }
    let d = match d {
        Some((d, _)) if n > 0 => d,
        _ => bail!("{origin}: no data rows; give one point per line as comma-separated numbers"),
    };
    Ok(Points { n, d, data, header })
}

/// Reads a weights file: one non-negative number per line (a single CSV column),
/// an optional header line, exactly `n` values for the `n` points of `data_path`,
/// not all zero.
pub fn read_weights(path: &Path, n: usize, data_path: &Path) -> Result<Vec<f64>> {
    weights_from(
        open(path)?,
        &path.display().to_string(),
        n,
        &data_path.display().to_string(),
    )
}

/// Reads weights (as [`read_weights`] does) from `bytes` for the `n` points of
/// `data_origin`; `origin` names them in errors.
pub fn parse_weights(bytes: &[u8], origin: &str, n: usize, data_origin: &str) -> Result<Vec<f64>> {
    weights_from(reader(bytes), origin, n, data_origin)
}

fn weights_from<R: Read>(
    mut rdr: csv::Reader<R>,
    origin: &str,
    n: usize,
    data_origin: &str,
) -> Result<Vec<f64>> {
    let mut weights = Vec::with_capacity(n);
    let mut first = true;
    let mut last_line = 0;
    let mut record = csv::StringRecord::new();
    while let Some(line) = next_record(&mut rdr, &mut record, origin)? {
        last_line = line;
        if first {
            first = false;
            if record.iter().all(|f| parse_number(f).is_none()) {
                continue; // header
            }
        }
        if record.len() != 1 {
            bail!(
                "{origin}: line {line} has {} fields; a weights file holds one weight per line",
                record.len()
            );
        }
        let w = check_value(origin, line, 0, &record[0])?;
        if w < 0.0 {
            bail!(
                "{origin}: line {line}: weight {w} is negative; weights are multiplicities and must be >= 0"
            );
        }
        if weights.len() == n {
            bail!(
                "{origin}: line {line}: more weights than the {n} points of {data_origin}; give exactly one weight per point"
            );
        }
        weights.push(w);
    }
    if weights.len() != n {
        bail!(
            "{origin}: ends at line {last_line} with {} weights for the {n} points of {data_origin}; give exactly one weight per point",
            weights.len()
        );
    }
    if !weights.iter().any(|&w| w > 0.0) {
        bail!("{origin}: every weight is zero; give at least one positive weight");
    }
    Ok(weights)
}

/// Writes one integer label per line, in input order.
pub fn write_labels(path: &Path, labels: &[usize]) -> Result<()> {
    let mut s = String::with_capacity(labels.len() * 3);
    for l in labels {
        s.push_str(&l.to_string());
        s.push('\n');
    }
    write_bytes(path, s.as_bytes())
}

/// Writes rows of numbers as CSV with a header.
pub fn write_csv(path: &Path, header: &[&str], rows: &[Vec<String>]) -> Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header)?;
    for r in rows {
        w.write_record(r)?;
    }
    let bytes = w.into_inner().map_err(|e| anyhow!("{e}"))?;
    write_bytes(path, &bytes)
}

/// Reads one reward per line from `bytes` for a batch of `expected` points;
/// `origin` names the file in errors. Blank lines are skipped; every other
/// line must hold exactly one finite number. Errors name the line.
pub fn parse_rewards(bytes: &[u8], origin: &str, expected: usize) -> Result<Vec<f64>> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| anyhow!("{origin}: a reward file must be text ({e})"))?;
    // A byte-order mark, as some editors write, is accepted as in point files.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut rewards = Vec::with_capacity(expected);
    let mut last_line = 0;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let field = raw.trim();
        if field.is_empty() {
            continue;
        }
        last_line = line;
        if field.contains(',') || field.split_whitespace().count() > 1 {
            bail!(
                "{origin}: line {line} holds more than one value ({field:?}); give one reward per line"
            );
        }
        let v: f64 = field.parse().map_err(|_| {
            anyhow!("{origin}: line {line}: {field:?} is not a number; give one reward per line")
        })?;
        if !v.is_finite() {
            bail!(
                "{origin}: line {line}: {field} is not a finite number; every reward must be finite \
                 (give a very bad but finite reward for a failed evaluation)"
            );
        }
        if rewards.len() == expected {
            bail!(
                "{origin}: line {line}: more rewards than the {expected} points of the batch; \
                 give exactly one reward per asked point"
            );
        }
        rewards.push(v);
    }
    if rewards.len() != expected {
        bail!(
            "{origin}: {} rewards (the last on line {last_line}) for the {expected} points of the \
             batch; give exactly one reward per asked point, in the order they were asked",
            rewards.len()
        );
    }
    Ok(rewards)
}

/// Formats a point as one CSV row with 17 significant digits per value.
pub fn csv_row(x: &[f64]) -> String {
    let mut s = String::with_capacity(x.len() * 24);
    for (j, v) in x.iter().enumerate() {
        if j > 0 {
            s.push(',');
        }
        s.push_str(&format!("{v:.16e}"));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn file(content: &str) -> tempfile::NamedTempFile {
        let mut f = tempfile::NamedTempFile::new().unwrap();
        f.write_all(content.as_bytes()).unwrap();
        f
    }

    #[test]
    fn reads_points_with_and_without_header() {
        let f = file("x,y\n1,2\n3,4.5\n\n");
        let p = read_points(f.path()).unwrap();
        assert_eq!((p.n, p.d), (2, 2));
        assert_eq!(p.data, vec![1.0, 2.0, 3.0, 4.5]);
        assert_eq!(p.header.unwrap(), vec!["x", "y"]);
        let f = file("1, 2\n3,4\n");
        let p = read_points(f.path()).unwrap();
        assert_eq!(p.n, 2);
        assert!(p.header.is_none());
    }

    #[test]
    fn point_errors_name_the_line() {
        for (content, needle) in [
            ("1,2\n3\n", "line 2"),
            ("1,2\n3,abc\n", "line 2, column 2"),
            ("1,2\n3,NaN\n", "line 2, column 2"),
            ("1,2\ninf,3\n", "line 2, column 1"),
            ("1,abc\n3,4\n", "line 1, column 2"),
            ("x,y\n1,2,3\n", "line 2"),
            ("", "no data rows"),
            ("x,y\n", "no data rows"),
        ] {
            let f = file(content);
            let e = format!("{:#}", read_points(f.path()).unwrap_err());
            assert!(e.contains(needle), "{content:?}: {e}");
            assert!(e.contains(&f.path().display().to_string()), "{e}");
        }
    }

    #[test]
    fn bytes_read_as_files_do() {
        let text = "x,y\n1,2\n\n3,4.5\n";
        let p = parse_points(text.as_bytes(), "mem").unwrap();
        let q = read_points(file(text).path()).unwrap();
        assert_eq!(
            (p.n, p.d, &p.data, &p.header),
            (q.n, q.d, &q.data, &q.header)
        );
        let e = format!("{:#}", parse_points(b"1,2\n3\n", "mem").unwrap_err());
        assert!(e.starts_with("mem: line 2"), "{e}");
        assert_eq!(
            parse_weights(b"1\n2\n", "w", 2, "d").unwrap(),
            vec![1.0, 2.0]
        );
        let e = format!("{:#}", parse_weights(b"1\n", "w", 2, "d").unwrap_err());
        assert!(e.contains("the 2 points of d"), "{e}");
    }

    #[test]
    fn weights_are_checked() {
        let data = Path::new("data.csv");
        assert_eq!(
            read_weights(file("w\n1\n2.5\n").path(), 2, data).unwrap(),
            vec![1.0, 2.5]
        );
        for (content, needle) in [
            ("1\n-2\n", "line 2"),
            ("1\n2\n3\n", "line 3"),
            ("1\n", "ends at line 1"),
            ("1\nx\n", "line 2"),
            ("0\n0\n", "zero"),
            ("1,2\n3\n", "line 1"),
        ] {
            let f = file(content);
            let e = format!("{:#}", read_weights(f.path(), 2, data).unwrap_err());
            assert!(e.contains(needle), "{content:?}: {e}");
        }
    }
    #[test]
    fn rewards_are_checked_line_by_line() {
        assert_eq!(
            parse_rewards(b"1\n-2.5e3\n\n", "r.csv", 2).unwrap(),
            vec![1.0, -2500.0]
        );
        // A byte-order mark, as in point files.
        assert_eq!(
            parse_rewards("\u{feff}1\n2\n".as_bytes(), "r.csv", 2).unwrap(),
            vec![1.0, 2.0]
        );
        for (text, needle) in [
            ("1\n", "1 rewards (the last on line 1) for the 2 points"),
            ("1\n2\n3\n", "line 3: more rewards"),
            ("1\nabc\n", "line 2: \"abc\" is not a number"),
            ("1\nNaN\n", "line 2: NaN is not a finite"),
            ("inf\n2\n", "line 1: inf is not a finite"),
            ("1,2\n3\n", "line 1 holds more than one value"),
            ("1 2\n3\n", "line 1 holds more than one value"),
        ] {
            let e = format!(
                "{:#}",
                parse_rewards(text.as_bytes(), "r.csv", 2).unwrap_err()
            );
            assert!(e.contains(needle), "{text:?}: {e}");
        }
    }

    #[test]
    fn rows_have_17_significant_digits() {
        let x = [0.1, -3.0e-300, 1.0 / 3.0];
        let row = csv_row(&x);
        let back: Vec<f64> = row.split(',').map(|f| f.parse().unwrap()).collect();
        assert_eq!(back, x);
        assert_eq!(row.split(',').next().unwrap(), "1.0000000000000001e-1");
    }
}
