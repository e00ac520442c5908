#!/usr/bin/env python3
"""Check a phcf run folder with Polars and pyarrow: columns, types, metadata, one statistic.

Usage: check_output.py RUN_DIR
Exits non-zero with a message on the first problem.
"""
import math
import sys
import tomllib
from pathlib import Path

import polars as pl
import pyarrow.parquet as pq

SCHEMAS = {
    "timeseries.parquet": {"t": pl.Float64, "observable": pl.String, "count": pl.UInt64,
                           "mean": pl.Float64, "variance": pl.Float64, "min": pl.Float64,
                           "max": pl.Float64, "q05": pl.Float64, "q25": pl.Float64,
                           "q50": pl.Float64, "q75": pl.Float64, "q95": pl.Float64},
    "summary.parquet": {"quantity": pl.String, "estimate": pl.Float64, "std_error": pl.Float64,
                        "theory": pl.Float64, "z": pl.Float64, "theory_kind": pl.String},
    "histograms.parquet": {"observable": pl.String, "bin_lo": pl.Float64, "bin_hi": pl.Float64,
                           "count": pl.UInt64, "density": pl.Float64,
                           "theory_density": pl.Float64},
    "trajectories.parquet": {"replica": pl.UInt64, "t": pl.Float64, "vehicle": pl.UInt32,
                             "position": pl.Float64, "speed": pl.Float64},
    "replicas.parquet": {"replica": pl.UInt64, "t": pl.Float64, "mean_speed": pl.Float64,
                         "speed_variance": pl.Float64, "gap_variance": pl.Float64,
                         "min_gap": pl.Float64, "vehicle_speed": pl.Float64,
                         "energy": pl.Float64},
}
KEYS = ["phcf.version", "phcf.scenario", "phcf.seed", "phcf.replicas", "phcf.shard"]
OBSERVABLES = ["mean_speed", "speed_variance", "gap_variance", "min_gap", "vehicle_speed",
               "energy"]


def fail(msg):
    print(f"check_output: {msg}", file=sys.stderr)
    sys.exit(1)


def main(run):
    run = Path(run)
    metas = {}
    for name, schema in SCHEMAS.items():
        path = run / name
        if not path.exists():
            if name in ("trajectories.parquet", "replicas.parquet"):
                continue
            fail(f"{path} is missing")
        df = pl.read_parquet(path)
        if dict(df.schema) != schema:
            fail(f"{name}: schema {dict(df.schema)} != {schema}")
        file_meta = pl.read_parquet_metadata(path)  # the file's key-value metadata (Polars)
        schema_meta = {k.decode(): v.decode()
                       for k, v in (pq.read_schema(path).metadata or {}).items()}  # pyarrow
        for key in KEYS:
            if key not in file_meta:
                fail(f"{name}: {key} missing from the file metadata")
            if schema_meta.get(key) != file_meta[key]:
                fail(f"{name}: {key} differs between the file and the Arrow schema metadata")
        metas[name] = {k: file_meta[k] for k in KEYS}
    if len({tuple(m.items()) for m in metas.values()}) != 1:
        fail("the files of one run carry different metadata")
    meta = metas["timeseries.parquet"]
    scenario = tomllib.loads(meta["phcf.scenario"])
    replicas = int(meta["phcf.replicas"])
    if scenario["ensemble"]["replicas"] != replicas:
        fail("phcf.replicas differs from the scenario's ensemble.replicas")

    ts = pl.read_parquet(run / "timeseries.parquet")
    if sorted(ts["observable"].unique().to_list()) != sorted(OBSERVABLES):
        fail(f"observables {ts['observable'].unique().to_list()}")
    if ts.filter(pl.col("t") == 0.0)["count"].to_list() != [replicas] * len(OBSERVABLES):
        fail("every replica must count at t = 0")

    # One statistic from the files: the final-time Var[p̄] across replicas from
    # replicas.parquet must equal the one in timeseries.parquet (same numbers, two paths).
    reps_path = run / "replicas.parquet"
    if reps_path.exists():
        reps = pl.read_parquet(reps_path)
        t_end = reps["t"].max()
        var_py = reps.filter(pl.col("t") == t_end)["mean_speed"].var()
        var_rs = ts.filter((pl.col("t") == t_end) & (pl.col("observable") == "mean_speed"))[
            "variance"].item()
        if abs(var_py - var_rs) > 1e-9 * max(1.0, abs(var_rs)):
            fail(f"Var[p̄(T)] from replicas.parquet {var_py} != timeseries.parquet {var_rs}")
        print(f"{run.name}: Var[p̄(t={t_end})] = {var_rs:.6g} (Polars recomputes {var_py:.6g})")
        # The quantile columns: one of the values, of rank within 0.5 % of ceil(phi n).
        final = reps.filter(pl.col("t") == t_end)["speed_variance"]
        row = ts.filter((pl.col("t") == t_end) & (pl.col("observable") == "speed_variance"))
        n = final.len()
        for q, phi in [("q05", 0.05), ("q25", 0.25), ("q50", 0.5), ("q75", 0.75), ("q95", 0.95)]:
            v = row[q].item()
            below, upto = (final < v).sum(), (final <= v).sum()
            r = max(1, math.ceil(phi * n))
            if not (below + 1 <= r + 0.005 * n and upto >= r - 0.005 * n):
                fail(f"{q} of V(t={t_end}) = {v}: ranks {below + 1}..{upto}, target {r}")
    summary = pl.read_parquet(run / "summary.parquet")
    kinds = set(summary["theory_kind"].drop_nulls().to_list())
    if not kinds <= {"exact", "scheme", "linearised"}:
        fail(f"theory_kind values {sorted(kinds)}")
    if summary.filter(pl.col("theory").is_null() != pl.col("theory_kind").is_null()).height:
        fail("theory_kind must be null exactly where theory is")
    print(summary)
    print(f"{run.name}: OK ({replicas} replicas, metadata in file and schema)")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        fail("usage: check_output.py RUN_DIR")
    main(sys.argv[1])
