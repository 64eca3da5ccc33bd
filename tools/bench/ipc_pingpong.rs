//! iceoryx2's own same-machine latency, as its publish-subscribe benchmark measures it: two
//! threads, two ipc services, busy-polling, a sample of rig-sim's `StateSample` size bounced
//! back and forth. Prints the one-way latency (round trip / 2) percentiles.
//!   cargo bench --bench ipc_pingpong [-- ROUND_TRIPS]

use hdrhistogram::Histogram;
use rig_sim::ipc::{self, StateSample};
use rig_sim::os::clock::monotonic_ns;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

fn main() -> anyhow::Result<()> {
    let round_trips: u64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(100_000);
    let instance = format!("pingpong-{}", std::process::id());
    let stop = Arc::new(AtomicBool::new(false));
    let ready = Arc::new(AtomicBool::new(false));

    let (inst, st, rd) = (instance.clone(), stop.clone(), ready.clone());
    let echo = std::thread::spawn(move || -> anyhow::Result<()> {
        let node = ipc::node("pingpong-echo")?;
        let ping = ipc::state_subscriber(&node, &format!("{inst}-ping"), 16)?;
        let pong = ipc::state_service(&node, &format!("{inst}-pong"), 16)?
            .publisher_builder()
            .create()
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        rd.store(true, Ordering::SeqCst);
        while !st.load(Ordering::Relaxed) {
            if let Ok(Some(s)) = ping.receive() {
                let v = *s.payload();
                drop(s);
                pong.send_copy(v).map_err(|e| anyhow::anyhow!("{e:?}"))?;
            } else {
                std::hint::spin_loop();
            }
        }
        Ok(())
    });

    let node = ipc::node("pingpong-main")?;
    let pong = ipc::state_subscriber(&node, &format!("{instance}-pong"), 16)?;
    while !ready.load(Ordering::SeqCst) {
        std::thread::yield_now();
    }
    let ping = ipc::state_service(&node, &format!("{instance}-ping"), 16)?
        .publisher_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("{e:?}"))?;
    let mut one_way = Histogram::<u64>::new_with_bounds(1, 1_000_000_000, 3)?;
    let warm_up = round_trips / 10;
    for n in 0..warm_up + round_trips {
        let started = monotonic_ns();
        let sample = StateSample {
            sequence: n,
            ..Default::default()
        };
        ping.send_copy(sample)
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        loop {
            if let Ok(Some(s)) = pong.receive() {
                if s.payload().sequence == n {
                    break;
                }
            } else {
                std::hint::spin_loop();
            }
        }
        if n >= warm_up {
            one_way.saturating_record((monotonic_ns() - started) / 2);
        }
    }
    stop.store(true, Ordering::SeqCst);
    echo.join().expect("echo thread")?;
    let us = |q: f64| one_way.value_at_quantile(q) as f64 / 1000.0;
    println!(
        "iceoryx2 ping-pong, {} round trips, {} B payload, one-way latency [us]: p50 {:.2}, p90 {:.2}, p99 {:.2}, p99.9 {:.2}, max {:.2}",
        round_trips,
        std::mem::size_of::<StateSample>(),
        us(0.5),
        us(0.9),
        us(0.99),
        us(0.999),
        one_way.max() as f64 / 1000.0
    );
    Ok(())
}
