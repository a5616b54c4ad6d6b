//! An LCM log as an MCAP file Foxglove opens: every event a message on its channel's topic,
//! JSON with the type's JSON Schema, and the derived scene beside them.
//!
//! Log time is the event's timestamp; publish time is the message's `utime` where it has one
//! (the sender's clock), else the log time. A message with a non-finite float goes to a second
//! channel of the same topic whose schema allows the string forms (Foxglove reads the strict one).
//! Events of unknown types, or that do not decode, are kept as raw LCM bytes on a schemaless
//! channel (`message_encoding` "lcm"), counted and logged: nothing in the log is lost.

use crate::json::{JsonConverter, JsonError};
use crate::scene::{Scene, SceneMessage};
use fluentpick_lcm::log::{LogReader, LogRecord};
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: writing MCAP: {source}")]
    Mcap {
        path: String,
        source: mcap::McapError,
    },
}

/// What to export.
#[derive(Debug, Default)]
pub struct ExportOptions {
    /// Only LCM channels whose whole name matches (the scene still reads every channel).
    pub channel: Option<regex_lite::Regex>,
    /// The derived scene; `None` leaves it out.
    pub scene: Option<Scene>,
    /// The policies the scene draws the field of from a log time on (µs, in time order): each
    /// save of the run, so the field changes as the teaching did.
    pub policies: Vec<PolicyUpdate>,
}

/// Policies in force from `time_us` (log time) on.
#[derive(Debug, Clone)]
pub struct PolicyUpdate {
    pub time_us: i64,
    pub policies: BTreeMap<String, fluentpick_attractor::glue::FramePolicy>,
}

/// What an export wrote.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ExportSummary {
    pub events: u64,
    /// MCAP messages per topic (LCM channels and scene topics).
    pub messages: BTreeMap<String, u64>,
    /// Messages written with the relaxed schema (a non-finite float).
    pub non_finite: u64,
    /// Events kept as raw bytes: of no known type, or not decoding as theirs.
    pub raw: u64,
    /// Events the channel filter left out.
    pub filtered: u64,
    /// Damaged stretches of the log skipped (as `log dump` reports them).
    pub damaged: usize,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Form {
    Strict,
    Relaxed,
    Raw,
}

/// MCAP channels and schemas, added as they are first needed.
struct Channels<W: Write + Seek> {
    writer: mcap::Writer<W>,
    schemas: HashMap<(String, Form), u16>,
    channels: HashMap<(String, Form), u16>,
    sequence: u32,
}

impl<W: Write + Seek> Channels<W> {
    fn schema(&mut self, name: &str, form: Form, data: &str) -> Result<u16, mcap::McapError> {
        if form == Form::Raw {
            return Ok(0);
        }
        if let Some(id) = self.schemas.get(&(name.to_string(), form)) {
            return Ok(*id);
        }
        let id = self
            .writer
            .add_schema(name, "jsonschema", data.as_bytes())?;
        self.schemas.insert((name.to_string(), form), id);
        Ok(id)
    }

    fn channel(
        &mut self,
        topic: &str,
        form: Form,
        schema_id: u16,
        metadata: BTreeMap<String, String>,
    ) -> Result<u16, mcap::McapError> {
        if let Some(id) = self.channels.get(&(topic.to_string(), form)) {
            return Ok(*id);
        }
        let encoding = if form == Form::Raw { "lcm" } else { "json" };
        let id = self
            .writer
            .add_channel(schema_id, topic, encoding, &metadata)?;
        self.channels.insert((topic.to_string(), form), id);
        Ok(id)
    }

    fn write(
        &mut self,
        channel: u16,
        log_ns: u64,
        publish_ns: u64,
        data: &[u8],
    ) -> Result<(), mcap::McapError> {
        self.sequence = self.sequence.wrapping_add(1);
        self.writer.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: channel,
                sequence: self.sequence,
                log_time: log_ns,
                publish_time: publish_ns,
            },
            data,
        )
    }

    fn scene(
        &mut self,
        m: &SceneMessage,
        summary: &mut ExportSummary,
    ) -> Result<(), mcap::McapError> {
        let schema = self.schema(m.schema.name(), Form::Strict, m.schema.json_schema())?;
        let channel = self.channel(m.topic, Form::Strict, schema, BTreeMap::new())?;
        let t = ns(m.time_us);
        self.write(channel, t, t, m.value.to_string().as_bytes())?;
        *summary.messages.entry(m.topic.to_string()).or_default() += 1;
        Ok(())
    }
}

