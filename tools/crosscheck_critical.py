#!/usr/bin/env python3
"""The linear passive critical speed for each gear ratio on the command line, by numpy: the
state matrices of tools/crosscheck_map.py (docs/model.md's SI equations built from the table
in config/rig.toml, no code shared with rig-sim) along the gear line Omega = n v / r0,
numpy.linalg.eigvals, the scan of `[analysis]` (from the creep regularisation speed up) and a
bisection to 1e-12 m/s. Prints a JSON list, null where nothing crosses. Run from the
repository's root:

    python3 tools/crosscheck_critical.py [--config FILE] 5 6 7

With --intervals, prints instead for each ratio every unstable speed interval (from, to, open
at the scan's top, peak growth rate) and the ln of the amplification a ramp at
roller.max-acceleration-m-s2 accumulates across it (scipy-free: numpy's trapezoid on 4000
points between the refined edges), and the hunting boundary: the lowest interval whose
amplification reaches analysis.hunting-amplification (or that is still open at the top).
"""
import json, sys, tomllib
import numpy as np
sys.path.insert(0, "tools")
from crosscheck_map import matrices

config_path = "config/rig.toml"
if sys.argv[1:2] == ["--config"]:
    config_path = sys.argv[2]
    del sys.argv[1:3]
with open(config_path, "rb") as f:
    cfg = tomllib.load(f)
r0 = cfg["wheelset"]["rolling-radius-m"]
v_reg = cfg["model"]["creep-regularisation-speed-m-s"]
search = cfg["analysis"]


def growth(v, n):
    """Largest real part on the gear line Omega = n v / r0, at each speed of v."""
    a = matrices(cfg, v, np.array([1.0]))  # gyroscopic entries for Omega = 1 rad/s ...
    omega = n * v / r0
    a[:, 4, 5] *= omega  # ... scaled: H = J''y Omega is linear in Omega
    a[:, 5, 4] *= omega
    return np.linalg.eigvals(a).real.max(axis=1)


def crossing(lo, hi, n):
    """Bisection of a sign change of the growth rate between lo and hi to 1e-12 m/s."""
    lo_unstable = growth(np.array([lo]), n)[0] >= 0
    while hi - lo > 1e-12:
        mid = 0.5 * (lo + hi)
        if (growth(np.array([mid]), n)[0] >= 0) == lo_unstable:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def intervals(speeds, n):
    """Unstable intervals of ratio n along the scan, with peak growth and ln amplification."""
    g = growth(speeds, n)
    unstable = g >= 0
    edges, start = [], speeds[0] if unstable[0] else None
    for i in range(1, speeds.size):
        if unstable[i] != unstable[i - 1]:
            e = crossing(speeds[i - 1], speeds[i], n)
            if start is None:
                start = e
            else:
                edges.append((start, e, False))
                start = None
    if start is not None:
        edges.append((start, speeds[-1], True))
    accel = cfg["roller"]["max-acceleration-m-s2"]
    threshold = np.log(search["hunting-amplification"])
    out = []
    for a, b, open_top in edges:
        v = np.linspace(a, b, 4000)
        gv = np.maximum(growth(v, n), 0.0)
        log_amp = float(np.sum(0.5 * (gv[1:] + gv[:-1]) * np.diff(v)) / accel)
        out.append({"from_m_s": a, "to_m_s": b, "open_ended": open_top,
                    "peak_growth_per_s": float(gv.max()), "log_amplification": log_amp,
                    "hunting": bool(open_top or log_amp >= threshold)})
    boundary = next((i["from_m_s"] for i in out if i["hunting"]), None)
    return {"gear_ratio": n, "intervals": out, "hunting_boundary_m_s": boundary}


speeds = np.linspace(search["search-min-speed-m-s"], search["search-max-speed-m-s"],
                     search["search-points"])
speeds = speeds[speeds >= v_reg]  # matrices() holds above the creep regularisation speed
if sys.argv[1:2] == ["--intervals"]:
    print(json.dumps([intervals(speeds, float(n)) for n in sys.argv[2:]]))
    sys.exit(0)
out = []
for n in map(float, sys.argv[1:]):
    g = growth(speeds, n)
    if g[0] >= 0:
        sys.exit(f"gear ratio {n}: unstable at {speeds[0]} m/s")
    up = np.flatnonzero(g >= 0)
    if up.size == 0:
        out.append(None)
        continue
    lo, hi = speeds[up[0] - 1], speeds[up[0]]
    while hi - lo > 1e-12:
        mid = 0.5 * (lo + hi)
        if growth(np.array([mid]), n)[0] >= 0:
            hi = mid
        else:
            lo = mid
    out.append(0.5 * (lo + hi))
print(json.dumps(out))
