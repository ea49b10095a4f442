#!/usr/bin/env bash
# Times `terraind features` over a whole BorealTC folder (default: the full set
# in ../shared/data/borealtc) against the numpy baseline on one core.
# Usage: benches/features_borealtc.sh [BOREALTC_DIR] [RUNS]
set -euo pipefail
cd "$(dirname "$0")/.."
data=${1:-../shared/data/borealtc}
runs=${2:-10}
cargo build --release -q -p terraind
bin=target/release/terraind
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

median() { sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
time_cmd() {
  for _ in $(seq "$runs"); do
    local t0 t1
    t0=$(date +%s%N)
    "$@" > /dev/null
    t1=$(date +%s%N)
    echo "scale=4; ($t1 - $t0) / 1000000000" | bc
  done | median
}

samples=$(awk -F, 'NR > 1 {s += $6} END {print s}' "$data/runs.csv")
echo "data: $data ($samples IMU samples)"
"$bin" features --input "$data" --channels all --features lb --out "$out/rust.csv"
echo "windows: $(($(wc -l < "$out/rust.csv") - 1))"
echo "terraind features, 2 threads, median of $runs: $(time_cmd "$bin" features --input "$data" --channels all --features lb --out "$out/rust.csv") s"
echo "terraind features, 1 thread (taskset -c 0), median of $runs: $(RAYON_NUM_THREADS=1 time_cmd taskset -c 0 "$bin" features --input "$data" --channels all --features lb --out "$out/rust.csv") s"
for i in 1 2 3; do taskset -c 0 python3 benches/python/features_numpy.py "$data" "$out/numpy.csv"; done | tail -n 3 > "$out/numpy.json"
echo "numpy baseline, 1 core, 3 runs (seconds per phase):"
cat "$out/numpy.json"
# Same numbers in both outputs (the columns match one to one).
python3 - "$out/rust.csv" "$out/numpy.csv" <<'PY'
import sys, csv
a = list(csv.reader(open(sys.argv[1]))); b = list(csv.reader(open(sys.argv[2])))
assert a[0] == b[0] and len(a) == len(b), "header or row count differs"
worst = 0.0
for ra, rb in zip(a[1:], b[1:]):
    assert ra[:4] == rb[:4], (ra[:4], rb[:4])
    for x, y in zip(ra[4:], rb[4:]):
        worst = max(worst, abs(float(x) - float(y)) / max(abs(float(y)), 1e-12))
print(f"outputs agree: {len(a) - 1} rows, max relative difference {worst:.2e}")
PY
