#!/usr/bin/env python3
"""The NumPy peer of phcf: the seed's scheme vectorised over (replicas, vehicles) arrays.

Usage: bench_numpy.py [--replicas R] [--steps S] [--phcf PATH [--phcf-replicas R2]
                      [--phcf-horizon H] [--threads T ...]]

Runs the paper's closed-loop scenario (Figure 3: N = 20, L = 141, α = 0.5, β = 1, σ = 1,
γ = 1, T = 1, ℓ = 5, δt = 0.001) from the uniform start with the same scheme as phcf-core:

    p⁺ = p + δt [c0 + c_gap Δq − γ p + β (p_{n+1} − 2 p + p_{n−1}) + α² (Δq − Δq_{n−1})]
         + σ √δt ξ,          Δq⁺_n = Δq_n + δt (p⁺_{n+1} − p⁺_n),

every operation on a whole (R, N) array with preallocated buffers (no temporaries in the
loop), the normals from NumPy's default generator (PCG64, ziggurat), and the ensemble means
of the six observables every 100 steps, as phcf records them. It prints vehicle-steps per
second (R · S · N / wall time; NumPy runs these element-wise loops on one core).

With --phcf PATH it then times `PATH run scenarios/closed-loop.toml` in the same process
(wall clock of the whole command: streams, scheme, statistics and Parquet files) on each
--threads value and prints phcf's vehicle-steps per second and the ratio phcf / NumPy:

    python3 scripts/bench_numpy.py --phcf target/release/phcf --threads 1 2
"""
import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

N, L, ALPHA, BETA, SIGMA = 20, 141.0, 0.5, 1.0, 1.0
GAMMA, T_GAP, ELL, DT = 1.0, 1.0, 5.0, 0.001
RECORD_EVERY = 100


def numpy_run(replicas, steps, seed=1):
    """Runs the scheme; returns (vehicle-steps per second, final mean speed)."""
    rng = np.random.default_rng(seed)
    c0, c_gap, a2 = -GAMMA * ELL / T_GAP, GAMMA / T_GAP, ALPHA * ALPHA
    noise = SIGMA * np.sqrt(DT)
    shape = (replicas, N)
    g = np.full(shape, L / N)
    p = np.full(shape, (L / N - ELL) / T_GAP)
    xi, a, t, new = (np.empty(shape) for _ in range(4))
    records = []
    start = time.perf_counter()
    for k in range(1, steps + 1):
        rng.standard_normal(out=xi)
        # a = c0 + c_gap g − γ p
        np.multiply(g, c_gap, out=a)
        a += c0
        np.multiply(p, GAMMA, out=t)
        a -= t
        # + β (p_{n+1} − 2 p + p_{n−1}), the ring closed by the first and last columns
        np.multiply(p, -2.0, out=t)
        t[:, :-1] += p[:, 1:]
        t[:, -1] += p[:, 0]
        t[:, 1:] += p[:, :-1]
        t[:, 0] += p[:, -1]
        t *= BETA
        a += t
        # + α² (g − g_{n−1})
        np.subtract(g, 0.0, out=t)
        t[:, 1:] -= g[:, :-1]
        t[:, 0] -= g[:, -1]
        t *= a2
        a += t
        # p⁺ = p + δt a + σ√δt ξ
        a *= DT
        np.add(p, a, out=new)
        xi *= noise
        new += xi
        # Δq⁺ = Δq + δt (p⁺_{n+1} − p⁺_n)
        np.negative(new, out=t)
        t[:, :-1] += new[:, 1:]
        t[:, -1] += new[:, 0]
        t *= DT
        g += t
        p, new = new, p
        if k % RECORD_EVERY == 0:
            mean = p.mean(axis=1)
            records.append(
                (
                    mean.mean(),
                    p.var(axis=1, ddof=1).mean(),
                    ((g - L / N) ** 2).sum(axis=1).mean() / (N - 1),
                    g.min(axis=1).mean(),
                    p[:, 0].mean(),
                    ((0.5 * (p * p).sum(axis=1) + 0.5 * a2 * (g * g).sum(axis=1)) / N).mean(),
                )
            )
    elapsed = time.perf_counter() - start
    return replicas * steps * N / elapsed, records[-1][0] if records else float("nan")


def phcf_run(exe, replicas, horizon, threads):
    """Times `phcf run` on the closed-loop scenario; returns vehicle-steps per second."""
    scenario = Path(__file__).resolve().parent.parent / "scenarios" / "closed-loop.toml"
    steps = round(horizon / DT)
    with tempfile.TemporaryDirectory() as out:
        cmd = [
            str(exe), "run", str(scenario), "--replicas", str(replicas),
            "--set", f"time.horizon={horizon}", "--set", f"analysis.stationary_from={horizon / 2}",
            "--threads", str(threads), "--out", str(Path(out) / "run"), "--quiet",
        ]
        start = time.perf_counter()
        done = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        elapsed = time.perf_counter() - start
        if done.returncode != 0:
            sys.exit(f"bench_numpy: {' '.join(cmd)} failed:\n{done.stderr}")
    return replicas * steps * N / elapsed


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--replicas", type=int, default=3000, help="NumPy replicas (rows)")
    ap.add_argument("--steps", type=int, default=1000, help="NumPy steps")
    ap.add_argument("--phcf", type=Path, help="the phcf binary to compare with")
    ap.add_argument("--phcf-replicas", type=int, default=4000)
    ap.add_argument("--phcf-horizon", type=float, default=5.0)
    ap.add_argument("--threads", type=int, nargs="+", default=[1])
    args = ap.parse_args()

    rate, pbar = numpy_run(args.replicas, args.steps)
    print(f"numpy {np.__version__}: {args.replicas} replicas x {args.steps} steps x N = {N}: "
          f"{rate:.3e} vehicle-steps/s (final mean speed {pbar:.4f})")
    if args.phcf is None:
        return
    for threads in args.threads:
        phcf = phcf_run(args.phcf, args.phcf_replicas, args.phcf_horizon, threads)
        print(f"phcf run, {args.phcf_replicas} replicas x {round(args.phcf_horizon / DT)} steps, "
              f"{threads} thread(s): {phcf:.3e} vehicle-steps/s, "
              f"ratio phcf/numpy = {phcf / rate:.1f}")


if __name__ == "__main__":
    sys.exit(main())
