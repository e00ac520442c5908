#!/usr/bin/env python3
"""A worked example of reading a phcf run folder with Polars.

Usage: analyze.py RUN_DIR [--band-out FILE.parquet]

Prints the run's metadata (version, seed, replicas, shard, the resolved scenario), the final-time
ensemble means and quantiles of timeseries.parquet, the summary (estimates beside theory), then:

- the 5 %, 50 % and 95 % quantiles of the speed variance V(t) across replicas at every record
  time, a band that, unlike mean ± 2 sd, never goes below 0 and shows the skew of V: from the
  columns q05, q50, q95 of timeseries.parquet (rank error <= 0.5 %), or, in folders written
  before those columns, computed from replicas.parquet (`phcf run --per-replica`);
- from replicas.parquet, a statistic phcf does not write: the share of replicas in which some
  gap Δq_n has become negative (a vehicle passed through its leader, which the linear model
  allows) by the horizon, and the median time of the first one.

With --band-out the quantile band is written as Parquet (columns t, q05, q50, q95).
"""
import argparse
import sys
import tomllib
from pathlib import Path

import polars as pl

QUANTILES = ["q05", "q25", "q50", "q75", "q95"]


def fail(msg):
    print(f"analyze: {msg}", file=sys.stderr)
    sys.exit(2)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--band-out", type=Path, help="write the V(t) quantile band as Parquet")
    args = ap.parse_args()
    run = args.run_dir
    ts_path = run / "timeseries.parquet"
    if not ts_path.is_file():
        fail(f"{run}: not a phcf run folder (no timeseries.parquet)")

    # The metadata: Polars reads the file's key-value metadata.
    meta = pl.read_parquet_metadata(ts_path)
    scenario = tomllib.loads(meta["phcf.scenario"])
    print(f"run folder    {run}")
    for key in ["phcf.version", "phcf.seed", "phcf.replicas", "phcf.shard"]:
        print(f"{key:<13} {meta[key]}")
    print("phcf.scenario (the resolved TOML):")
    for line in meta["phcf.scenario"].strip().splitlines():
        print(f"    {line}")
    model, time = scenario["model"], scenario["time"]
    road, control = scenario["road"], scenario["control"]
    print(f"\n{scenario['name']}: control {control['kind']}, N = {road['vehicles']}, "
          f"L = {road['length']}, alpha = {model['alpha']}, beta = {model['beta']}, "
          f"sigma = {model['sigma']}, dt = {time['dt']}, horizon = {time['horizon']}")

    ts = pl.read_parquet(ts_path)
    t_end = ts["t"].max()
    final = (ts.filter(pl.col("t") == t_end)
             .with_columns(std_error=(pl.col("variance") / pl.col("count")).sqrt())
             .select("observable", "count", "mean", "std_error", "min", "max",
                     *[q for q in QUANTILES if q in ts.columns]))
    with pl.Config(tbl_rows=-1, tbl_cols=-1, tbl_width_chars=120, float_precision=6):
        print(f"\nensemble at t = {t_end} (timeseries.parquet):")
        print(final)
        summary_path = run / "summary.parquet"
        if summary_path.is_file():
            print("\nsummary.parquet (estimates beside theory):")
            print(pl.read_parquet(summary_path))

    # 1. The 5-95 % quantile band of V(t) across replicas, at every record time.
    reps_path = run / "replicas.parquet"
    v = pl.col("speed_variance")
    if "q05" in ts.columns:
        band = (ts.filter(pl.col("observable") == "speed_variance")
                .select("t", "q05", "q50", "q95", "mean").sort("t"))
        source = "timeseries.parquet"
    elif reps_path.is_file():  # a folder written before the quantile columns
        band = (pl.scan_parquet(reps_path).group_by("t")
                .agg(q05=v.quantile(0.05, "linear"), q50=v.quantile(0.50, "linear"),
                     q95=v.quantile(0.95, "linear"), mean=v.mean())
                .sort("t").collect())
        source = "replicas.parquet"
    else:
        band = None
    if band is not None:
        every = max(1, band.height // 10)
        with pl.Config(tbl_rows=-1, float_precision=4):
            print(f"\nspeed variance V(t) across replicas: 5 %, 50 %, 95 % quantiles and mean "
                  f"(every tenth of the run, from {source}):")
            print(band.gather_every(every))
        if args.band_out:
            band.select("t", "q05", "q50", "q95").write_parquet(args.band_out)
            print(f"wrote {args.band_out}")

    if not reps_path.is_file():
        print(f"\n{run}: no replicas.parquet: run with --per-replica for the share of replicas "
              "with a negative gap")
        return
    reps = pl.scan_parquet(reps_path)

    # 2. The first time each replica has a negative gap (min_gap < 0), if ever.
    first = (reps.filter(pl.col("min_gap") < 0)
             .group_by("replica")
             .agg(pl.col("t").min().alias("first_negative_gap"))
             .collect())
    replicas = reps.select(pl.col("replica").n_unique()).collect().item()
    share = first.height / replicas
    print(f"\nreplicas with a negative gap by t = {t_end}: {first.height} of {replicas} "
          f"({100 * share:.1f} %)", end="")
    if first.height:
        print(f", the first at median t = {first['first_negative_gap'].median():.1f}")
    else:
        print()


if __name__ == "__main__":
    main()
