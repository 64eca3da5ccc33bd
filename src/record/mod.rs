//! `--record DIR`: every CAN frame the daemon sends and receives, as a candump log
//! (`DIR/can.log`), and every state sample, as CSV (`DIR/samples.csv`). The real-time loop
//! hands records to a lock-free queue; this module's thread formats and writes them, and
//! checks the sample sequence numbers as it goes. In lockstep the loop waits for room, so
//! nothing is ever lost; on the wall clock a full queue loses the record and counts it (the
//! report says so, and the gap shows in the sequence check).
//!
//! Timestamps are simulated time: a frame carries the time of the tick that sent or took
//! it, from 0 in lockstep (so two runs record byte for byte the same) and from the Unix time
//! of the first tick on the wall clock.

pub mod candump;
pub mod mcap;

use crate::can::RawFrame;
use crate::ipc::{StateSample, csv};
use crate::worker::Worker;
use anyhow::Context;
use candump::Direction;
use crossbeam::queue::ArrayQueue;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};

pub const CAN_LOG: &str = "can.log";
/// Written instead of can.log when the run has no bus: says so, and why.
pub const CAN_OFF: &str = "CAN-OFF.txt";
pub const SAMPLES_CSV: &str = "samples.csv";

/// What `--record-format` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// can.log (candump) and samples.csv: the default.
    Csv,
    /// recording.mcap ([`mcap`]).
    Mcap,
}

impl Format {
    pub fn parse(s: &str) -> Result<Self, String> {
        match s {
            "csv" => Ok(Self::Csv),
            "mcap" => Ok(Self::Mcap),
            "mf4" => {
                Err("mf4: ASAM MDF4 is not written by this build yet; `csv` and `mcap` are".into())
            }
            other => Err(format!("{other:?}: must be csv or mcap")),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::Csv => "csv",
            Self::Mcap => "mcap",
        }
    }
}

#[derive(Clone, Copy, Debug)]
pub enum Record {
    Frame {
        time_s: f64,
        direction: Direction,
        frame: RawFrame,
    },
    Sample(StateSample),
}

#[derive(Debug, Default)]
pub struct RecordStats {
    pub frames: AtomicU64,
    pub samples: AtomicU64,
    /// The queue was full (wall clock only).
    pub lost: AtomicU64,
    /// Samples whose sequence number did not follow the one before.
    pub sequence_gaps: AtomicU64,
    /// Write errors (the first one is printed).
    pub write_errors: AtomicU64,
    /// The recorder thread's CPU time, ns (at its end).
    pub cpu_ns: AtomicU64,
}

pub struct Recorder {
    queue: Arc<ArrayQueue<Record>>,
    pub stats: Arc<RecordStats>,
    pub dir: PathBuf,
    lossless: bool,
    thread: Worker,
}

/// Records queued between the loop and the writer thread.
const QUEUE_RECORDS: usize = 1 << 16;

impl Recorder {
    /// Creates `dir` and its two files (an error names the path), then starts the writer.
    /// `epoch_us` is added to every frame's simulated time; `interface` names the bus. With
    /// CAN off (`can_off` says why) there is no can.log but a CAN-OFF.txt saying so.
    pub fn start(
        dir: &Path,
        interface: &str,
        epoch_us: u64,
        lossless: bool,
        can_off: Option<&str>,
        formats: &[Format],
    ) -> anyhow::Result<Self> {
        let csv_wanted = formats.contains(&Format::Csv);
        std::fs::create_dir_all(dir)
            .with_context(|| format!("--record {}: cannot create the directory", dir.display()))?;
        let create = |name: &str| {
            let p = dir.join(name);
            File::create(&p)
                .map(BufWriter::new)
                .with_context(|| format!("--record: cannot create {}", p.display()))
        };
        let mcap_wanted = formats.contains(&Format::Mcap);
        // An --overwrite: the files of formats not written now would be an older run's.
        let stale: &[&str] = match (csv_wanted, mcap_wanted) {
            (true, true) => &[],
            (true, false) => &[mcap::MCAP_FILE],
            (false, _) => &[CAN_LOG, SAMPLES_CSV],
        };
        for name in stale {
            let _ = std::fs::remove_file(dir.join(name));
        }
        // CAN off: a note saying so and why, whatever the formats.
        match can_off {
            None => {
                let _ = std::fs::remove_file(dir.join(CAN_OFF));
            }
            Some(why) => {
                let p = dir.join(CAN_OFF);
                std::fs::write(
                    &p,
                    format!("CAN was off in this run ({why}): no frames were recorded, so there is no {CAN_LOG}.\n"),
                )
                .with_context(|| format!("--record: cannot create {}", p.display()))?;
                let _ = std::fs::remove_file(dir.join(CAN_LOG));
            }
        }
        let mut writer = Writer {
            can: (csv_wanted && can_off.is_none())
                .then(|| create(CAN_LOG))
                .transpose()?,
            csv: csv_wanted.then(|| create(SAMPLES_CSV)).transpose()?,
            mcap: match mcap_wanted {
                true => {
                    let p = dir.join(mcap::MCAP_FILE);
                    let file = File::create(&p)
                        .with_context(|| format!("--record: cannot create {}", p.display()))?;
                    Some(
                        mcap::McapRecording::create(file, interface, epoch_us, !lossless)
                            .with_context(|| format!("--record: cannot start {}", p.display()))?,
                    )
                }
                false => None,
            },
            interface: interface.to_string(),
            epoch_us,
            line: String::with_capacity(256),
            last_sequence: None,
            // The queue is lossless in a virtual-clock run, where the loop waits for it.
            wall_time: !lossless,
        };
        if let Some(c) = writer.csv.as_mut() {
            writeln!(c, "{}", csv::header()).context("--record: cannot write samples.csv")?;
        }
        let queue = Arc::new(ArrayQueue::new(QUEUE_RECORDS));
        let stats = Arc::new(RecordStats::default());
        let (q, st) = (queue.clone(), stats.clone());
        let thread = Worker::spawn("rig-sim-record", move |stop| {
            while !stop.load(Relaxed) {
                writer.drain(&q, &st);
                std::thread::park_timeout(std::time::Duration::from_millis(5));
            }
            writer.drain(&q, &st);
            writer.flush(&st);
            st.cpu_ns.store(thread_cpu_ns(), Relaxed);
        })?;
        Ok(Self {
            queue,
            stats,
            dir: dir.to_path_buf(),
            lossless,
            thread,
        })
    }

