#!/usr/bin/env python3
"""Independent check of `rig-sim analyze uncertainty` with numpy and scipy.

Reads the samples file that `--out FILE` writes and the summary that `--json` prints, and
checks, without code shared with rig-sim:
  - the draws: each varied parameter's values against its configured distribution
    (config/rig.toml's [[uncertainty.parameter]]), by scipy.stats' Kolmogorov-Smirnov test
    (truncated normal, uniform, truncated log-normal); p must exceed 1e-3;
  - the hunting boundary of the first --boundaries samples: each sample's values written into
    the config, the state matrices of tools/crosscheck_map.py along Omega = n v / r0,
    numpy.linalg.eigvals on a 0.005 m/s scan, bisection, and the trapezoid of the growth
    rate over each unstable interval against ln(hunting-amplification) * acceleration;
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
    w = cfg["wheelset"]
    n = cfg["gimbal"]["gear-ratio"]
    a = matrices(cfg, v, np.array([1.0]))
    omega = n * v / w["rolling-radius-m"]
    a[:, 4, 5] *= omega
    a[:, 5, 4] *= omega
    return np.linalg.eigvals(a).real.max(axis=1)


def boundary(cfg):
    """The lowest crossing into an interval amplifying beyond the threshold (or open at the top)."""
    search = cfg["analysis"]
    lo_v = max(search["search-min-speed-m-s"], cfg["model"]["creep-regularisation-speed-m-s"])
    v = np.arange(lo_v, search["search-max-speed-m-s"] + 1e-12, SCAN_STEP_M_S)
    g = growth(cfg, v)
    threshold = np.log(search["hunting-amplification"]) * cfg["roller"]["max-acceleration-m-s2"]

    def edge(a, b):
        a_unstable = growth(cfg, np.array([a]))[0] >= 0
        while b - a > 1e-9:
            mid = 0.5 * (a + b)
            if (growth(cfg, np.array([mid]))[0] >= 0) == a_unstable:
                a = mid
            else:
                b = mid
        return 0.5 * (a + b)

    unstable = g >= 0
    start = v[0] if unstable[0] else None
    for i in range(1, v.size):
        if unstable[i] and not unstable[i - 1]:
            start = edge(v[i - 1], v[i])
        elif unstable[i - 1] and not unstable[i]:
            end = edge(v[i - 1], v[i])
            x = np.linspace(start, end, 400)
            gx = np.maximum(growth(cfg, x), 0)
            if np.sum(0.5 * (gx[1:] + gx[:-1]) * np.diff(x)) >= threshold:
                return start
            start = None
    return start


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
        want = boundary(c)
        got = hb[i]
        agree = (want is None and got == np.inf) or (
            want is not None and abs(got - want) < BOUNDARY_TOL_M_S)
        report["boundaries"].append({"index": i, "rig_sim": got if got != np.inf else None,
                                     "numpy": want, "agree": bool(agree)})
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
    report["ok"] = bool(ok)
    print(json.dumps(report, indent=1))
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
