"""Numeric delimited text -> float64 table: a fast numba scanner and a plain Python reference.

The fast path (:func:`_scan`) reads the raw bytes once, parses the numbers it needs with an
exact-when-possible decimal conversion and stops at the first line it does not understand.
The rest of the file from that line on goes through the reference path (:func:`parse_slow`,
Python ``float``), which also decides what is wrong and whether a repair is safe. So the fast path
never changes a result, it only makes the common case quick.

Accuracy of the fast conversion: a value with at most 15-16 significant digits (mantissa <= 2**53)
and a decimal exponent within +-22 is converted exactly (one correctly rounded IEEE operation on
exact operands, Clinger's fast path); other values are computed in double-double arithmetic
(Dekker's exact product, steps of the exact 10**22) and rounded once, which makes them equal to
``float(text)`` except, very rarely, 1 ulp off next to a rounding tie. Exponents beyond +-280 go to
the reference path.
Digits beyond the 19th are dropped (relative change < 1e-18); 19-digit integers (ns stamps) are
exact up to the one rounding of ``float(int)``. Tested against the reference in
tests/test_readers_csv.py.

Measured on a 3.6 M-row EuRoC csv (502 MB, 17-digit values) on a shared 2-core VM:
``np.loadtxt`` 5.3 s, ``np.fromstring(sep=",")`` 6.2 s, this scanner 1.2 s of compute per core;
``read()`` end to end 2.4-2.8 s (file read 0.27 s, the rest is page faults of the fresh arrays).
Since then: a large file is memory-mapped, not read (csvlog), and the output is sized from the
first 64 kB and grown when short instead of counting the lines first (two passes of 0.12 s):
1.5-1.9 s end to end on an idle machine.
"""

from __future__ import annotations

import mmap
import os
import re
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from imunav._numba import kernel
from imunav.errors import ReaderError

#: A file's bytes: read, or a read-only memory map of a large file.
Data = bytes | mmap.mmap

# Exact doubles 10**k for k = 0..308 (float(10**k) is correctly rounded).
_POW10 = np.array([float(10**k) for k in range(309)], dtype=np.float64)
_MIN_CHUNK = 16 * 1024 * 1024
_MAX_DIGITS = 19  # a uint64 holds 19 decimal digits without overflow

_SPACE, _CR, _TAB, _LF = 32, 13, 9, 10
_MINUS, _PLUS, _DOT, _E, _LOWER_E, _HASH = 45, 43, 46, 69, 101, 35


@kernel(inline="always")
def _two_prod(a: float, b: float) -> tuple[float, float]:
    """Dekker: ``a * b == hi + lo`` exactly (no FMA needed)."""
    hi = a * b
    c = 134217729.0 * a  # 2**27 + 1
    a_hi = c - (c - a)
    a_lo = a - a_hi
    c = 134217729.0 * b
    b_hi = c - (c - b)
    b_lo = b - b_hi
    lo = ((a_hi * b_hi - hi) + a_hi * b_lo + a_lo * b_hi) + a_lo * b_lo
    return hi, lo


@kernel(inline="always")
def _dd_mul(a_hi: float, a_lo: float, p: float) -> tuple[float, float]:
    """Double-double ``(a_hi + a_lo) * p``, renormalised."""
    hi, lo = _two_prod(a_hi, p)
    lo += a_lo * p
    s = hi + lo
    return s, lo - (s - hi)


@kernel(inline="always")
def _dd_div(a_hi: float, a_lo: float, p: float) -> tuple[float, float]:
    """Double-double ``(a_hi + a_lo) / p`` (one Newton correction), renormalised."""
    q = a_hi / p
    hi, lo = _two_prod(q, p)
    q_lo = (((a_hi - hi) - lo) + a_lo) / p
    s = q + q_lo
    return s, q_lo - (s - q)


@kernel(inline="always")
def _to_double(m: np.uint64, e10: int, pow10: NDArray[np.float64]) -> float:
    """``m * 10**e10`` as a double: exact on Clinger's fast path, else via double-double steps."""
    x = float(m)
    if m <= np.uint64(9007199254740992) and -22 <= e10 <= 22:  # 2**53: one correctly rounded op
        return float(x * pow10[e10] if e10 >= 0 else x / pow10[-e10])
    r = 0.0  # m - float(m), exactly (|r| <= 1024)
    if x < 18446744073709551615.0:
        xm = np.uint64(x)
        r = float(m - xm) if m >= xm else -float(xm - m)
    hi = x + r
    lo = r - (hi - x)
    k = e10 if e10 >= 0 else -e10
    while k > 22:  # 10**22 is the largest exact power of ten
        hi, lo = _dd_mul(hi, lo, 1e22) if e10 >= 0 else _dd_div(hi, lo, 1e22)
        k -= 22
    hi, lo = _dd_mul(hi, lo, pow10[k]) if e10 >= 0 else _dd_div(hi, lo, pow10[k])
    return float(hi + lo)


