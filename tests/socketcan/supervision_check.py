#!/usr/bin/env python3
"""Checks tests/socketcan/supervision.sh's run against independent sources:
- candump's log (kernel receive timestamps, -L): the DRIVE_CMD frames are classified by an
  E2E Profile 1 receiver written here from the specification (CRC by tools/e2e_oracle.py,
  counter steps mod 15, e2e-max-delta 2), which must agree with what the DUT says it sent;
  the intervals between valid frames give the percentiles the report's histogram must show
  within 0.5 ms, and the deadline misses (later than 22 ms);
- exactly one timeout, at 60 ms (3 cycles) after the last valid frame before the gap (within
  5 ms), recovered at the first valid frame after it, and one more 60 ms after its last frame;
- samples.csv: the setpoint ramps down at the drive's acceleration limit (1 m/s^2) from the
  timeout's tick to the recovery, then is 3.0 m/s again;
- every E2E frame the daemon sent (Profiles 1, 5 and 2) passes the oracle's check with its
  counter moving on by one;
- the report's E2E statuses equal the receiver's counts; the budget named as failed is the
  timeouts one alone;
- the device's timing on iceoryx2 (rig-sim/<instance>/rx), read by the client kit in another
  process and by `rig-sim monitor`, equals the report at the end: the stats thread's own
  histograms, fed value by value from the loop, give the same percentiles as the supervisor's.
"""
import csv
import json
import sys

import numpy as np

sys.path.insert(0, "tools")
import e2e_oracle  # noqa: E402

sys.path.insert(0, "tests/socketcan")
from timing_lib import Checks, candump_frames  # noqa: E402

out = sys.argv[1]
check = Checks("supervision_check")
frames, check.capture_lost = candump_frames(f"{out}/candump.log")
# The receiver, from the specification.
P01 = {"data_id": 0x0456, "mode": "alt"}


def receive(drive_cmd):
    """The E2E status of each frame as a receiver reading them in this order, and the kernel
    timestamps of the valid ones."""
    last, kinds, valid_t = None, [], []
    for t, data in drive_cmd:
        if not e2e_oracle.check("p01", P01, data):
            kinds.append("error")
            continue
        c = data[1] & 0x0F
        delta = None if last is None else (c - last) % 15
        if delta == 0:
            kinds.append("repeated")
            continue
        last = c
        if delta is not None and delta > 2:
            kinds.append("wrong_sequence")
            continue
        kinds.append("ok")
        valid_t.append(t)
    return kinds, valid_t


# As delivered: the order the rig's socket read them in too. The kernel stamps each frame as
# it is sent, and a loaded guest can still deliver two of them the other way round (the
# sender moved between CPUs, whose receive backlogs run apart): the DUT's plan is judged on
# the frames in their send order, the rig on the order it was given.
drive_cmd = [(t, data) for t, ident, data in frames if ident == 0x310]
kinds, valid_t = receive(drive_cmd)
in_send_order = sorted(drive_cmd, key=lambda f: f[0])
swapped = sum(a != b for a, b in zip(drive_cmd, in_send_order))
sent = json.load(open(f"{out}/sent.json"))
check.by_capture(receive(in_send_order)[0] == sent,
                 f"the receiver's statuses equal what the DUT sent ({len(sent)} frames; in their send "
                 f"order, {swapped} delivered out of it)")

report = json.load(open(f"{out}/report.json"))
msg = next(m for m in report["can"]["messages"] if m["name"] == "DRIVE_CMD")
e2e = msg["e2e"]
want = {k: kinds.count(k) for k in ("ok", "repeated", "wrong_sequence", "error")}
check.by_capture(all(e2e[k] == want[k] for k in want), f"E2E statuses {e2e} equal the receiver's {want}")
check.by_capture(want["ok"] > 150 and min(want.values()) == 1, f"each bad kind once: {want}")

