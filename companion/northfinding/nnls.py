"""Non-negative least squares, min ||A x - b|| subject to x >= 0 (Lawson & Hanson 1974, algorithm NNLS).

Here so the estimator's path does not need scipy.optimize at all (importing it costs about 50 MB of
memory, half the service's budget on a Pi Zero 2 W); tests check it against scipy.optimize.nnls.
"""

import numpy as np


def nnls(a, b, max_iter: int | None = None, tol: float | None = None) -> tuple[np.ndarray, float]:
    """(x, residual norm) of min ||a x - b|| with x >= 0; a (m, n), b (m,)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    m, n = a.shape
    if b.shape != (m,):
        raise ValueError(f"nnls: b must have shape ({m},), got {b.shape}")
    max_iter = 3 * n if max_iter is None else max_iter
    tol = 10.0 * max(m, n) * np.finfo(float).eps * np.linalg.norm(a, 1) if tol is None else tol
    x = np.zeros(n)
    passive = np.zeros(n, dtype=bool)
    w = a.T @ (b - a @ x)
    for _ in range(max_iter):
        if passive.all() or np.max(np.where(passive, -np.inf, w)) <= tol:
            break
        passive[int(np.argmax(np.where(passive, -np.inf, w)))] = True
        while True:
            z = np.zeros(n)
            z[passive] = np.linalg.lstsq(a[:, passive], b, rcond=None)[0]
            if np.all(z[passive] > 0):
                x = z
                break
            neg = passive & (z <= 0)
            alpha = np.min(x[neg] / (x[neg] - z[neg]))
            x = x + alpha * (z - x)
            passive &= x > tol
            x[~passive] = 0.0
        w = a.T @ (b - a @ x)
    return x, float(np.linalg.norm(a @ x - b))