@kernel
def _scan(
    buf: NDArray[np.uint8],
    pos: int,
    end: int,
    line_no: int,
    delim: int,
    col_slot: NDArray[np.int64],
    out: NDArray[np.float64],
    out_line: NDArray[np.int64],
    pow10: NDArray[np.float64],
) -> tuple[int, int, int]:
    """Parse lines in ``buf[pos:end]``: (rows, offset of the first bad line or -1, its line no).

    When ``out`` is full before ``end`` the offset is ``-2 - (offset of the next line)``.
    """
    n = end
    ncols = col_slot.size
    ws = delim == _SPACE
    row = 0
    while pos < n:
        line_start = pos
        p = pos
        while p < n and (buf[p] == _SPACE or buf[p] == _CR or (buf[p] == _TAB and delim != _TAB)):
            p += 1
        if p >= n:
            return row, -1, line_no
        if buf[p] == _HASH:  # a comment line counts as blank
            while p < n and buf[p] != _LF:
                p += 1
        if p >= n:
            return row, -1, line_no
        if buf[p] == _LF:  # blank line
            pos = p + 1
            line_no += 1
            continue
        if row >= out.shape[0]:
            return row, -2 - line_start, line_no  # full: the caller grows ``out`` and resumes here
        ok = True
        for c in range(ncols):
            while p < n and (buf[p] == _SPACE or (buf[p] == _TAB and delim != _TAB)):
                p += 1
            slot = col_slot[c]
            if slot < 0:
                while p < n and buf[p] != delim and buf[p] != _LF and not (ws and buf[p] == _TAB):
                    p += 1
            else:
                neg = False
                if p < n and (buf[p] == _MINUS or buf[p] == _PLUS):
                    neg = buf[p] == _MINUS
                    p += 1
                m = np.uint64(0)
                nsig = 0
                ndig = 0
                e10 = 0
                while p < n and buf[p] >= 48 and buf[p] <= 57:
                    if nsig < _MAX_DIGITS:
                        m = m * np.uint64(10) + np.uint64(buf[p] - 48)
                        if m > np.uint64(0):
                            nsig += 1
                    else:
                        e10 += 1
                    ndig += 1
                    p += 1
                if p < n and buf[p] == _DOT:
                    p += 1
                    while p < n and buf[p] >= 48 and buf[p] <= 57:
                        if nsig < _MAX_DIGITS:
                            m = m * np.uint64(10) + np.uint64(buf[p] - 48)
                            e10 -= 1
                            if m > np.uint64(0):
                                nsig += 1
                        ndig += 1
                        p += 1
                if ndig == 0:
                    ok = False
                    break
                if p < n and (buf[p] == _E or buf[p] == _LOWER_E):
                    p += 1
                    eneg = False
                    if p < n and (buf[p] == _MINUS or buf[p] == _PLUS):
                        eneg = buf[p] == _MINUS
                        p += 1
                    ev = 0
                    ne = 0
                    while p < n and buf[p] >= 48 and buf[p] <= 57:
                        if ev < 100000:
                            ev = ev * 10 + (int(buf[p]) - 48)
                        ne += 1
                        p += 1
                    if ne == 0:
                        ok = False
                        break
                    e10 += -ev if eneg else ev
                if m == np.uint64(0):
                    v = 0.0
                elif e10 > 280 or e10 < -280:
                    ok = False  # overflow or subnormal territory: leave it to float()
                    break
                else:
                    v = _to_double(m, e10, pow10)
                out[row, slot] = -v if neg else v
            q = p
            while p < n and (buf[p] == _SPACE or buf[p] == _CR or (buf[p] == _TAB and delim != _TAB)):
                p += 1
            if c < ncols - 1:
                if ws and p > q and p < n and buf[p] != _LF:
                    pass  # a run of blanks is the delimiter
                elif not ws and p < n and buf[p] == delim:
                    p += 1
                else:
                    ok = False
                    break
            elif p < n and buf[p] != _LF:
                ok = False
                break
        if not ok:
            return row, line_start, line_no
        out_line[row] = line_no
        row += 1
        line_no += 1
        pos = p + 1
    return row, -1, line_no


