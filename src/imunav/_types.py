"""Array type aliases shared by every layer (a leaf module: it imports nothing of imunav)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

__all__ = ["BoolArray", "FloatArray", "IntArray"]
