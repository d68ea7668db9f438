"""Three-axis values as the dataclasses hold them: a typed (x, y, z) of floats."""

from collections.abc import Iterable


def vec3(values: Iterable) -> tuple[float, float, float]:
    """(x, y, z) of three numbers (a list, a tuple, a numpy array); ValueError if there are not three."""
    x, y, z = (float(v) for v in values)
    return x, y, z