sup = next(s for s in report["can"]["supervision"] if s["message"] == "DRIVE_CMD")
dt_ms = np.diff(np.array(valid_t)) * 1e3
period = sup["period"]
check.by_capture(period["count"] == len(dt_ms), f"{period['count']} intervals, candump {len(dt_ms)}")
# Within the 0.5 ms and the histogram's resolution (3 significant digits: 0.1 % of the
# value). The rig and candump take the same kernel receive timestamps; most runs agree within
# 0.06 ms, but one run's p90 lay 0.17 ms off candump's (a neighbouring order statistic), so the
# tighter 0.1 ms tried for a while was not safe.
def near(got, ref):
    return abs(got - ref) <= 0.5 + 0.002 * ref


for name, q in [("p50_us", 50), ("p90_us", 90), ("p99_us", 99)]:
    ref = np.percentile(dt_ms, q, method="inverted_cdf")
    got = period[name] / 1e3
    check.by_capture(near(got, ref), f"period {name[:-3]} {got:.3f} ms, candump {ref:.3f} ms")
check.by_capture(near(period["max_us"] / 1e3, dt_ms.max()),
      f"period max {period['max_us'] / 1e3:.3f} ms, candump {dt_ms.max():.3f} ms (the gap)")
misses = int(np.sum(dt_ms > 22.0))
# An interval near 22 ms can fall on either side: the rig and candump read the same kernel
# timestamps, but the rig brings them onto CLOCK_MONOTONIC by an offset it samples each
# millisecond, and the emulated VM can preempt it between the two clock reads (a run's p90
# once lay 0.17 ms off candump's; a CI run counted 54 misses against candump's 55 with no
# interval within 2 us of the edge). Intervals within 0.25 ms of it may go either way.
near_edge = int(np.sum(np.abs(dt_ms - 22.0) < 0.25))
check.by_capture(abs(sup["misses"] - misses) <= near_edge,
      f"{sup['misses']} deadline misses, candump {misses} (>22 ms; {near_edge} at the edge)")

# One timeout in the 5-cycle gap and its recovery; one more at the DUT's end (it stops sending
# for good); and one for each other interval between valid frames (candump's) that the DUT,
# stalled by a loaded VM, stretched past the timeout. An interval longer than 60 ms (by the
# kernel timestamps both read; 0.5 ms for the rig's offset onto its clock) is a timeout however
# late the loop: the frame that ends it is one if no poll saw it first. A shorter one is one
# only if its frame reached the loop more than the 2 ms grace late: one within a tick and a
# half of 60 ms may go either way.
tick_ms = 1e3 / report["rate_hz"]
late_max_ms = report["wakeup_latency"]["max_us"] / 1e3
sure = int(np.sum(dt_ms > 60.5))
maybe = int(np.sum(dt_ms > 58.5)) - sure
check.by_capture(sure >= 1 and sure + 1 <= sup["timeouts"] <= sure + maybe + 1
      and sup["recoveries"] == sup["timeouts"] - 1 and sup["timed_out"],
      f"a timeout and its recovery for each of candump's {sure} intervals past 60 ms (the gap "
      f"among them; {maybe} at the edge), then the DUT's end: {sup['timeouts']} timeouts, "
      f"{sup['recoveries']} recoveries")

# The rig's receive times of DRIVE_CMD (its recording, rec/can.log: simulated time at tick
# resolution), the k-th being candump's k-th.
rig_rx = [float(line.split()[0].strip("()")) for line in open(f"{out}/rec/can.log")
          if line.rstrip().endswith(" R") and line.split()[2].split("#")[0] == "310"]
check.by_capture(len(rig_rx) == len(kinds), f"the rig recorded {len(rig_rx)} DRIVE_CMD frames, candump {len(kinds)}")
rig_valid = [r for r, k in zip(rig_rx, kinds) if k == "ok"]

gap = int(np.argmax(dt_ms))
before, after = valid_t[gap], valid_t[gap + 1]
# The gap's timeout: the first after its last valid frame on the rig's clock.
j = next(i for i, at in enumerate(sup["timeouts_at_s"]) if at > rig_valid[gap])
t_out, t_back = sup["timeouts_at_s"][j], sup["recovered_at_s"][j]
# The report's times are simulated time at tick resolution (the recording's clock): the timeout
# comes 60 ms after the last valid frame, late by the grace, a tick and a wake-up at most (5 ms
# allowed, more by the run's latest wake-up), within a tick and a half of early (less by it:
# each stamp lags its wake-up by that wake-up's lateness, see below).
late_ms = 1e3 * ((after - before) - 0.060 - (t_back - t_out))
check.by_capture(-1.5 - late_max_ms <= late_ms <= 5.0 + late_max_ms,
      f"the timeout {late_ms:.2f} ms after 60 ms without a valid frame (candump: gap "
      f"{1e3 * (after - before):.2f} ms; recovered {1e3 * (t_back - t_out):.2f} ms later)")