fn ns(us: i64) -> u64 {
    u64::try_from(us).unwrap_or(0).saturating_mul(1000)
}

/// Exports `input` (an LCM log) to `output` (created or replaced).
pub fn export(
    input: &Path,
    output: &Path,
    mut opts: ExportOptions,
) -> Result<ExportSummary, ExportError> {
    let io = |path: &Path| {
        let path = path.display().to_string();
        move |source| ExportError::Io { path, source }
    };
    let mcap_err = |source| ExportError::Mcap {
        path: output.display().to_string(),
        source,
    };
    let mut reader = LogReader::open(input).map_err(io(input))?;
    let file = File::create(output).map_err(io(output))?;
    let writer = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("")
        .library(concat!("fluentpick ", env!("CARGO_PKG_VERSION")))
        .create(BufWriter::new(file))
        .map_err(mcap_err)?;
    let mut out = Channels {
        writer,
        schemas: HashMap::new(),
        channels: HashMap::new(),
        sequence: 0,
    };
    let mut summary = ExportSummary::default();
    let mut converter = JsonConverter::new();
    let mut updates = std::mem::take(&mut opts.policies).into_iter().peekable();
    while let Some(record) = reader.next_record().map_err(io(input))? {
        let LogRecord::Event(e) = record else {
            continue;
        };
        summary.events += 1;
        if let Some(scene) = opts.scene.as_mut() {
            while let Some(u) = updates.next_if(|u| u.time_us <= e.timestamp) {
                scene.set_policies(u.policies);
            }
            for m in scene.handle(&e.channel, e.timestamp, &e.data) {
                out.scene(&m, &mut summary).map_err(mcap_err)?;
            }
        }
        if opts
            .channel
            .as_ref()
            .is_some_and(|re| !full_match(re, &e.channel))
        {
            summary.filtered += 1;
            continue;
        }
        let log_ns = ns(e.timestamp);
        match converter.convert(&e.data) {
            Ok(m) => {
                let (form, schema) = if m.non_finite {
                    summary.non_finite += 1;
                    (Form::Relaxed, m.info.json_schema_relaxed)
                } else {
                    (Form::Strict, m.info.json_schema)
                };
                let schema_id = out.schema(m.info.name, form, schema).map_err(mcap_err)?;
                let meta = BTreeMap::from([
                    ("lcm_type".to_string(), m.info.name.to_string()),
                    (
                        "lcm_fingerprint".to_string(),
                        format!("{:016x}", m.info.fingerprint),
                    ),
                ]);
                let channel = out
                    .channel(&e.channel, form, schema_id, meta)
                    .map_err(mcap_err)?;
                let publish_ns = m
                    .value
                    .get("utime")
                    .and_then(|u| u.as_i64())
                    .map_or(log_ns, ns);
                out.write(channel, log_ns, publish_ns, m.value.to_string().as_bytes())
                    .map_err(mcap_err)?;
            }
            Err(why) => {
                summary.raw += 1;
                match &why {
                    JsonError::UnknownType(_) => {
                        tracing::debug!(channel = %e.channel, event = e.event_number, "kept as raw LCM: {why}")
                    }
                    _ => {
                        tracing::warn!(channel = %e.channel, event = e.event_number, "kept as raw LCM: {why}")
                    }
                }
                let channel = out
                    .channel(&e.channel, Form::Raw, 0, BTreeMap::new())
                    .map_err(mcap_err)?;
                out.write(channel, log_ns, log_ns, &e.data)
                    .map_err(mcap_err)?;
            }
        }
        *summary.messages.entry(e.channel.clone()).or_default() += 1;
    }
    summary.damaged = reader.damage().len();
    out.writer.finish().map_err(mcap_err)?;
    let mut file = out.writer.into_inner();
    file.flush().map_err(io(output))?;
    Ok(summary)
}

fn full_match(re: &regex_lite::Regex, text: &str) -> bool {
    re.find(text)
        .is_some_and(|m| m.start() == 0 && m.end() == text.len())
}
