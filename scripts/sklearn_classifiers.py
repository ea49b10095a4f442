#!/usr/bin/env python3
"""Plain scikit-learn baselines on the folds and feature matrices of
`terrain-lab classifiers`.

The lab exports, per feature configuration, one CSV: a header
`fold,run,label,<feature columns>` and one row per window, where `fold` is
the window's test fold of the lab's grouped k-fold (whole runs as groups),
`run` the run index and `label` the class index. This script trains, for
each fold f, on the rows whose fold is not f and predicts the rows whose
fold is f, so that the folds are exactly the lab's. Each model standardises
inside its pipeline (fitted on the training rows only, as the lab's z-score).

    python3 scripts/sklearn_classifiers.py FILE.csv --classes 5 [--models svc,rf]

Prints one JSON object on stdout:
    {"windows": N, "folds": F, "dim": D,
     "models": [{"name": ..., "tpr": ..., "per_class": [...], "fit_s": ...}]}
with `tpr` the average per-class TPR (macro recall over the classes present)
of the pooled out-of-fold predictions, `per_class` the recall of each class
index (null for a class without windows) and `fit_s` the mean fit time per
fold. Exit status 3 when numpy or scikit-learn cannot be imported (the lab
then says the line is absent), 2 on a malformed input file.
"""

import argparse
import json
import sys
import time

MODELS = {
    "svc": 'make_pipeline(StandardScaler(), SVC(C=10, gamma="scale"))',
    "rf": "make_pipeline(StandardScaler(), RandomForestClassifier(n_estimators=200, random_state=0))",
}


def make(name):
    from sklearn.ensemble import RandomForestClassifier
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC

    if name == "svc":
        return make_pipeline(StandardScaler(), SVC(C=10, gamma="scale"))
    if name == "rf":
        return make_pipeline(
            StandardScaler(), RandomForestClassifier(n_estimators=200, random_state=0)
        )
    raise ValueError(name)


def read(path):
    import numpy as np

    with open(path, encoding="utf-8") as f:
        header = f.readline().rstrip("\n").split(",")
        if header[:3] != ["fold", "run", "label"] or len(header) < 4:
            raise ValueError(
                f"{path}: line 1: expected header fold,run,label,<features>, got {','.join(header[:4])}"
            )
        rows = []
        for n, line in enumerate(f, start=2):
            parts = line.rstrip("\n").split(",")
            if len(parts) != len(header):
                raise ValueError(
                    f"{path}: line {n}: {len(parts)} fields, header has {len(header)}"
                )
            try:
                rows.append([float(v) for v in parts])
            except ValueError as e:
                raise ValueError(f"{path}: line {n}: {e}") from None
    if not rows:
        raise ValueError(f"{path}: no rows")
    a = np.array(rows)
    if not np.isfinite(a).all():
        bad = int(np.argwhere(~np.isfinite(a))[0][0]) + 2
        raise ValueError(f"{path}: line {bad}: a value is not finite")
    return a[:, 0].astype(int), a[:, 1].astype(int), a[:, 2].astype(int), a[:, 3:]


def evaluate(name, fold, y, x, classes):
    import numpy as np

    pred = np.full(len(y), -1)
    fit_s = 0.0
    folds = sorted(set(fold.tolist()))
    for f in folds:
        train, test = fold != f, fold == f
        model = make(name)
        t0 = time.perf_counter()
        model.fit(x[train], y[train])
        fit_s += time.perf_counter() - t0
        pred[test] = model.predict(x[test])
    per_class = []
    for c in range(classes):
        n = int((y == c).sum())
        per_class.append(float((pred[y == c] == c).sum() / n) if n else None)
    present = [r for r in per_class if r is not None]
    return {
        "name": f"sklearn {name}",
        "pipeline": MODELS[name],
        "tpr": sum(present) / len(present),
        "per_class": per_class,
        "fit_s": fit_s / len(folds),
    }


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("input", help="feature matrix exported by terrain-lab classifiers")
    p.add_argument("--classes", type=int, required=True, help="number of classes")
    p.add_argument("--models", default="svc,rf", help="comma-separated: svc, rf")
    a = p.parse_args()
    names = [m for m in a.models.split(",") if m]
    for m in names:
        if m not in MODELS:
            print(f"sklearn_classifiers.py: unknown model {m!r} (svc, rf)", file=sys.stderr)
            return 2
    try:
        import numpy  # noqa: F401
        import sklearn
    except ImportError as e:
        print(f"sklearn_classifiers.py: {e} (pip install scikit-learn)", file=sys.stderr)
        return 3
    try:
        fold, _run, y, x = read(a.input)
    except (OSError, ValueError) as e:
        print(f"sklearn_classifiers.py: {e}", file=sys.stderr)
        return 2
    if y.min() < 0 or y.max() >= a.classes:
        print(
            f"sklearn_classifiers.py: {a.input}: label {int(y.max())} outside 0..{a.classes - 1}",
            file=sys.stderr,
        )
        return 2
    out = {
        "sklearn": sklearn.__version__,
        "windows": int(len(y)),
        "folds": len(set(fold.tolist())),
        "dim": int(x.shape[1]),
        "models": [evaluate(m, fold, y, x, a.classes) for m in names],
    }
    json.dump(out, sys.stdout)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
