#!/usr/bin/env python3
"""Flange climb judged over a window, by numpy, from a samples.csv alone (docs/model.md,
"Flange climb: Y/Q against Nadal's limit"), no code shared with rig-sim:

- each row's flange force Y = k_f max(|y| - delta, 0) (y_m, the true lateral displacement) and
  Y/Q with Q the wheel load, plus Y r0 / (2 d0) with the load transfer on;
- each row's roller travel ds = |roller_speed_m_s| * dt (dt from sim_time_s);
- the windowed Y/Q at row i: the travel-weighted mean over the latest rows k..i, k the largest
  index whose rows k..i travel at least the window (all rows so far before they do), at most
  8192 rows; with no travel, row i's own Y/Q;
- Nadal's limit (tan delta_f - mu) / (1 + mu tan delta_f);
- risk events: rises of the windowed Y/Q over the limit; instantaneous rises likewise of each
  row's Y/Q; the rows flagged (windowed over the limit).

usage: climb_window_oracle.py SAMPLES.csv CONFIG.toml
Prints one JSON object: peak_y_over_q, peak_windowed_y_over_q, events, instantaneous_rises,
nadal_limit, window_m, rows_over (row indices where the windowed Y/Q is over the limit) and
rows_near (those within 1e-9 of the limit, where rounding may decide).
"""
import csv
import json
import math
import sys
import tomllib

import numpy as np

MAX_ROWS = 8192


def main():
    samples, config = sys.argv[1], sys.argv[2]
    with open(config, "rb") as f:
        cfg = tomllib.load(f)
    c, w = cfg["contact"], cfg["wheelset"]
    with open(samples) as f:
        rows = list(csv.DictReader(f))
    y = np.array([float(r["y_m"]) for r in rows])
    v = np.array([float(r["roller_speed_m_s"]) for r in rows])
    t = np.array([float(r["sim_time_s"]) for r in rows])
    dt = float(np.median(np.diff(t)))
    force = c["flange-stiffness-n-m"] * np.maximum(np.abs(y) - c["flange-clearance-m"], 0.0)
    transfer = w["rolling-radius-m"] / w["contact-spacing-m"] if c.get("wheel-load-transfer") else 0.0
    yq = force / (c["wheel-load-n"] + transfer * force)
    ds = np.abs(v) * dt
    window = c.get("climb-window-m", 0.158)
    cum = np.concatenate([[0.0], np.cumsum(ds)])
    cum_w = np.concatenate([[0.0], np.cumsum(yq * ds)])
    windowed = np.empty_like(yq)
    for i in range(yq.size):
        # Rows k..i travel cum[i+1] - cum[k]; the largest k with that >= window.
        k = int(np.searchsorted(cum, cum[i + 1] - window, side="right")) - 1
        k = max(k, 0, i - MAX_ROWS + 1)
        travel = cum[i + 1] - cum[k]
        windowed[i] = (cum_w[i + 1] - cum_w[k]) / travel if travel > 0 else yq[i]
    tan = math.tan(math.radians(c["flange-angle-deg"]))
    mu = c["friction-coefficient"]
    limit = (tan - mu) / (1 + mu * tan)
    over = (windowed > 0) & (windowed > limit)
    over_now = (yq > 0) & (yq > limit)
    rises = lambda x: int(np.sum(x[1:] & ~x[:-1]) + (1 if x.size and x[0] else 0))  # noqa: E731
    print(json.dumps({
        "peak_y_over_q": float(yq.max(initial=0.0)),
        "peak_windowed_y_over_q": float(windowed.max(initial=0.0)),
        "events": rises(over),
        "instantaneous_rises": rises(over_now),
        "nadal_limit": limit,
        "window_m": window,
        "rows_over": np.flatnonzero(over).tolist(),
        "rows_near": np.flatnonzero(np.abs(windowed - limit) < 1e-9).tolist(),
    }))


if __name__ == "__main__":
    main()
