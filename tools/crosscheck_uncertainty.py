#!/usr/bin/env python3
"""Independent check of `rig-sim analyze uncertainty` with numpy and scipy.

Reads the samples file that `--out FILE` writes and the summary that `--json` prints, and
checks, without code shared with rig-sim:
  - the draws: each varied parameter's values against its configured distribution
    (config/rig.toml's [[uncertainty.parameter]]), by scipy.stats' Kolmogorov-Smirnov test
    (truncated normal, uniform, truncated log-normal); p must exceed 1e-3;
  - the hunting boundary of the first --boundaries samples and the mode that sets it: each
    sample's values written into the config, the state matrices of tools/crosscheck_map.py
    along Omega = n v / r0, numpy.linalg.eig on a 0.005 m/s scan, each eigenvalue given to
    the wheelset or the gimbal by its eigenvector's kinetic energy, bisection of each body's
    runs, and the trapezoid of the wheelset's own growth rate against
    ln(hunting-amplification) * acceleration (a gimbal run never sets the boundary); and the
    gimbal's largest growth rate below the boundary at the study's scan points;
  - the summary: numpy.quantile (linear), the share below, scipy.stats.spearmanr per parameter.

usage: crosscheck_uncertainty.py SAMPLES.json SUMMARY.json [--config FILE] [--boundaries N]
exit 0 when everything agrees, 1 otherwise (a JSON report on stdout either way).
"""
import argparse
import json
import sys
import tomllib

import numpy as np
from scipy import stats

sys.path.insert(0, "tools")
from crosscheck_map import matrices  # noqa: E402

KS_MIN_P = 1e-3
BOUNDARY_TOL_M_S = 1e-5
SCAN_STEP_M_S = 0.005


def set_key(cfg, key, value):
    section, name = key.split(".")
    cfg[section][name] = value


def growth(cfg, v):
    """Each body's largest real part at each speed of v, shape (len(v), 2): [wheelset, gimbal].

    Each eigenvalue belongs to the body with the larger share of its mode's kinetic energy
    (numpy's eigenvector: M |y'|^2 + J0 |psi'|^2 against J_xi |xi'|^2, the gimbal's above one
    half), as docs/model.md, "Uncertainty", defines it."""
    w, g = cfg["wheelset"], cfg["gyro"]
    n = cfg["gimbal"]["gear-ratio"]
    a = matrices(cfg, v, np.array([1.0]))
    omega = n * v / w["rolling-radius-m"]
    a[:, 4, 5] *= omega
    a[:, 5, 4] *= omega
    lam, vec = np.linalg.eig(a)
    inertia = np.array([w["mass-kg"], w["yaw-inertia-kg-m2"],
                        g["rotor-transverse-inertia-kg-m2"] + g["gimbal-inertia-kg-m2"]])
    energy = inertia[None, :, None] * np.abs(vec[:, 3:6, :]) ** 2   # (points, body, mode)
    gimbal = energy[:, 2, :] / energy.sum(axis=1) > 0.5
    out = np.full((v.size, 2), -np.inf)
    out[:, 0] = np.where(~gimbal, lam.real, -np.inf).max(axis=1)
    out[:, 1] = np.where(gimbal, lam.real, -np.inf).max(axis=1)
    return out


def boundary(cfg):
    """By mode: the wheelset's unstable runs, each judged on its own growth rate; the lowest
    run start amplifying beyond the threshold, or the run still open at the top. A gimbal run
    never sets it (docs/model.md, "The stability analysis"). Returns (speed, mode) or
    (None, None)."""
    search = cfg["analysis"]
    lo_v = max(search["search-min-speed-m-s"], cfg["model"]["creep-regularisation-speed-m-s"])
    v = np.arange(lo_v, search["search-max-speed-m-s"] + 1e-12, SCAN_STEP_M_S)
    g = growth(cfg, v)
    threshold = np.log(search["hunting-amplification"]) * cfg["roller"]["max-acceleration-m-s2"]
    best = (None, None)

    def edge(a, b, k):
        a_unstable = growth(cfg, np.array([a]))[0, k] >= 0
        while b - a > 1e-9:
            mid = 0.5 * (a + b)
            if (growth(cfg, np.array([mid]))[0, k] >= 0) == a_unstable:
                a = mid
            else:
                b = mid
        return 0.5 * (a + b)

    def amplifies(start, end, k):
        x = np.linspace(start, end, 400)
        gk = np.maximum(growth(cfg, x)[:, k], 0)
        return np.sum(0.5 * (gk[1:] + gk[:-1]) * np.diff(x)) >= threshold

    for k, mode in enumerate(["wheelset"]):
        unstable = g[:, k] >= 0
        start = v[0] if unstable[0] else None
        for i in range(1, v.size):
            if unstable[i] and not unstable[i - 1]:
                start = edge(v[i - 1], v[i], k)
            elif unstable[i - 1] and not unstable[i]:
                end = edge(v[i - 1], v[i], k)
                if amplifies(start, end, k) and (best[0] is None or start < best[0]):
                    best = (start, mode)
                start = None
        if start is not None and (best[0] is None or start < best[0]):
            best = (start, mode)
    return best


