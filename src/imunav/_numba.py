"""The one place that imports numba, so every kernel is compiled the same way (cached on disk).

numba's on-disk cache is keyed on the decorated function's own file only: a kernel that inlines
a helper from another module keeps its old machine code after that helper changes. The cache
therefore lives in a folder named after a hash of every source file of the package (and the
numba version): any change to the package starts a fresh cache. The folder is
``$IMUNAV_CACHE_DIR`` or ``~/.cache/imunav``; where it cannot be written, numba's default
(``__pycache__`` beside the sources) is used.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path
from typing import Any, TypeVar, cast, overload

import numba
import numpy as np

F = TypeVar("F", bound=Callable[..., Any])


@lru_cache(maxsize=1)
def cache_dir() -> str | None:
    """The numba cache folder for this exact package source, or None if it cannot be written."""
    digest = hashlib.sha256(numba.__version__.encode())
    for path in sorted(Path(__file__).parent.rglob("*.py")):
        digest.update(path.read_bytes())
    root = os.environ.get("IMUNAV_CACHE_DIR") or os.path.join(os.path.expanduser("~"), ".cache", "imunav")
    folder = os.path.join(root, f"numba-{digest.hexdigest()[:16]}")
    try:
        os.makedirs(folder, exist_ok=True)
        probe = os.path.join(folder, f".probe-{os.getpid()}")
        with open(probe, "w", encoding="ascii") as f:
            f.write("ok")
        os.remove(probe)
    except OSError:
        return None
    return folder


def _compile(func: F, options: dict[str, Any]) -> F:
    config: Any = numba.config  # numba's config module: its attributes are set at run time
    folder = cache_dir()
    previous = config.CACHE_DIR
    if folder is not None:
        config.CACHE_DIR = folder  # read when the dispatcher's cache locator is made
    try:
        compiled: Any = numba.njit(cache=True, nogil=True, fastmath=False, **options)(func)
    finally:
        config.CACHE_DIR = previous
    return cast(F, compiled)


@overload
def kernel(func: F, /) -> F: ...
@overload
def kernel(*, inline: str = "never") -> Callable[[F], F]: ...
def kernel(func: F | None = None, /, *, inline: str = "never") -> F | Callable[[F], F]:
    """Compile ``func`` with numba in nopython mode, cached on disk so the cost is paid once.

    Use as ``@kernel`` or ``@kernel(inline="always")`` (numba's inlining of small helpers).
    """
    options: dict[str, Any] = {} if inline == "never" else {"inline": inline}
    if func is not None:
        return _compile(func, options)
    return lambda f: _compile(f, options)


def entry_point(dispatcher: Callable[..., Any], *example_args: Any) -> Callable[..., Any]:
    """The compiled version of ``dispatcher`` for the types of ``example_args``, called directly.

    Skips numba's per-call type dispatch (~0.35 us of a ~1 us call with nine arguments), for a
    per-sample call from Python. The caller must then pass exactly these types: arrays are not
    checked by the compiled entry point (floats are converted as ``float()`` would).
    """
    disp: Any = dispatcher
    typeof: Any = numba.typeof
    sig = tuple(typeof(a) for a in example_args)
    disp.compile(sig)  # loads it from the on-disk cache when it is there
    return cast(Callable[..., Any], disp.overloads[sig].entry_point)


@kernel(inline="always")
def fdiv(a: float, b: float) -> float:
    """``a / b`` (IEEE, the same bits) without Python's ZeroDivisionError check.

    Used in the per-sample code: the check's raise path keeps numba from pruning the reference
    counting of the inlined state arrays, which then costs an atomic increment/decrement pair and
    an opaque call (forcing every value through memory) per sample. A zero divisor gives inf/nan,
    which the output records reject.
    """
    return np.divide(a, b)  # type: ignore[no-any-return]


@kernel(inline="always")
def ring_index(k: int, w: int) -> int:
    """``k % w`` for k >= 0, w > 0, without the zero-divisor check (see :func:`fdiv`)."""
    return np.remainder(k, w)  # type: ignore[no-any-return]
