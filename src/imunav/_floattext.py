"""Float64 -> shortest-ish round-trip text in numba, for the writers (>= 1e6 rows/s, bounded memory).

Python's ``repr`` is exact and shortest but costs ~0.2-1.3 us per value (10^7 poses: 95 s and all
lines in memory). Here each value is written with the fewest of 15, 16 or 17 significant digits
that provably reads back to the same double: the digits are ``D = round(x * 10**k)`` with the
product computed exactly as a double-double (Dekker's exact product; ``10**k`` exact for k <= 22,
one more exact-operand step for k <= 44), and a candidate is kept only if its residual
``|x * 10**k - D|`` is below half an ulp of ``x`` scaled by ``10**k`` with a 1e-6 relative margin;
17 correctly rounded digits always round-trip. Values this cannot place (|x| >= 1e17, 0 < |x| <
1e-28, non-finite) are left to Python's ``repr`` by the caller (:func:`format_rows` stops there).
Tested value by value against ``float(text) == x`` in tests/test_writers.py.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence

import numpy as np
from numpy.typing import NDArray

from imunav._numba import kernel
from imunav.readers.fastcsv import _two_prod

_POW10 = np.array([float(10**k) for k in range(23)], dtype=np.float64)
_TEN17 = 1e17


@kernel(inline="always")
def _scaled(x: float, k: int, pow10: NDArray[np.float64]) -> tuple[float, float, bool]:
    """``x * 10**k`` as hi + lo (exact for k <= 22; |error| < 1e-30 relative for k <= 44)."""
    if k <= 22:
        hi, lo = _two_prod(x, pow10[k])
        return hi, lo, True
    hi, lo = _two_prod(x, pow10[22])
    h2, l2 = _two_prod(hi, pow10[k - 22])
    l2 += lo * pow10[k - 22]
    s = h2 + l2
    return s, l2 - (s - h2), False


@kernel(inline="always")
def _digits(x: float, pow10: NDArray[np.float64]) -> tuple[np.int64, int]:
    """(D, k) with x == D / 10**k after parsing, fewest of 15-17 digits; k = -999 if not placeable.

    One exact product gives the correctly rounded 17 digits ``D17`` and the residual ``r17``; the
    16- and 15-digit candidates and their residuals follow from them by integer steps
    (``x * 10**(k-1) = (D17 + r17) / 10``), each kept only if it provably reads back to ``x``.
    """
    e = math.floor(math.log10(x))
    m, ex = math.frexp(x)
    ulp = math.ldexp(1.0, ex - 53)
    if m == 0.5:
        ulp *= 0.5  # a power of two: the next double below is half as far (take the narrower side)
    k = 16 - e
    if k < 0 or k > 44:
        return np.int64(0), -999
    hi, lo, _exact = _scaled(x, k, pow10)
    dh = float(np.rint(hi))
    r = (hi - dh) + lo
    adj = float(np.rint(r))  # |lo| reaches a few units once hi > 2**53
    d = np.int64(dh) + np.int64(adj)
    r -= adj
    if d < np.int64(10**16) and k < 44:  # log10 rounded e up (x just below a power of ten)
        k += 1
        hi, lo, _exact = _scaled(x, k, pow10)
        dh = float(np.rint(hi))
        r = (hi - dh) + lo
        adj = float(np.rint(r))
        d = np.int64(dh) + np.int64(adj)
        r -= adj
    best_d, best_k = d, k
    scale = 0.5 * ulp * (pow10[k] if k <= 22 else pow10[22] * pow10[k - 22])
    for _ in range(2):  # 16, then 15 digits
        q = d // 10
        rem = d - 10 * q
        if rem >= 5:
            q += 1
            rem -= 10
        r = (float(rem) + r) * 0.1  # x * 10**(k-1) - q (to ~1e-16 relative: the 1e-6 margin covers it)
        scale *= 0.1
        if not abs(r) < scale * (1.0 - 1e-6):
            break
        d, k = q, k - 1
        best_d, best_k = d, k
    return best_d, best_k


#: 10**i as int64 (i = 0..18) and the two-digit strings "00".."99", for the integer writers.
_POW10_INT = np.array([10**i for i in range(19)], dtype=np.int64)
_PAIRS = np.frombuffer("".join(f"{i:02d}" for i in range(100)).encode(), dtype=np.uint8).copy()


@kernel(inline="always")
def _ndigits(v: np.int64) -> int:
    """Number of decimal digits of ``v >= 0`` (1 for 0); a few compares for the usual 15-17 digits."""
    n = 15
    while n > 1 and v < _POW10_INT[n - 1]:
        n -= 1
    while n < 19 and v >= _POW10_INT[n]:
        n += 1
    return n


@kernel(inline="always")
def _put_pairs(out: NDArray[np.uint8], stop: int, v: np.int64, count: int) -> np.int64:
    """The last ``count`` decimal digits of ``v >= 0`` into ``out[stop - count:stop]``; returns the rest.

    Two digits per division by a constant (compiled to a multiplication), from a table of pairs.
    """
    i = stop
    while count >= 2:
        q = v // 100
        r = v - 100 * q
        out[i - 1] = _PAIRS[2 * r + 1]
        out[i - 2] = _PAIRS[2 * r]
        v = q
        i -= 2
        count -= 2
    if count == 1:
        q = v // 10
        out[i - 1] = 48 + (v - 10 * q)
        v = q
    return v


@kernel(inline="always")
def _put_digits(out: NDArray[np.uint8], stop: int, v: np.int64, count: int) -> np.int64:
    """As :func:`_put_pairs`; more than 8 digits are split in two independent halves first (the
    CPU overlaps their chains of dependent divisions)."""
    if count <= 8:
        return _put_pairs(out, stop, v, count)
    hi = v // 100_000_000
    _put_pairs(out, stop, v - 100_000_000 * hi, 8)
    return _put_pairs(out, stop - 8, hi, count - 8)


@kernel(inline="always")
def _put_int(out: NDArray[np.uint8], pos: int, v: np.int64) -> int:
    """Decimal digits of ``v >= 0`` at ``out[pos]``; returns the next position."""
    n = _ndigits(v)
    _put_digits(out, pos + n, v, n)
    return pos + n


@kernel(inline="always")
def _put_float(out: NDArray[np.uint8], pos: int, x: float, pow10: NDArray[np.float64]) -> int:  # noqa: PLR0911
    """Write ``x``; returns the next position, or -1 when Python must format it."""
    if x == 0.0:
        if math.copysign(1.0, x) < 0:
            out[pos] = 45
            pos += 1
        out[pos] = 48
        out[pos + 1] = 46
        out[pos + 2] = 48
        return pos + 3
    if not math.isfinite(x):
        return -1
    a = abs(x)
    if a >= _TEN17 or a < 1e-28:
        return -1
    d, k = _digits(a, pow10)
    if k == -999:
        return -1
    while k >= 8 and d % 100_000_000 == 0:
        d //= 100_000_000
        k -= 8
    while k > 0 and d % 10 == 0:
        d //= 10
        k -= 1
    if x < 0:
        out[pos] = 45
        pos += 1
    n = _ndigits(d)
    if k <= 0:  # an integer: digits, zeros, ".0" (as repr)
        pos = _put_int(out, pos, d)
        for _ in range(-k):
            out[pos] = 48
            pos += 1
        out[pos] = 46
        out[pos + 1] = 48
        return pos + 2
    if k - n > 4:  # tiny: d.ddde-XX
        start = pos
        pos = _put_int(out, pos + 1, d)
        out[start] = out[start + 1]
        out[start + 1] = 46
        if n == 1:
            out[pos] = 48
            pos += 1
        exp10 = n - 1 - k
        out[pos] = 101
        out[pos + 1] = 45
        pos += 2
        e = -exp10
        if e < 10:
            out[pos] = 48
            pos += 1
        return _put_int(out, pos, np.int64(e))
    if n > k:  # iii.fff: the n digits from the right, the point k digits from the end
        end = pos + n  # index of the last digit once the point is in
        point = end - k
        d = _put_digits(out, end + 1, d, k)
        out[point] = 46
        _put_digits(out, point, d, n - k)
        return end + 1
    out[pos] = 48  # 0.000ddd
    out[pos + 1] = 46
    pos += 2
    for _ in range(k - n):
        out[pos] = 48
        pos += 1
    return _put_int(out, pos, d)


@kernel
def _format_rows(
    table: NDArray[np.float64],
    is_int: NDArray[np.bool_],
    sep: int,
    start: int,
    out: NDArray[np.uint8],
    pow10: NDArray[np.float64],
) -> tuple[int, int]:
    """Rows ``start..`` of ``table`` as text lines into ``out``; columns with ``is_int`` as integers.

    Returns ``(next_row, bytes_written)``; stops before a row with a value it cannot place, or
    when ``out`` may not hold another row (``32 * cols`` bytes are kept free).
    """
    n, m = table.shape
    pos = 0
    need = 32 * m
    row = start
    while row < n and pos + need <= out.size:
        p = pos
        for c in range(m):
            if c:
                out[p] = sep
                p += 1
            x = table[row, c]
            if is_int[c] and 0.0 <= x < 1e18 and x == math.floor(x):
                p = _put_int(out, p, np.int64(x))
            else:
                p = _put_float(out, p, x, pow10)
            if p < 0:
                return row, pos
        out[p] = 10
        pos = p + 1
        row += 1
    return row, pos


def format_rows(
    table: NDArray[np.float64], sep: str, int_cols: Sequence[int] = (), *, chunk_rows: int = 1 << 16
) -> Iterator[bytes]:
    """Yield the text of ``table``: one line per row, ``sep`` between values.

    Columns ``int_cols`` hold whole numbers >= 0 (flags, counts) and are written without a
    decimal point. Bytes chunks of at most ``chunk_rows`` rows: memory stays bounded whatever the
    table's length.
    """
    table = np.ascontiguousarray(table, dtype=np.float64)
    n, m = table.shape
    is_int = np.zeros(m, dtype=np.bool_)
    is_int[list(int_cols)] = True
    buf = np.empty(min(max(n, 1), chunk_rows) * 32 * m + 64, dtype=np.uint8)
    row = 0
    while row < n:
        nxt, size = _format_rows(table, is_int, ord(sep), row, buf, _POW10)
        if size:
            yield buf[:size].tobytes()
        if nxt == row:  # a value only Python can write: this one row the slow way
            values = table[row].tolist()
            words = [str(int(v)) if is_int[c] and v.is_integer() else repr(v) for c, v in enumerate(values)]
            yield (sep.join(words) + "\n").encode()
            nxt = row + 1
        row = nxt
