#!/bin/bash
# Parallel efficiency of the two long-ring commands of issue 19 (target 4), this build against
# $BEFORE, in interleaved rounds: the probe on 1 and 2 threads, then for R = 8, N = 10^4 and
# R = 64, N = 1000 this build and $BEFORE on 1 and 2 threads, the probe on 2 threads again.
# Usage: BEFORE=/tmp/phcf-before ROUNDS=6 scripts/bench_theory_par.sh (wall times in s).
cd "$(dirname "$0")/.." || exit 1
BEFORE=${BEFORE:?set BEFORE to the parent build of phcf}
P=target/probe/release/limit
out=$(mktemp -d)
w() { /usr/bin/time -f %e "$@" 2>&1 >/dev/null | tail -1; }
BIG="--replicas 8 --set road.vehicles=10000 --set road.length=70500"
MID="--replicas 64 --set road.vehicles=1000 --set road.length=7050"
COM="--set time.horizon=5 --set analysis.stationary_from=2.5 --quiet --trajectories 0 --force"
for i in $(seq 1 "${ROUNDS:-5}"); do
  l=$(cut -d' ' -f1 /proc/loadavg)
  p1=$(RAYON_NUM_THREADS=1 $P step 1000 5000 | grep -o "wall=[0-9.]*" | cut -d= -f2)
  p2=$(RAYON_NUM_THREADS=2 $P step 1000 5000 | grep -o "wall=[0-9.]*" | cut -d= -f2)
  line="round $i load $l probe $p1 $p2"
  for c in BIG MID; do
    for b in target/release/phcf "$BEFORE"; do
      a=$(w $b run scenarios/closed-loop.toml ${!c} $COM --threads 1 --out $out/1)
      t=$(w $b run scenarios/closed-loop.toml ${!c} $COM --threads 2 --out $out/2)
      line="$line | $c $(basename $b) $a $t"
    done
  done
  p3=$(RAYON_NUM_THREADS=2 $P step 1000 5000 | grep -o "wall=[0-9.]*" | cut -d= -f2)
  echo "$line | probe2 $p3"
done
rm -rf "$out"
