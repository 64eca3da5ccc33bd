//! `rig-probe can`: frames from SocketCAN, decoded with the signals of the DBC file.

use rig_sim::can::dbc;
use socketcan::{CanSocket, EmbeddedFrame, Frame, Socket};
use std::collections::HashMap;
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

#[derive(clap::Args, Debug)]
pub struct CanArgs {
    #[arg(long, default_value = "vcan0")]
    iface: String,
    /// The DBC file that describes the frames.
    #[arg(long, default_value = "config/rig.dbc")]
    dbc: PathBuf,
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
    let frames = dbc::load(&a.dbc)?;
    let stop = super::stop_flag()?;
    let socket = CanSocket::open(&a.iface)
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
        let Some(layout) = frames.get(&frame.raw_id()) else {
            unknown += 1;
            continue;
        };
        *per_frame.entry(layout.name.clone()).or_default() += 1;
        if let Some(o) = out.as_mut() {
            let t = start.elapsed().as_secs_f64();
            for (signal, value) in layout.values(frame.data()) {
                writeln!(
                    o,
                    "{t:.6},0x{:03X},{},{signal},{value}",
                    frame.raw_id(),
                    layout.name
                )?;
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
