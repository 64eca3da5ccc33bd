//! `--record-format mcap`: the recording as one MCAP file (DIR/recording.mcap) that Foxglove,
//! PlotJuggler or the `mcap` libraries open: a channel of state samples (`/rig/state`) and one
//! of CAN frames (`/rig/can`), JSON messages with JSON schemas, log time = simulated time in
//! ns (plus the Unix epoch of the first tick on the wall clock, as can.log), zstd-compressed
//! chunks with message indexes and a summary written at the end. Written by the recorder
//! thread, never by the real-time loop.
//!
//! A chunk is closed and flushed to the file at every whole second of simulated time (and when
//! it reaches 1 MiB): a run killed with SIGKILL leaves every chunk closed before the kill
//! readable in order (no summary, and the last partial record is cut: docs/scenarios.md).

use super::candump::{Direction, LogFrame};
use super::event::Event;
use crate::can::RawFrame;
use crate::ipc::StateSample;
use crate::ipc::csv::{COLUMNS, DESCRIPTIONS, Field, fields};
use crate::ipc::stats::{HISTOGRAMS, HistogramStats, StatsMessage};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs::File;
use std::io::BufWriter;

pub const MCAP_FILE: &str = "recording.mcap";
pub const STATE_TOPIC: &str = "/rig/state";
pub const CAN_TOPIC: &str = "/rig/can";
pub const STATS_TOPIC: &str = "/rig/stats";
pub const EVENTS_TOPIC: &str = "/rig/events";

pub struct McapRecording {
    /// None once finished.
    writer: Option<mcap::Writer<BufWriter<File>>>,
    state: u16,
    can: u16,
    stats: u16,
    events: u16,
    can_sequence: u32,
    events_sequence: u32,
    rate_hz: f64,
    epoch_ns: u64,
    /// The whole second of simulated time whose chunk is open.
    second: u64,
    wall_time: bool,
    json: String,
    /// The interface's name as a JSON string (quoted and escaped once).
    interface_json: String,
}

impl McapRecording {
    pub fn create(
        file: File,
        interface: &str,
        epoch_us: u64,
        wall_time: bool,
        rate_hz: f64,
    ) -> mcap::McapResult<Self> {
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            // One thread: the recorder's own (its CPU is measured in the report).
            .compression_threads(0)
            .profile("")
            .library(concat!("rig-sim ", env!("CARGO_PKG_VERSION")));
        let mut writer = options.create(BufWriter::new(file))?;
        let none = BTreeMap::new();
        let state_schema = writer.add_schema(
            "rig_sim.StateSample",
            "jsonschema",
            state_schema().as_bytes(),
        )?;
        let state = writer.add_channel(state_schema, STATE_TOPIC, "json", &none)?;
        let can_schema =
            writer.add_schema("rig_sim.CanFrame", "jsonschema", CAN_SCHEMA.as_bytes())?;
        let can = writer.add_channel(can_schema, CAN_TOPIC, "json", &none)?;
        let stats_schema = writer.add_schema(
            "rig_sim.Statistics",
            "jsonschema",
            stats_schema().as_bytes(),
        )?;
        let stats = writer.add_channel(stats_schema, STATS_TOPIC, "json", &none)?;
        // Foxglove's own log schema: its Log panel shows these without configuration.
        let log_schema = writer.add_schema("foxglove.Log", "jsonschema", LOG_SCHEMA.as_bytes())?;
        let events = writer.add_channel(log_schema, EVENTS_TOPIC, "json", &none)?;
        Ok(Self {
            writer: Some(writer),
            state,
            can,
            stats,
            events,
            can_sequence: 0,
            events_sequence: 0,
            rate_hz,
            epoch_ns: epoch_us * 1000,
            second: 0,
            wall_time,
            json: String::with_capacity(1024),
            interface_json: serde_json::to_string(interface).expect("a string serialises"),
        })
    }

    fn log_time(&self, time_s: f64) -> u64 {
        self.epoch_ns + (time_s * 1e9).round() as u64
    }

    /// Closes the open chunk at each whole second of simulated time.
    fn roll(&mut self, time_s: f64) -> mcap::McapResult<()> {
        let second = time_s as u64;
        if second > self.second {
            self.second = second;
            self.open()?.flush()?;
        }
        Ok(())
    }

