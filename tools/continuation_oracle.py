#!/usr/bin/env python3
"""Independent oracle for the fold of the hunting limit cycle (scipy, no code shared with rig-sim).

The nonlinear plant of docs/model.md ("Equations (SI)", "Low speed", "Nonlinear contact"):
flange contact AND creep saturation on, with the `[contact]` values of the config; gimbal
free, rotor passive (Omega = gimbal.gear-ratio * v / wheelset.rolling-radius-m). State
[y, psi, xi, y', psi', xi'], integrated by scipy.integrate.solve_ivp (DOP853).

Continuation downwards in speed: start at V_TOP from y = 1.5 clearances (all else 0); at each
speed v_k = V_TOP - k DV (down to 0.3 V_TOP) carry the state over and dwell in 2 s windows,
recording each window's peak |y|. A speed is left when the newest peak is within 0.5 % (of the
larger) of the peak four windows earlier ("steady"), when it falls below 0.05 clearances
("collapsed"), or after --max-dwell seconds. The cycle is held if it ended steady with a peak
of at least 0.1 clearances; the first speed where it is not ends the continuation.
fold_m_s is the lowest speed that held, lost_m_s the first that did not.

Run from the repository's root:

    python3 tools/continuation_oracle.py --config config/rig.toml --top 3.2020727 --step 0.0060992 [--json]
    python3 tools/continuation_oracle.py --config config/rig.toml --linear-check

--linear-check compares the oracle's linear plant (contact off) at 3 m/s with the state matrix
of tools/crosscheck_map.py (largest real part, 1e-9 relative) and exits 1 on a mismatch.
"""
import argparse
import json
import math
import os
import sys
import time
import tomllib

import numpy as np
from scipy.integrate import solve_ivp

WINDOW_S = 2.0              # dwell window [s]
START_CLEARANCES = 1.5      # initial y [clearances]
HOLD_CLEARANCES = 0.1       # minimum peak |y| of a held cycle [clearances]
COLLAPSE_CLEARANCES = 0.05  # below this peak |y| the cycle has collapsed [clearances]
STEADY_REL = 0.005          # steadiness: relative change of the peak ...
STEADY_LAG = 4              # ... against the peak this many windows earlier
STOP_FRACTION = 0.3         # the continuation stops below this fraction of V_TOP
RTOL, ATOL = 1e-9, 1e-12    # solve_ivp tolerances [-], [SI]
MAX_STEP_S = 0.01           # solve_ivp max step [s]; the error control resolves the flange kink
SAMPLE_S = 1e-3             # peak |y| sampled on this grid of the dense output [s]
CHECK_SPEED_M_S = 3.0       # speed of the linear check [m/s]
CHECK_REL = 1e-9            # linear check tolerance, relative


