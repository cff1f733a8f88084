//! The files that define and carry a run: state files (ask/tell sessions and
//! `solve` checkpoints), TOML run files, and reward files.
//!
//! # State files
//!
//! A state file is a JSON object:
//!
//! ```json
//! {
//!  "format": "infimix-state",
//!  "version": 1,
//!  "infimix_version": "0.1.0",
//!  "config": { "seed": 0, "algorithm": { "name": "dp-reps", ... }, ... },
//!  "bounds": { "lower": [...], "upper": [...] },
//!  "session": { "algorithm": { "dp-reps": { ... } }, "evaluations": 0, ... }
//! }
//! ```
//!
//! `format` and `version` are checked first, so that a foreign file, a
//! damaged one or one written by another format version gets a message that
//! says so. Every f64 is written with the shortest representation that
//! reads back to the same value (and read back exactly: serde_json's
//! `float_roundtrip`), so a restored run continues bit for bit. JSON has no
//! infinities or NaN: those are written as the strings `"Infinity"`,
//! `"-Infinity"` and `"NaN"` (see [`nonfinite`]).
//!
//! A state file is replaced atomically: the new content goes to a temporary
//! file in the same directory, which is flushed and synced to disk and then
//! renamed over the old file (and the directory is synced), so a crash or a
//! kill at any moment leaves either the old state or the new one, never a
//! mixture. One process at a time should drive a state file.

use crate::io::write_atomic_with;
use anyhow::{Context as _, Result, anyhow, bail};
use infimix::problems::Bounds;
use infimix::search::config::RunConfig;
use infimix::search::state::{STATE_FORMAT_VERSION, Session};
use serde::{Deserialize, Serialize};
use std::io::Write as _;
use std::path::Path;

/// The value of the `format` key of every state file.
pub const FORMAT: &str = "infimix-state";

/// The content of a state file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateFile {
    /// Always [`FORMAT`].
    pub format: String,
    /// The format version, [`STATE_FORMAT_VERSION`].
    pub version: u32,
    /// The version of infimix that wrote the file.
    pub infimix_version: String,
    /// The effective configuration of the run (budget resolved, seed set).
    pub config: RunConfig,
    /// The search box.
    pub bounds: Bounds,
    /// The run.
    pub session: Session,
}

impl StateFile {
    /// A state file for `session`, written by this version of infimix.
    pub fn new(config: RunConfig, bounds: Bounds, session: Session) -> Self {
        StateFile {
            format: FORMAT.to_string(),
            version: STATE_FORMAT_VERSION,
            infimix_version: env!("CARGO_PKG_VERSION").to_string(),
            config,
            bounds,
            session,
        }
    }

    /// The file's text (pretty-printed JSON with a final newline).
    pub fn to_text(&self) -> Result<String> {
        let mut buf = Vec::new();
        {
            let fmt = serde_json::ser::PrettyFormatter::with_indent(b" ");
            let mut ser = serde_json::Serializer::with_formatter(&mut buf, fmt);
            self.serialize(nonfinite::Ser(&mut ser))
                .context("cannot serialise the run's state")?;
        }
        buf.push(b'\n');
        String::from_utf8(buf).map_err(|e| anyhow!("state is not UTF-8: {e}"))
    }
}

/// Reads the state file at `path` (see [`parse_state`]).
pub fn read_state(path: &Path) -> Result<StateFile> {
    let bytes = std::fs::read(path).with_context(|| {
        format!(
            "cannot read the state file {}; create a run with `infimix init --state {}`",
            path.display(),
            path.display()
        )
    })?;
    parse_state(&bytes, &path.display().to_string())
}

/// Parses a state file's bytes; `origin` names the file in errors. Never
/// panics: a file that is not JSON, not an infimix state file, of another
/// format version, or damaged gets an error that says which.
pub fn parse_state(bytes: &[u8], origin: &str) -> Result<StateFile> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        anyhow!("{origin} is not an infimix state file: it is not UTF-8 text ({e})")
    })?;
    #[derive(Deserialize)]
    struct Header {
        format: Option<serde_json::Value>,
        version: Option<serde_json::Value>,
    }
    let header: Header = serde_json::from_str(text).map_err(|e| {
        if e.is_syntax() || e.is_eof() {
            anyhow!("{origin} is not an infimix state file: it is not valid JSON ({e})")
        } else {
            anyhow!("{origin} is not an infimix state file: it is not a JSON object ({e})")
        }
    })?;
    match header.format {
        Some(serde_json::Value::String(f)) if f == FORMAT => {}
        _ => bail!(
            "{origin} is not an infimix state file (it has no \"format\": \"{FORMAT}\" entry); \
             give the file written by `infimix init` or `infimix solve --checkpoint`"
        ),
    }
    match header.version.as_ref().and_then(|v| v.as_u64()) {
        Some(v) if v == u64::from(STATE_FORMAT_VERSION) => {}
        Some(v) => bail!(
            "{origin} has state format version {v}, but this infimix ({}) reads version \
             {STATE_FORMAT_VERSION}; continue the run with the infimix that wrote it",
            env!("CARGO_PKG_VERSION")
        ),
        None => bail!("{origin}: the state file has no valid \"version\" entry"),
    }
    let mut de = serde_json::Deserializer::from_str(text);
    let state = StateFile::deserialize(nonfinite::De(&mut de))
        .and_then(|s| de.end().map(|()| s))
        .map_err(|e| anyhow!("{origin}: the state file is damaged or was edited by hand ({e})"))?;
    Bounds::new(state.bounds.lower.clone(), state.bounds.upper.clone())
        .map_err(|e| anyhow!("{origin}: the state file is damaged (bounds: {e})"))?;
    if infimix::search::ask_tell::AskTell::dim(state.session.algorithm()) != state.bounds.dim() {
        bail!("{origin}: the state file is damaged (its bounds and its algorithm disagree)");
    }
    Ok(state)
}

