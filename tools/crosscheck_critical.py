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


def growth(cfg, v, n):
    """Largest real part on the gear line Omega = n v / r0, at each speed of v."""
    r0 = cfg["wheelset"]["rolling-radius-m"]
    a = matrices(cfg, v, np.array([1.0]))  # gyroscopic entries for Omega = 1 rad/s ...
    omega = n * v / r0
    a[:, 4, 5] *= omega  # ... scaled: H = J''y Omega is linear in Omega
    a[:, 5, 4] *= omega
    return np.linalg.eigvals(a).real.max(axis=1)


def crossing(cfg, lo, hi, n):
    """Bisection of a sign change of the growth rate between lo and hi to 1e-12 m/s."""
    lo_unstable = growth(cfg, np.array([lo]), n)[0] >= 0
    while hi - lo > 1e-12:
        mid = 0.5 * (lo + hi)
        if (growth(cfg, np.array([mid]), n)[0] >= 0) == lo_unstable:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def scan_speeds(cfg):
    """The scan of `[analysis]`, from the creep regularisation speed up (where matrices()
    holds)."""
    search = cfg["analysis"]
    speeds = np.linspace(search["search-min-speed-m-s"], search["search-max-speed-m-s"],
                         search["search-points"])
    return speeds[speeds >= cfg["model"]["creep-regularisation-speed-m-s"]]


def intervals(cfg, n):
    """Unstable intervals of ratio n along the scan, with peak growth and ln amplification."""
    speeds = scan_speeds(cfg)
    g = growth(cfg, speeds, n)
    unstable = g >= 0
    edges, start = [], speeds[0] if unstable[0] else None
    for i in range(1, speeds.size):
        if unstable[i] != unstable[i - 1]:
            e = crossing(cfg, speeds[i - 1], speeds[i], n)
            if start is None:
                start = e
            else:
                edges.append((start, e, False))
                start = None
    if start is not None:
        edges.append((start, speeds[-1], True))
    accel = cfg["roller"]["max-acceleration-m-s2"]
    threshold = np.log(cfg["analysis"]["hunting-amplification"])
    out = []
    for a, b, open_top in edges:
        v = np.linspace(a, b, 4000)
        gv = np.maximum(growth(cfg, v, n), 0.0)
        log_amp = float(np.sum(0.5 * (gv[1:] + gv[:-1]) * np.diff(v)) / accel)
        out.append({"from_m_s": a, "to_m_s": b, "open_ended": open_top,
                    "peak_growth_per_s": float(gv.max()), "log_amplification": log_amp,
                    "hunting": bool(open_top or log_amp >= threshold)})
    boundary = next((i["from_m_s"] for i in out if i["hunting"]), None)
    return {"gear_ratio": n, "intervals": out, "hunting_boundary_m_s": boundary}


def first_crossing(cfg, n):
    """The lowest speed where any eigenvalue crosses, None if none does."""
    speeds = scan_speeds(cfg)
    g = growth(cfg, speeds, n)
    if g[0] >= 0:
        sys.exit(f"gear ratio {n}: unstable at {speeds[0]} m/s")
    up = np.flatnonzero(g >= 0)
    if up.size == 0:
        return None
    lo, hi = speeds[up[0] - 1], speeds[up[0]]
    while hi - lo > 1e-12:
        mid = 0.5 * (lo + hi)
        if growth(cfg, np.array([mid]), n)[0] >= 0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def main():
    config_path = "config/rig.toml"
    args = sys.argv[1:]
    if args[:1] == ["--config"]:
        config_path = args[1]
        args = args[2:]
    with open(config_path, "rb") as f:
        cfg = tomllib.load(f)
    if args[:1] == ["--intervals"]:
        print(json.dumps([intervals(cfg, float(n)) for n in args[1:]]))
        return
    print(json.dumps([first_crossing(cfg, float(n)) for n in args]))


if __name__ == "__main__":
    main()
