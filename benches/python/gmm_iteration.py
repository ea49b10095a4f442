#!/usr/bin/env python3
"""Per-iteration cost of scikit-learn's full-covariance GaussianMixture.

The counterpart of `gmm_em/iteration` in crates/terrain-cluster/benches/em.rs:
the same synthetic drive (100 000 windows x 6 features, 5 classes in patches of
40 windows, SplitMix64 + Box-Muller noise, bit-identical to the Rust bench), the
same starting model (member statistics of the true labels, reg_covar = 1e-6),
and one EM iteration = `_e_step(X)` + `_m_step(X, log_resp)`.

Two measurements are printed:

- direct: the median over repeats of one `_e_step` + `_m_step` call pair
  (private sklearn methods, the exact work of one iteration of `fit`), wall and
  process CPU time (the better figure on a loaded machine, comparable with the
  CPU time the Rust bench prints);
- fit difference: (t(fit, max_iter=T2) - t(fit, max_iter=T1)) / (T2 - T1) with
  tol = 0 and the model given through weights_init/means_init/precisions_init,
  which cancels the set-up and the final E-step of `fit`.

Usage, from the workspace root (numpy 2.4.6, scikit-learn 1.9.1):

    python3 benches/python/gmm_iteration.py [--repeats 15] [--threads N]

Thread count: numpy's BLAS may use several threads; the default leaves it as
it is, --threads sets OMP/OPENBLAS/MKL_NUM_THREADS before numpy is imported.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
import warnings

N, D, K, PATCH = 100_000, 6, 5, 40
MASK64 = (1 << 64) - 1


def parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeats", type=int, default=15)
    p.add_argument("--threads", type=int, default=None)
    return p.parse_args()


def main() -> None:
    args = parse()
    if args.threads is not None:
        for v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ[v] = str(args.threads)
    import numpy as np
    import sklearn
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.mixture import GaussianMixture

    def splitmix64(z):
        z = z + np.uint64(0x9E3779B97F4A7C15)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        return z ^ (z >> np.uint64(31))

    def uniform(i):
        return ((splitmix64(i) >> np.uint64(11)).astype(np.float64) + 1.0) * (1.0 / float(1 << 53))

    with np.errstate(over="ignore"):
        i = np.arange(N, dtype=np.int64)
        c = ((i // PATCH) * 3 + (i // (PATCH * 7))) % K
        j = np.arange(D, dtype=np.int64)
        e = 2 * (i[:, None] * D + j[None, :]).astype(np.uint64)
        u1, u2 = uniform(e), uniform(e + np.uint64(1))
    z = np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)
    mean = ((c[:, None] * 7 + j[None, :] * 3) % 5).astype(np.float64)
    X = mean + (1.2 + 0.1 * j[None, :]) * z

    weights = np.array([(c == k).mean() for k in range(K)])
    means = np.array([X[c == k].mean(axis=0) for k in range(K)])
    covs = np.array([np.cov(X[c == k].T, bias=True) + 1e-6 * np.eye(D) for k in range(K)])
    precisions = np.array([np.linalg.inv(s) for s in covs])

    def model(max_iter: int) -> GaussianMixture:
        return GaussianMixture(
            n_components=K,
            covariance_type="full",
            weights_init=weights,
            means_init=means,
            precisions_init=precisions,
            reg_covar=1e-6,
            tol=0.0,
            max_iter=max_iter,
            init_params="random_from_data",
            random_state=0,
        )

    warnings.simplefilter("ignore", ConvergenceWarning)
    gm = model(1).fit(X)
    # Direct timing of one iteration's work.
    gm._initialize(X, None)
    direct = []
    cpu = []
    for _ in range(args.repeats):
        c0 = time.process_time()
        t0 = time.perf_counter()
        _, log_resp = gm._e_step(X)
        gm._m_step(X, log_resp)
        direct.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        gm._initialize(X, None)
    direct.sort()
    cpu.sort()
    # Difference of fits.
    t1, t2 = 2, 12
    diffs = []
    for _ in range(max(3, args.repeats // 5)):
        a = time.perf_counter()
        model(t1).fit(X)
        b = time.perf_counter()
        model(t2).fit(X)
        e2 = time.perf_counter()
        diffs.append(((e2 - b) - (b - a)) / (t2 - t1))
    diffs.sort()
    print(f"# {platform.node()} {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"python {sys.version.split()[0]}, numpy {np.__version__}, sklearn {sklearn.__version__}, "
          f"threads={args.threads or 'default'}")
    print(f"data: {N} x {D}, k = {K}; X[0,:3] = {X[0, :3].tolist()}")
    print(f"direct _e_step+_m_step: median {1e3 * direct[len(direct) // 2]:.2f} ms, "
          f"min {1e3 * direct[0]:.2f} ms over {len(direct)}; "
          f"process CPU time (all threads) median {1e3 * cpu[len(cpu) // 2]:.2f} ms")
    print(f"fit({t2}) - fit({t1}) per iteration: median {1e3 * diffs[len(diffs) // 2]:.2f} ms over {len(diffs)}")


if __name__ == "__main__":
    main()
