#!/usr/bin/env python3
"""One drive -> other drives with plain scikit-learn (issue 12), the baseline
line of docs/results/transfer.md.

Reads a window-feature CSV written by `terraind features` (columns
window_start_ns, window_end_ns, run_id, label, features...). Repetition i
trains on the i-th longest run of every terrain (ties in the file's order,
wrapping for terrains with fewer runs) and tests on every other run, exactly as
`cargo run --release -p terrain-filter --example transfer` does. The model is
StandardScaler + SVC(C=10, gamma="scale") (scikit-learn's defaults apart from
C); with --sd-floor R the scaler's sd is floored at R*|mean| first (the
normaliser of terrain-filter's classifiers, R = 0.01). Prints one line per
repetition and the mean, average per-class TPR (balanced accuracy).

    python3 scripts/sklearn_transfer.py FEATURES.csv [--reps 5] [--sd-floor 0.01]
"""

import argparse
import csv
import sys

import numpy as np
import sklearn
from sklearn.metrics import balanced_accuracy_score
from sklearn.svm import SVC


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("features")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--sd-floor", type=float, default=0.0)
    ap.add_argument("--c", type=float, default=10.0)
    a = ap.parse_args()
    runs, labels, rows = [], [], []
    with open(a.features, newline="") as f:
        r = csv.reader(f)
        header = next(r)
        first = header.index("label") + 1
        for line in r:
            if not line[first - 1]:
                continue
            runs.append(line[header.index("run_id")])
            labels.append(line[first - 1])
            rows.append([float(v) for v in line[first:]])
    x = np.array(rows)
    runs = np.array(runs)
    labels = np.array(labels)
    runs_of = {}
    for run, lab in zip(runs, labels):
        runs_of.setdefault(lab, [])
        if run not in runs_of[lab]:
            runs_of[lab].append(run)
    length = {r: int((runs == r).sum()) for r in set(runs)}
    for v in runs_of.values():
        v.sort(key=lambda r: -length[r])  # stable: ties keep the file's order
    total = 0.0
    for rep in range(a.reps):
        train_runs = {v[rep % len(v)] for v in runs_of.values()}
        tr = np.isin(runs, list(train_runs))
        mean = x[tr].mean(axis=0)
        sd = x[tr].std(axis=0, ddof=1)
        sd = np.maximum(sd, a.sd_floor * np.abs(mean))
        sd[sd == 0] = 1.0
        z = (x - mean) / sd
        svc = SVC(C=a.c, gamma="scale").fit(z[tr], labels[tr])
        tpr = balanced_accuracy_score(labels[~tr], svc.predict(z[~tr]))
        print(f"sklearn-svc\t{rep}\t{tpr:.4f}\t{','.join(sorted(train_runs))}")
        total += tpr
    print(
        f"sklearn-svc\tmean\t{total / a.reps:.4f}\tSVC(C={a.c:g}, gamma='scale') "
        f"sd_floor={a.sd_floor:g} scikit-learn {sklearn.__version__}"
    )


if __name__ == "__main__":
    sys.exit(main())