@dataclass
class Table:
    """Numbers read from a delimited text body.

    Attributes
    ----------
    values : (n, k) float64
        The wanted columns, in the order of ``columns``.
    lines : (n,) int64
        1-based line number in the file of each row (for error messages).
    warnings : list of str
        Repairs made (a truncated last line dropped).
    """

    values: NDArray[np.float64]
    lines: NDArray[np.int64]
    warnings: list[str] = field(default_factory=list)


def parse_table(
    data: Data,
    start: int,
    first_line: int,
    *,
    ncols: int,
    wanted: list[int],
    names: list[str],
    delim: str,
    source: object,
    fast: bool = True,
) -> Table:
    """Parse the numeric body of a delimited file.

    Parameters
    ----------
    data : bytes or mmap
        The whole file.
    start : int
        Byte offset where the body starts (after the header line).
    first_line : int
        1-based line number at ``start``.
    ncols : int
        Fields per line (from the header).
    wanted : list of int
        Column indices to return, in this order.
    names : list of str
        Column names (for messages).
    delim : str
        One-character delimiter, or ``" "`` for runs of blanks (spaces, tabs). Lines starting with
        ``#`` are comments.
    source : path-like
        Named in messages.
    fast : bool
        Use the numba scanner (False: reference path only, used by the tests as the oracle).
    """
    k = len(wanted)
    if not fast:
        return parse_slow(
            data[start:], first_line, ncols=ncols, wanted=wanted, names=names, delim=delim, source=source
        )
    slots = np.full(ncols, -1, dtype=np.int64)
    for j, c in enumerate(wanted):
        slots[c] = j
    buf = np.frombuffer(data, dtype=np.uint8)
    bounds = _chunk_bounds(data, start)
    # rows per byte from the first lines, so no pass is spent counting lines (grown if short)
    sample = bytes(data[start : start + 65536])
    per_byte = (sample.count(b"\n") + 1) / max(len(sample), 1)

    def run(i: int) -> tuple[NDArray[np.float64], NDArray[np.int64], int, int, int]:
        a, b = bounds[i], bounds[i + 1]
        nmax = int((b - a) * per_byte * 1.05) + 64
        out = np.empty((nmax, k), dtype=np.float64)
        out_line = np.empty(nmax, dtype=np.int64)
        nrows, pos, line = 0, a, 0  # line numbers relative to the chunk start, fixed up below
        while True:
            got, bad_at, line = _scan(
                buf, pos, b, line, ord(delim), slots, out[nrows:], out_line[nrows:], _POW10
            )
            nrows += got
            if bad_at > -2:
                return out[:nrows], out_line[:nrows], bad_at, line, a
            pos = -2 - bad_at
            grown = np.empty((2 * out.shape[0], k), dtype=np.float64)
            grown[:nrows] = out[:nrows]
            lines = np.empty(2 * out.shape[0], dtype=np.int64)
            lines[:nrows] = out_line[:nrows]
            out, out_line = grown, lines

    nchunks = len(bounds) - 1
    if nchunks == 1:
        parts = [run(0)]
    else:
        with ThreadPoolExecutor(max_workers=nchunks) as pool:
            parts = list(pool.map(run, range(nchunks)))
    values: list[NDArray[np.float64]] = []
    line_nos: list[NDArray[np.int64]] = []
    notes: list[str] = []
    line0 = first_line
    for vals, lns, bad_at, bad_line, _ in parts:
        values.append(vals)
        line_nos.append(np.add(lns, line0, out=lns))
        if bad_at >= 0:  # the reference path takes over from the first line the scanner refused
            tail = parse_slow(
                data[bad_at:],
                line0 + bad_line,
                ncols=ncols,
                wanted=wanted,
                names=names,
                delim=delim,
                source=source,
            )
            values.append(tail.values)
            line_nos.append(tail.lines)
            notes = tail.warnings
            break
        line0 += bad_line  # the chunk's line count: the next chunk starts there
    if len(values) == 1:
        return Table(values[0], line_nos[0], notes)
    return Table(np.concatenate(values), np.concatenate(line_nos), notes)