class Plant:
    """Constants of docs/model.md's SI equations, from the config table."""

    def __init__(self, cfg, flange=True, saturation=True):
        w, g, gb, c = cfg["wheelset"], cfg["gyro"], cfg["gimbal"], cfg["contact"]
        if cfg.get("model", {}).get("coefficients", "physical") != "physical":
            sys.exit("continuation_oracle: needs the physical coefficient set")
        if gb.get("rotor", "passive") != "passive" or gb.get("state", "free") != "free":
            print("continuation_oracle: note: always runs gimbal free, rotor passive", file=sys.stderr)
        self.m = w["mass-kg"]                                   # M [kg]
        self.j0 = w["yaw-inertia-kg-m2"]                        # J0 [kg m^2]
        self.d0 = w["contact-spacing-m"] / 2                    # half contact spacing [m]
        self.r0 = w["rolling-radius-m"]                         # rolling radius [m]
        self.gam = w["conicity"]                                # gamma_e [-]
        self.kap_x = w["creep-longitudinal-n"]                  # kappa_x [N]
        self.kap_y = w["creep-lateral-n"]                       # kappa_y [N]
        tension = 1 - w["spring-natural-length-m"] / w["spring-length-m"]
        self.k_y = {                                            # docs/model.md, "Lateral stiffness" [N/m]
            "spring-geometry": self.m * w["lateral-frequency-rad-s"] ** 2 * tension,
            "printed-eq1": w["suspension-stiffness-n-m"] * tension,
            "measured-frequency": self.m * w["lateral-frequency-rad-s"] ** 2,
        }[w.get("lateral-stiffness", "spring-geometry")]
        self.k_psi = self.j0 * w["yaw-frequency-rad-s"] ** 2    # [N m/rad]
        self.j_xi = g["rotor-transverse-inertia-kg-m2"] + g["gimbal-inertia-kg-m2"]  # [kg m^2]
        self.k_xi = self.j_xi * g["gimbal-frequency-rad-s"] ** 2                    # [N m/rad]
        self.c_xi = self.j_xi * w["yaw-frequency-rad-s"] * g["gimbal-damping-coefficient"]  # [N m s]
        self.j_spin = g["rotor-spin-inertia-kg-m2"]             # J''y [kg m^2]
        self.gear = gb["gear-ratio"]                            # n [-]
        self.v_reg = cfg["model"]["creep-regularisation-speed-m-s"]  # [m/s]
        self.clearance = c["flange-clearance-m"]                # delta [m]
        self.k_f = c["flange-stiffness-n-m"] if flange else 0.0  # [N/m]
        self.saturation = saturation
        mu_n = c["friction-coefficient"] * c["wheel-load-n"]    # mu N [N]
        self.lim_y = 2 * mu_n / self.m                          # lateral creep limit [m/s^2]
        self.lim_psi = 2 * self.d0 * mu_n / self.j0             # yaw creep limit [rad/s^2]

    def v_eff(self, v):
        """Effective creep speed of "Low speed" [m/s]."""
        a = abs(v)
        return a if a >= self.v_reg else (v * v + self.v_reg ** 2) / (2 * self.v_reg)

    def rhs(self, v):
        """The derivative f(t, x) at running speed v [m/s] (passive rotor), plain floats."""
        ve = self.v_eff(v)
        h = self.j_spin * self.gear * v / self.r0               # H = J''y Omega [kg m^2/s]
        cy_d, cy_p = 2 * self.kap_y / (self.m * ve), 2 * self.kap_y / self.m * (v / ve)
        cp_d = 2 * self.d0 ** 2 * self.kap_x / (self.j0 * ve)
        cp_y = 2 * self.d0 * self.kap_x * self.gam / (self.j0 * self.r0) * (v / ve)
        ky_m, kp_j, h_j0 = self.k_y / self.m, self.k_psi / self.j0, h / self.j0
        h_jx, cx_j, kx_j = h / self.j_xi, self.c_xi / self.j_xi, self.k_xi / self.j_xi
        kf_m, delta, sat = self.k_f / self.m, self.clearance, self.saturation
        inv_ly, inv_lp = 1 / self.lim_y, 1 / self.lim_psi

        def f(t, x):
            y, psi, xi, yd, psid, xid = x.tolist()
            c_y = -cy_d * yd + cy_p * psi
            c_psi = -cp_d * psid - cp_y * y
            eps = 1.0
            if sat:
                beta = math.hypot(c_y * inv_ly, c_psi * inv_lp)
                eps = 1 - beta / 3 + beta * beta / 27 if beta < 3 else 1 / beta
            a_y = eps * c_y - ky_m * y
            if y > delta:
                a_y -= kf_m * (y - delta)
            elif y < -delta:
                a_y -= kf_m * (y + delta)
            a_psi = eps * c_psi - kp_j * psi - h_j0 * xid
            a_xi = h_jx * psid - cx_j * xid - kx_j * xi
            return [yd, psid, xid, a_y, a_psi, a_xi]
        return f


