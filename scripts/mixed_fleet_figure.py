#!/usr/bin/env python3
"""The analogue of Stern et al. (2018) on phcf's mixed ring: stability against the number of
controlled vehicles, and the ring's speed standard deviation with and without them.

Usage: mixed_fleet_figure.py --sweep DIR [--decay DIR ...] [--run DIR ...] --out DIR
                             [--phcf BIN] [--dpi N]

Reads (README, "The analogue of Stern et al. (2018)", gives the commands that write them):

- --sweep: a `phcf sweep --grid fleet.<class>.count=…` folder (the noisy ensemble);
- --decay: sweeps over the same grid from noise-free Fourier starts (`model.sigma = 0`,
  `initial.mode = j`): half the fitted slope of log V is the growth rate of the slowest mode
  the start excites, and the largest over the starts is the simulation's estimate of max Re λ
  (of the scheme at δt: the lower bound sup over starts of the asymptotic rate);
- --run: `phcf run` folders, one per curve of the time series.

Writes into --out:

- stability.png: (a) max Re λ against k, the dense theory of the mixed ring in continuous time
  (`max_re_lambda` of sweep.parquet), the theory of the paper's scheme at δt (ln ρ/δt from
  `phcf theory --format json`, only with --phcf) and the simulation's estimate (--decay);
  (b) the limit speed standard deviation of the ring, sqrt(speed_variance_limit_mean) ± 2 SE
  (delta method, SE/(2 sqrt V)), beside the square root of its linearised theory where the
  ring has one;
- speed-sd.png: the ring's speed standard deviation sqrt(V(t)) of every --run: the square root
  of the ensemble mean of V (the RMS over replicas) and the 25-75 % and 5-95 % bands across
  replicas (the square roots of the quantiles of V, which are the quantiles of sqrt V).

Stern et al. (Transp. Res. C 89 (2018) 205, arXiv:1705.01693) measured 3.31 m/s without and
0.64 m/s with one controlled car: both are drawn as grey reference lines. Speeds are in m/s
because the scenario's optimal-velocity function is Helbing & Tilch's, in m/s.
"""
import argparse
import json
import math
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import polars as pl  # noqa: E402

STERN = (3.31, 0.64)  # m/s: the ring's speed sd without and with the controlled car
COLOURS = ["#c0392b", "#1f5ab4", "#2e8b57", "#8e44ad", "#d68910"]


def fail(msg):
    print(f"mixed_fleet_figure: {msg}", file=sys.stderr)
    sys.exit(2)


def read(path, name):
    f = Path(path) / name
    if not f.is_file():
        fail(f"{path}: no {name}")
    return pl.read_parquet(f), pl.read_parquet_metadata(f)


def count_key(sweep):
    keys = [c for c in sweep.columns if c.startswith("fleet.") and c.endswith(".count")]
    if len(keys) != 1:
        fail(f"the sweep must have one axis fleet.<class>.count, found {keys}")
    return keys[0]


def quantity(sweep, key, name):
    return sweep.filter(pl.col("quantity") == name).sort(key)


def describe(scenario):
    """One line: the scenario, its ring and its classes."""
    r, m = scenario["road"], scenario["model"]
    c = scenario["control"]
    line = (f"scenario {scenario['name']}: N = {r['vehicles']}, L = {r['length']:g} m, "
            f"σ = {m['sigma']:g} m/s$^{{1.5}}$, δt = {scenario['time']['dt']:g} s; "
            f"drivers: {c['function']}, γ = {c['gamma']:g} 1/s")
    for cls in scenario.get("fleet", []):
        if "function" in cls and cls["function"] != c["function"]:
            keys = ", ".join(f"{sym} = {cls[k]:g} {unit}" for k, sym, unit in (
                ("gamma", "γ", "1/s"), ("time_gap", "T", "s"), ("vehicle_length", "ℓ", "m"))
                if isinstance(cls.get(k), (int, float)))
            line += f"; {cls['name']}: {cls['function']}, {keys}"
    return line + f"; placement {r.get('placement', 'block')}"


def scheme_rates(phcf, scenario_toml, key, ks):
    """ln ρ / δt of the paper's scheme at δt from `phcf theory --format json`, per k."""
    out = []
    with tempfile.NamedTemporaryFile("w", suffix=".toml") as f:
        f.write(scenario_toml)
        f.flush()
        for k in ks:
            out.append(scheme_rate(phcf, f.name, key, k))
    return np.array(out)


