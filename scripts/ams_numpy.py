#!/usr/bin/env python3
"""A NumPy peer of `phcf rare`: the same generalised AMS on the same process and event.

Usage: ams_numpy.py [--replicas n] [--runs R] [--x X] [--seed S]
                    [--phcf PATH [--phcf-runs R2]]

The process is the open-loop ring of scenarios/open-loop.toml (N = 20, L = 141, α = 0.5,
β = 1, σ = 1, γ = 0.1, u = 2.05) under the paper's scheme at δt = 0.02 to T = 5 (K = 250
steps), whose mean speed p̄ is an Ornstein–Uhlenbeck AR(1) walk; the event is
max_{k ≤ K} p̄_k > x (default 3.9, p ≈ 4.6·10⁻⁶), the score the running maximum of p̄, k = 1.
The algorithm is phcf's (crates/ensemble/src/rare/ams.rs): the k-th smallest score is the
level, every replica at or below it is killed, each is replaced by a uniformly chosen
survivor cut at its first step above the level and continued on fresh normals (NumPy's
PCG64), p̂ = Π(1 − K_q/n)·(reached)/n. As Python implementations do (stochrare keeps whole
trajectories too), each replica stores its path of states, so a branch needs no replay; the
initial n paths are vectorised over the replicas, a branch steps one (N,) state at a time.

It prints the estimate, its SE over the runs, the wall time per run and the work-normalised
variance, time × (SE/p̂)² × R (the time for relative SE 1). With --phcf it runs
`PATH rare scenarios/open-loop.toml` on the same event, n, k, δt and T with one thread, in
the same process, and prints the ratio of the two work-normalised variances:

    python3 scripts/ams_numpy.py --phcf target/release/phcf
"""
import argparse
import json
import subprocess
import sys
import tempfile
import time

import numpy as np

N, L, ALPHA, BETA, SIGMA, GAMMA, U = 20, 141.0, 0.5, 1.0, 1.0, 0.1, 2.05
DT, K = 0.02, 250


def step(p, g, xi):
    """One step of the paper's scheme on arrays (..., N): speeds, then gaps."""
    a2 = ALPHA * ALPHA
    drift = (GAMMA * (U - p) + BETA * (np.roll(p, -1, -1) - 2 * p + np.roll(p, 1, -1))
             + a2 * (g - np.roll(g, 1, -1)))
    p = p + DT * drift + SIGMA * np.sqrt(DT) * xi
    g = g + DT * (np.roll(p, -1, -1) - p)
    return p, g


def path(p, g, start, x, rng):
    """Continues one state from step `start` to K or the first p̄ > x: the p̄ of each step
    and the states, as lists."""
    ps, gs, means = [p], [g], [p.mean()]
    for _ in range(start, K):
        p, g = step(p, g, rng.standard_normal(N))
        ps.append(p)
        gs.append(g)
        means.append(p.mean())
        if means[-1] > x:
            break
    return ps, gs, means


def ams_run(n, x, rng):
    """One run: (p̂, iterations)."""
    p0, g0 = np.full(N, U), np.full(N, L / N)
    # The initial paths, vectorised over the replicas.
    p, g = np.tile(p0, (n, 1)), np.tile(g0, (n, 1))
    ps, gs, ms = [p], [g], [p.mean(1)]
    alive = np.ones(n, bool)
    for _ in range(K):
        p, g = step(p, g, rng.standard_normal((n, N)))
        ps.append(p)
        gs.append(g)
        ms.append(np.where(alive, p.mean(1), -np.inf))
        alive &= ms[-1] <= x
    ms = np.array(ms)  # (K + 1, n)
    reps = []
    for j in range(n):
        end = K + 1 if alive[j] else int(np.argmax(ms[:, j] > x)) + 1
        reps.append(([a[j] for a in ps[:end]], [a[j] for a in gs[:end]], list(ms[:end, j]), 0))
    scores = np.array([max(r[2]) for r in reps])
    weight, iterations = 1.0, 0
    while True:
        level = np.partition(scores, 0)[0]
        if level >= x:
            break
        killed = np.nonzero(scores <= level)[0]
        iterations += 1
        if len(killed) == n:
            return 0.0, iterations
        weight *= (n - len(killed)) / n
        survivors = np.nonzero(scores > level)[0]
        for j in killed:
            parent = reps[survivors[rng.integers(len(survivors))]]
            b = next(i for i, m in enumerate(parent[2]) if m > level)
            st = parent[3] + b
            ps2, gs2, m2 = path(parent[0][b], parent[1][b], st, x, rng)
            reps[j] = (ps2, gs2, m2, st)
            scores[j] = max(m2)
    return weight * np.count_nonzero(scores > x) / n, iterations


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--replicas", type=int, default=100)
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--x", type=float, default=3.9)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--phcf")
    ap.add_argument("--phcf-runs", type=int, default=40)
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    t0 = time.perf_counter()
    est, its = zip(*(ams_run(a.replicas, a.x, rng) for _ in range(a.runs)))
    wall = time.perf_counter() - t0
    est = np.array(est)
    m, se = est.mean(), est.std(ddof=1) / np.sqrt(a.runs)
    work = wall * (se / m) ** 2 if m > 0 else float("nan")
    print(f"numpy: p = {m:.4e} ± {se:.2e} (rel {se / m:.3f}), {np.mean(its):.0f} iterations, "
          f"{wall / a.runs:.2f} s per run; time × rel. variance = {work:.3g} s")
    if a.phcf:
        with tempfile.TemporaryDirectory() as out:
            cmd = [a.phcf, "rare", "scenarios/open-loop.toml", "--event", f"mean_speed>{a.x}",
                   "--set", f"time.dt={DT}", "--set", f"time.horizon={DT * K}",
                   "--set", "analysis.stationary_from=2", "--replicas", str(a.replicas),
                   "--runs", str(a.phcf_runs), "--threads", "1", "--format", "json",
                   "--quiet", "--out", out]
            t0 = time.perf_counter()
            r = json.loads(subprocess.run(cmd, check=True, capture_output=True).stdout)
            pw = time.perf_counter() - t0
        pm, pse = r["estimate"], r["std_error"]
        pwork = pw * (pse / pm) ** 2
        print(f"phcf:  p = {pm:.4e} ± {pse:.2e} (rel {pse / pm:.3f}), "
              f"{r['mean_iterations']:.0f} iterations, {pw / a.phcf_runs:.3f} s per run; "
              f"time × rel. variance = {pwork:.3g} s (theory {r['theory']:.4e})")
        print(f"ratio numpy / phcf of the time for the same relative error: {work / pwork:.1f}; "
              f"of the time per run (the same algorithm, n and k: the same variance in law): "
              f"{wall / a.runs / (pw / a.phcf_runs):.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
