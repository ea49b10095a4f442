#!/usr/bin/env python3
"""Where the SVM's held-out TPR goes: a scikit-learn replica of our SVM's
probability path on the matrices of `terrain-lab classifiers --export DIR`.

Per outer fold (the lab's, whole runs), on the training rows: a z-score
(`std`: plain; `floor`: our normaliser's sd floor of 1 % of |mean|), then per
class pair an RBF SVC (C = 10, gamma = 1/d), a Platt sigmoid fitted the
LIBSVM way on decision values of an internal 5-fold CV whose folds are
`shuffled` (LIBSVM), `group` (whole runs, seeded) or `blocks` (contiguous
time blocks per class), and Wu-Lin-Weng coupling (exact); the argmax of the
coupled posterior is scored by average per-class TPR of the pooled
out-of-fold predictions. `vote_*` is SVC's own one-vs-one vote.

    python3 scripts/svm_platt_folds.py DIR/config1.csv SEED SCHEME

prints one line per variant: name, TPR, per-class TPR. Used for
docs/results/classifiers-notes.md (why the SVM's Platt folds default to the
shuffle).
"""
import os, sys, time

import numpy as np
from sklearn.svm import SVC
from sklearn.preprocessing import StandardScaler
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from sklearn_classifiers import read

def platt(dec, y):  # LIBSVM sigmoid_train, y in {+1,-1}
    prior1 = (y > 0).sum(); prior0 = len(y) - prior1
    hi = (prior1 + 1.0) / (prior1 + 2.0); lo = 1.0 / (prior0 + 2.0)
    t = np.where(y > 0, hi, lo)
    A = 0.0; B = np.log((prior0 + 1.0) / (prior1 + 1.0))
    def fval(A, B):
        f = dec * A + B
        return np.sum(np.where(f >= 0, t * f + np.log1p(np.exp(-f)), (t - 1) * f + np.log1p(np.exp(f))))
    fv = fval(A, B)
    for it in range(100):
        f = dec * A + B
        p = np.where(f >= 0, np.exp(-f) / (1 + np.exp(-f)), 1 / (1 + np.exp(f)))
        q = 1 - p
        d2 = p * q
        h11 = 1e-12 + np.sum(dec * dec * d2); h22 = 1e-12 + np.sum(d2); h21 = np.sum(dec * d2)
        d1 = t - p
        g1 = np.sum(dec * d1); g2 = np.sum(d1)
        if abs(g1) < 1e-5 and abs(g2) < 1e-5: break
        det = h11 * h22 - h21 * h21
        dA = -(h22 * g1 - h21 * g2) / det; dB = -(-h21 * g1 + h11 * g2) / det
        gd = g1 * dA + g2 * dB
        step = 1.0
        while step >= 1e-10:
            nA = A + step * dA; nB = B + step * dB
            nf = fval(nA, nB)
            if nf < fv + 1e-4 * step * gd:
                A, B, fv = nA, nB, nf; break
            step /= 2
        else:
            break
    return A, B

def couple(r):  # r[i,j] = P(i | i or j); exact Wu-Lin-Weng method 2
    k = r.shape[0]
    Q = np.zeros((k, k))
    for i in range(k):
        for j in range(k):
            if i != j:
                Q[i, i] += r[j, i] ** 2
                Q[i, j] = -r[j, i] * r[i, j]
    M = np.zeros((k + 1, k + 1)); M[:k, :k] = Q; M[:k, k] = 1; M[k, :k] = 1
    rhs = np.zeros(k + 1); rhs[k] = 1
    p = np.linalg.solve(M, rhs)[:k]
    p = np.clip(p, 0, None)
    return p / p.sum()

def tpr(y, pred, k):
    rs = [np.mean(pred[y == c] == c) for c in range(k) if (y == c).any()]
    return np.mean(rs), rs

def zfloor(xtr, xte, rel):
    m = xtr.mean(0); s = xtr.std(0)
    s = np.maximum(s, rel * np.abs(m))
    s[s == 0] = 1
    return (xtr - m) / s, (xte - m) / s

def internal_dec(xp, yp, gp, scheme, rng, gamma):
    n = len(yp); folds = np.zeros(n, int)
    if scheme == 'blocks':
        for cls in (1, -1):
            idx = np.where(yp == cls)[0]
            m = len(idx)
            for f in range(5): folds[idx[f * m // 5:(f + 1) * m // 5]] = f
    elif scheme == 'shuffled':
        perm = rng.permutation(n)
        for f in range(5): folds[perm[f * n // 5:(f + 1) * n // 5]] = f
    else:
        ids = np.unique(gp); order = rng.permutation(len(ids)); size = {g: (gp == g).sum() for g in ids}
        fr = np.zeros(5)
        fog = {}
        for o in order:
            b = int(np.argmin(fr)); fog[ids[o]] = b; fr[b] += size[ids[o]]
        folds = np.array([fog[g] for g in gp])
    dec = np.zeros(n)
    for f in range(5):
        tr = folds != f
        if len(np.unique(yp[tr])) < 2:
            dec[~tr] = yp[tr][0] if tr.any() else 0; continue
        m = SVC(C=10, gamma=gamma).fit(xp[tr], yp[tr])
        dec[~tr] = m.decision_function(xp[~tr])
    return dec

path = sys.argv[1]; k = 5
fold, run, y, x = read(path)
d = x.shape[1]; gamma = 1.0 / d
res = {}
scheme_arg = sys.argv[3]
allpred = {f'vote_{n}': np.zeros(len(y), int) - 1 for n in ('std', 'floor')}
allpred.update({f'platt_{scheme_arg}_{n}': np.zeros(len(y), int) - 1 for n in ('std', 'floor')})
t0 = time.time()
for f in np.unique(fold):
    tr = fold != f; te = fold == f
    for norm in ['std', 'floor']:
        xtr, xte = zfloor(x[tr], x[te], 0.0 if norm == 'std' else 0.01)
        m = SVC(C=10, gamma=gamma, decision_function_shape='ovo').fit(xtr, y[tr])
        allpred['vote_' + norm][te] = m.predict(xte)
        ytr = y[tr]; gtr = run[tr]
        for scheme in [scheme_arg]:
            rng = np.random.default_rng(int(sys.argv[2]))
            R = np.zeros((te.sum(), k, k))
            for i in range(k):
                for j in range(i + 1, k):
                    sel = (ytr == i) | (ytr == j)
                    yp = np.where(ytr[sel] == i, 1, -1)
                    dec = internal_dec(xtr[sel], yp, gtr[sel], {'shuf':'shuffled','group':'group','blocks':'blocks'}[scheme], rng, gamma)
                    A, B = platt(dec, yp)
                    mm = SVC(C=10, gamma=gamma).fit(xtr[sel], yp)
                    dte = mm.decision_function(xte)
                    pij = 1 / (1 + np.exp(np.clip(A * dte + B, -500, 500)))
                    pij = np.clip(pij, 1e-7, 1 - 1e-7)
                    R[:, i, j] = pij; R[:, j, i] = 1 - pij
            allpred[f'platt_{scheme}_{norm}'][te] = [np.argmax(couple(R[t])) for t in range(te.sum())]
    print('fold', f, 'done', round(time.time() - t0), flush=True)
for key, p in allpred.items():
    a, rs = tpr(y, p, k)
    print(f'{key:20s} {a:.3f}', ' '.join(f'{r:.3f}' for r in rs))