# The last timeout against the last valid frame, both on the rig's simulated clock (its
# recording's receive times). The loop stamps both with the tick it has reached when it wakes, so
# each stamp lags its wake-up by that wake-up's lateness (the catch-up steps run after it), and
# the stamps lose the periods the loop skips in between. The supervisor decides the timeout on
# the loop's clock at the first wake-up more than 60 ms and the CAN thread's 2 ms grace after
# the frame's kernel timestamp. So the span is at most those 62 ms, a tick, and the lateness
# of the wake-up that took the frame (at most the run's largest: a CI run measured 65.00 ms
# with a 2 ms late wake-up there); and it is early by the skipped periods at most (a loaded VM
# skipped 505 in one CI run, and that run measured 53 ms), so the lower bound holds only for a
# run that skipped none. (Against candump's timestamps the span crosses clocks over seconds:
# that run measured 46.73 ms.)
end_ms = 1e3 * (sup["timeouts_at_s"][sup["timeouts"] - 1] - rig_valid[-1])
skipped = report["skipped_periods"]
low = 58.5 if skipped == 0 else max(0.0, 58.5 - skipped * tick_ms)
high = 62.0 + tick_ms + late_max_ms + 0.01
check(low <= end_ms <= high,
      f"the last timeout {end_ms:.2f} ms after the last valid frame on the rig's clock "
      f"({low:.1f}..{high:.2f} ms: {skipped} skipped periods, the latest wake-up "
      f"{late_max_ms:.2f} ms late)")

rows = list(csv.DictReader(open(f"{out}/rec/samples.csv")))
t = np.array([float(r["sim_time_s"]) for r in rows])
sp = np.array([float(r["roller_setpoint_m_s"]) for r in rows])
# The first tick at 3.0 m/s after the gap's last valid frame (the DUT's command acting), then
# the first below it: the stop ramp from the gap's timeout.
at_3 = int(np.argmax((t >= rig_valid[gap]) & (np.abs(sp - 3.0) < 1e-9)))
k_out = at_3 + int(np.argmax(sp[at_3:] < 3.0 - 1e-9))
k_back = int(np.searchsorted(t, t_back - 1e-9))
if t_back <= t_out:
    # The loop was stalled through the whole gap (the frame that ended it found the timeout,
    # over at once): the rig had no time to react, and there is no ramp to check.
    print(f"skip the stop ramp: the loop was stalled through the gap (its timeout at {t_out:.4f} s "
          f"found by the frame that ended it; the latest wake-up {late_max_ms:.2f} ms late)")
else:
    check(abs(t[k_out] - t_out) <= 0.005,
          f"the ramp starts at {t[k_out]:.4f} s, the timeout's time {t_out:.4f} s")
    check(abs(sp[k_out - 1] - 3.0) < 1e-9, f"setpoint 3.0 m/s before the timeout ({sp[k_out - 1]})")
    ramp = sp[k_out:k_back - 1]
    slope = np.diff(ramp) / np.diff(t[k_out:k_back - 1])
    check(len(ramp) > 10 and np.allclose(slope, -1.0, atol=1e-6),
          f"the setpoint ramps at -1 m/s^2 from the timeout ({len(ramp)} ticks, "
          f"{slope.min() if len(slope) else 0:.6f}..{slope.max() if len(slope) else 0:.6f})")
    check(abs(sp[k_back + 2] - 3.0) < 1e-9, f"3.0 m/s again after the recovery ({sp[k_back + 2]})")

