#!/usr/bin/env python3
"""An independent fit for `rig-sim analyze identify`, written from docs/model.md's equations
(not from rig-sim's code): the linear clamped wheelset

    M y''    + (2 kappa_y / v) y'        + k_y y - 2 kappa_y psi      = 0
    J0 psi'' + (2 d0^2 kappa_x / v) psi' + (2 d0 kappa_x gamma_e / r0) y + k_psi psi = 0

with k_y = M omega_y^2 (1 - l0/l) and k_psi = J0 omega_psi^2, propagated exactly over each
sample step (the matrix exponential, its eigen-decomposition for all steps at once), read by
the laser's first-order filter x += alpha (input - x), alpha = 1 - exp(-T / tau), and fitted
by scipy.optimize.least_squares: wheelset.conicity, the creep coefficients on a log scale,
and per recording the initial y, psi, y', psi' and the filter's output before the first
sample, from the config's values (each recording's first reading for y and the filter), over
a growing horizon (1 s, 2 s, ... of every recording, then all of it).

  identify_oracle.py CONFIG.toml RUN_DIR... > result.json

Each RUN_DIR holds a samples.csv of a clamped run at a constant speed. Prints the fitted
values as JSON ({"wheelset.conicity": ..., ...}).
"""
import csv
import json
import sys
import tomllib

import numpy as np
from scipy.linalg import expm
from scipy.optimize import least_squares
from scipy.signal import lfilter

KEYS = ["wheelset.conicity", "wheelset.creep-lateral-n", "wheelset.creep-longitudinal-n"]


def load(run):
    rows = list(csv.DictReader(open(f"{run}/samples.csv")))
    t = np.array([float(r["sim_time_s"]) for r in rows])
    laser = np.array([float(r["laser_y_m"]) for r in rows])
    v = np.array([float(r["roller_speed_m_s"]) for r in rows])
    assert np.ptp(v) == 0.0, f"{run}: the oracle takes constant speeds"
    return {"h": (t[-1] - t[0]) / (len(t) - 1), "laser": laser, "v": v[0]}


def matrix(w, gamma, ky_c, kx_c, v):
    M, J0, d0, r0 = w["mass-kg"], w["yaw-inertia-kg-m2"], w["contact-spacing-m"] / 2, w["rolling-radius-m"]
    k_y = M * w["lateral-frequency-rad-s"] ** 2 * (1 - w["spring-natural-length-m"] / w["spring-length-m"])
    k_psi = J0 * w["yaw-frequency-rad-s"] ** 2
    a = np.zeros((4, 4))
    a[0, 2] = a[1, 3] = 1.0
    a[2] = [-k_y / M, 2 * ky_c / M, -2 * ky_c / (v * M), 0.0]
    a[3] = [-2 * d0 * kx_c * gamma / (r0 * J0), -k_psi / J0, 0.0, -2 * d0 ** 2 * kx_c / (v * J0)]
    return a


def predict(w, g, rec, x0, f0, n, alpha, offset):
    phi = expm(matrix(w, *g, rec["v"]) * rec["h"])
    lam, vec = np.linalg.eig(phi)
    c = np.linalg.solve(vec, x0.astype(complex))
    k = np.arange(n)
    states = (vec[:2, :] * c) @ (lam[:, None] ** k[None, :])
    target = states[0].real + offset * states[1].real
    if alpha is None:
        return target
    out, _ = lfilter([alpha], [1.0, -(1.0 - alpha)], target, zi=[(1.0 - alpha) * f0])
    return out


def main():
    cfg = tomllib.load(open(sys.argv[1], "rb"))
    w = cfg["wheelset"]
    laser = cfg.get("laser", {})
    tau = laser.get("response-time-s", 0.0)
    offset = laser.get("measuring-offset-m", 0.0)
    recs = [load(r) for r in sys.argv[2:]]
    alpha = [None if tau <= 0 else 1 - np.exp(-r["h"] / tau) for r in recs]
    per = 5 if tau > 0 else 4

    def unpack(x):
        return (x[0], np.exp(x[1]), np.exp(x[2])), [x[3 + per * i: 3 + per * (i + 1)] for i in range(len(recs))]

    def residuals(x, horizon):
        g, blocks = unpack(x)
        out = []
        for rec, b, a in zip(recs, blocks, alpha):
            n = min(len(rec["laser"]), max(10, int(np.ceil(horizon / rec["h"]))))
            pred = predict(w, g, rec, np.array(b[:4]), b[4] if per == 5 else 0.0, n, a, offset)
            out.append(pred - rec["laser"][:n])
        return np.concatenate(out)

    x = [w["conicity"], np.log(w["creep-lateral-n"]), np.log(w["creep-longitudinal-n"])]
    for r in recs:
        x += [r["laser"][0], 0.0, 0.0, 0.0] + ([r["laser"][0]] if per == 5 else [])
    x = np.array(x)
    full = max(len(r["laser"]) * r["h"] for r in recs)
    horizons, h = [], 1.0
    while h < full:
        horizons.append(h)
        h *= 2
    for horizon in horizons + [full + 1]:
        x = least_squares(residuals, x, args=(horizon,), method="lm", x_scale="jac",
                          ftol=1e-12, xtol=1e-12, gtol=1e-12, max_nfev=20000).x
    g, _ = unpack(x)
    print(json.dumps(dict(zip(KEYS, [float(v) for v in g]))))


if __name__ == "__main__":
    main()