def _chunk_bounds(data: Data, start: int) -> list[int]:
    """Split ``data[start:]`` at line ends into one chunk per core (chunks of at least 16 MB)."""
    size = len(data) - start
    n = max(1, min(os.cpu_count() or 1, 8, size // _MIN_CHUNK))
    bounds = [start]
    for i in range(1, n):
        cut = data.find(b"\n", start + i * size // n)
        if cut < 0 or cut + 1 <= bounds[-1]:
            break
        bounds.append(cut + 1)
    bounds.append(len(data))
    return bounds


def parse_slow(
    data: bytes,
    first_line: int,
    *,
    ncols: int,
    wanted: list[int],
    names: list[str],
    delim: str,
    source: object,
) -> Table:
    """Reference parser (Python ``float`` per field); decides errors and the truncated-last-line repair.

    A last line with fewer fields than the header, or whose last field is cut (``1.2e``), is the
    trace of an interrupted write: it is dropped and noted in ``Table.warnings`` (the caller warns).
    Any other bad line raises
    :class:`ReaderError` naming the file, the line and the column.
    """
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ReaderError(f"{source}: not a text file (byte {err.start} is not UTF-8)") from err
    lines = text.split("\n")
    last = max((i for i, s in enumerate(lines) if s.strip() and not s.lstrip().startswith("#")), default=-1)

    def split(line: str) -> list[str]:
        return line.split() if delim == " " else [f.strip().strip("\"'") for f in line.split(delim)]

    def junk_tail(i: int, line_no: int, line: str) -> bool:
        """True (and noted) when line i and every later line are non-data: a spreadsheet's trailer."""
        rest = [r.strip() for r in lines[i : last + 1]]
        rest = [r for r in rest if r and not r.startswith("#")]
        if len(rest) > MAX_TRAILING_JUNK or not all(_is_junk(split(r), ncols, wanted) for r in rest):
            return False
        notes.append(
            f"{source}: dropped {len(rest)} trailing non-data line(s) from line {line_no} "
            f"({_clip(line, 40)!r}: a spreadsheet's footer or a truncated write)"
        )
        return True

    rows: list[list[float]] = []
    line_nos: list[int] = []
    notes: list[str] = []
    for i, raw in enumerate(lines[: last + 1]):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        line_no = first_line + i
        fields = split(line)
        if len(fields) != ncols:
            if i == last and len(fields) < ncols:
                notes.append(_truncated(source, line_no, f"{len(fields)} of {ncols} fields"))
                break
            if junk_tail(i, line_no, line):
                break
            raise ReaderError(
                f"{source}: line {line_no} has {len(fields)} fields, the header has {ncols}: {_clip(line)}"
            )
        vals: list[float] = []
        for c in wanted:
            try:
                vals.append(number(fields[c]))
            except ValueError as err:
                if i == last and c == ncols - 1 and fields[c]:
                    notes.append(_truncated(source, line_no, f"last field {fields[c]!r} is cut"))
                    break
                if junk_tail(i, line_no, line):
                    break
                raise ReaderError(
                    f"{source}: line {line_no}, column {names[c]!r}: {fields[c]!r} is not a number"
                ) from err
        else:
            rows.append(vals)
            line_nos.append(line_no)
            continue
        break
    values = np.array(rows, dtype=np.float64).reshape(len(rows), len(wanted))
    return Table(values, np.array(line_nos, dtype=np.int64), notes)


#: At most this many non-data lines at the end of a file are dropped as a footer (more: an error).
MAX_TRAILING_JUNK = 10
#: A decimal number as written by loggers: ASCII digits, optional sign, point and exponent; or
#: nan/inf (reported later as not finite). Python's float() also takes "1_0.5" and non-ASCII digits.
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|[+-]?(?:nan|inf|infinity)", re.I)


def number(text: str) -> float:
    """``float(text)`` for a plain decimal number only; ValueError for ``"1_0.5"``, ``"١٢"``, ``""``."""
    if not _NUMBER.fullmatch(text):
        raise ValueError(text)
    return float(text)


def _is_junk(fields: list[str], ncols: int, wanted: list[int]) -> bool:
    """A footer line: another field count than the header, or not one number in the wanted columns.

    A line of the right shape with some numbers and one bad value is a damaged data line: an error.
    """
    if len(fields) != ncols:
        return True
    for c in wanted:
        try:
            number(fields[c])
        except ValueError:
            continue
        return False
    return True


def _truncated(source: object, line_no: int, what: str) -> str:
    return f"{source}: dropped truncated last line {line_no} ({what})"


def _clip(line: str, n: int = 60) -> str:
    return line if len(line) <= n else line[:n] + "..."
