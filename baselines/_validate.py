"""Input checks shared by the analytic model: clear ``ValueError`` instead of silent NaN."""

from __future__ import annotations

from typing import Any

import numpy as np


def as_vector(name: str, value: Any, size: int = 2) -> np.ndarray:
    """``value`` as a finite float array of shape ``(size,)``.

    Raises:
        ValueError: naming ``name``, if the shape is wrong or an entry is not finite.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} = {value!r}: must be {size} numbers") from exc
    if arr.shape != (size,):
        raise ValueError(f"{name} has shape {arr.shape}: expected ({size},)")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} = {arr.tolist()}: every entry must be finite")
    return arr
