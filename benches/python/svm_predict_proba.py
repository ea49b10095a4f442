#!/usr/bin/env python3
"""scikit-learn's SVC(probability=True).predict_proba per window, the counterpart
of `cargo bench -p terrain-filter --bench svm` (crates/terrain-filter/benches/svm.rs).

Same model: LB features of every 128-sample window (hop 100) of a BorealTC
folder, z-scored with ddof=1 (terrain-dsp ZScore), SVC(kernel="rbf", C=10,
gamma=1/d, probability=True, random_state=0), trained on all windows; queries
cycle through the same windows. Two numbers per feature set:

- single: one predict_proba call per window (the streaming case the Rust bench
  times: one window in, one posterior out), median over rounds;
- batch: predict_proba on all windows at once, divided by their number (no
  per-call Python overhead; LIBSVM's own cost per window).

Wall-clock medians over rounds, the thread CPU time (time.thread_time, robust to
time slicing on a shared machine), and the best 20-window batch (the least
disturbed; compare with the Rust bench's best-of-20 CPU-time line).

Features are computed with numpy exactly as scripts/fixtures/dsp_golden.py
(window t = samples [100t, 100t+128), LB = bin means of |rfft|[:32]), or read
from a CSV made by `terraind features ... --features lb` (--features-csv).

Run from the workspace root:
  python3 benches/python/svm_predict_proba.py [--data ../shared/data/borealtc]
"""
import argparse
import csv
import os
import platform
import time
import warnings

import numpy as np
import sklearn
from sklearn.svm import SVC

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
M, HOP = 128, 100
AXES = [("ax", "ax"), ("ay", "ay"), ("az", "az"), ("gx", "wx"), ("gy", "wy"), ("gz", "wz")]
EDGES = [0, 1, 2, 4, 8, 16, 32]

warnings.filterwarnings("ignore", category=FutureWarning)  # SVC(probability=True) in 1.9


def default_data():
    full = os.path.join(ROOT, "..", "shared", "data", "borealtc")
    if os.path.exists(os.path.join(full, "runs.csv")):
        return full
    return os.path.join(ROOT, "data", "borealtc-mini")


def lb_windows(data_dir):
    """LB of all six axes per window, labels (sorted terrain names), as terrain-eval."""
    with open(os.path.join(data_dir, "runs.csv"), newline="") as f:
        runs = list(csv.DictReader(f))
    classes = sorted({r["terrain"] for r in runs})
    feats, labels = [], []
    for run in runs:
        with open(os.path.join(data_dir, run["imu_file"]), newline="") as f:
            rows = list(csv.DictReader(f))
        sig = np.array([[float(r[col]) for _, col in AXES] for r in rows])
        n_win = (len(sig) - M) // HOP + 1
        for t in range(max(n_win, 0)):
            a = np.abs(np.fft.rfft(sig[HOP * t : HOP * t + M], axis=0)[: M // 2])
            lb = np.stack([a[EDGES[i] : EDGES[i + 1]].mean(0) for i in range(6)], axis=1)
            feats.append(lb.ravel())  # channel-major: ax.lb0..5, ay.lb0..5, ...
            labels.append(classes.index(run["terrain"]))
    return np.array(feats), np.array(labels)


def csv_windows(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    x = np.array([[float(v) for v in r[4:]] for r in body])
    names = [r[3] for r in body]
    classes = sorted(set(names))
    assert header[4:] == [f"{ch}.lb{i}" for ch, _ in AXES for i in range(6)], "need --channels all --features lb"
    return x, np.array([classes.index(n) for n in names])


def time_model(x, y, rounds, n_single):
    z = (x - x.mean(0)) / np.where(x.std(0, ddof=1) > 0, x.std(0, ddof=1), 1.0)
    d = z.shape[1]
    t0 = time.perf_counter()
    model = SVC(kernel="rbf", C=10.0, gamma=1.0 / d, probability=True, random_state=0).fit(z, y)
    fit_s = time.perf_counter() - t0
    n_single = min(n_single, len(z))
    model.predict_proba(z[:1])  # warm-up
    single, single_cpu, batch, batch_cpu, best20 = [], [], [], [], float("inf")
    for _ in range(rounds):
        c0, t0 = time.thread_time(), time.perf_counter()
        for i in range(n_single):
            model.predict_proba(z[i : i + 1])
        single.append((time.perf_counter() - t0) / n_single)
        single_cpu.append((time.thread_time() - c0) / n_single)
        c0, t0 = time.thread_time(), time.perf_counter()
        model.predict_proba(z)
        batch.append((time.perf_counter() - t0) / len(z))
        batch_cpu.append((time.thread_time() - c0) / len(z))
        # Best short batch: on a shared machine, the one least disturbed.
        for i in range(0, len(z) - 20, 20):
            t0 = time.perf_counter()
            model.predict_proba(z[i : i + 20])
            best20 = min(best20, (time.perf_counter() - t0) / 20)
    us = lambda v: float(np.median(v) * 1e6)
    return {
        "d": d,
        "windows": len(z),
        "n_sv": int(model.n_support_.sum()),
        "fit_s": fit_s,
        "single_us": us(single),
        "single_cpu_us": us(single_cpu),
        "batch_us": us(batch),
        "batch_cpu_us": us(batch_cpu),
        "best20_us": best20 * 1e6,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default=default_data(), help="BorealTC folder (with runs.csv)")
    ap.add_argument("--features-csv", help="`terraind features --channels all --features lb` output instead")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--single", type=int, default=500, help="windows per single-call round")
    args = ap.parse_args()
    x, y = csv_windows(args.features_csv) if args.features_csv else lb_windows(args.data)
    print(f"python {platform.python_version()}, numpy {np.__version__}, scikit-learn {sklearn.__version__}")
    print(f"data: {args.features_csv or os.path.normpath(args.data)}: {len(y)} windows, {y.max() + 1} classes")
    for name, cols in [("lb_az_d6", slice(12, 18)), ("lb_all_d36", slice(0, 36))]:
        r = time_model(x[:, cols], y, args.rounds, args.single)
        print(
            f"{name}: d={r['d']}, {r['n_sv']} support vectors, fit {r['fit_s']:.2f} s; "
            f"predict_proba per window: single call {r['single_us']:.1f} us "
            f"(cpu {r['single_cpu_us']:.1f}), batch {r['batch_us']:.1f} us "
            f"(cpu {r['batch_cpu_us']:.1f}), best 20-window batch {r['best20_us']:.1f} us"
        )


if __name__ == "__main__":
    main()
