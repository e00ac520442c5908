#!/usr/bin/env python3
"""The seed's Figures 1-3 from a phcf run folder with matplotlib, for users who restyle them.

Usage: figures.py RUN_DIR OUT_DIR [--replica R] [--format png[,svg,pdf]]

Writes into OUT_DIR, as `phcf plot` does with plotters:

- spacetime.png: the positions q_n mod L of one replica's vehicles against t, coloured by speed
  (the upper panels of the seed's figures; needs `phcf run --trajectories K`);
- timeseries.png: the mean speed, the speed variance and the speed of vehicle 1 of that replica
  (needs `--per-replica`), beside the ensemble's 5-95 % and 25-75 % bands across replicas
  (mean +- 2 sd for folders written before the quantile columns);
- histogram.png: the final-time histograms of p-bar, p_n - p-bar and the gaps against the
  Gaussian law of the scheme (`theory_density` of histograms.parquet).

Theory in the time series: phcf's own figure draws phcf-theory's exact transient moments of the
scheme, which are not in the Parquet files. This script draws what can be had from the files and
the scenario alone: the continuous-time law of p-bar (an Ornstein-Uhlenbeck process, or a
Brownian motion when gamma = 0; within O(dt) of the scheme), and the theory of the stationary
window average of V from summary.parquet where the deviations converge.
"""
import argparse
import math
import sys
import tomllib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import polars as pl  # noqa: E402
from matplotlib.colors import LinearSegmentedColormap  # noqa: E402

# The speed colours of `phcf plot`: red (slow) through orange, yellow and green to blue (fast).
SPEED = LinearSegmentedColormap.from_list("phcf_speed", [
    (165 / 255, 0, 38 / 255), (230 / 255, 85 / 255, 30 / 255), (240 / 255, 170 / 255, 30 / 255),
    (170 / 255, 200 / 255, 60 / 255), (50 / 255, 160 / 255, 110 / 255),
    (40 / 255, 110 / 255, 185 / 255), (45 / 255, 35 / 255, 140 / 255)])


def fail(msg):
    print(f"figures: {msg}", file=sys.stderr)
    sys.exit(2)


class Run:
    """A run folder: the resolved scenario from the metadata, and the files."""

    def __init__(self, path):
        self.path = Path(path)
        ts = self.path / "timeseries.parquet"
        if not ts.is_file():
            fail(f"{self.path}: not a phcf run folder (no timeseries.parquet)")
        meta = pl.read_parquet_metadata(ts)
        self.scenario = tomllib.loads(meta["phcf.scenario"])
        self.replicas = int(meta["phcf.replicas"])
        self.ts = pl.read_parquet(ts)

    def file(self, name, flag, what):
        path = self.path / name
        if not path.is_file():
            fail(f"{self.path}: no {name}: run with {flag} to draw {what}")
        return path

    def regime(self):
        c = self.scenario["control"]
        if c["kind"] == "none":
            return "uncontrolled, γ = 0"
        if c["kind"] == "open-loop":
            return f"open-loop control $u_n \\equiv x = {c['speed']:g}$, γ = {c['gamma']:g}"
        return (f"closed-loop control $u_n = (\\Delta q_n - \\ell)/T$, γ = {c['gamma']:g}, "
                f"T = {c['time_gap']:g}, ℓ = {c['vehicle_length']:g}")

    def parameters(self):
        s = self.scenario
        m, r = s["model"], s["road"]
        return (f"scenario {s['name']}: N = {r['vehicles']}, L = {r['length']:g}, "
                f"α = {m['alpha']:g}, β = {m['beta']:g}, σ = {m['sigma']:g}, "
                f"δt = {s['time']['dt']:g}; {self.replicas} replicas, seed {s['ensemble']['seed']}")

    def title(self, what):
        return f"{what}: {self.regime()}\n{self.parameters()}"

    def mean_speed_law(self, t):
        """E p-bar(t) and Var p-bar(t) in continuous time from the uniform start (seed, 3.1-3.3)."""
        s = self.scenario
        c, r = s["control"], s["road"]
        n, sigma = r["vehicles"], s["model"]["sigma"]
        if c["kind"] == "none":
            target, gamma = 0.0, 0.0
        elif c["kind"] == "open-loop":
            target, gamma = c["speed"], c["gamma"]
        else:
            target = (r["length"] / n - c["vehicle_length"]) / c["time_gap"]
            gamma = c["gamma"]
        p0 = s.get("initial", {}).get("speed", target)
        if gamma == 0.0:
            return np.full_like(t, p0), sigma**2 * t / n
        mean = target + (p0 - target) * np.exp(-gamma * t)
        var = sigma**2 * (1 - np.exp(-2 * gamma * t)) / (2 * gamma * n)
        return mean, var


