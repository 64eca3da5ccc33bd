#!/usr/bin/env python3
"""Checks tests/socketcan/reaction.sh's run: each latency the rig measured (report
`can.reactions`, `latencies_ms`) against candump's (kernel timestamps: from the RIG_EVENT frame
that says the clamp closed to the next DRIVE_CMD frame): never shorter than candump's by more
than 0.2 ms, and longer by at most the time from the stimulus to its frame's write, which both
fall in one tick's compute time, so at most the run's longest (plus 0.2 ms: the kernel
timestamps are brought onto the loop's clock by an offset). Most come within 1 ms (counted,
not asserted: the emulated VM can stall the loop between the stimulus and its frame by
several ms, a loaded one on two of six in one CI run; a real kernel's SCHED_FIFO loop is not
stalled so); candump's never earlier than the DUT's planned delay (20 ms,
60 ms in turn; Python in the emulated VM sleeps late by up to tens of ms); the budget named as
failed is reaction.brake.p99 alone."""
import json
import sys

sys.path.insert(0, "tests/socketcan")
from timing_lib import Checks, candump_frames  # noqa: E402

out = sys.argv[1]
check = Checks("reaction_check")
frames, check.capture_lost = candump_frames(f"{out}/candump.log")
latencies, clamp, since = [], None, None
for t, ident, data in frames:
    if ident == 0x303:
        closed = bool(data[0] & 1)
        if closed and clamp is False:
            since = t
        clamp = closed
    elif ident == 0x310 and since is not None and int.from_bytes(data[2:4], "little") < 2500:
        latencies.append(1e3 * (t - since))
        since = None

answers = json.load(open(f"{out}/answers.json"))
report = json.load(open(f"{out}/report.json"))
r = next(x for x in report["can"]["reactions"] if x["name"] == "brake")
got = r["latencies_ms"]
check(r["triggers"] == len(answers) == r["answered"] and r["unanswered"] == 0,
      f"{r['triggers']} stimuli, {r['answered']} answered, {r['unanswered']} unanswered; the DUT answered {len(answers)}")
check.by_capture(len(got) == len(latencies), f"{len(got)} latencies, candump {len(latencies)}")
close = 0
compute_max_ms = report["compute"]["max_us"] / 1e3
for i, (g, c, a) in enumerate(zip(got, latencies, answers)):
    print(f"     answer {i + 1}: rig {g:.3f} ms, candump {c:.3f} ms, planned {a['planned_ms']:.0f} ms")
    close += abs(g - c) < 1.0
    check.by_capture(g > c - 0.2, f"answer {i + 1}: the rig's latency is not shorter than candump's")
    check.by_capture(g <= c + compute_max_ms + 0.2,
          f"answer {i + 1}: the rig's latency is longer than candump's by {g - c:.3f} ms, at most "
          f"a tick's compute time (the run's longest {compute_max_ms:.3f} ms)")
    check.by_capture(a["planned_ms"] - 0.2 <= c,
          f"answer {i + 1}: candump's {c:.3f} ms is not earlier than the planned {a['planned_ms']:.0f} ms")
print(f"     {close} of {len(got)} within 1 ms of candump's")
err = open(f"{out}/daemon.err").read()
failed = [line for line in err.splitlines() if "budget failed" in line]
check(len(failed) == 1 and "reaction.brake.p99" in failed[0],
      f"only reaction.brake.p99 fails: {failed}")
# `ctl status` before the end and the monitor's copy of the daemon's last device timing.
status = open(f"{out}/status.txt").read()
line = next((x for x in status.splitlines() if x.startswith("reaction brake:")), "")
n = len(answers)
check(line.startswith(f"reaction brake: {n} triggers, {n} answered (longest "
                      f"{r['latency']['max_us'] / 1e3:.3f} ms), 0 unanswered"),
      f"ctl status: {line!r}")
rx = json.load(open(f"{out}/rx_monitor.json"))
m = next(x for x in rx["reactions"] if x["name"] == "brake")
same = {k: (m[k], r[k]) for k in ("triggers", "answered", "unanswered", "within_ms", "latency")
        if m[k] != r[k]}
check(not same and not m["waiting"] and rx["values_dropped"] == 0,
      f"the monitor's /api/rx equals the report's reaction ({same or 'all'})")
check.done()
