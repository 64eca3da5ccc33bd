//! `rig-probe can`: frames from SocketCAN, decoded with the signals of the DBC file.

use can_dbc::{ByteOrder, Dbc, ValueType};
use rig_sim::can::bits::{get, get_signed};
use socketcan::{CanSocket, EmbeddedFrame, Frame, Socket};
use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};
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

/// One signal's layout, from the DBC.
pub struct SignalLayout {
    pub name: String,
    pub start: u32,
    pub bits: u32,
    pub signed: bool,
    pub factor: f64,
    pub offset: f64,
}

impl SignalLayout {
    pub fn decode(&self, word: u64) -> f64 {
        let raw = if self.signed {
            get_signed(word, self.start, self.bits) as f64
        } else {
            get(word, self.start, self.bits) as f64
        };
        raw * self.factor + self.offset
    }
}

/// Frame ID -> (frame name, signals), for the Intel-order signals rig.dbc uses.
pub fn load_dbc(path: &Path) -> anyhow::Result<HashMap<u32, (String, Vec<SignalLayout>)>> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| anyhow::anyhow!("cannot read DBC file {}: {e}", path.display()))?;
    let dbc = Dbc::try_from(text.as_str())
        .map_err(|e| anyhow::anyhow!("invalid DBC file {}: {e:?}", path.display()))?;
    let mut frames = HashMap::new();
    for m in dbc.messages {
        let mut signals = Vec::new();
        for s in m.signals {
            anyhow::ensure!(
                s.byte_order == ByteOrder::LittleEndian,
                "{}: signal {}.{} is big-endian; rig-probe decodes little-endian signals only",
                path.display(),
                m.name,
                s.name
            );
            signals.push(SignalLayout {
                name: s.name,
                start: s.start_bit as u32,
                bits: s.size as u32,
                signed: s.value_type == ValueType::Signed,
                factor: s.factor,
                offset: s.offset,
            });
        }
        frames.insert(m.id.raw(), (m.name, signals));
    }
    Ok(frames)
}

pub fn run(a: &CanArgs) -> anyhow::Result<u8> {
    let frames = load_dbc(&a.dbc)?;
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
        let mut data = [0u8; 8];
        data[..frame.data().len()].copy_from_slice(frame.data());
        let word = u64::from_le_bytes(data);
        let Some((name, signals)) = frames.get(&frame.raw_id()) else {
            unknown += 1;
            continue;
        };
        *per_frame.entry(name.clone()).or_default() += 1;
        if let Some(o) = out.as_mut() {
            let t = start.elapsed().as_secs_f64();
            for s in signals {
                writeln!(
                    o,
                    "{t:.6},0x{:03X},{name},{},{}",
                    frame.raw_id(),
                    s.name,
                    s.decode(word)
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
