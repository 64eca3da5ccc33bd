#!/usr/bin/env python3
"""Constant-speed stability by numpy: for each setup on the command line, every unstable speed
interval's peak growth rate with its e-folding time and its growth over analysis.dwell-s, and
the constant-speed critical speed (the lowest speed whose growth rate reaches
ln(analysis.hunting-amplification) / analysis.dwell-s). The state matrices are those of
tools/crosscheck_map.py (docs/model.md's SI equations from the table in config/rig.toml, no
code shared with rig-sim), numpy.linalg.eigvals, the scan of `[analysis]`, bisection to
1e-12 m/s, and each interval's peak on 4000 points refined by golden-section search.

    python3 tools/crosscheck_constant_speed.py [--config FILE] passive:7 passive:7.25 driven:300

A setup is `passive:N` (gimbal free, Omega = N v / r0) or `driven:OMEGA` (gimbal free, Omega
fixed in rad/s). Prints a JSON list, one object per setup.
"""
import json
import math
import sys
import tomllib

import numpy as np

sys.path.insert(0, "tools")
from crosscheck_map import matrices  # noqa: E402

config_path = "config/rig.toml"
if sys.argv[1:2] == ["--config"]:
    config_path = sys.argv[2]
    del sys.argv[1:3]
with open(config_path, "rb") as f:
    cfg = tomllib.load(f)
r0 = cfg["wheelset"]["rolling-radius-m"]
v_reg = cfg["model"]["creep-regularisation-speed-m-s"]
an = cfg["analysis"]
dwell_s = an.get("dwell-s", 60.0)
held = math.log(an["hunting-amplification"]) / dwell_s   # growth threshold [1/s]


def growth(v, kind, value):
    """Largest real part at each speed of v [1/s]."""
    v = np.atleast_1d(np.asarray(v, dtype=float))
    a = matrices(cfg, v, np.array([1.0]))   # gyroscopic entries for Omega = 1 rad/s ...
    omega = value * v / r0 if kind == "passive" else np.full_like(v, value)
    a[:, 4, 5] *= omega                      # ... scaled: H = J''y Omega is linear in Omega
    a[:, 5, 4] *= omega
    return np.linalg.eigvals(a).real.max(axis=1)


def bisect(lo, hi, f):
    """The sign change of f between lo and hi to 1e-12 m/s (f(lo) < 0 <= f(hi) or reverse)."""
    lo_sign = f(lo) >= 0
    while hi - lo > 1e-12:
        mid = 0.5 * (lo + hi)
        if (f(mid) >= 0) == lo_sign:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def peak(a, b, g):
    """The largest growth in [a, b]: 4000 points, then golden-section search around the best."""
    v = np.linspace(a, b, 4000)
    gv = g(v)
    k = int(np.argmax(gv))
    lo, hi = v[max(k - 1, 0)], v[min(k + 1, v.size - 1)]
    r = (math.sqrt(5) - 1) / 2
    for _ in range(80):
        m1, m2 = hi - r * (hi - lo), lo + r * (hi - lo)
        if g(m1)[0] < g(m2)[0]:
            lo = m1
        else:
            hi = m2
    best = 0.5 * (lo + hi)
    return max(float(g(best)[0]), float(gv[k])), best


def study(setup):
    kind, value = setup.split(":")
    value = float(value)
    g = lambda v: growth(v, kind, value)  # noqa: E731
    speeds = np.linspace(an["search-min-speed-m-s"], an["search-max-speed-m-s"], an["search-points"])
    speeds = speeds[speeds >= v_reg]
    gs = g(speeds)
    unstable = gs >= 0
    edges, start = [], speeds[0] if unstable[0] else None
    for i in range(1, speeds.size):
        if unstable[i] != unstable[i - 1]:
            e = bisect(speeds[i - 1], speeds[i], lambda x: g(x)[0])
            if start is None:
                start = e
            else:
                edges.append((start, e))
                start = None
    if start is not None:
        edges.append((start, speeds[-1]))
    intervals = []
    for a, b in edges:
        p, at = peak(a, b, g)
        intervals.append({"from_m_s": a, "to_m_s": b, "peak_growth_per_s": p, "peak_at_m_s": at,
                          "e_folding_s": 1 / p, "log_dwell_growth": p * dwell_s})
    above = np.flatnonzero(gs >= held)
    constant = None
    if above.size:
        k = above[0]
        constant = (float(speeds[0]) if k == 0 else
                    bisect(speeds[k - 1], speeds[k], lambda x: g(x)[0] - held))
    return {"setup": setup, "dwell_s": dwell_s, "threshold_per_s": held,
            "intervals": intervals, "constant_speed_m_s": constant}


print(json.dumps([study(s) for s in sys.argv[1:]]))
