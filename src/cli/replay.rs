//! `rig-sim replay FILE --can IFACE`: sends a recorded session's frames with their recorded
//! spacing (divided by --time-scale), in the recorded order; `--to FILE|-` writes that
//! schedule as a candump log instead.

use super::args::{ReplayArgs, ReplayFrames};
use crate::can::io::explain_open_error;
use crate::record::candump::{self, Direction, LogFrame};
use anyhow::Context;
use socketcan::{CanFdSocket, Socket};
use std::time::{Duration, Instant};

/// Retries of a frame the kernel's queue had no room for, 100 us apart.
const NO_BUFFER_RETRIES: u32 = 1000;

/// The frames to send, and the wall-time offset of each from the first, in ns.
pub fn schedule(frames: &[LogFrame], which: ReplayFrames, time_scale: f64) -> Vec<(u64, LogFrame)> {
    let chosen: Vec<&LogFrame> = frames
        .iter()
        .filter(|f| match which {
            ReplayFrames::All => true,
            ReplayFrames::Sent => f.direction != Some(Direction::Received),
            ReplayFrames::Received => f.direction == Some(Direction::Received),
        })
        .collect();
    let t0 = chosen.first().map_or(0, |f| f.time_us);
    chosen
        .into_iter()
        .map(|f| {
            let offset_ns = if time_scale > 0.0 {
                (f.time_us.saturating_sub(t0) as f64 * 1e3 / time_scale).round() as u64
            } else {
                0
            };
            (offset_ns, *f)
        })
        .collect()
}

/// The frames of a candump log or of a rig-sim MCAP recording (told apart by the MCAP magic);
/// an MDF4 file is refused by name.
pub fn read_frames(path: &std::path::Path) -> anyhow::Result<Vec<LogFrame>> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let name = path.display();
    if bytes.starts_with(mcap::MAGIC) {
        let (frames, cut) = crate::record::mcap::read_can_frames(&bytes)
            .map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
        if let Some(why) = cut {
            eprintln!(
                "rig-sim: warning: {name} is cut short ({why}): replaying the {} frames before the cut",
                frames.len()
            );
        }
        return Ok(frames);
    }
    if bytes.starts_with(b"MDF     ") || bytes.starts_with(b"UnFinMF ") {
        anyhow::bail!(
            "{name} is an MDF4 file: replay reads candump logs and rig-sim's MCAP recordings; \
             replay the same run's can.log or recording.mcap (--record-format csv or mcap)"
        );
    }
    let text = String::from_utf8(bytes)
        .map_err(|_| anyhow::anyhow!("{name}: neither a candump log (text) nor an MCAP file"))?;
    candump::parse_log(&text).map_err(|e| anyhow::anyhow!("{name}: {e}"))
}

pub fn run(args: &ReplayArgs) -> anyhow::Result<()> {
    let frames = read_frames(&args.file)?;
    let plan = schedule(&frames, args.frames, args.time_scale);
    anyhow::ensure!(
        !plan.is_empty(),
        "{}: no {} frames to replay",
        args.file.display(),
        match args.frames {
            ReplayFrames::Sent => "sent",
            ReplayFrames::Received => "received",
            ReplayFrames::All => "",
        }
    );
    let iface = match (&args.can, &args.to) {
        (_, Some(to)) => return write_schedule(&plan, to),
        (Some(iface), None) => iface.as_str(),
        (None, None) => anyhow::bail!("replay needs --can IFACE or --to FILE"),
    };
    let socket =
        CanFdSocket::open(iface).map_err(|e| anyhow::anyhow!(explain_open_error(iface, &e)))?;
    // On one CPU the frames reach the bus's other sockets in the order they are written.
    let _ = crate::os::realtime::keep_on_cpu(crate::os::realtime::current_cpu());
    let started = Instant::now();
    let mut retried = 0_u64;
    for (offset_ns, f) in &plan {
        let due = started + Duration::from_nanos(*offset_ns);
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        }
        let frame = crate::can::io::to_socket_frame(&f.frame)
            .ok_or_else(|| anyhow::anyhow!("frame {} cannot be built", f.frame.id_text()))?;
        let mut tries = 0;
        loop {
            match socket.write_frame(&frame) {
                Ok(()) => break,
                Err(e) if e.raw_os_error() == Some(libc::ENOBUFS) && tries < NO_BUFFER_RETRIES => {
                    tries += 1;
                    retried += 1;
                    std::thread::sleep(Duration::from_micros(100));
                }
                Err(e) => anyhow::bail!("sending on {iface}: {}", explain_open_error(iface, &e)),
            }
        }
    }
    let span_s = plan.last().map_or(0.0, |(o, _)| *o as f64 * 1e-9);
    eprintln!(
        "rig-sim: replayed {} frames on {} in {:.3} s (schedule {:.3} s at time scale {}; {} retries on a full queue)",
        plan.len(),
        iface,
        started.elapsed().as_secs_f64(),
        span_s,
        args.time_scale,
        retried
    );
    Ok(())
}

/// The schedule as candump log lines: the due time from the start, the recorded direction.
fn write_schedule(plan: &[(u64, LogFrame)], to: &std::path::Path) -> anyhow::Result<()> {
    use std::io::Write;
    let mut text = String::new();
    for (offset_ns, f) in plan {
        let dir = f.direction.unwrap_or(Direction::Sent);
        candump::write_line(&mut text, offset_ns / 1000, "replay", dir, &f.frame);
    }
    if to.as_os_str() == "-" {
        let mut out = std::io::stdout().lock();
        out.write_all(text.as_bytes())
            .and_then(|()| out.flush())
            .context("writing the schedule to stdout")?;
    } else {
        std::fs::write(to, text).with_context(|| format!("--to {}", to.display()))?;
    }
    eprintln!(
        "rig-sim: wrote the schedule of {} frames to {} (nothing sent)",
        plan.len(),
        if to.as_os_str() == "-" {
            "stdout".to_string()
        } else {
            to.display().to_string()
        }
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::can::RawFrame;

    fn at(time_us: u64, id: u32, direction: Option<Direction>) -> LogFrame {
        LogFrame {
            time_us,
            frame: RawFrame {
                id,
                ..RawFrame::default()
            },
            direction,
        }
    }

    #[test]
    fn schedule_keeps_order_and_scales_spacing() {
        let log = [
            at(1_000_000, 0x100, Some(Direction::Sent)),
            at(1_000_500, 0x200, Some(Direction::Received)),
            at(1_002_000, 0x101, Some(Direction::Sent)),
            at(1_004_000, 0x102, None),
        ];
        let s = schedule(&log, ReplayFrames::Sent, 2.0);
        let ids: Vec<u32> = s.iter().map(|(_, f)| f.frame.id).collect();
        assert_eq!(ids, [0x100, 0x101, 0x102]);
        assert_eq!(
            s.iter().map(|(o, _)| *o).collect::<Vec<_>>(),
            [0, 1_000_000, 2_000_000]
        );
        let r = schedule(&log, ReplayFrames::Received, 1.0);
        assert_eq!(r.len(), 1);
        assert!(
            schedule(&log, ReplayFrames::All, 0.0)
                .iter()
                .all(|(o, _)| *o == 0)
        );
    }
}
