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
    python3 tools/continuation_oracle.py --config config/rig.toml --settle-at 3.2,4.4,6 \
        [--gimbal locked|free] [--settle 60] [--measure 10] [--json]

--settle-at runs the plant at each speed from a 2 mm kick (y = 0.002 m, all else 0) for
--settle + --measure seconds and reports the peak |y|, |psi| and |xi| over the second half of
the measured window and the frequency from the upward zero crossings of y (sampled every
1 ms, linearly interpolated): the limit cycle a daemon run at that speed settles into.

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

    def __init__(self, cfg, flange=True, saturation=True, locked=False):
        w, g, gb, c = cfg["wheelset"], cfg["gyro"], cfg["gimbal"], cfg["contact"]
        st = cfg.get("stops", {})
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
        self.locked = locked                                    # gimbal clamped: xi = xi' = 0
        # End stops (docs/model.md, "End stops and the envelope"): a buffer at q_s with
        # k/I = (2 pi f)^2, c/I = 2 zeta 2 pi f, pushing back k (|q| - q_s) + c q' sign(q) >= 0.
        om = 2 * math.pi * st.get("buffer-frequency-hz", 100.0)
        self.stop_k, self.stop_c = om * om, 2 * st.get("buffer-damping-ratio", 0.2) * om
        self.stops = (st.get("lateral-m", 0.004), st.get("yaw-rad", 0.03),
                      st.get("gimbal-roll-rad", 0.35))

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
        sk, sc, (sy, sp, sx), locked = self.stop_k, self.stop_c, self.stops, self.locked

        def stop(q, qd, at):
            pen = abs(q) - at
            if pen <= 0:
                return 0.0
            s = 1.0 if q > 0 else -1.0
            push = sk * pen + sc * qd * s
            return -s * push if push > 0 else 0.0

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
            a_y += stop(y, yd, sy)
            if locked:
                return [yd, psid, 0.0, a_y, eps * c_psi - kp_j * psi + stop(psi, psid, sp), 0.0]
            a_psi = eps * c_psi - kp_j * psi - h_j0 * xid + stop(psi, psid, sp)
            a_xi = h_jx * psid - cx_j * xid - kx_j * xi + stop(xi, xid, sx)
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


def settle_at(plant, v, settle_s, measure_s):
    """From a 2 mm kick at speed v: the measured window's peaks and frequency."""
    f, x0 = plant.rhs(v), [0.002, 0, 0, 0, 0, 0]
    total = settle_s + measure_s
    grid = np.linspace(settle_s, total, round(measure_s / SAMPLE_S) + 1)
    sol = solve_ivp(f, (0.0, total), x0, method="DOP853", t_eval=grid, rtol=RTOL, atol=ATOL,
                    max_step=MAX_STEP_S)
    if not sol.success:
        sys.exit(f"continuation_oracle: solve_ivp failed at v={v}: {sol.message}")
    t, y = sol.t, sol.y[0]
    half = len(t) // 2
    up = np.nonzero((y[:-1] < 0) & (y[1:] >= 0))[0]
    cross = t[up] - (t[up + 1] - t[up]) * y[up] / (y[up + 1] - y[up])
    freq = (len(cross) - 1) / (cross[-1] - cross[0]) if len(cross) >= 2 else None
    return {"v_m_s": v, "y_m": float(np.abs(y[half:]).max()),
            "psi_rad": float(np.abs(sol.y[1][half:]).max()),
            "xi_rad": float(np.abs(sol.y[2][half:]).max()), "frequency_hz": freq}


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
    p.add_argument("--settle-at", help="speeds V1,V2,... to settle a kick at [m/s]")
    p.add_argument("--gimbal", choices=["locked", "free"], default="free")
    p.add_argument("--settle", type=float, default=60.0, help="settling time [s]")
    p.add_argument("--measure", type=float, default=10.0, help="measured window [s]")
    args = p.parse_args()
    with open(args.config, "rb") as fh:
        cfg = tomllib.load(fh)
    if args.linear_check:
        return linear_check(cfg)
    if args.settle_at:
        plant = Plant(cfg, locked=args.gimbal == "locked")
        res = [settle_at(plant, float(v), args.settle, args.measure)
               for v in args.settle_at.split(",")]
        if args.json:
            print(json.dumps(res))
        else:
            for r in res:
                print(f"{r['v_m_s']:8.3f} m/s  f {r['frequency_hz']:.5f} Hz  peak y {r['y_m'] * 1e3:.5f} mm"
                      f"  psi {r['psi_rad'] * 1e3:.4f} mrad  xi {r['xi_rad']:.5f} rad")
        return 0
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
