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

use super::candump::Direction;
use crate::can::RawFrame;
use crate::ipc::StateSample;
use crate::ipc::csv::{COLUMNS, Field, fields};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs::File;
use std::io::BufWriter;

pub const MCAP_FILE: &str = "recording.mcap";
pub const STATE_TOPIC: &str = "/rig/state";
pub const CAN_TOPIC: &str = "/rig/can";

/// What each state field is, with its unit (the schema's descriptions).
const DESCRIPTIONS: [&str; 20] = [
    "1 for the first tick, then +1 per tick",
    "simulated time, s",
    "CLOCK_MONOTONIC when the sample was written, ns (0 in lockstep)",
    "roller encoder count",
    "laser reading in resolution steps",
    "laser reading of y, m",
    "flags: 1 gimbal locked, 2 rotor driven, 4 laser out of range, 8 overrun, 16 encoder index, 32 A, 64 B, 128 plant fault, 256 flange-climb risk",
    "roller speed, m/s",
    "roller setpoint, m/s",
    "roller angle, rad",
    "gimbal angle as its sensor reads it, rad",
    "rotor speed, rad/s",
    "lateral displacement y (true state), m",
    "yaw psi (true state), rad",
    "gimbal angle xi (true state), rad",
    "lateral velocity, m/s",
    "yaw rate, rad/s",
    "gimbal rate, rad/s",
    "overruns so far",
    "encoder count at the last index pulse",
];

pub struct McapRecording {
    /// None once finished.
    writer: Option<mcap::Writer<BufWriter<File>>>,
    state: u16,
    can: u16,
    can_sequence: u32,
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
        Ok(Self {
            writer: Some(writer),
            state,
            can,
            can_sequence: 0,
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
                // Rust's shortest round-trip form, as samples.csv: the exact bits (-0 as
                // -0.0, which a JSON reader keeps a float, sign and all).
                Field::Float(v) if v == 0.0 && v.is_sign_negative() => self.json.push_str("-0.0"),
                Field::Float(v) if v.is_finite() => {
                    let _ = write!(self.json, "{v}");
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
