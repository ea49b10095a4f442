#!/usr/bin/env python3
"""The plain scikit-learn line of `terrain-lab clustering`.

Reads a CSV of paths (header `path,f0,...,f{d-1}`; rows of one path
consecutive, in path order), fits on each path
`GaussianMixture(n_components=K, covariance_type="full", random_state=0)` to
the features z-scored on that path (ddof = 1, a constant column to 0, as the
Rust pipeline does), and writes
`path,label` rows (the predicted component of each window, in input order).
The lab scores the labels with its own Hungarian TPR and AMI, so both lines
use the same metric code.

    python3 scripts/sklearn_clustering.py --input paths.csv --k 5 --out labels.csv
"""

import argparse
import csv
import sys

import numpy as np
from sklearn.mixture import GaussianMixture


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--input", required=True)
    ap.add_argument("--k", type=int, required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    data = np.loadtxt(a.input, delimiter=",", skiprows=1, ndmin=2)
    if data.shape[1] < 2:
        print(f"{a.input}: expected path,f0,... columns, got {data.shape[1]}", file=sys.stderr)
        return 2
    paths = data[:, 0].astype(np.int64)
    x = data[:, 1:]
    with open(a.out, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["path", "label"])
        starts = np.flatnonzero(np.r_[True, paths[1:] != paths[:-1]])
        ends = np.r_[starts[1:], len(paths)]
        for s, e in zip(starts, ends):
            xs = x[s:e]
            sd = xs.std(axis=0, ddof=1)
            sd[sd == 0] = 1.0
            z = (xs - xs.mean(axis=0)) / sd
            gm = GaussianMixture(n_components=a.k, covariance_type="full", random_state=0)
            labels = gm.fit_predict(z)
            for l in labels:
                w.writerow([int(paths[s]), int(l)])
    return 0


if __name__ == "__main__":
    sys.exit(main())
