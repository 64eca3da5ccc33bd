#!/usr/bin/env python3
"""A DAQ script against rig-sim: subscribe to the samples, log them to CSV, run a roller
speed staircase through the control service (a 1 mm kick on each stair), and print the
laser's RMS per stair: the paper's speed sweep, done the way a DAQ would do it.

    rig-sim run --instance daq &
    python3 clients/python/examples/daq.py --instance daq --csv /tmp/daq.csv
"""

import argparse
import csv
import math
import sys

import rigsim

#: The one sample schema (samples.csv's columns, rig-probe's and the monitor's).
FIELDS = rigsim.SAMPLE_FIELDS


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--instance", default="default")
    ap.add_argument("--csv", default="daq.csv", help="where every sample goes")
    ap.add_argument("--stairs", default="2.0,2.5,3.0,3.5,4.0", help="roller speeds, m/s")
    ap.add_argument("--stair-s", type=float, default=2.0, help="seconds on each stair (simulated time)")
    ap.add_argument("--kick-m", type=float, default=0.001, help="lateral kick at the start of each stair, m")
    a = ap.parse_args()
    stairs = [float(v) for v in a.stairs.split(",")]

    with rigsim.Rig(a.instance) as rig, open(a.csv, "w", newline="") as out:
        log = csv.writer(out)
        log.writerow(FIELDS)
        print(f"{'speed m/s':>10} {'samples':>8} {'laser rms mm':>13} {'peak mm':>8}")
        for v in stairs:
            for words in (f"set speed {v}", f"kick {a.kick_m}"):
                answer = rig.ctl(words)
                if not answer.ok:
                    sys.exit(f"daq.py: `{words}` refused: {answer.text}")
            # The stair starts at the tick the kick acted (the answer names it).
            start = int(answer.text.rsplit("(tick ", 1)[1].split(")")[0])
            ticks = None
            ys = []
            for s in rig.samples(timeout=5):
                log.writerow([s[f] for f in FIELDS])
                if s["sequence"] <= start:
                    continue
                ticks = ticks or round(a.stair_s / (s["sim_time_s"] / s["sequence"]))
                # The RMS over the stair's second half: what the kick grew or decayed to.
                if s["sequence"] > start + ticks // 2:
                    ys.append(s["laser_y_m"])
                if s["sequence"] >= start + ticks:
                    break
            if not ys:
                sys.exit("daq.py: the daemon stopped sending samples")
            rms = math.sqrt(sum(y * y for y in ys) / len(ys))
            peak = max(abs(y) for y in ys)
            print(f"{v:10.3f} {len(ys):8d} {rms * 1e3:13.4f} {peak * 1e3:8.4f}", flush=True)
        print(f"samples {rig.received}, gaps {rig.gaps}, csv {a.csv}")
        if rig.gaps:
            sys.exit(f"daq.py: {rig.gaps} samples lost")


if __name__ == "__main__":
    main()
