//! `rig-probe can`: frames from SocketCAN, or from a candump log (`--log`), decoded with the
//! signals of the DBC file.

use rig_sim::can::dbc;
use socketcan::{CanAnyFrame, CanFdSocket, EmbeddedFrame, Frame, Socket};
use std::collections::HashMap;
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

#[derive(clap::Args, Debug)]
pub struct CanArgs {
    #[arg(long, default_value = "vcan0")]
    iface: String,
    /// The DBC file that describes the frames (default: the one of --config).
    #[arg(long)]
    dbc: Option<PathBuf>,
    /// The daemon's config: its `[can] dbc` (or rig-sim's own config/rig.dbc).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Write one row per decoded signal to FILE ("-" = stdout).
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Stop after this many frames.
    #[arg(long, value_name = "N")]
    count: Option<u64>,
    /// Stop when no frame came for this long, s.
    #[arg(long, value_name = "S", default_value = "5")]
    timeout: f64,
    /// Decode the frames of a candump log (`candump -l`, or `--record DIR`'s can.log)
    /// instead of a live interface: no bus needed. Times are the log's, from its first frame.
    #[arg(long, value_name = "FILE", conflicts_with = "iface")]
    log: Option<PathBuf>,
}

/// Decoded frames, written as CSV rows and counted.
struct Decoder<'a> {
    frames: &'a HashMap<u32, dbc::FrameLayout>,
    out: Option<Box<dyn Write>>,
    received: u64,
    unknown: u64,
    per_frame: HashMap<String, u64>,
}

impl Decoder<'_> {
    fn frame(&mut self, t: f64, id: u32, extended: bool, data: &[u8]) -> anyhow::Result<()> {
        self.received += 1;
        let key = if extended { id | dbc::EXTENDED_KEY } else { id };
        let Some(layout) = self.frames.get(&key) else {
            self.unknown += 1;
            return Ok(());
        };
        *self.per_frame.entry(layout.name.clone()).or_default() += 1;
        if let Some(o) = self.out.as_mut() {
            let id = if extended {
                format!("0x{id:08X}")
            } else {
                format!("0x{id:03X}")
            };
            for (signal, value) in layout.values(data) {
                writeln!(o, "{t:.6},{id},{},{signal},{value}", layout.name)?;
            }
        }
        Ok(())
    }

    fn finish(mut self, source: &str) -> anyhow::Result<u8> {
        if let Some(o) = self.out.as_mut() {
            o.flush()?;
        }
        let mut counts: Vec<_> = self.per_frame.into_iter().collect();
        counts.sort();
        eprintln!(
            "rig-probe: {} frames on {source} ({} not in the DBC): {counts:?}",
            self.received, self.unknown
        );
        Ok(0)
    }
}

pub fn run(a: &CanArgs) -> anyhow::Result<u8> {
    let frames = match &a.dbc {
        Some(path) => dbc::load(path)?,
        None => {
            let c = rig_sim::config::RigConfig::load_or_default(a.config.as_deref())?;
            match &c.can.dbc {
                Some(path) => dbc::load(path)?,
                None => dbc::layouts(rig_sim::can::plan::load::RIG_DBC, "config/rig.dbc")?,
            }
        }
    };
    let mut out = super::csv_out(&a.csv)?;
    if let Some(o) = out.as_mut() {
        writeln!(o, "time_s,id,frame,signal,value")?;
    }
    let mut d = Decoder {
        frames: &frames,
        out,
        received: 0,
        unknown: 0,
        per_frame: HashMap::new(),
    };
    if let Some(path) = &a.log {
        let text = std::fs::read_to_string(path)
            .map_err(|e| anyhow::anyhow!("cannot read {}: {e}", path.display()))?;
        let log = rig_sim::record::candump::parse_log(&text)
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let t0 = log.first().map_or(0, |f| f.time_us);
        for f in log.iter().take(a.count.map_or(usize::MAX, |n| n as usize)) {
            let t = f.time_us.saturating_sub(t0) as f64 * 1e-6;
            d.frame(t, f.frame.id, f.frame.extended, f.frame.payload())?;
        }
        return d.finish(&path.display().to_string());
    }
    let stop = super::stop_flag()?;
    let socket = CanFdSocket::open(&a.iface)
        .map_err(|e| anyhow::anyhow!("{}", rig_sim::can::io::explain_open_error(&a.iface, &e)))?;
    socket.set_read_timeout(Duration::from_millis(100))?;
    let start = Instant::now();
    let mut last_frame = Instant::now();
    while !stop.load(Ordering::Relaxed) && a.count.is_none_or(|n| d.received < n) {
        let frame = match socket.read_frame() {
            Ok(f) => f,
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                if last_frame.elapsed().as_secs_f64() > a.timeout {
                    break;
                }
                continue;
            }
            Err(e) => anyhow::bail!("reading {}: {e}", a.iface),
        };
        last_frame = Instant::now();
        let t = start.elapsed().as_secs_f64();
        match &frame {
            CanAnyFrame::Normal(f) => d.frame(t, f.raw_id(), f.is_extended(), f.data())?,
            CanAnyFrame::Fd(f) => d.frame(t, f.raw_id(), f.is_extended(), f.data())?,
            _ => {
                d.received += 1;
                d.unknown += 1;
            }
        }
    }
    d.finish(&a.iface)
}