/// Writes `state` to `path` atomically and durably (see the module documentation).
pub fn write_state(path: &Path, state: &StateFile) -> Result<()> {
    write_text_durably(path, &state.to_text()?)
}

/// Writes `text` to `path`: temporary file in the same directory, flush,
/// fsync, rename, fsync of the directory.
pub fn write_text_durably(path: &Path, text: &str) -> Result<()> {
    write_atomic_with(path, |tmp| {
        let mut f = std::fs::File::create(tmp)?;
        f.write_all(text.as_bytes())?;
        f.flush()?;
        f.sync_all()?;
        Ok(())
    })?;
    #[cfg(unix)]
    {
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        // Makes the rename itself durable; not every file system supports it.
        if let Ok(d) = std::fs::File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

/// Progress of a command made of many independent runs (`bench niching`,
/// `experiment himmelblau`): the results of the runs done so far, saved after
/// every run, so that `--resume` skips them. `key` describes the command's
/// settings; a checkpoint with another key belongs to another command line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunsCheckpoint<T> {
    /// `infimix-runs`.
    pub format: String,
    /// The format version, [`STATE_FORMAT_VERSION`].
    pub version: u32,
    /// What the runs are, e.g. `bench niching`.
    pub kind: String,
    /// The settings that determine the results.
    pub key: serde_json::Value,
    /// The finished runs, in the order they finished.
    pub done: Vec<T>,
}

impl<T: Serialize + serde::de::DeserializeOwned> RunsCheckpoint<T> {
    /// An empty checkpoint.
    pub fn new(kind: &str, key: serde_json::Value) -> Self {
        RunsCheckpoint {
            format: "infimix-runs".into(),
            version: STATE_FORMAT_VERSION,
            kind: kind.into(),
            key,
            done: Vec::new(),
        }
    }

    /// The checkpoint at `path` if `resume` and it exists (checked to belong to
    /// this `kind` and `key`), or a new one.
    pub fn open(path: &Path, resume: bool, kind: &str, key: serde_json::Value) -> Result<Self> {
        if !resume || !path.exists() {
            return Ok(Self::new(kind, key));
        }
        let bytes =
            std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        let mut de = serde_json::Deserializer::from_slice(&bytes);
        let c = Self::deserialize(nonfinite::De(&mut de))
            .and_then(|c| de.end().map(|()| c))
            .map_err(|e| {
                anyhow!(
                    "{} is not a checkpoint of `{kind}` this infimix can read ({e}); remove it to start anew",
                    path.display()
                )
            })?;
        if c.format != "infimix-runs" || c.version != STATE_FORMAT_VERSION || c.kind != kind {
            bail!(
                "{} is not a checkpoint of `{kind}` (format {}, version {}, kind {}); remove it to start anew",
                path.display(),
                c.format,
                c.version,
                c.kind
            );
        }
        if c.key != key {
            bail!(
                "{} holds the runs of other settings ({}); use the same settings to resume, or remove it",
                path.display(),
                c.key
            );
        }
        Ok(c)
    }

    /// Writes the checkpoint atomically and durably.
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut buf = Vec::new();
        self.serialize(nonfinite::Ser(&mut serde_json::Serializer::new(&mut buf)))
            .context("cannot serialise the checkpoint")?;
        buf.push(b'\n');
        let text = String::from_utf8(buf).map_err(|e| anyhow!("{e}"))?;
        write_text_durably(path, &text)
    }
}

/// A run file as read: the configuration, and whether it chose the algorithm
/// (an `[algorithm]` table) and the seed.
#[derive(Debug, Clone, PartialEq)]
pub struct RunFile {
    /// The configuration (validated).
    pub config: RunConfig,
    /// Whether the file has an `[algorithm]` table.
    pub has_algorithm: bool,
}

/// Reads a TOML run file (see [`parse_run_file`]).
pub fn read_run_file(path: &Path) -> Result<RunFile> {
    let bytes = std::fs::read(path)
        .with_context(|| format!("cannot read the run file {}", path.display()))?;
    parse_run_file(&bytes, &path.display().to_string())
}

