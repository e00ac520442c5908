#!/bin/bash
# Interleaved timings: probe, phcf EM, phcf BAOAB dt=0.001, phcf BAOAB dt=0.05 (2e8 vehicle-steps each).
P=./target/release/phcf
S=./scenarios/closed-loop.toml
t() { local s=$(date +%s.%N); "$@" >/dev/null 2>&1; echo "$(echo "$(date +%s.%N) - $s" | bc)"; }
for round in $(seq 1 ${ROUNDS:-3}); do
  a=$(RAYON_NUM_THREADS=2 ./target/probe/release/limit step 1000 10000 | grep -o "wall=[0-9.]*" | cut -d= -f2)
  b=$(t $P run $S --replicas 1000 --set time.horizon=10 --set analysis.stationary_from=5 --threads 2 --quiet --force --out /tmp/ia)
  c=$(t $P run $S --replicas 1000 --set time.horizon=10 --set analysis.stationary_from=5 --set time.scheme=baoab --threads 2 --quiet --force --out /tmp/ib)
  d=$(t $P run $S --replicas 1000 --set time.dt=0.05 --set time.horizon=500 --set time.record_every=5 --set analysis.stationary_from=250 --set time.scheme=baoab --threads 2 --quiet --force --out /tmp/ic)
  echo "round $round probe=$a em=$b baoab001=$c baoab05=$d load=$(cut -d' ' -f1 /proc/loadavg)"
done
