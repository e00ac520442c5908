#!/bin/bash
# Long rings (issue 26): the cost per vehicle-step of a ring of 10⁵ vehicles (8 replicas)
# against the seed's N = 20 (40 000 replicas), the same 1.6·10⁹ vehicle-steps (horizon 2), on
# 2 threads, whole runs interleaved round by round, with the probe's N = 20 in the same rounds,
# and N = 10⁵ under `analysis.transient = "per-record"` (the theory from record to record).
#
# Usage: ROUNDS=3 BEFORE=/path/to/old/phcf scripts/bench_n1e5.sh   (from the repository root;
# the probe built as its README says, into target/probe)
B=${B:-target/release/phcf}
P=${P:-target/probe/release/limit}
out=$(mktemp -d)
w() { /usr/bin/time -f "%e %U" "$@" 2>&1 >/dev/null | tail -1; }
run() {
  w "$1" run scenarios/closed-loop.toml --threads 2 --quiet --force --trajectories 0 \
    --set time.horizon=2 --set analysis.stationary_from=1 --out "$out/r" "${@:2}"
}
for i in $(seq 1 "${ROUNDS:-3}"); do
  for tag in now ${BEFORE:+before}; do
    b=$B; [ "$tag" = before ] && b=$BEFORE
    echo "round $i $tag N=1e5 $(run "$b" --replicas 8 --set road.vehicles=100000 --set road.length=705000)"
    echo "round $i $tag N=20 $(run "$b" --replicas 40000)"
  done
  echo "round $i now N=1e5 per-record $(run "$B" --replicas 8 --set road.vehicles=100000 \
    --set road.length=705000 --set analysis.transient=per-record)"
  echo "round $i probe N=20 $(RAYON_NUM_THREADS=2 w $P step 40000 2000)"
done
rm -rf "$out"
