#!/bin/bash
# Parallel efficiency of one phcf command on a shared host, gated by the probe.
#
# Usage: B=target/release/phcf TRIES=8 scripts/bench_long_rings_gated.sh PHCF_RUN_ARGS…
#
# Each try runs the probe on 1 and 2 threads (`limit step 1000 5000`), the phcf command
# `$B run scenarios/closed-loop.toml PHCF_RUN_ARGS --threads 1` and `--threads 2`, and the
# probe on 2 threads again, and prints the wall times and the efficiencies T1 / (2 T2) of phcf
# and of the probe before and after. A try counts when the probe had two cores on both sides
# (its efficiencies ≥ 0.9): on a host shared with other builds, the others' runs only show the
# contention. Build the probe first (../shared/probe/README.md).
cd "$(dirname "$0")/.." || exit 1
P=target/probe/release/limit
B=${B:-target/release/phcf}
out=$(mktemp -d)
w() { /usr/bin/time -f %e "$@" 2>&1 >/dev/null | tail -1; }
for i in $(seq 1 "${TRIES:-8}"); do
  p1=$(RAYON_NUM_THREADS=1 $P step 1000 5000 | grep -o "wall=[0-9.]*" | cut -d= -f2)
  p2=$(RAYON_NUM_THREADS=2 $P step 1000 5000 | grep -o "wall=[0-9.]*" | cut -d= -f2)
  a=$(w "$B" run scenarios/closed-loop.toml "$@" --threads 1 --quiet --force --out "$out/1")
  b=$(w "$B" run scenarios/closed-loop.toml "$@" --threads 2 --quiet --force --out "$out/2")
  p3=$(RAYON_NUM_THREADS=2 $P step 1000 5000 | grep -o "wall=[0-9.]*" | cut -d= -f2)
  python3 -c "
a, b, p1, p2, p3 = $a, $b, $p1, $p2, $p3
e, q2, q3 = a / (2 * b), p1 / (2 * p2), p1 / (2 * p3)
ok = 'counts' if min(q2, q3) >= 0.9 else 'contended'
print(f'try $i: phcf T1 {a:.2f} T2 {b:.2f} eff {e:.3f}; probe eff {q2:.3f} {q3:.3f}: {ok}')"
done
rm -rf "$out"