    /// Wait-free on the wall clock; in lockstep waits for room.
    #[inline]
    pub fn push(&self, r: Record) {
        if self.lossless {
            self.thread.push_waiting(&self.queue, r);
        } else if self.queue.push(r).is_err() {
            self.stats.lost.fetch_add(1, Relaxed);
        }
    }

    #[inline]
    pub fn wake(&self) {
        self.thread.wake();
    }
}

struct Writer {
    /// None when CAN is off (no frames can come).
    can: Option<BufWriter<File>>,
    /// None unless `--record-format` has csv.
    csv: Option<BufWriter<File>>,
    mcap: Option<mcap::McapRecording>,
    interface: String,
    epoch_us: u64,
    line: String,
    last_sequence: Option<u64>,
    /// Write each sample's wall time (a wall-clock run; 0 in a lockstep one, which repeats
    /// byte for byte).
    wall_time: bool,
}

impl Writer {
    fn drain(&mut self, q: &ArrayQueue<Record>, st: &RecordStats) {
        while let Some(r) = q.pop() {
            self.line.clear();
            let result = match r {
                Record::Frame {
                    time_s,
                    direction,
                    frame,
                } => {
                    st.frames.fetch_add(1, Relaxed);
                    let mcap = match self.mcap.as_mut() {
                        Some(m) => m.frame(time_s, direction, &frame).map_err(io::Error::other),
                        None => Ok(()),
                    };
                    let t_us = self.epoch_us + (time_s * 1e6).round() as u64;
                    mcap.and(match self.can.as_mut() {
                        Some(can) => {
                            candump::write_line(
                                &mut self.line,
                                t_us,
                                &self.interface,
                                direction,
                                &frame,
                            );
                            can.write_all(self.line.as_bytes())
                        }
                        None => Ok(()),
                    })
                }
                Record::Sample(s) => {
                    if self.last_sequence.is_some_and(|l| s.sequence != l + 1) {
                        st.sequence_gaps.fetch_add(1, Relaxed);
                    }
                    self.last_sequence = Some(s.sequence);
                    st.samples.fetch_add(1, Relaxed);
                    let mcap = match self.mcap.as_mut() {
                        Some(m) => m.sample(&s).map_err(io::Error::other),
                        None => Ok(()),
                    };
                    mcap.and(match self.csv.as_mut() {
                        Some(c) => {
                            csv::row(&mut self.line, &s, self.wall_time);
                            c.write_all(self.line.as_bytes())
                        }
                        None => Ok(()),
                    })
                }
            };
            if let Err(e) = result
                && st.write_errors.fetch_add(1, Relaxed) == 0
            {
                eprintln!("rig-sim: error: --record: cannot write: {e}");
            }
        }
    }

    fn flush(&mut self, st: &RecordStats) {
        let can = self.can.as_mut().map_or(Ok(()), |c| c.flush());
        let csv = self.csv.as_mut().map_or(Ok(()), |c| c.flush());
        let mcap = self
            .mcap
            .as_mut()
            .map_or(Ok(()), |m| m.finish().map_err(io::Error::other));
        for r in [can, csv, mcap] {
            if let Err(e) = r
                && st.write_errors.fetch_add(1, Relaxed) == 0
            {
                eprintln!("rig-sim: error: --record: cannot write: {e}");
            }
        }
    }
}

/// This thread's CPU time so far, ns.
fn thread_cpu_ns() -> u64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid timespec to write; CLOCK_THREAD_CPUTIME_ID exists on Linux.
    if unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) } != 0 {
        return 0;
    }
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}
