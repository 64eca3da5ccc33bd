#!/usr/bin/env python3
"""The linear passive critical speed for each gear ratio on the command line, by numpy: the
state matrices of tools/crosscheck_map.py (docs/model.md's SI equations built from the table
in config/rig.toml, no code shared with rig-sim) along the gear line Omega = n v / r0,
numpy.linalg.eigvals, the scan of `[analysis]` (from the creep regularisation speed up) and a
bisection to 1e-12 m/s. Prints a JSON list, null where nothing crosses. Run from the
repository's root:

    python3 tools/crosscheck_critical.py 5 6 7
"""
import json, sys, tomllib
import numpy as np
sys.path.insert(0, "tools")
from crosscheck_map import matrices

with open("config/rig.toml", "rb") as f:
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


speeds = np.linspace(search["search-min-speed-m-s"], search["search-max-speed-m-s"],
                     search["search-points"])
speeds = speeds[speeds >= v_reg]  # matrices() holds above the creep regularisation speed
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
