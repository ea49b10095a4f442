#!/usr/bin/env python3
"""The numpy baseline for `terraind features`: the same job done the way a Python
notebook would do it, vectorised.

Reads every run of a BorealTC folder (pandas.read_csv if pandas is installed,
else numpy.loadtxt), cuts windows of 128 with hop 100, computes
abs(rfft)[:64] and the 6-bin log binning of the six channels, and writes the
same CSV columns as `terraind features --channels all --features lb`.

One core: the thread-count variables are set before numpy is imported.
Usage: features_numpy.py BOREALTC_DIR OUT.csv
Prints one line of JSON with the phase timings in seconds.
"""
import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[var] = "1"

import csv  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

try:
    import pandas as pd  # noqa: E402
except ImportError:  # pragma: no cover
    pd = None

M, HOP = 128, 100
CHANNELS = [("ax", "ax"), ("ay", "ay"), ("az", "az"), ("gx", "wx"), ("gy", "wy"), ("gz", "wz")]
EDGES = [0, 1, 2, 4, 8, 16, 32]


def read(path):
    if pd is not None:
        df = pd.read_csv(path)
        return {c: df[col].to_numpy() for c, col in CHANNELS}, df["time"].to_numpy()
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    names = open(path).readline().strip().split(",")
    return {c: data[:, names.index(col)] for c, col in CHANNELS}, data[:, names.index("time")]


def main():
    root, out = sys.argv[1], sys.argv[2]
    t0 = time.perf_counter()
    runs = list(csv.DictReader(open(os.path.join(root, "runs.csv"), newline="")))
    signals = [(r, *read(os.path.join(root, r["imu_file"]))) for r in runs]
    t1 = time.perf_counter()
    blocks = []
    for run, sig, t in signals:
        n_win = (len(t) - M) // HOP + 1
        starts = np.arange(n_win) * HOP
        cols = []
        for c, _ in CHANNELS:
            w = np.lib.stride_tricks.sliding_window_view(sig[c], M)[starts]
            das = np.abs(np.fft.rfft(w, axis=1)[:, : M // 2])
            cols.append(np.stack([das[:, EDGES[i]:EDGES[i + 1]].mean(axis=1) for i in range(6)], axis=1))
        t_ns = np.round(t * 1e9).astype(np.int64)
        blocks.append((run, t_ns[starts], t_ns[starts + M - 1], np.concatenate(cols, axis=1)))
    t2 = time.perf_counter()
    with open(out, "w") as f:
        names = [f"{c}.lb{i}" for c, _ in CHANNELS for i in range(6)]
        f.write("window_start_ns,window_end_ns,run_id,label," + ",".join(names) + "\n")
        for run, s, e, feats in blocks:
            for i in range(len(s)):
                f.write(f"{s[i]},{e[i]},{run['run_id']},{run['terrain']}," + ",".join(repr(float(v)) for v in feats[i]) + "\n")
    t3 = time.perf_counter()
    print(json.dumps({
        "read_s": t1 - t0, "features_s": t2 - t1, "write_s": t3 - t2, "total_s": t3 - t0,
        "windows": int(sum(len(b[1]) for b in blocks)),
        "samples": int(sum(len(t) for _, _, t in signals)),
        "numpy": np.__version__, "pandas": None if pd is None else pd.__version__,
    }))


if __name__ == "__main__":
    main()
