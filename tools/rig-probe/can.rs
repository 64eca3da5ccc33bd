//! `rig-probe can`: frames from SocketCAN, decoded with the signals of the DBC file.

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
    let stop = super::stop_flag()?;
    let socket = CanFdSocket::open(&a.iface)
        .map_err(|e| anyhow::anyhow!("{}", rig_sim::can::io::explain_open_error(&a.iface, &e)))?;
    socket.set_read_timeout(Duration::from_millis(100))?;
    let mut out = super::csv_out(&a.csv)?;
    if let Some(o) = out.as_mut() {
        writeln!(o, "time_s,id,frame,signal,value")?;
    }
    let start = Instant::now();
    let mut last_frame = Instant::now();
    let (mut received, mut unknown) = (0_u64, 0_u64);
    let mut per_frame: HashMap<String, u64> = HashMap::new();
    while !stop.load(Ordering::Relaxed) && a.count.is_none_or(|n| received < n) {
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
        received += 1;
        let (id, extended, data) = match &frame {
            CanAnyFrame::Normal(f) => (f.raw_id(), f.is_extended(), f.data()),
            CanAnyFrame::Fd(f) => (f.raw_id(), f.is_extended(), f.data()),
            _ => {
                unknown += 1;
                continue;
            }
        };
        let key = if extended { id | dbc::EXTENDED_KEY } else { id };
        let Some(layout) = frames.get(&key) else {
            unknown += 1;
            continue;
        };
        *per_frame.entry(layout.name.clone()).or_default() += 1;
        if let Some(o) = out.as_mut() {
            let t = start.elapsed().as_secs_f64();
            let id = if extended {
                format!("0x{id:08X}")
            } else {
                format!("0x{id:03X}")
            };
            for (signal, value) in layout.values(data) {
                writeln!(o, "{t:.6},{id},{},{signal},{value}", layout.name)?;
            }
        }
    }
    if let Some(o) = out.as_mut() {
        o.flush()?;
    }
    let mut counts: Vec<_> = per_frame.into_iter().collect();
    counts.sort();
    eprintln!(
        "rig-probe: {received} frames on {} ({unknown} not in the DBC): {counts:?}",
        a.iface
    );
    Ok(0)
}
