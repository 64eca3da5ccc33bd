//! `rig-probe ipc`: every sample of `rig-sim/<instance>/state`, sequence gaps and latency.

use hdrhistogram::Histogram;
use rig_sim::ipc::{self, csv};
use rig_sim::os::clock::monotonic_ns;
use std::io::Write;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

#[derive(clap::Args, Debug)]
pub struct IpcArgs {
    /// The daemon's instance name.
    #[arg(long, default_value = "default")]
    instance: String,
    /// Write every sample as CSV to FILE ("-" = stdout).
    #[arg(long, value_name = "FILE")]
    csv: Option<std::path::PathBuf>,
    /// Stop after this many samples: received, or lost to a full buffer (counted by their
    /// sequence numbers), so a reader that fell behind stops at the same sample.
    #[arg(long, value_name = "N")]
    count: Option<u64>,
    /// Stop when no sample came for this long, s (counted from the start until the first).
    /// Once samples came, the probe also stops when the daemon's publisher has gone and every
    /// sample is read: a daemon that ended is not waited for.
    #[arg(long, value_name = "S", default_value = "5")]
    timeout: f64,
    /// Samples the subscriber may fall behind before the oldest are lost.
    #[arg(long, value_name = "N", default_value = "4096")]
    buffer: usize,
    /// Busy-poll instead of sleeping 20 us between polls: the lowest latency, one core busy.
    #[arg(long)]
    spin: bool,
    /// Write the latency summary (count, missing, p50_us ... max_us) as JSON to FILE.
    #[arg(long, value_name = "FILE")]
    latency_json: Option<std::path::PathBuf>,
    /// Exit with code 3 when a sequence number is missing or no sample arrived (2 stays the
    /// code of a bad command line).
    #[arg(long)]
    require_contiguous: bool,
}

pub fn run(a: &IpcArgs) -> anyhow::Result<u8> {
    let stop = super::stop_flag()?;
    let node = ipc::node(&format!("rig-probe-{}", std::process::id()))?;
    let service = ipc::state_service(&node, &a.instance, a.buffer)?;
    let sub = ipc::subscriber_of(&service, a.buffer)?;
    let mut out = super::csv_out(&a.csv)?;
    if let Some(o) = out.as_mut() {
        writeln!(o, "{}", csv::header())?;
    }
    eprintln!(
        "rig-probe: subscribed to {}",
        ipc::service_name(&a.instance, "state")
    );
    let mut latency = Histogram::<u64>::new_with_bounds(1, 60_000_000_000, 3)?;
    let (mut received, mut missing, mut first, mut last) = (0_u64, 0_u64, None, 0_u64);
    let timeout = Duration::from_secs_f64(a.timeout);
    // When the subscriber was last found empty after receiving (not a clock read per sample:
    // a reader of a lockstep run as fast as possible takes hundreds of thousands a second).
    let (mut last_receipt, mut received_then) = (Instant::now(), 0_u64);
    let mut line = String::with_capacity(512);
    while !stop.load(Ordering::Relaxed) && a.count.is_none_or(|n| received + missing < n) {
        match sub.receive() {
            Ok(Some(sample)) => {
                let now = monotonic_ns();
                let s = *sample.payload();
                drop(sample);
                latency.saturating_record(now.saturating_sub(s.wall_time_ns));
                if first.is_none() {
                    first = Some(s.sequence);
                } else if s.sequence > last + 1 {
                    missing += s.sequence - last - 1;
                }
                last = s.sequence;
                received += 1;
                if let Some(o) = out.as_mut() {
                    line.clear();
                    csv::row(&mut line, &s, true);
                    o.write_all(line.as_bytes())?;
                }
            }
            Ok(None) => {
                if received != received_then {
                    (last_receipt, received_then) = (Instant::now(), received);
                }
                if last_receipt.elapsed() > timeout || received > 0 && publisher_gone(&service) {
                    break;
                }
                if a.spin {
                    std::hint::spin_loop();
                } else {
                    std::thread::sleep(Duration::from_micros(20));
                }
            }
            Err(e) => anyhow::bail!("receiving from the state service: {e:?}"),
        }
    }
    // Gone as a subscriber before the summary: a daemon at its end waits while one is there.
    drop(sub);
    if let Some(o) = out.as_mut() {
        o.flush()?;
    }
    let us = |q: f64| latency.value_at_quantile(q) as f64 / 1000.0;
    eprintln!(
        "rig-probe: received {received} samples (sequence {}..{last}), missing {missing}",
        first.unwrap_or(0)
    );
    if received > 0 {
        if let Some(path) = &a.latency_json {
            let summary = serde_json::json!({
                "count": received,
                "missing": missing,
                "p50_us": us(0.5),
                "p90_us": us(0.9),
                "p99_us": us(0.99),
                "p999_us": us(0.999),
                "max_us": latency.max() as f64 / 1000.0,
            });
            std::fs::write(path, summary.to_string() + "\n")?;
        }
        eprintln!(
            "rig-probe: latency sample->receipt [us]: p50 {:.1}, p90 {:.1}, p99 {:.1}, max {:.1}",
            us(0.5),
            us(0.9),
            us(0.99),
            latency.max() as f64 / 1000.0
        );
    }
    Ok(if a.require_contiguous && (missing > 0 || received == 0) {
        super::EXIT_GAP
    } else {
        0
    })
}

/// The state service has no publisher left (the daemon ended, its samples delivered: it
/// lingers for its subscribers before it goes).
fn publisher_gone(service: &ipc::StateService) -> bool {
    use iceoryx2::service::port_factory::PortFactory as _;
    service.dynamic_config().number_of_publishers() == 0
}