    fn open(&mut self) -> mcap::McapResult<&mut mcap::Writer<BufWriter<File>>> {
        self.writer
            .as_mut()
            .ok_or_else(|| mcap::McapError::Io(std::io::Error::other("the recording is finished")))
    }

    pub fn sample(&mut self, s: &StateSample) -> mcap::McapResult<()> {
        self.roll(s.sim_time_s)?;
        self.json.clear();
        self.json.push('{');
        for (i, (name, value)) in COLUMNS.iter().zip(fields(s, self.wall_time)).enumerate() {
            if i > 0 {
                self.json.push(',');
            }
            let _ = write!(self.json, "\"{name}\":");
            match value {
                Field::Integer(v) => {
                    let _ = write!(self.json, "{v}");
                }
                // The shortest text that reads back, as samples.csv: the exact bits (-0 as
                // -0.0, which a JSON reader keeps a float, sign and all).
                Field::Float(v) if v == 0.0 && v.is_sign_negative() => self.json.push_str("-0.0"),
                Field::Float(v) if v.is_finite() => {
                    let _ = write!(self.json, "{}", crate::ipc::csv::Shortest(v));
                }
                // JSON has no NaN or infinity (the schema allows null).
                Field::Float(_) => self.json.push_str("null"),
            }
        }
        self.json.push('}');
        let t = self.log_time(s.sim_time_s);
        let header = mcap::records::MessageHeader {
            channel_id: self.state,
            // The sample's own sequence number (mod 2^32): a lost sample shows as a gap.
            sequence: s.sequence as u32,
            log_time: t,
            publish_time: t,
        };
        self.write(&header)
    }

    /// Writes the message in `self.json`.
    fn write(&mut self, header: &mcap::records::MessageHeader) -> mcap::McapResult<()> {
        let Some(writer) = self.writer.as_mut() else {
            return Err(mcap::McapError::Io(std::io::Error::other(
                "the recording is finished",
            )));
        };
        writer.write_to_known_channel(header, self.json.as_bytes())
    }

    pub fn frame(
        &mut self,
        time_s: f64,
        direction: Direction,
        frame: &RawFrame,
    ) -> mcap::McapResult<()> {
        self.roll(time_s)?;
        self.json.clear();
        let direction = match direction {
            Direction::Sent => "sent",
            Direction::Received => "received",
        };
        let _ = write!(
            self.json,
            "{{\"time_s\":{time_s},\"interface\":{},\"direction\":\"{direction}\",\"id\":{},\"extended\":{},\"fd\":{},\"len\":{},\"data\":[",
            self.interface_json, frame.id, frame.extended, frame.fd, frame.len
        );
        for (i, b) in frame.data[..usize::from(frame.len)].iter().enumerate() {
            if i > 0 {
                self.json.push(',');
            }
            let _ = write!(self.json, "{b}");
        }
        self.json.push_str("]}");
        self.can_sequence = self.can_sequence.wrapping_add(1);
        let t = self.log_time(time_s);
        let header = mcap::records::MessageHeader {
            channel_id: self.can,
            sequence: self.can_sequence,
            log_time: t,
            publish_time: t,
        };
        self.write(&header)
    }

    /// A scenario or ctl action, or a fault's end, as a `foxglove.Log` message (a refused
    /// action a warning, the rest information).
    pub fn event(&mut self, time_s: f64, e: &Event) -> mcap::McapResult<()> {
        self.roll(time_s)?;
        let t = self.log_time(time_s);
        let message = serde_json::json!({
            "timestamp": { "sec": t / 1_000_000_000, "nsec": t % 1_000_000_000 },
            "level": if e.refused() { LOG_WARNING } else { LOG_INFO },
            "message": e.text(self.rate_hz),
            "name": e.name(),
            "file": "",
            "line": 0,
        });
        self.json.clear();
        self.json.push_str(&message.to_string());
        self.events_sequence = self.events_sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: self.events,
            sequence: self.events_sequence,
            log_time: t,
            publish_time: t,
        };
        self.write(&header)
    }

    /// A statistics message (what `rig-sim/<instance>/stats` published), at its own simulated
    /// time. It reaches the recorder after the loop has passed that second (in a fast lockstep
    /// run perhaps seconds after), so it may sit in a later second's chunk.
    pub fn statistics(&mut self, m: &StatsMessage) -> mcap::McapResult<()> {
        self.json.clear();
        self.json.push_str(&stats_json(m).to_string());
        let t = self.log_time(m.sim_time_s);
        let header = mcap::records::MessageHeader {
            channel_id: self.stats,
            sequence: m.sequence as u32,
            log_time: t,
            publish_time: t,
        };
        self.write(&header)
    }

    /// The last chunk, the summary and the index, flushed to the file: the file complete (an
    /// error here is counted: the file may lack its end).
    pub fn finish(&mut self) -> mcap::McapResult<()> {
        let Some(mut writer) = self.writer.take() else {
            return Ok(());
        };
        writer.finish()?;
        use std::io::Write as _;
        writer.into_inner().flush()?;
        Ok(())
    }
}