for ident, profile, cfg, modulus in [
    (0x300, "p01", {"data_id": 0x0123, "mode": "both"}, 15),
    (0x301, "p05", {"data_id": 0x4321, "offset": 0}, 256),
    (0x302, "p02", {"data_ids": bytes([0x10, 0x21, 0x32, 0x43, 0x54, 0x65, 0x76, 0x87, 0x98,
                                       0xA9, 0xBA, 0xCB, 0xDC, 0xED, 0xFE, 0x0F])}, 16),
]:
    mine = [d for _, i, d in frames if i == ident]
    good = all(e2e_oracle.check(profile, cfg, d) for d in mine)
    counters = [e2e_oracle.counter_of(profile, cfg, d) for d in mine]
    steps = all((b - a) % modulus == 1 for a, b in zip(counters, counters[1:]))
    check.by_capture(len(mine) > 100 and good and steps,
          f"0x{ident:X} {profile}: {len(mine)} frames pass the oracle, counters step by 1")

err = open(f"{out}/daemon.err").read()
failed = sorted(line.split("budget failed: ")[1].split(" =")[0]
                for line in err.splitlines() if "budget failed" in line)
# period.p50=40ms passes unless the DUT itself (not the rig) sent slower than that: a sender
# stalled that much by a loaded VM leaves nothing for this budget to show.
dut_p50_ms = float(np.percentile(dt_ms, 50, method="inverted_cdf"))
want_failed = ["rx.DRIVE_CMD.period.p99", "rx.DRIVE_CMD.timeouts.max"]
if dut_p50_ms > 40.0:
    check.skip("period.p50=40ms passes", f"the DUT itself sent at a median interval of "
               f"{dut_p50_ms:.2f} ms on candump's clock (it stalled), so the budget must fail")
    want_failed = sorted(want_failed + ["rx.DRIVE_CMD.period.p50"])
check(failed == want_failed
      and f"budget failed: rx.DRIVE_CMD.timeouts.max = {sup['timeouts']} > 1" in err,
      f"the timeouts and period.p99 budgets fail, named; period.p50 passes (the DUT's median "
      f"interval {dut_p50_ms:.2f} ms): {failed}")

# The device's timing as the DAQ side and the monitor saw it last (the daemon's final totals).
for who in ("kit", "monitor"):
    rx = json.load(open(f"{out}/rx_{who}.json"))
    m = next(x for x in rx["messages"] if x["message"] == "DRIVE_CMD")
    same = {k: (m[k], sup[k]) for k in ("misses", "timeouts", "timed_out", "timeout_ms",
                                        "cycle_ms", "tolerance_ms") if m[k] != sup[k]}
    check(not same, f"{who}: DRIVE_CMD's counts equal the report's ({same or 'all'})")
    hist = {k: (m["period"][k], period[k]) for k in period if m["period"][k] != period[k]}
    check(not hist and rx["values_dropped"] == 0,
          f"{who}: the period histogram equals the report's ({hist or period['count']} "
          f"intervals; {rx['values_dropped']} dropped)")
    check(m["e2e"] == {k: e2e[k] for k in want}, f"{who}: E2E statuses {m['e2e']}")

# The page, as the user sees it: the row of DRIVE_CMD in the device-timing table.
page = json.load(open(f"{out}/page.json"))
head, rows_ = page["messages"][0], page["messages"][1:]
row = dict(zip(head, next(r for r in rows_ if r[0] == "DRIVE_CMD")))
ms = lambda us: round(us / 1e3, 2)  # noqa: E731
want_row = {"cycle [ms]": "20", "intervals": str(period["count"]), "misses": str(sup["misses"]),
            "timeouts": str(sup["timeouts"]), "state": "TIMED OUT",
            "E2E ok / rep / seq / err": " / ".join(str(e2e[k]) for k in want)}
off = {k: (row[k], v) for k, v in want_row.items() if row[k] != v}
for col, key in (("p50 [ms]", "p50_us"), ("p99 [ms]", "p99_us"), ("max [ms]", "max_us")):
    if abs(float(row[col]) - ms(period[key])) > 0.006:
        off[col] = (row[col], ms(period[key]))
check(not off and not page["errors"],
      f"the page's DRIVE_CMD row equals the report ({off or row}; console errors {page['errors']})")

check.done()
