"""Input checks shared by every layer. None of them relies on ``assert``."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hea_opt.errors import InvalidInputError


def finite_scalar(field: str, value: Any) -> float:
    """Return ``value`` as a finite float, or raise :class:`InvalidInputError`.

    Booleans and strings are refused: ``True`` is not a pressure.
    """
    if isinstance(value, bool | str | bytes) or value is None:
        raise InvalidInputError(field, f"expected a finite number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(field, f"expected a finite number, got {value!r}") from exc
    if not math.isfinite(x):
        raise InvalidInputError(field, f"must be finite, got {x}")
    return x


def positive_scalar(field: str, value: Any) -> float:
    """Finite and strictly positive."""
    x = finite_scalar(field, value)
    if x <= 0.0:
        raise InvalidInputError(field, f"must be > 0, got {x}")
    return x


def in_range(field: str, value: Any, lo: float, hi: float) -> float:
    """Finite and inside the closed interval [lo, hi]."""
    x = finite_scalar(field, value)
    if not lo <= x <= hi:
        raise InvalidInputError(field, f"must be in [{lo}, {hi}], got {x}")
    return x


def finite_array(field: str, value: Any, ndim: int | None = None) -> NDArray[np.float64]:
    """Return ``value`` as a float64 array with every element finite.

    The error names the first bad index.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(field, f"expected numbers, got {value!r}") from exc
    if ndim is not None and arr.ndim != ndim:
        raise InvalidInputError(field, f"expected {ndim}-d array, got shape {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        index: Any = idx[0] if len(idx) == 1 else idx
        raise InvalidInputError(field, f"must be finite, got {arr[idx]}", index=index)
    return arr