def gimbal_peak_below(cfg, scan_step, below):
    """The gimbal mode's largest growth rate at rig-sim's own scan points (search minimum plus
    whole steps) below `below` (the whole range for None), from the creep regularisation speed
    up; None where it is stable at all of them."""
    search = cfg["analysis"]
    lo, hi = search["search-min-speed-m-s"], search["search-max-speed-m-s"]
    v = lo + scan_step * np.arange(int(np.ceil((hi - lo) / scan_step)) + 1)
    v = np.minimum(v, hi)
    v = v[(v >= cfg["model"]["creep-regularisation-speed-m-s"]) & (v < (below or np.inf))]
    g = growth(cfg, v)[:, 1].max()
    return float(g) if g >= 0 else None


def dist_cdf(p, centre):
    """The configured distribution's CDF (truncated to min..max)."""
    lo, hi = p.get("min", -np.inf), p.get("max", np.inf)
    kind = p["distribution"]
    if kind == "uniform":
        return stats.uniform(loc=p["min"], scale=p["max"] - p["min"]).cdf
    if kind == "normal":
        mean, sd = p.get("mean", centre), p["sd"]
        return stats.truncnorm((lo - mean) / sd, (hi - mean) / sd, loc=mean, scale=sd).cdf
    median, s = p.get("mean", centre), p["sigma-ln"]
    base = stats.lognorm(s, scale=median)
    a, b = base.cdf(lo) if lo > 0 else 0.0, base.cdf(hi)
    return lambda x: (base.cdf(x) - a) / (b - a)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("samples")
    ap.add_argument("summary")
    ap.add_argument("--config", default="config/rig.toml")
    ap.add_argument("--boundaries", type=int, default=30)
    args = ap.parse_args()
    with open(args.config, "rb") as f:
        cfg = tomllib.load(f)
    with open(args.samples) as f:
        shard = json.load(f)
    with open(args.summary) as f:
        summary = json.load(f)["summary"]
    keys = shard["study"]["keys"]
    values = np.array(shard["values"])
    hb = [np.inf if b is None else b for b in shard["hunting_boundary_m_s"]]
    report, ok = {"ks": {}, "boundaries": [], "summary": {}}, True

    params = cfg["uncertainty"]["parameter"]
    for k, p in enumerate(params):
        section, name = p["key"].split(".")
        cdf = dist_cdf(p, cfg[section][name])
        pval = stats.kstest(values[:, k], cdf).pvalue
        report["ks"][p["key"]] = pval
        ok &= pval > KS_MIN_P

    for i in range(min(args.boundaries, len(hb))):
        c = json.loads(json.dumps(cfg))
        for k, key in enumerate(keys):
            set_key(c, key, float(values[i, k]))
        want, want_mode = boundary(c)
        got = hb[i]
        agree = (want is None and got == np.inf) or (
            want is not None and abs(got - want) < BOUNDARY_TOL_M_S
            and shard["mode"][i] == want_mode)
        g_want = gimbal_peak_below(c, shard["study"]["scan_step_m_s"], want)
        g_got = shard["gimbal_peak_growth_below_per_s"][i]
        agree &= (g_want is None and g_got is None) or (
            g_want is not None and g_got is not None and abs(g_want - g_got) < 1e-8)
        report["boundaries"].append({"index": i, "rig_sim": got if got != np.inf else None,
                                     "rig_sim_mode": shard["mode"][i], "numpy": want,
                                     "numpy_mode": want_mode, "agree": bool(agree),
                                     "rig_sim_gimbal_peak": g_got, "numpy_gimbal_peak": g_want})
        ok &= bool(agree)

    hb = np.array(hb)
    for p, q in summary["quantiles"]:
        want = np.quantile(hb, p) if np.isfinite(np.quantile(hb, p)) else None
        agree = (q is None and want is None) or (
            q is not None and want is not None and abs(q - want) < 1e-12)
        report["summary"][f"q{p}"] = [q, want]
        ok &= bool(agree)
    share = float(np.mean(hb < summary["below_m_s"]))
    report["summary"]["share_below"] = [summary["share_below"], share]
    ok &= abs(share - summary["share_below"]) < 1e-12
    for s in summary["sensitivity"]:
        k = keys.index(s["key"])
        rho = stats.spearmanr(values[:, k], hb).statistic
        report["summary"]["spearman " + s["key"]] = [s["spearman"], rho]
        ok &= abs(rho - s["spearman"]) < 1e-9
    held = np.log(shard["study"]["hunting_amplification"]) / shard["study"]["dwell_s"]
    peaks = [g for g in shard["gimbal_peak_growth_below_per_s"] if g is not None]
    counts = {"unstable": len(peaks), "over_dwell_threshold": int(sum(g >= held for g in peaks))}
    report["summary"]["gimbal_growth_below"] = [summary["gimbal_growth_below"], counts]
    ok &= all(summary["gimbal_growth_below"][k] == v for k, v in counts.items())
    report["ok"] = bool(ok)
    print(json.dumps(report, indent=1))
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
