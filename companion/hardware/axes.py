"""Mounting of a sensor chip in the S-frame (x forward, y right, z down): a signed axis permutation.

`("x", "-y", "-z")` means S-frame x = chip x, S-frame y = -chip y, S-frame z = -chip z (a chip lying
face up). Only proper rotations are accepted: a left-handed mapping is a wiring or config mistake.
"""

import numpy as np

_AXES = {"x": 0, "y": 1, "z": 2}


def mounting_matrix(spec) -> np.ndarray:
    """3x3 matrix M with v_S = M v_chip; raises ValueError naming what is wrong with `spec`."""
    if not isinstance(spec, (list, tuple)) or len(spec) != 3:
        raise ValueError(f"axes must list three chip axes for S-frame x, y, z, e.g. [x, -y, -z]; got {spec!r}")
    m = np.zeros((3, 3))
    for row, item in enumerate(spec):
        text = str(item).strip().lower()
        sign = -1.0 if text.startswith("-") else 1.0
        name = text.lstrip("+-")
        if name not in _AXES:
            raise ValueError(f"axes[{row}] = {item!r}: expected x, y or z with an optional sign")
        m[row, _AXES[name]] = sign
    if not np.allclose(np.abs(m).sum(axis=0), 1.0):
        raise ValueError(f"axes {list(spec)!r}: each chip axis must appear exactly once")
    if np.linalg.det(m) < 0:
        raise ValueError(f"axes {list(spec)!r} is left-handed (a mirror): check the sign of one axis")
    return m