/// Parses a TOML run file ([`infimix::search::config`] documents its keys);
/// unknown keys are errors naming the key and its line.
pub fn parse_run_file(bytes: &[u8], origin: &str) -> Result<RunFile> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| anyhow!("{origin}: a run file must be UTF-8 text ({e})"))?;
    let table: toml::Table = toml::from_str(text).map_err(|e| anyhow!("{origin}: {e}"))?;
    if let Some(a) = table.get("algorithm").and_then(|a| a.as_table())
        && a.contains_key("seed")
    {
        bail!("{origin}: [algorithm] has a seed; set the seed once, at the top level (seed = N)");
    }
    let config: RunConfig = toml::from_str(text).map_err(|e| anyhow!("{origin}: {e}"))?;
    config.validate().map_err(|e| anyhow!("{origin}: {e}"))?;
    Ok(RunFile {
        config,
        has_algorithm: table.contains_key("algorithm"),
    })
}

/// The configuration as a TOML run file that reads back to the same
/// configuration (the seed at the top level only).
pub fn config_to_toml(config: &RunConfig) -> Result<String> {
    let mut table = toml::Table::try_from(config).context("cannot write the configuration")?;
    if let Some(a) = table.get_mut("algorithm").and_then(|a| a.as_table_mut()) {
        a.remove("seed");
    }
    toml::to_string(&table).context("cannot write the configuration")
}

/// Reads one reward per line from `bytes` for a batch of `expected` points;
/// `origin` names the file in errors. Blank lines are skipped; every other
/// line must hold exactly one finite number. Errors name the line.
pub fn parse_rewards(bytes: &[u8], origin: &str, expected: usize) -> Result<Vec<f64>> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| anyhow!("{origin}: a reward file must be text ({e})"))?;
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

/// A serde proxy that writes non-finite floats as the strings `"Infinity"`,
/// `"-Infinity"` and `"NaN"` and reads them back, around any serializer and
/// deserializer (here serde_json's, which has no such values). Everything
/// else passes through unchanged.
pub mod nonfinite {
    use serde::de::{self, DeserializeSeed, Deserializer, Visitor};
    use serde::ser::{self, Serialize, Serializer};
    use std::fmt;