def dwell(plant, v, x, max_dwell):
    """Dwell at speed v from state x; returns (last peak |y|, held, dwell [s], state)."""
    f, delta, peaks, t = plant.rhs(v), plant.clearance, [], 0.0
    grid = np.linspace(0.0, WINDOW_S, round(WINDOW_S / SAMPLE_S) + 1)
    while True:
        sol = solve_ivp(f, (0.0, WINDOW_S), x, method="DOP853", t_eval=grid, rtol=RTOL,
                        atol=ATOL, max_step=MAX_STEP_S)
        if not sol.success:
            sys.exit(f"continuation_oracle: solve_ivp failed at v={v}: {sol.message}")
        x, t = sol.y[:, -1], t + WINDOW_S
        peaks.append(float(np.abs(sol.y[0]).max()))
        p = peaks[-1]
        steady = len(peaks) > STEADY_LAG and abs(p - peaks[-1 - STEADY_LAG]) <= STEADY_REL * max(
            p, peaks[-1 - STEADY_LAG])
        if steady or p < COLLAPSE_CLEARANCES * delta or t >= max_dwell - 1e-9:
            return p, bool(steady and p >= HOLD_CLEARANCES * delta), t, x


def continuation(plant, top, step, max_dwell):
    """The downward continuation; returns the result object of --json."""
    x = np.array([START_CLEARANCES * plant.clearance, 0, 0, 0, 0, 0], dtype=float)
    points, fold, lost, k = [], None, None, 0
    while (v := top - k * step) >= STOP_FRACTION * top:
        peak, held, t, x = dwell(plant, v, x, max_dwell)
        points.append({"speed_m_s": v, "peak_m": peak, "held": held, "dwell_s": t})
        if not held:
            lost = v
            break
        fold, k = v, k + 1
    return {"fold_m_s": fold, "lost_m_s": lost, "points": points}


def linear_check(cfg):
    """Largest real part at CHECK_SPEED_M_S, contact off, against tools/crosscheck_map.py."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from crosscheck_map import matrices
    plant = Plant(cfg, flange=False, saturation=False)
    f = plant.rhs(CHECK_SPEED_M_S)
    a = np.array([f(0.0, e) for e in np.eye(6)]).T   # linear, f(0) = 0: columns are f(e_j)
    omega = plant.gear * CHECK_SPEED_M_S / plant.r0
    ref = matrices(cfg, np.array([CHECK_SPEED_M_S]), np.array([omega]))[0]
    ours, theirs = np.linalg.eigvals(a).real.max(), np.linalg.eigvals(ref).real.max()
    rel = abs(ours - theirs) / abs(theirs)
    print(f"linear check at v={CHECK_SPEED_M_S} m/s, Omega={omega:.6f} rad/s: oracle {ours:.15e}, "
          f"crosscheck_map {theirs:.15e} 1/s, relative difference {rel:.2e}, "
          f"max |A - A_ref| {np.abs(a - ref).max():.2e}")
    return 0 if rel <= CHECK_REL else 1


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", default="config/rig.toml")
    p.add_argument("--top", type=float, help="starting (highest) speed V_TOP [m/s]")
    p.add_argument("--step", type=float, help="speed decrement DV [m/s]")
    p.add_argument("--max-dwell", type=float, default=120.0, help="longest dwell per speed [s]")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--linear-check", action="store_true", help="check the linear part and exit")
    args = p.parse_args()
    with open(args.config, "rb") as fh:
        cfg = tomllib.load(fh)
    if args.linear_check:
        return linear_check(cfg)
    if args.top is None or args.step is None or args.step <= 0:
        p.error("--top and a positive --step are required")
    start = time.perf_counter()
    res = continuation(Plant(cfg), args.top, args.step, args.max_dwell)
    if args.json:
        print(json.dumps(res))
        return 0
    print(f"{'v [m/s]':>10} {'peak [mm]':>10} {'held':>5} {'dwell [s]':>9}")
    for q in res["points"]:
        print(f"{q['speed_m_s']:10.5f} {q['peak_m'] * 1e3:10.5f} {str(q['held']):>5} {q['dwell_s']:9.1f}")
    print(f"fold {res['fold_m_s']} m/s, lost {res['lost_m_s']} m/s "
          f"({time.perf_counter() - start:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
