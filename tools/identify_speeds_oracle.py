#!/usr/bin/env python3
"""The onsets `rig-sim analyze identify --critical-speed` fits, by an independent route: the
clamped critical speed by the Routh-Hurwitz closed form of docs/model.md ("Checks that need no
simulator"), and the free (passive) onset of the wheelset's hunting mode: the lowest speed where
an eigenvalue whose mode shape is mostly the wheelset's (kinetic energy share of the gimbal at
most one half, from numpy's eigenvectors) crosses into the right half-plane, on the state
matrices of tools/crosscheck_map.py (the SI equations, no code shared with rig-sim). Run from
the repository's root:

    python3 tools/identify_speeds_oracle.py [--config FILE] [--set KEY=VALUE ...]

KEY is a config key as `section.key`, or fit.creep-scale (both creep coefficients times
VALUE). Prints JSON: {"clamped": m/s, "free_wheelset": m/s or null, "free_hz": the hunting
frequency there, "clamped_infinite_creep": m/s or null (the closed form's limit as both creep
coefficients grow without bound)}.
"""
import json, math, sys, tomllib
import numpy as np
sys.path.insert(0, "tools")
from crosscheck_map import matrices
from crosscheck_critical import scan_speeds


def wheelset_growth(cfg, v):
    """Largest real part among the wheelset's modes at speed v (passive rotor), and that
    eigenvalue."""
    g, w = cfg["gyro"], cfg["wheelset"]
    omega = cfg["gimbal"]["gear-ratio"] * v / w["rolling-radius-m"]
    a = matrices(cfg, np.array([v]), np.array([1.0]))[0]
    a[4, 5] *= omega
    a[5, 4] *= omega
    values, vectors = np.linalg.eig(a)
    weights = np.array([w["mass-kg"], w["yaw-inertia-kg-m2"],
                        g["rotor-transverse-inertia-kg-m2"] + g["gimbal-inertia-kg-m2"]])
    best = None
    for k in range(values.size):
        rates = vectors[3:, k]  # y', psi', xi'
        energy = weights * np.abs(rates) ** 2
        if energy[2] / energy.sum() <= 0.5 and (best is None or values[k].real > best.real):
            best = values[k]
    return best


def free_wheelset_onset(cfg):
    """The lowest scan speed's bracket where the wheelset's growth turns positive, bisected to
    1e-12 m/s; None if it never does."""
    speeds = scan_speeds(cfg)
    previous = speeds[0]
    for v in speeds[1:]:
        if wheelset_growth(cfg, v).real >= 0:
            lo, hi = previous, v
            while hi - lo > 1e-12:
                mid = 0.5 * (lo + hi)
                if wheelset_growth(cfg, mid).real >= 0:
                    hi = mid
                else:
                    lo = mid
            return 0.5 * (lo + hi)
        previous = v
    return None


def clamped_closed_form(cfg, creep_factor=1.0):
    """v_c^2 = 4 b r0 A (b^2 f11 k_y + f22 k_psi) / (4 gamma_e A^2 - b r0 (m k_psi - C k_y)^2),
    A = C f22 + b^2 f11 m; None when the denominator is not positive (no crossing)."""
    w = cfg["wheelset"]
    m, c = w["mass-kg"], w["yaw-inertia-kg-m2"]
    f11 = w["creep-longitudinal-n"] * creep_factor
    f22 = w["creep-lateral-n"] * creep_factor
    b, r0, gam = w["contact-spacing-m"] / 2, w["rolling-radius-m"], w["conicity"]
    tension = 1 - w["spring-natural-length-m"] / w["spring-length-m"]
    k_y = {
        "spring-geometry": m * w["lateral-frequency-rad-s"] ** 2 * tension,
        "printed-eq1": w["suspension-stiffness-n-m"] * tension,
        "measured-frequency": m * w["lateral-frequency-rad-s"] ** 2,
    }[w.get("lateral-stiffness", "spring-geometry")]
    k_psi = c * w["yaw-frequency-rad-s"] ** 2
    a = c * f22 + b * b * f11 * m
    den = 4 * gam * a * a - b * r0 * (m * k_psi - c * k_y) ** 2
    if den <= 0:
        return None
    return math.sqrt(4 * b * r0 * a * (b * b * f11 * k_y + f22 * k_psi) / den)


def main():
    args = sys.argv[1:]
    path = "config/rig.toml"
    if args[:1] == ["--config"]:
        path, args = args[1], args[2:]
    with open(path, "rb") as f:
        cfg = tomllib.load(f)
    while args[:1] == ["--set"]:
        key, value = args[1].split("=")
        args = args[2:]
        if key == "fit.creep-scale":
            for k in ("creep-longitudinal-n", "creep-lateral-n"):
                cfg["wheelset"][k] = cfg["wheelset"].get(k) * float(value)
        else:
            section, name = key.split(".", 1)
            cfg.setdefault(section, {})[name] = float(value)
    if args:
        sys.exit(f"unexpected arguments {args}")
    big = 1e9  # a creep factor standing for "without bound"
    onset = free_wheelset_onset(cfg)
    print(json.dumps({
        "clamped": clamped_closed_form(cfg),
        "free_wheelset": onset,
        "free_hz": None if onset is None
        else abs(wheelset_growth(cfg, onset).imag) / (2 * math.pi),
        "clamped_infinite_creep": clamped_closed_form(cfg, big),
    }))


if __name__ == "__main__":
    main()
