#!/usr/bin/env python3
"""Long rings (issue 19, target 4): parallel efficiency and the cost per vehicle-step against N.

Usage: bench_long_rings.py [--phcf PATH] [--before PATH] [--probe PATH] [--rounds K] [--only WHAT]

Every round runs each command once, in the same order (the commands of one round are thus
interleaved with those of the other rounds), and the medians over the rounds are printed:

  eff    `phcf run scenarios/closed-loop.toml --replicas R --set road.vehicles=N
         --set road.length=7.05·N --set time.horizon=5 --set analysis.stationary_from=2.5
         --quiet` on 1 and 2 threads for (R, N) = (64, 1000) and (8, 10⁴): wall and user time,
         the parallel efficiency T(1) / (2 T(2)); with --before, the same for that binary;
         and the probe's own efficiency, `RAYON_NUM_THREADS=1|2 limit step 2000 5000`, in the
         same rounds (what the shared host gave a perfectly parallel program meanwhile).
  cost   the same command on one thread with R · N = 8·10⁴ (4·10⁸ vehicle-steps) for
         N = 20, 100, 1000, 10⁴: ns per vehicle-step, and its ratio to N = 20 (with
         --before, for that binary too);
  probe  `RAYON_NUM_THREADS=1 limit step 4000 5000` (N = 20, the same 4·10⁸ vehicle-steps):
         ns per vehicle-step; printed with the ratio probe / phcf at N = 20.

Wall times are of the whole command (start-up, statistics and Parquet files included); cpu is
the child's user + system time, the steadier figure of a one-thread run on a shared host.
"""
import argparse
import os
import resource
import statistics
import subprocess
import tempfile
import time

STEPS = 5000  # horizon 5 at δt = 0.001


def timed(cmd, env=None):
    """Runs `cmd`; returns (wall seconds, user+system seconds of the child, stdout)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, out.stdout


def phcf(binary, replicas, n, threads, out):
    return [
        binary, "run", "scenarios/closed-loop.toml", "--replicas", str(replicas),
        "--threads", str(threads), "--set", f"road.vehicles={n}",
        "--set", f"road.length={7.05 * n:g}", "--set", "time.horizon=5",
        "--set", "analysis.stationary_from=2.5", "--quiet", "--force", "--out", out,
    ]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--phcf", default="target/release/phcf")
    ap.add_argument("--before", help="a phcf binary to compare with (eff only)")
    ap.add_argument("--probe", default="target/probe/release/limit")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--only", choices=["eff", "cost"], help="one part only")
    a = ap.parse_args()
    out = tempfile.mkdtemp(prefix="phcf-long-rings-")
    jobs = []  # (key, command, env)
    bins = [("now", a.phcf)] + ([("before", a.before)] if a.before else [])
    if a.only in (None, "eff"):
        for r, n in [(64, 1000), (8, 10_000)]:
            for tag, b in bins:
                for t in [1, 2]:
                    jobs.append(((tag, "eff", r, n, t), phcf(b, r, n, t, out), None))
        env2 = [dict(os.environ, RAYON_NUM_THREADS=str(t)) for t in [1, 2]]
        for t in [1, 2]:
            cmd = [a.probe, "step", "2000", str(STEPS)]
            jobs.append((("probe", "eff", 2000, 20, t), cmd, env2[t - 1]))
    if a.only in (None, "cost"):
        for n in [20, 100, 1000, 10_000]:
            for tag, b in bins:
                jobs.append(((tag, "cost", 80_000 // n, n, 1), phcf(b, 80_000 // n, n, 1, out), None))
        env = dict(os.environ, RAYON_NUM_THREADS="1")
        jobs.append((("probe", "cost", 4000, 20, 1), [a.probe, "step", "4000", str(STEPS)], env))
    times = {key: [] for key, _, _ in jobs}
    for k in range(a.rounds):
        for key, cmd, env in jobs:
            wall, cpu, _ = timed(cmd, env)
            times[key].append((wall, cpu))
        print(f"round {k + 1} done; load {os.getloadavg()[0]:.2f}", flush=True)
    for key, v in times.items():
        print(" ".join(str(x) for x in key), "wall", " ".join(f"{w:.3f}" for w, _ in v))
    med = {key: (statistics.median(w for w, _ in v), statistics.median(c for _, c in v))
           for key, v in times.items()}
    for (tag, what, r, n, t), (wall, cpu) in med.items():
        vs = r * n * STEPS
        print(f"{tag:6} {what:4} R={r:<5} N={n:<6} threads={t}  wall {wall:7.3f} s  "
              f"cpu {cpu:7.3f} s  {wall * 1e9 / vs:6.3f} ns/vehicle-step (wall)")
    cases = [(t, r, n) for t, _ in bins for r, n in [(64, 1000), (8, 10_000)]]
    for tag, r, n in cases + [("probe", 2000, 20)]:
        k1, k2 = (tag, "eff", r, n, 1), (tag, "eff", r, n, 2)
        if k1 in med:
            e = med[k1][0] / (2 * med[k2][0])
            best = min(w for w, _ in times[k1]) / (2 * min(w for w, _ in times[k2]))
            print(f"{tag:6} efficiency R={r} N={n}: T1/(2 T2) = {e:.3f} (medians), "
                  f"{best:.3f} (fastest rounds)")
    for tag, _ in bins:
        base = med.get((tag, "cost", 4000, 20, 1))
        if base:
            for n in [20, 100, 1000, 10_000]:
                w, c = med[(tag, "cost", 80_000 // n, n, 1)]
                print(f"{tag:6} cost N={n}: {w / base[0]:.3f} x N=20 (wall), "
                      f"{c / base[1]:.3f} x (cpu)")
            p = med[("probe", "cost", 4000, 20, 1)]
            print(f"{tag:6} probe / phcf at N=20, one thread: {p[0] / base[0]:.3f} (wall), "
                  f"{p[1] / base[1]:.3f} (cpu)")


if __name__ == "__main__":
    main()
