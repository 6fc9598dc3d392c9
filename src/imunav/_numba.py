"""The one place that imports numba, so every kernel is compiled the same way (cached on disk)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import numba

F = TypeVar("F", bound=Callable[..., Any])


def kernel(func: F) -> F:
    """Compile ``func`` with numba in nopython mode, cached on disk so the cost is paid once."""
    return numba.njit(cache=True, nogil=True, fastmath=False)(func)  # type: ignore[no-any-return]