def spacetime(run, replica, out):
    traj = pl.read_parquet(run.file("trajectories.parquet", "--trajectories K",
                                    "the space-time diagram"))
    kept = traj["replica"].max() + 1
    traj = traj.filter(pl.col("replica") == replica).sort("vehicle", "t")
    if traj.height == 0:
        fail(f"--replica {replica}: trajectories.parquet holds replicas 0..{kept}")
    speed = traj["speed"].to_numpy()
    lo, hi = np.nanquantile(speed, [0.005, 0.995])
    fig, ax = plt.subplots(figsize=(12, 6.4), dpi=100)
    sc = ax.scatter(traj["t"], traj["position"], c=speed, s=1.5, cmap=SPEED, vmin=lo,
                    vmax=hi, rasterized=True, linewidths=0)
    ax.set_xlim(0, run.scenario["time"]["horizon"])
    ax.set_ylim(0, run.scenario["road"]["length"])
    ax.set_xlabel("time t (model time units)")
    ax.set_ylabel("position $q_n$ mod L (model length units)")
    ax.set_title(run.title(f"Trajectories of replica {replica} on the ring"), fontsize=11)
    fig.colorbar(sc, ax=ax, label="speed $p_n$", pad=0.01)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def timeseries(run, replica, out):
    reps = pl.read_parquet(run.file("replicas.parquet", "--per-replica",
                                    f"the time series of replica {replica}"))
    one = reps.filter(pl.col("replica") == replica).sort("t")
    if one.height == 0:
        fail(f"--replica {replica}: not in replicas.parquet")
    summary_path = run.path / "summary.parquet"
    summary = pl.read_parquet(summary_path) if summary_path.is_file() else None
    fig, axes = plt.subplots(3, 1, figsize=(12, 9.6), dpi=100, sharex=True)
    panels = [
        ("mean_speed", r"mean speed $\bar p(t) = \frac{1}{N}\sum_n p_n$", r"$\bar p$"),
        ("speed_variance", r"speed variance $V(t) = \frac{1}{N-1}\sum_n (p_n - \bar p)^2$", "V"),
        ("vehicle_speed", "speed of vehicle 1, $p_1(t)$", "$p_1$"),
    ]
    t_end = run.scenario["time"]["horizon"]
    for ax, (obs, title, ylabel) in zip(axes, panels):
        ens = run.ts.filter(pl.col("observable") == obs).sort("t")
        t, mean, sd = ens["t"].to_numpy(), ens["mean"].to_numpy(), np.sqrt(ens["variance"])
        if "q05" in ens.columns:  # the quantile columns; mean ± 2 sd in older folders
            ax.fill_between(t, ens["q05"], ens["q95"], color="#7896c8", alpha=0.25, lw=0,
                            label=f"5–95 % of {run.replicas} replicas")
            ax.fill_between(t, ens["q25"], ens["q75"], color="#7896c8", alpha=0.45, lw=0,
                            label="25–75 %")
        else:
            ax.fill_between(t, mean - 2 * sd, mean + 2 * sd, color="#7896c8", alpha=0.35, lw=0,
                            label=f"ensemble mean ± 2 sd across {run.replicas} replicas")
        ax.plot(one["t"], one[obs], color="#1f5ab4", lw=0.8, label=f"replica {replica}")
        ax.plot(t, mean, color="k", lw=0.8, label="ensemble mean")
        if obs in ("mean_speed", "vehicle_speed"):
            law_mean, law_var = run.mean_speed_law(t)
            ax.plot(t, law_mean, "--", color="#d21e1e", lw=1.5,
                    label=r"theory: E$\bar p(t)$, continuous time")
            if obs == "mean_speed":
                for sign in (-1, 1):
                    ax.plot(t, law_mean + sign * 2 * np.sqrt(law_var), ":", color="#d21e1e",
                            lw=1, label=r"theory: E$\bar p$ ± 2 sd" if sign > 0 else None)
        if obs == "speed_variance" and summary is not None:
            row = summary.filter(pl.col("quantity") == "speed_variance_limit_mean")
            if row.height and row["theory"][0] is not None:
                start = run.scenario["analysis"]["stationary_from"]
                ax.hlines(row["theory"][0], start, t_end, colors="#d21e1e", linestyles="--",
                          lw=1.5, label="theory: window mean of E V (summary.parquet)")
        ax.set_title(title, fontsize=11)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.2)
        ax.legend(loc="upper left", fontsize=8, framealpha=0.85)
    axes[-1].set_xlabel("time t (model time units)")
    axes[-1].set_xlim(0, t_end)
    fig.suptitle(run.title(f"Replica {replica}, the ensemble and the theory"), fontsize=11)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def histogram(run, out):
    hist = pl.read_parquet(run.file("histograms.parquet", "a current phcf", "the limit laws"))
    fig, axes = plt.subplots(1, 3, figsize=(15, 5.4), dpi=100)
    panels = [("mean_speed", r"mean speed $\bar p$", r"$\bar p$"),
              ("speed_deviation", r"speed deviations $p_n - \bar p$, all vehicles",
               r"$p_n - \bar p$"),
              ("gap", r"gaps $\Delta q_n$, all vehicles", r"$\Delta q_n$")]
    for ax, (obs, title, xlabel) in zip(axes, panels):
        h = hist.filter(pl.col("observable") == obs).sort("bin_lo")
        lo, hi = h["bin_lo"].to_numpy(), h["bin_hi"].to_numpy()
        ax.bar(lo, h["density"], width=hi - lo, align="edge", color="#7896c8", alpha=0.6,
               label=f"histogram, {h['count'].sum()} values")
        ax.plot(0.5 * (lo + hi), h["theory_density"], color="#d21e1e", lw=1.5,
                label="theory: Gaussian law of the scheme")
        filled = h.filter(pl.col("count") > 0)
        if filled.height:
            pad = 0.1 * (filled["bin_hi"].max() - filled["bin_lo"].min())
            ax.set_xlim(filled["bin_lo"].min() - pad, filled["bin_hi"].max() + pad)
        ax.set_title(title, fontsize=11)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("probability density")
        ax.legend(loc="upper right", fontsize=8)
    horizon = run.scenario["time"]["horizon"]
    fig.suptitle(run.title(f"Distributions at the horizon t = {horizon:g}"), fontsize=11)
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run_dir")
    ap.add_argument("out_dir", type=Path)
    ap.add_argument("--replica", type=int, default=0)
    ap.add_argument("--format", default="png", help="comma-separated: png, svg, pdf")
    args = ap.parse_args()
    run = Run(args.run_dir)
    if not 0 <= args.replica < run.replicas:
        fail(f"--replica {args.replica}: the run has replicas 0..{run.replicas}")
    # Check every input before writing anything.
    run.file("trajectories.parquet", "--trajectories K", "the space-time diagram")
    run.file("replicas.parquet", "--per-replica", f"the time series of replica {args.replica}")
    run.file("histograms.parquet", "a current phcf", "the limit laws")
    args.out_dir.mkdir(parents=True, exist_ok=True)
    for fmt in args.format.split(","):
        for name, draw in [("spacetime", lambda o: spacetime(run, args.replica, o)),
                           ("timeseries", lambda o: timeseries(run, args.replica, o)),
                           ("histogram", lambda o: histogram(run, o))]:
            out = args.out_dir / f"{name}.{fmt}"
            draw(out)
            print(f"wrote {out}")


if __name__ == "__main__":
    main()