def scheme_rate(phcf, path, key, k):
    cmd = [phcf, "theory", path, "--set", f"{key}={int(k)}", "--format", "json"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        fail(f"{' '.join(cmd)}: {res.stderr.strip()}")
    s = json.loads(res.stdout)["scheme"]
    if "spectral_radius" in s:
        return math.log(s["spectral_radius"]) / s["dt"]
    return s["growth_rate_of_modes"]  # the circulant ring: the modes' rate


def stability(args, out):
    sweep, meta = read(args.sweep, "sweep.parquet")
    scenario_toml = meta["phcf.scenario"]
    scenario = tomllib.loads(scenario_toml)
    key = count_key(sweep)
    cls = key.split(".")[1]
    lam = quantity(sweep, key, "max_re_lambda")
    ks = lam[key].to_numpy()

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.8), dpi=args.dpi)
    ax.axhline(0, color="0.5", lw=0.8)
    ax.plot(ks, lam["theory"], "o-", color="k", lw=1.2, ms=5,
            label="theory: dense linearisation, continuous time")
    if args.phcf:
        ax.plot(ks, scheme_rates(args.phcf, scenario_toml, key, ks), "s--", color="#7f8c8d",
                lw=1, ms=4, mfc="none", label=f"theory: the scheme at δt = "
                f"{scenario['time']['dt']:g} s, ln ρ/δt")
    if args.decay:
        rates = []
        for d in args.decay:
            s, m = read(d, "sweep.parquet")
            g = quantity(s, key, "speed_variance_growth_rate")
            if not np.array_equal(g[key].to_numpy(), ks):
                fail(f"{d}: another grid than {args.sweep}")
            rates.append(g["estimate"].to_numpy() / 2)
        ax.plot(ks, np.max(rates, axis=0), "x", color="#c0392b", ms=9, mew=2,
                label=f"simulation: ½ slope of log V, largest over {len(args.decay)} "
                "noise-free Fourier starts")
    ax.set_xlabel(f"k, the number of vehicles of class “{cls}” among N = "
                  f"{scenario['road']['vehicles']}")
    ax.set_ylabel("max Re λ (1/s)")
    ax.set_title("(a) linear stability of the uniform flow", fontsize=11)
    ax.set_xticks(ks)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.15))

    v = quantity(sweep, key, "speed_variance_limit_mean")
    est, se = v["estimate"].to_numpy(), v["std_error"].to_numpy()
    sd = np.sqrt(est)
    sd_se = se / (2 * sd)
    window = scenario["analysis"].get("stationary_from")
    bx.errorbar(ks, sd, yerr=2 * sd_se, fmt="o", color="#1f5ab4", capsize=3, ms=5,
                label=f"ensemble ({scenario['ensemble']['replicas']} replicas): "
                f"√V averaged over t ∈ [{window:g}, {scenario['time']['horizon']:g}] s, ± 2 SE")
    th = v["theory"].to_numpy()
    ok = np.isfinite(th)
    bx.plot(ks[ok], np.sqrt(th[ok]), "_", color="k", ms=18, mew=2,
            label="√ of the linearised theory (the scheme's moments, same window)")
    for y, what in zip(STERN, ("without", "with")):
        bx.axhline(y, color="0.6", lw=1, ls=":")
        bx.text(ks[-1], y * 1.08, f"Stern et al. 2018, {what} the controlled car: {y} m/s",
                ha="right", fontsize=8, color="0.4")
    bx.set_yscale("log")
    bx.set_xlabel(f"k, the number of vehicles of class “{cls}”")
    bx.set_ylabel("limit speed standard deviation of the ring (m/s)")
    bx.set_title("(b) the ring's speed standard deviation", fontsize=11)
    bx.set_xticks(ks)
    bx.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.15))
    fig.suptitle(describe(scenario) + f"\nsweep {args.sweep}: {key} = "
                 + ", ".join(f"{k:g}" for k in ks), fontsize=9)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def speed_sd(args, out):
    fig, ax = plt.subplots(figsize=(12, 4.8), dpi=args.dpi)
    scenario = None
    for i, run in enumerate(args.run):
        ts, meta = read(run, "timeseries.parquet")
        sc = tomllib.loads(meta["phcf.scenario"])
        scenario = scenario or sc
        counts = [f"{c['count']} {c['name']}" for c in sc.get("fleet", []) if "count" in c]
        v = ts.filter((pl.col("observable") == "speed_variance") & (pl.col("t") > 0)).sort("t")
        t = v["t"].to_numpy()
        colour = COLOURS[i % len(COLOURS)]
        ax.fill_between(t, np.sqrt(v["q05"]), np.sqrt(v["q95"]), color=colour, alpha=0.12,
                        lw=0)
        ax.fill_between(t, np.sqrt(v["q25"]), np.sqrt(v["q75"]), color=colour, alpha=0.3,
                        lw=0)
        ax.plot(t, np.sqrt(v["mean"]), color=colour, lw=1.5,
                label=f"{', '.join(counts) or 'homogeneous'} ({meta['phcf.replicas']} replicas)")
    for y, what in zip(STERN, ("without", "with")):
        ax.axhline(y, color="0.6", lw=1, ls=":")
        ax.text(0.99, y * 1.08, f"Stern et al. 2018, {what} the controlled car: {y} m/s",
                transform=ax.get_yaxis_transform(), ha="right", fontsize=8, color="0.4")
    ax.set_yscale("log")
    ax.set_xlabel("time t (s)")
    ax.set_ylabel("speed standard deviation of the ring √V(t) (m/s)")
    ax.set_xlim(0, scenario["time"]["horizon"])
    ax.set_ylim(0.02, 20)
    ax.legend(fontsize=9, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3, title="line: √(ensemble mean of V); bands: "
              "25–75 % and 5–95 % of √V across replicas", title_fontsize=8)
    ax.set_title(describe(scenario) + "\nV(t) = (1/(N−1)) Σ_n (p_n − p̄)², the variance of "
                 "the speeds over the ring's vehicles at time t", fontsize=9)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--sweep", required=True)
    p.add_argument("--decay", nargs="*", default=[])
    p.add_argument("--run", nargs="*", default=[])
    p.add_argument("--out", required=True)
    p.add_argument("--phcf", help="the phcf binary, for the scheme's theory curve")
    p.add_argument("--dpi", type=int, default=90)
    args = p.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stability(args, out / "stability.png")
    if args.run:
        speed_sd(args, out / "speed-sd.png")


if __name__ == "__main__":
    main()