/// The state channel's JSON schema: every samples.csv column with its type and unit.
fn state_schema() -> String {
    let mut properties = String::new();
    for (i, (name, about)) in COLUMNS.iter().zip(DESCRIPTIONS).enumerate() {
        let kind = match fields(&StateSample::default(), false)[i] {
            Field::Integer(_) => "\"integer\"",
            // null: a value JSON cannot hold (NaN, infinity).
            Field::Float(_) => "[\"number\",\"null\"]",
        };
        if i > 0 {
            properties.push(',');
        }
        let _ = write!(
            properties,
            "\"{name}\":{{\"type\":{kind},\"description\":\"{about}\"}}"
        );
    }
    format!(
        "{{\"title\":\"rig-sim state sample\",\"type\":\"object\",\"properties\":{{{properties}}},\"required\":[{}]}}",
        COLUMNS.map(|c| format!("\"{c}\"")).join(",")
    )
}

const CAN_SCHEMA: &str = r#"{"title":"rig-sim CAN frame","type":"object","properties":{"time_s":{"type":"number","description":"simulated time of the tick that sent or took the frame, s"},"interface":{"type":"string"},"direction":{"type":"string","enum":["sent","received"]},"id":{"type":"integer","description":"11- or 29-bit identifier"},"extended":{"type":"boolean"},"fd":{"type":"boolean","description":"a CAN FD frame"},"len":{"type":"integer","description":"payload bytes"},"data":{"type":"array","items":{"type":"integer","minimum":0,"maximum":255}}},"required":["time_s","interface","direction","id","extended","fd","len","data"]}"#;

/// foxglove.Log levels.
const LOG_INFO: u8 = 2;
const LOG_WARNING: u8 = 3;

/// The fields of Foxglove's `foxglove.Log`, as its JSON schema names them.
const LOG_SCHEMA: &str = r#"{"title":"foxglove.Log","description":"A log message","type":"object","properties":{"timestamp":{"type":"object","title":"time","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}},"description":"simulated time of the tick before the action"},"level":{"type":"integer","description":"1 debug, 2 info, 3 warning (a refused action), 4 error, 5 fatal"},"message":{"type":"string"},"name":{"type":"string","description":"who acted: scenario, ctl, or faults (a fault's time ran out)"},"file":{"type":"string"},"line":{"type":"integer","minimum":0}},"required":["timestamp","level","message","name","file","line"]}"#;

fn histograms_json(h: &[HistogramStats; 4]) -> serde_json::Value {
    let mut out = serde_json::Map::new();
    for (name, s) in HISTOGRAMS.iter().zip(h) {
        out.insert(
            (*name).to_string(),
            serde_json::json!({
                "count": s.count, "p50_ns": s.p50_ns, "p90_ns": s.p90_ns, "p99_ns": s.p99_ns,
                "p999_ns": s.p999_ns, "max_ns": s.max_ns,
            }),
        );
    }
    out.into()
}

/// A statistics message as JSON: its counters, the loop's histograms since the start and over
/// the last second (percentiles in ns), the CAN counters.
fn stats_json(m: &StatsMessage) -> serde_json::Value {
    let c = &m.can;
    serde_json::json!({
        "sequence": m.sequence,
        "sim_time_s": m.sim_time_s,
        "ticks": m.ticks,
        "interval_ticks": m.interval_ticks,
        "rate_hz": m.rate_hz,
        "overruns": m.overruns,
        "catch_up_steps": m.catch_up_steps,
        "skipped_periods": m.skipped_periods,
        "commands_applied": m.commands_applied,
        "commands_rejected_ipc": m.commands_rejected_ipc,
        "commands_rejected_can": m.commands_rejected_can,
        "samples_published": m.samples_published,
        "samples_publish_errors": m.samples_publish_errors,
        "speed_m_s": m.speed_m_s,
        "setpoint_m_s": m.setpoint_m_s,
        "rotor_rad_s": m.rotor_rad_s,
        "flags": m.flags,
        "faults_active": m.faults_active,
        "can": {
            "sent": c.sent, "received": c.received, "dropped_queue_full": c.dropped_queue_full,
            "dropped_no_buffer": c.dropped_no_buffer,
            "dropped_interface_down": c.dropped_interface_down,
            "dropped_other": c.dropped_other, "dropped_unencodable": c.dropped_unencodable,
            "received_dropped_queue_full": c.received_dropped_queue_full,
            "reopened": c.reopened,
        },
        "last_interval": histograms_json(&m.last_interval),
        "since_start": histograms_json(&m.since_start),
    })
}

