#!/bin/bash
# The noise (issue 26): the seed's closed loop (1000 replicas, 10⁴ steps, 2 threads) under the
# Gaussian, two-point and three-point increments with the AVX-512 kernel, and Gaussian and
# two-point with PHCF_KERNEL=avx2, whole runs interleaved round by round with the probe's
# `limit step 1000 10000` (the same 2·10⁸ vehicle-steps). Prints wall seconds per run.
#
# Usage: ROUNDS=7 scripts/bench_noise.sh   (from the repository root; the probe built as its
# README says, into target/probe)
B=${B:-target/release/phcf}
P=${P:-target/probe/release/limit}
out=$(mktemp -d)
w() { local TIMEFORMAT=%3R; { time "$@" >/dev/null 2>&1; } 2>&1; }
run() {
  w "$B" run scenarios/closed-loop.toml --replicas 1000 --set time.horizon=10 \
    --set analysis.stationary_from=5 --threads 2 --quiet --trajectories 0 --force \
    --out "$out/r" "$@"
}
for i in $(seq 1 "${ROUNDS:-7}"); do
  echo "round $i probe $(RAYON_NUM_THREADS=2 w $P step 1000 10000)" \
    "gaussian $(run)" "two-point $(run --set time.noise=two-point)" \
    "three-point $(run --set time.noise=three-point)" \
    "avx2-gaussian $(PHCF_KERNEL=avx2 run)" \
    "avx2-two-point $(PHCF_KERNEL=avx2 run --set time.noise=two-point)"
done
rm -rf "$out"
