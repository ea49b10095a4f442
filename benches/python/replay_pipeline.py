#!/usr/bin/env python3
"""The Python pipeline beside `terraind --replay`: the same work done the
way a Python notebook would, vectorised where numpy allows.

Reads the IMU channel of an MCAP log with the `mcap` package (header stamp
and the used channels taken straight out of the CDR bytes with numpy, which
is far faster than mcap-ros2-support's generic decoder), frames windows as the
model says, computes the 6-bin log binning of |rfft| per channel with numpy,
z-scores, and computes the GMM classifier's class posteriors with
scikit-learn's GaussianMixture (its parameters set from the model file).
The Bayes filter is left out (a few flops per window).

One core: the thread-count variables are set before numpy is imported.
Usage: replay_pipeline.py LOG.mcap MODEL.json OUT_CLASSES.txt
Prints one line of JSON: phase timings (s), samples, windows, samples/s.
"""
import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[var] = "1"

import json  # noqa: E402
import struct  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import sklearn  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from sklearn.mixture import GaussianMixture  # noqa: E402
from sklearn.preprocessing import StandardScaler  # noqa: E402

EDGES = [0, 1, 2, 4, 8, 16, 32]
# CDR field index of each channel among the 37 doubles (orientation 4,
# covariance 9, angular_velocity 3, covariance 9, linear_acceleration 3, ...).
DOUBLE = {"gx": 13, "gy": 14, "gz": 15, "ax": 25, "ay": 26, "az": 27}


def read_imu(path, channels):
    stamps, values = [], []
    idx = [DOUBLE[c] for c in channels]
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, _channel, message in reader.iter_messages():
            if schema is None or schema.name != "sensor_msgs/msg/Imu":
                continue
            d = message.data
            sec, nsec, n = struct.unpack_from("<iII", d, 4)
            pos = 16 + n
            pos += (8 - (pos - 4) % 8) % 8
            v = np.frombuffer(d, dtype="<f8", count=37, offset=pos)
            stamps.append(sec * 1_000_000_000 + nsec)
            values.append(v[idx])
    return np.asarray(stamps, dtype=np.int64), np.asarray(values)


def main():
    log, model_path, out = sys.argv[1], sys.argv[2], sys.argv[3]
    model = json.load(open(model_path))
    feat = model["features"]
    m, hop, channels = feat["window"], feat["hop"], feat["channels"]
    t0 = time.perf_counter()
    stamps, values = read_imu(log, channels)
    t1 = time.perf_counter()
    n_win = (len(stamps) - m) // hop + 1
    starts = np.arange(n_win) * hop
    cols = []
    for c in range(len(channels)):
        w = np.lib.stride_tricks.sliding_window_view(values[:, c], m)[starts]
        das = np.abs(np.fft.rfft(w, axis=1)[:, : m // 2])
        cols.append(np.stack([das[:, EDGES[i]:EDGES[i + 1]].mean(axis=1) for i in range(6)], axis=1))
    x = np.concatenate(cols, axis=1)
    t2 = time.perf_counter()
    scaler = StandardScaler()
    scaler.mean_ = np.asarray(model["normaliser"]["mean"])
    scaler.scale_ = np.asarray(model["normaliser"]["sd"])
    scaler.var_ = scaler.scale_ ** 2
    scaler.n_features_in_ = x.shape[1]
    z = scaler.transform(x)
    state = model["classifier"]["state"]
    k, d = len(state["classes"]), x.shape[1]
    gm = GaussianMixture(n_components=k, covariance_type="full")
    chol = [np.asarray(c["chol"]).reshape(d, d) for c in state["classes"]]
    gm.weights_ = np.exp(np.asarray(state["log_priors"]))
    gm.means_ = np.asarray([c["mean"] for c in state["classes"]])
    gm.covariances_ = np.asarray([L @ L.T for L in chol])
    gm.precisions_cholesky_ = np.asarray([np.linalg.inv(L).T for L in chol])
    gm.n_features_in_ = d
    post = gm.predict_proba(z)
    classes = post.argmax(axis=1)
    t3 = time.perf_counter()
    with open(out, "w") as f:
        f.write("\n".join(str(int(c)) for c in classes) + "\n")
    print(json.dumps({
        "read_s": t1 - t0, "features_s": t2 - t1, "classify_s": t3 - t2, "total_s": t3 - t0,
        "samples": int(len(stamps)), "windows": int(n_win),
        "samples_per_s": len(stamps) / (t3 - t0),
        "numpy": np.__version__, "sklearn": sklearn.__version__,
    }))


if __name__ == "__main__":
    main()
