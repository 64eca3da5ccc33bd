#!/usr/bin/env python3
"""The modal route of `rig-sim analyze identify --modal`, by an independent route: a damped
sinusoid c + e^{s t} (a cos w t + b sin w t) fitted to each recording's laser reading by
scipy.optimize.curve_fit (the start from numpy's FFT peak), and the eigenvalue of the clamped
linear equations of docs/model.md (tools/crosscheck_map.py's state matrix without the gimbal's
rows, numpy.linalg.eigvals) of a given config at the recording's speed, nearest the fitted
one. No code shared with rig-sim. Run from the repository's root:

    python3 tools/modal_oracle.py [--from S] [--truth CONFIG] RUN...

RUN is a samples.csv or the --record directory holding it. Prints a JSON list, per run:
{"sigma_per_s", "omega_rad_s", "speed_m_s"} and, with --truth, "truth_sigma_per_s" and
"truth_omega_rad_s".
"""
import csv, json, os, sys, tomllib
import numpy as np
from scipy.optimize import curve_fit
sys.path.insert(0, "tools")
from crosscheck_map import matrices


def decay(t, s, w, c, a, b):
    return c + np.exp(s * t) * (a * np.cos(w * t) + b * np.sin(w * t))


def read(path):
    if os.path.isdir(path):
        path = os.path.join(path, "samples.csv")
    with open(path) as f:
        rows = list(csv.DictReader(f))
    col = lambda name: np.array([float(r[name]) for r in rows])
    return col("sim_time_s"), col("laser_y_m"), col("roller_speed_m_s")


def fit(t, y):
    t = t - t[0]
    dt = t[1] - t[0]
    spectrum = np.abs(np.fft.rfft(y - y.mean()))
    freqs = np.fft.rfftfreq(y.size, dt)
    w0 = 2 * np.pi * freqs[1 + np.argmax(spectrum[1:])]
    basis = np.column_stack([np.ones_like(t), np.cos(w0 * t), np.sin(w0 * t)])
    c0, a0, b0 = np.linalg.lstsq(basis, y, rcond=None)[0]
    p, _ = curve_fit(decay, t, y, p0=[0.0, w0, c0, a0, b0], maxfev=20000,
                     xtol=1e-14, ftol=1e-14)
    return p[0], abs(p[1])


def main():
    args = sys.argv[1:]
    start, truth = None, None
    while args and args[0].startswith("--"):
        if args[0] == "--from":
            start, args = float(args[1]), args[2:]
        elif args[0] == "--truth":
            with open(args[1], "rb") as f:
                truth = tomllib.load(f)
            args = args[2:]
        else:
            sys.exit(f"unknown option {args[0]}")
    out = []
    for run in args:
        t, y, v = read(run)
        keep = t >= start - 1e-9 if start is not None else np.ones_like(t, bool)
        s, w = fit(t[keep], y[keep])
        speed = float(v[keep].mean())
        entry = {"sigma_per_s": s, "omega_rad_s": w, "speed_m_s": speed}
        if truth is not None:
            a = matrices(truth, np.array([speed]), np.array([0.0]))[0]
            clamped = a[np.ix_([0, 1, 3, 4], [0, 1, 3, 4])]
            values = np.linalg.eigvals(clamped)
            z = min((z for z in values if z.imag > 0), key=lambda z: abs(z - complex(s, w)))
            entry["truth_sigma_per_s"] = z.real
            entry["truth_omega_rad_s"] = z.imag
        out.append(entry)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
