#!/usr/bin/env python3
"""Held-out class posteriors of a plain scikit-learn SVC on the folds of
`terrain-lab filter`, for the report to filter (issue #13: the plain
scikit-learn line beside the lab's own classifiers).

Input: the CSV `terrain-lab` exports (header `fold,run,label,<features>`,
one row per window, `fold` the window's test fold of the lab's grouped
k-fold by run; see scripts/sklearn_classifiers.py). For each fold f the
pipeline `make_pipeline(StandardScaler(), SVC(C=10, gamma="scale",
probability=True, random_state=0))` is fitted on the rows whose fold is
not f and gives `predict_proba` of the rows whose fold is f, so every
posterior is of a window whose run was held out. (`probability=True` is
scikit-learn's Platt scaling of the one-vs-one SVMs, fitted by its own
internal 5-fold CV over windows: the posteriors the issue's user saw.)

    python3 scripts/sklearn_posteriors.py IN.csv --classes 5 --out POST.csv

Writes POST.csv: header `p0,...,p{k-1}` and one row per input row, in the
input's order (a class absent from a fold's training rows gets 0). Prints
one JSON object on stdout: {"sklearn": version, "windows": N, "folds": F,
"dim": D, "pipeline": ..., "fit_s": mean fit time per fold}. Exit status 3
when numpy or scikit-learn cannot be imported, 2 on a malformed input.
"""

import argparse
import json
import sys
import time

PIPELINE = 'make_pipeline(StandardScaler(), SVC(C=10, gamma="scale", probability=True, random_state=0))'


def read(path):
    """(fold, label, features) of an exported matrix; the reader (and its
    errors naming file and line) is scripts/sklearn_classifiers.py's."""
    import os

    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from sklearn_classifiers import read as read_export

    fold, _run, label, x = read_export(path)
    return fold, label, x


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("input", help="feature matrix exported by terrain-lab filter")
    p.add_argument("--classes", type=int, required=True, help="number of classes")
    p.add_argument("--out", required=True, help="posterior CSV to write")
    a = p.parse_args()
    try:
        import numpy as np
        import sklearn
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler
        from sklearn.svm import SVC
    except ImportError as e:
        print(f"sklearn_posteriors.py: {e} (pip install scikit-learn)", file=sys.stderr)
        return 3
    try:
        fold, y, x = read(a.input)
    except (OSError, ValueError) as e:
        print(f"sklearn_posteriors.py: {e}", file=sys.stderr)
        return 2
    k = a.classes
    if y.min() < 0 or y.max() >= k:
        print(f"sklearn_posteriors.py: {a.input}: label {int(y.max())} outside 0..{k - 1}", file=sys.stderr)
        return 2
    post = np.zeros((len(y), k))
    folds = sorted(set(fold.tolist()))
    fit_s = 0.0
    for f in folds:
        train, test = fold != f, fold == f
        model = make_pipeline(StandardScaler(), SVC(C=10, gamma="scale", probability=True, random_state=0))
        t0 = time.perf_counter()
        model.fit(x[train], y[train])
        fit_s += time.perf_counter() - t0
        proba = model.predict_proba(x[test])
        cols = model.classes_.astype(int)
        block = np.zeros((int(test.sum()), k))
        block[:, cols] = proba
        post[test] = block
    with open(a.out, "w", encoding="utf-8") as out:
        out.write(",".join(f"p{c}" for c in range(k)) + "\n")
        for row in post:
            out.write(",".join(repr(float(v)) for v in row) + "\n")
    json.dump(
        {
            "sklearn": sklearn.__version__,
            "windows": int(len(y)),
            "folds": len(folds),
            "dim": int(x.shape[1]),
            "pipeline": PIPELINE,
            "fit_s": fit_s / len(folds),
        },
        sys.stdout,
    )
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