    fn name(v: f64) -> &'static str {
        if v.is_nan() {
            "NaN"
        } else if v > 0.0 {
            "Infinity"
        } else {
            "-Infinity"
        }
    }

    fn parse(s: &str) -> Option<f64> {
        match s {
            "NaN" => Some(f64::NAN),
            "Infinity" => Some(f64::INFINITY),
            "-Infinity" => Some(f64::NEG_INFINITY),
            _ => None,
        }
    }

    /// The serializer proxy.
    pub struct Ser<S>(pub S);

    /// A value serialised through the proxy.
    struct W<'a, T: ?Sized>(&'a T);

    impl<T: ?Sized + Serialize> Serialize for W<'_, T> {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            self.0.serialize(Ser(s))
        }
    }

    /// Compound serializers of the proxy.
    pub struct C<T>(T);

    impl<S: Serializer> Serializer for Ser<S> {
        type Ok = S::Ok;
        type Error = S::Error;
        type SerializeSeq = C<S::SerializeSeq>;
        type SerializeTuple = C<S::SerializeTuple>;
        type SerializeTupleStruct = C<S::SerializeTupleStruct>;
        type SerializeTupleVariant = C<S::SerializeTupleVariant>;
        type SerializeMap = C<S::SerializeMap>;
        type SerializeStruct = C<S::SerializeStruct>;
        type SerializeStructVariant = C<S::SerializeStructVariant>;

        fn serialize_bool(self, v: bool) -> Result<S::Ok, S::Error> {
            self.0.serialize_bool(v)
        }
        fn serialize_i8(self, v: i8) -> Result<S::Ok, S::Error> {
            self.0.serialize_i8(v)
        }
        fn serialize_i16(self, v: i16) -> Result<S::Ok, S::Error> {
            self.0.serialize_i16(v)
        }
        fn serialize_i32(self, v: i32) -> Result<S::Ok, S::Error> {
            self.0.serialize_i32(v)
        }
        fn serialize_i64(self, v: i64) -> Result<S::Ok, S::Error> {
            self.0.serialize_i64(v)
        }
        fn serialize_i128(self, v: i128) -> Result<S::Ok, S::Error> {
            self.0.serialize_i128(v)
        }
        fn serialize_u8(self, v: u8) -> Result<S::Ok, S::Error> {
            self.0.serialize_u8(v)
        }
        fn serialize_u16(self, v: u16) -> Result<S::Ok, S::Error> {
            self.0.serialize_u16(v)
        }
        fn serialize_u32(self, v: u32) -> Result<S::Ok, S::Error> {
            self.0.serialize_u32(v)
        }
        fn serialize_u64(self, v: u64) -> Result<S::Ok, S::Error> {
            self.0.serialize_u64(v)
        }
        fn serialize_u128(self, v: u128) -> Result<S::Ok, S::Error> {
            self.0.serialize_u128(v)
        }
        fn serialize_f32(self, v: f32) -> Result<S::Ok, S::Error> {
            if v.is_finite() {
                self.0.serialize_f32(v)
            } else {
                self.0.serialize_str(name(f64::from(v)))
            }
        }
        fn serialize_f64(self, v: f64) -> Result<S::Ok, S::Error> {
            if v.is_finite() {
                self.0.serialize_f64(v)
            } else {
                self.0.serialize_str(name(v))
            }
        }
        fn serialize_char(self, v: char) -> Result<S::Ok, S::Error> {
            self.0.serialize_char(v)
        }
        fn serialize_str(self, v: &str) -> Result<S::Ok, S::Error> {
            self.0.serialize_str(v)
        }
        fn serialize_bytes(self, v: &[u8]) -> Result<S::Ok, S::Error> {
            self.0.serialize_bytes(v)
        }
        fn serialize_none(self) -> Result<S::Ok, S::Error> {
            self.0.serialize_none()
        }
        fn serialize_some<T: ?Sized + Serialize>(self, v: &T) -> Result<S::Ok, S::Error> {
            self.0.serialize_some(&W(v))
        }
        fn serialize_unit(self) -> Result<S::Ok, S::Error> {
            self.0.serialize_unit()
        }
        fn serialize_unit_struct(self, name: &'static str) -> Result<S::Ok, S::Error> {
            self.0.serialize_unit_struct(name)
        }
        fn serialize_unit_variant(
            self,
            name: &'static str,
            index: u32,
            variant: &'static str,
        ) -> Result<S::Ok, S::Error> {
            self.0.serialize_unit_variant(name, index, variant)
        }
        fn serialize_newtype_struct<T: ?Sized + Serialize>(
            self,
            name: &'static str,
            v: &T,
        ) -> Result<S::Ok, S::Error> {
            self.0.serialize_newtype_struct(name, &W(v))
        }
        fn serialize_newtype_variant<T: ?Sized + Serialize>(
            self,
            name: &'static str,
            index: u32,
            variant: &'static str,
            v: &T,
        ) -> Result<S::Ok, S::Error> {
            self.0
                .serialize_newtype_variant(name, index, variant, &W(v))
        }
        fn serialize_seq(self, len: Option<usize>) -> Result<Self::SerializeSeq, S::Error> {
            self.0.serialize_seq(len).map(C)
        }
        fn serialize_tuple(self, len: usize) -> Result<Self::SerializeTuple, S::Error> {
            self.0.serialize_tuple(len).map(C)
        }
        fn serialize_tuple_struct(
            self,
            name: &'static str,
            len: usize,
        ) -> Result<Self::SerializeTupleStruct, S::Error> {
            self.0.serialize_tuple_struct(name, len).map(C)
        }
        fn serialize_tuple_variant(
            self,
            name: &'static str,
            index: u32,
            variant: &'static str,
            len: usize,
        ) -> Result<Self::SerializeTupleVariant, S::Error> {
            self.0
                .serialize_tuple_variant(name, index, variant, len)
                .map(C)
        }
        fn serialize_map(self, len: Option<usize>) -> Result<Self::SerializeMap, S::Error> {
            self.0.serialize_map(len).map(C)
        }
        fn serialize_struct(
            self,
            name: &'static str,
            len: usize,
        ) -> Result<Self::SerializeStruct, S::Error> {
            self.0.serialize_struct(name, len).map(C)
        }
        fn serialize_struct_variant(
            self,
            name: &'static str,
            index: u32,
            variant: &'static str,
            len: usize,
        ) -> Result<Self::SerializeStructVariant, S::Error> {
            self.0
                .serialize_struct_variant(name, index, variant, len)
                .map(C)
        }
        fn is_human_readable(&self) -> bool {
            self.0.is_human_readable()
        }
    }

    impl<T: ser::SerializeSeq> ser::SerializeSeq for C<T> {
        type Ok = T::Ok;
        type Error = T::Error;
        fn serialize_element<V: ?Sized + Serialize>(&mut self, v: &V) -> Result<(), T::Error> {
            self.0.serialize_element(&W(v))
        }
        fn end(self) -> Result<T::Ok, T::Error> {
            self.0.end()
        }
    }

    impl<T: ser::SerializeTuple> ser::SerializeTuple for C<T> {
        type Ok = T::Ok;
        type Error = T::Error;
        fn serialize_element<V: ?Sized + Serialize>(&mut self, v: &V) -> Result<(), T::Error> {
            self.0.serialize_element(&W(v))
        }
        fn end(self) -> Result<T::Ok, T::Error> {
            self.0.end()
        }
    }

    impl<T: ser::SerializeTupleStruct> ser::SerializeTupleStruct for C<T> {
        type Ok = T::Ok;
        type Error = T::Error;
        fn serialize_field<V: ?Sized + Serialize>(&mut self, v: &V) -> Result<(), T::Error> {
            self.0.serialize_field(&W(v))
        }
        fn end(self) -> Result<T::Ok, T::Error> {
            self.0.end()
        }
    }

    impl<T: ser::SerializeTupleVariant> ser::SerializeTupleVariant for C<T> {
        type Ok = T::Ok;
        type Error = T::Error;
        fn serialize_field<V: ?Sized + Serialize>(&mut self, v: &V) -> Result<(), T::Error> {
            self.0.serialize_field(&W(v))
        }
        fn end(self) -> Result<T::Ok, T::Error> {
            self.0.end()
        }
    }

    impl<T: ser::SerializeMap> ser::SerializeMap for C<T> {
        type Ok = T::Ok;
        type Error = T::Error;
        fn serialize_key<V: ?Sized + Serialize>(&mut self, k: &V) -> Result<(), T::Error> {
            self.0.serialize_key(&W(k))
        }
        fn serialize_value<V: ?Sized + Serialize>(&mut self, v: &V) -> Result<(), T::Error> {
            self.0.serialize_value(&W(v))
        }
        fn end(self) -> Result<T::Ok, T::Error> {
            self.0.end()
        }
    }

    impl<T: ser::SerializeStruct> ser::SerializeStruct for C<T> {
        type Ok = T::Ok;
        type Error = T::Error;
        fn serialize_field<V: ?Sized + Serialize>(
            &mut self,
            key: &'static str,
            v: &V,
        ) -> Result<(), T::Error> {
            self.0.serialize_field(key, &W(v))
        }
        fn skip_field(&mut self, key: &'static str) -> Result<(), T::Error> {
            self.0.skip_field(key)
        }
        fn end(self) -> Result<T::Ok, T::Error> {
            self.0.end()
        }
    }

    impl<T: ser::SerializeStructVariant> ser::SerializeStructVariant for C<T> {
        type Ok = T::Ok;
        type Error = T::Error;
        fn serialize_field<V: ?Sized + Serialize>(
            &mut self,
            key: &'static str,
            v: &V,
        ) -> Result<(), T::Error> {
            self.0.serialize_field(key, &W(v))
        }
        fn skip_field(&mut self, key: &'static str) -> Result<(), T::Error> {
            self.0.skip_field(key)
        }
        fn end(self) -> Result<T::Ok, T::Error> {
            self.0.end()
        }
    }

    /// The deserializer proxy.
    pub struct De<D>(pub D);

    /// A visitor of the proxy: wraps everything it hands on.
    struct Vis<V>(V);

    /// The visitor of a float: also takes the three strings.
    struct FloatVis<V>(V);

    /// A seed of the proxy.
    struct Seed<S>(S);

    impl<'de, S: DeserializeSeed<'de>> DeserializeSeed<'de> for Seed<S> {
        type Value = S::Value;
        fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<S::Value, D::Error> {
            self.0.deserialize(De(d))
        }
    }

    macro_rules! forward_de {
        ($($method:ident),*) => {
            $(fn $method<V: Visitor<'de>>(self, v: V) -> Result<V::Value, D::Error> {
                self.0.$method(Vis(v))
            })*
        };
    }

    impl<'de, D: Deserializer<'de>> Deserializer<'de> for De<D> {
        type Error = D::Error;

        forward_de!(
            deserialize_any,
            deserialize_bool,
            deserialize_i8,
            deserialize_i16,
            deserialize_i32,
            deserialize_i64,
            deserialize_i128,
            deserialize_u8,
            deserialize_u16,
            deserialize_u32,
            deserialize_u64,
            deserialize_u128,
            deserialize_char,
            deserialize_str,
            deserialize_string,
            deserialize_bytes,
            deserialize_byte_buf,
            deserialize_option,
            deserialize_unit,
            deserialize_seq,
            deserialize_map,
            deserialize_identifier,
            deserialize_ignored_any
        );

        fn deserialize_f32<V: Visitor<'de>>(self, v: V) -> Result<V::Value, D::Error> {
            self.0.deserialize_any(FloatVis(v))
        }
        fn deserialize_f64<V: Visitor<'de>>(self, v: V) -> Result<V::Value, D::Error> {
            self.0.deserialize_any(FloatVis(v))
        }
        fn deserialize_unit_struct<V: Visitor<'de>>(
            self,
            name: &'static str,
            v: V,
        ) -> Result<V::Value, D::Error> {
            self.0.deserialize_unit_struct(name, Vis(v))
        }
        fn deserialize_newtype_struct<V: Visitor<'de>>(
            self,
            name: &'static str,
            v: V,
        ) -> Result<V::Value, D::Error> {
            self.0.deserialize_newtype_struct(name, Vis(v))
        }
        fn deserialize_tuple<V: Visitor<'de>>(
            self,
            len: usize,
            v: V,
        ) -> Result<V::Value, D::Error> {
            self.0.deserialize_tuple(len, Vis(v))
        }
        fn deserialize_tuple_struct<V: Visitor<'de>>(
            self,
            name: &'static str,
            len: usize,
            v: V,
        ) -> Result<V::Value, D::Error> {
            self.0.deserialize_tuple_struct(name, len, Vis(v))
        }
        fn deserialize_struct<V: Visitor<'de>>(
            self,
            name: &'static str,
            fields: &'static [&'static str],
            v: V,
        ) -> Result<V::Value, D::Error> {
            self.0.deserialize_struct(name, fields, Vis(v))
        }
        fn deserialize_enum<V: Visitor<'de>>(
            self,
            name: &'static str,
            variants: &'static [&'static str],
            v: V,
        ) -> Result<V::Value, D::Error> {
            self.0.deserialize_enum(name, variants, Vis(v))
        }
        fn is_human_readable(&self) -> bool {
            self.0.is_human_readable()
        }
    }

    impl<'de, V: Visitor<'de>> Visitor<'de> for FloatVis<V> {
        type Value = V::Value;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            self.0.expecting(f)
        }
        fn visit_f64<E: de::Error>(self, v: f64) -> Result<V::Value, E> {
            self.0.visit_f64(v)
        }
        fn visit_f32<E: de::Error>(self, v: f32) -> Result<V::Value, E> {
            self.0.visit_f32(v)
        }
        fn visit_i64<E: de::Error>(self, v: i64) -> Result<V::Value, E> {
            self.0.visit_i64(v)
        }
        fn visit_u64<E: de::Error>(self, v: u64) -> Result<V::Value, E> {
            self.0.visit_u64(v)
        }
        fn visit_i128<E: de::Error>(self, v: i128) -> Result<V::Value, E> {
            self.0.visit_i128(v)
        }
        fn visit_u128<E: de::Error>(self, v: u128) -> Result<V::Value, E> {
            self.0.visit_u128(v)
        }
        fn visit_str<E: de::Error>(self, v: &str) -> Result<V::Value, E> {
            match parse(v) {
                Some(x) => self.0.visit_f64(x),
                None => self.0.visit_str(v),
            }
        }
    }

    impl<'de, V: Visitor<'de>> Visitor<'de> for Vis<V> {
        type Value = V::Value;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            self.0.expecting(f)
        }
        fn visit_bool<E: de::Error>(self, v: bool) -> Result<V::Value, E> {
            self.0.visit_bool(v)
        }
        fn visit_i64<E: de::Error>(self, v: i64) -> Result<V::Value, E> {
            self.0.visit_i64(v)
        }
        fn visit_i128<E: de::Error>(self, v: i128) -> Result<V::Value, E> {
            self.0.visit_i128(v)
        }
        fn visit_u64<E: de::Error>(self, v: u64) -> Result<V::Value, E> {
            self.0.visit_u64(v)
        }
        fn visit_u128<E: de::Error>(self, v: u128) -> Result<V::Value, E> {
            self.0.visit_u128(v)
        }
        fn visit_f64<E: de::Error>(self, v: f64) -> Result<V::Value, E> {
            self.0.visit_f64(v)
        }
        fn visit_char<E: de::Error>(self, v: char) -> Result<V::Value, E> {
            self.0.visit_char(v)
        }
        fn visit_str<E: de::Error>(self, v: &str) -> Result<V::Value, E> {
            self.0.visit_str(v)
        }
        fn visit_borrowed_str<E: de::Error>(self, v: &'de str) -> Result<V::Value, E> {
            self.0.visit_borrowed_str(v)
        }
        fn visit_string<E: de::Error>(self, v: String) -> Result<V::Value, E> {
            self.0.visit_string(v)
        }
        fn visit_bytes<E: de::Error>(self, v: &[u8]) -> Result<V::Value, E> {
            self.0.visit_bytes(v)
        }
        fn visit_borrowed_bytes<E: de::Error>(self, v: &'de [u8]) -> Result<V::Value, E> {
            self.0.visit_borrowed_bytes(v)
        }
        fn visit_byte_buf<E: de::Error>(self, v: Vec<u8>) -> Result<V::Value, E> {
            self.0.visit_byte_buf(v)
        }
        fn visit_none<E: de::Error>(self) -> Result<V::Value, E> {
            self.0.visit_none()
        }
        fn visit_some<D2: Deserializer<'de>>(self, d: D2) -> Result<V::Value, D2::Error> {
            self.0.visit_some(De(d))
        }
        fn visit_unit<E: de::Error>(self) -> Result<V::Value, E> {
            self.0.visit_unit()
        }
        fn visit_newtype_struct<D2: Deserializer<'de>>(self, d: D2) -> Result<V::Value, D2::Error> {
            self.0.visit_newtype_struct(De(d))
        }
        fn visit_seq<A: de::SeqAccess<'de>>(self, a: A) -> Result<V::Value, A::Error> {
            self.0.visit_seq(SeqA(a))
        }
        fn visit_map<A: de::MapAccess<'de>>(self, a: A) -> Result<V::Value, A::Error> {
            self.0.visit_map(MapA(a))
        }
        fn visit_enum<A: de::EnumAccess<'de>>(self, a: A) -> Result<V::Value, A::Error> {
            self.0.visit_enum(EnumA(a))
        }
    }

    struct SeqA<A>(A);
    impl<'de, A: de::SeqAccess<'de>> de::SeqAccess<'de> for SeqA<A> {
        type Error = A::Error;
        fn next_element_seed<T: DeserializeSeed<'de>>(
            &mut self,
            seed: T,
        ) -> Result<Option<T::Value>, A::Error> {
            self.0.next_element_seed(Seed(seed))
        }
        fn size_hint(&self) -> Option<usize> {
            self.0.size_hint()
        }
    }

    struct MapA<A>(A);
    impl<'de, A: de::MapAccess<'de>> de::MapAccess<'de> for MapA<A> {
        type Error = A::Error;
        fn next_key_seed<K: DeserializeSeed<'de>>(
            &mut self,
            seed: K,
        ) -> Result<Option<K::Value>, A::Error> {
            self.0.next_key_seed(Seed(seed))
        }
        fn next_value_seed<T: DeserializeSeed<'de>>(
            &mut self,
            seed: T,
        ) -> Result<T::Value, A::Error> {
            self.0.next_value_seed(Seed(seed))
        }
        fn size_hint(&self) -> Option<usize> {
            self.0.size_hint()
        }
    }

    struct EnumA<A>(A);
    impl<'de, A: de::EnumAccess<'de>> de::EnumAccess<'de> for EnumA<A> {
        type Error = A::Error;
        type Variant = VarA<A::Variant>;
        fn variant_seed<T: DeserializeSeed<'de>>(
            self,
            seed: T,
        ) -> Result<(T::Value, Self::Variant), A::Error> {
            let (v, rest) = self.0.variant_seed(Seed(seed))?;
            Ok((v, VarA(rest)))
        }
    }

    struct VarA<A>(A);
    impl<'de, A: de::VariantAccess<'de>> de::VariantAccess<'de> for VarA<A> {
        type Error = A::Error;
        fn unit_variant(self) -> Result<(), A::Error> {
            self.0.unit_variant()
        }
        fn newtype_variant_seed<T: DeserializeSeed<'de>>(
            self,
            seed: T,
        ) -> Result<T::Value, A::Error> {
            self.0.newtype_variant_seed(Seed(seed))
        }
        fn tuple_variant<V: Visitor<'de>>(self, len: usize, v: V) -> Result<V::Value, A::Error> {
            self.0.tuple_variant(len, Vis(v))
        }
        fn struct_variant<V: Visitor<'de>>(
            self,
            fields: &'static [&'static str],
            v: V,
        ) -> Result<V::Value, A::Error> {
            self.0.struct_variant(fields, Vis(v))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use infimix::search::driver::RunOptions;
    use infimix::search::state::AlgorithmState;

    fn state(name: &str) -> StateFile {
        let bounds = Bounds::cube(2, -6.0, 6.0).unwrap();
        let algo = AlgorithmState::build(name, 3, bounds.clone()).unwrap();
        let opts = RunOptions {
            max_evaluations: Some(1000),
            ..RunOptions::default()
        };
        StateFile::new(
            RunConfig::default(),
            bounds,
            Session::new(algo, opts).unwrap(),
        )
    }

    #[test]
    fn nonfinite_floats_roundtrip_exactly() {
        #[derive(Debug, PartialEq, Serialize, Deserialize)]
        struct T {
            a: Vec<f64>,
            b: Option<f64>,
            c: (f64, String),
            e: Vec<E>,
        }
        #[derive(Debug, PartialEq, Serialize, Deserialize)]
        enum E {
            X(f64),
            Y { z: f64 },
        }
        let t = T {
            a: vec![
                1.0,
                f64::INFINITY,
                -0.1,
                f64::NEG_INFINITY,
                1e-310,
                0.1 + 0.2,
            ],
            b: Some(f64::NEG_INFINITY),
            c: (f64::INFINITY, "Infinity".into()),
            e: vec![E::X(f64::NEG_INFINITY), E::Y { z: 2.5e300 }],
        };
        let mut buf = Vec::new();
        t.serialize(nonfinite::Ser(&mut serde_json::Serializer::new(&mut buf)))
            .unwrap();
        let text = String::from_utf8(buf).unwrap();
        assert!(text.contains("\"-Infinity\""), "{text}");
        let mut de = serde_json::Deserializer::from_str(&text);
        let back = T::deserialize(nonfinite::De(&mut de)).unwrap();
        assert_eq!(back, t);
        // NaN reads back as NaN.
        let mut buf = Vec::new();
        vec![f64::NAN]
            .serialize(nonfinite::Ser(&mut serde_json::Serializer::new(&mut buf)))
            .unwrap();
        let mut de = serde_json::Deserializer::from_slice(&buf);
        let back = Vec::<f64>::deserialize(nonfinite::De(&mut de)).unwrap();
        assert!(back[0].is_nan());
    }

    #[test]
    fn state_files_roundtrip_and_refuse_foreign_files() {
        for name in infimix::search::state::STATE_ALGORITHMS {
            let s = state(name);
            let text = s.to_text().unwrap();
            let back = parse_state(text.as_bytes(), "run.json").unwrap();
            assert_eq!(back, s);
            assert_eq!(back.to_text().unwrap(), text);
        }
        let good = state("reps").to_text().unwrap();
        for (bytes, needle) in [
            (b"".to_vec(), "not valid JSON"),
            (b"\xff\xfe".to_vec(), "UTF-8"),
            (b"[1, 2]".to_vec(), "not an infimix state file"),
            (b"3".to_vec(), "not a JSON object"),
            (b"{\"a\": 1}".to_vec(), "not an infimix state file"),
            (
                good.replacen("\"version\": 1", "\"version\": 99", 1)
                    .into_bytes(),
                "version 99",
            ),
            (
                good.replacen("\"evaluations\": 0", "\"evaluations\": -3", 1)
                    .into_bytes(),
                "damaged",
            ),
            (good.as_bytes()[..good.len() / 2].to_vec(), "not valid JSON"),
        ] {
            let e = format!("{:#}", parse_state(&bytes, "run.json").unwrap_err());
            assert!(e.contains(needle), "{needle}: {e}");
            assert!(e.contains("run.json"), "{e}");
        }
    }

    /// Every algorithm, saved to text and read back after every ask and every
    /// tell, ends exactly as the driver's uninterrupted run.
    #[test]
    fn every_algorithm_resumes_exactly_through_state_files() {
        use infimix::problems::Problem;
        use infimix::problems::himmelblau::Himmelblau;
        let p = Himmelblau::new();
        for (name, budget) in [
            ("reps", 1_030),
            ("dp-reps", 3_000),
            ("hireps:4", 2_000),
            ("ladips:4", 2_000),
            // Its fitted mixture keeps its Cholesky factors in the state.
            ("dp-reps-thesis", 1_600),
        ] {
            let opts = RunOptions {
                max_evaluations: Some(budget),
                parallel: false,
                ..RunOptions::default()
            };
            let mut algo = AlgorithmState::build(name, 2, p.bounds().clone()).unwrap();
            let expected = infimix::search::driver::run(&mut algo, &p, &opts).unwrap();
            let algo = AlgorithmState::build(name, 2, p.bounds().clone()).unwrap();
            let mut s = StateFile::new(
                RunConfig::default(),
                p.bounds().clone(),
                Session::new(algo, opts).unwrap(),
            );
            let reload = |s: &StateFile| {
                let text = s.to_text().unwrap();
                let back = parse_state(text.as_bytes(), name).unwrap();
                assert_eq!(back.to_text().unwrap(), text, "{name}");
                back
            };
            loop {
                let batch = s.session.ask().unwrap();
                s = reload(&s);
                if batch.is_empty() {
                    break;
                }
                let r: Vec<f64> = batch.iter().map(|x| p.evaluate(x)).collect();
                s.session.tell(&r).unwrap();
                s = reload(&s);
            }
            assert_eq!(s.session.result(&p.name()), expected, "{name}");
        }
    }

    #[test]
    fn run_files_name_unknown_keys() {
        let ok = parse_run_file(
            b"seed = 3\nbudget = 500\n[algorithm]\nname = \"reps\"\nepsilon = 0.3\n",
            "run.toml",
        )
        .unwrap();
        assert!(ok.has_algorithm);
        assert_eq!(ok.config.algorithm_params().seed(), 3);
        let text = config_to_toml(&ok.config).unwrap();
        let again = parse_run_file(text.as_bytes(), "x").unwrap();
        assert_eq!(again.config, ok.config);
        for (text, needle) in [
            ("budjet = 3\n", "budjet"),
            ("[algorithm]\nname = \"reps\"\nepsilonn = 1\n", "epsilonn"),
            ("[algorithm]\nname = \"nope\"\n", "nope"),
            ("[algorithm]\nname = \"reps\"\nseed = 4\n", "top level"),
            ("budget = 0\n", "budget"),
            ("seed = \"x\"\n", "seed"),
            ("= 3", "run.toml"),
        ] {
            let e = format!(
                "{:#}",
                parse_run_file(text.as_bytes(), "run.toml").unwrap_err()
            );
            assert!(e.contains(needle), "{text:?}: {e}");
        }
    }

    #[test]
    fn rewards_are_checked_line_by_line() {
        assert_eq!(
            parse_rewards(b"1\n-2.5e3\n\n", "r.csv", 2).unwrap(),
            vec![1.0, -2500.0]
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