/// The statistics channel's JSON schema, from the shape of a message: every field typed
/// (integer, number, array of integers, object), all required.
fn stats_schema() -> String {
    fn schema_of(v: &serde_json::Value) -> serde_json::Value {
        match v {
            serde_json::Value::Object(o) => {
                let properties: serde_json::Map<String, serde_json::Value> =
                    o.iter().map(|(k, v)| (k.clone(), schema_of(v))).collect();
                let required: Vec<&String> = o.keys().collect();
                serde_json::json!({"type": "object", "properties": properties, "required": required})
            }
            serde_json::Value::Array(a) => {
                serde_json::json!({"type": "array", "items": a.first().map_or(serde_json::json!({}), schema_of)})
            }
            serde_json::Value::Number(n) if n.is_f64() => serde_json::json!({"type": "number"}),
            serde_json::Value::Number(_) => serde_json::json!({"type": "integer"}),
            _ => serde_json::json!({}),
        }
    }
    let mut schema = schema_of(&stats_json(&StatsMessage::default()));
    schema["title"] = "rig-sim statistics, once a second (the stats service's message)".into();
    schema["description"] = "percentiles in ns; flags as in docs/clients.md".into();
    schema.to_string()
}

/// One `/rig/can` message as [`CAN_SCHEMA`] has it (the fields replay needs).
#[derive(serde::Deserialize)]
struct CanMessage {
    time_s: f64,
    direction: String,
    id: u32,
    extended: bool,
    fd: bool,
    len: u8,
    data: Vec<u8>,
}

/// The CAN frames of a recording.mcap, in the order written (`rig-sim replay`'s input): each
/// `/rig/can` message as a candump log line would give it, at can.log's time of it (the epoch
/// the log time carries plus `time_s` in whole µs). A file cut short (a killed run) gives the
/// frames before the cut and what the reader said there. An error names the message (its
/// index in the channel) and what is wrong.
pub fn read_can_frames(bytes: &[u8]) -> Result<(Vec<LogFrame>, Option<String>), String> {
    let mut frames = Vec::new();
    let stream =
        mcap::MessageStream::new_with_options(bytes, mcap::read::Options::IgnoreEndMagic.into())
            .map_err(|e| format!("not a readable MCAP file: {e}"))?;
    for (n, m) in stream.enumerate() {
        let m = match m {
            Ok(m) => m,
            Err(e) => return Ok((frames, Some(format!("cut after {n} messages: {e}")))),
        };
        if m.channel.topic != CAN_TOPIC {
            continue;
        }
        let at = frames.len() + 1;
        let c: CanMessage = serde_json::from_slice(&m.data)
            .map_err(|e| format!("{CAN_TOPIC} message {at}: {e}"))?;
        let direction = match c.direction.as_str() {
            "sent" => Direction::Sent,
            "received" => Direction::Received,
            other => {
                return Err(format!(
                    "{CAN_TOPIC} message {at}: direction {other:?}, not sent or received"
                ));
            }
        };
        let frame = RawFrame::checked(c.id, c.extended, c.fd, &c.data)
            .map_err(|e| format!("{CAN_TOPIC} message {at}: {e}"))?;
        if usize::from(c.len) != c.data.len() {
            return Err(format!(
                "{CAN_TOPIC} message {at}: len {} but {} data bytes",
                c.len,
                c.data.len()
            ));
        }
        let sim_ns = (c.time_s * 1e9).round() as u64;
        let epoch_us = m.log_time.saturating_sub(sim_ns) / 1000;
        frames.push(LogFrame {
            time_us: epoch_us + (c.time_s * 1e6).round() as u64,
            frame,
            direction: Some(direction),
        });
    }
    Ok((frames, None))
}
