"""What the streaming :class:`~imunav.streaming.Navigator` returns: one sample's
:class:`NavState`, a chunk's :class:`NavChunk`, and the helpers that build them.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from imunav._types import BoolArray, FloatArray, IntArray

__all__ = ["NavChunk", "NavState", "concat_chunks", "part_chunk", "state_of", "uncalibrated_chunk"]


class NavState:
    """The navigator's estimate after one sample (world frame, see the package conventions).

    Attributes
    ----------
    t_s : float
    pos_w_m, vel_w_mps : (3,) m, m/s
    euler_rad : (3,) roll, pitch, yaw, rad
    stationary : bool
        At rest by the causal detector (Alg. 1); the static period counts as at rest. For
        ``eskf``: a rest update the filter accepted.
    calibrated : bool
        False while the static period is being measured (the other fields are then NaN/False).
    unaided_s : float
        Time since the last rest update, s (:mod:`imunav.validity`).
    pos_std_m : (3,) m
        Position standard deviation per world axis (the error budget of :mod:`imunav.validity`;
        for ``eskf`` the filter's covariance).
    valid : bool
        ``unaided_s <= ValiditySettings.max_unaided_s`` (False while calibrating).
    segment : int
        How many gaps came before this sample: each gap starts a new, separately calibrated segment.

    The vectors are views of one array per sample, made when read: a per-sample
    call from Python pays for one copy, not for ten fields.
    """

    __slots__ = ("_max_unaided_s", "_values", "calibrated", "segment", "stationary", "t_s")
    _fields = (
        "t_s",
        "pos_w_m",
        "vel_w_mps",
        "euler_rad",
        "stationary",
        "calibrated",
        "unaided_s",
        "pos_std_m",
        "valid",
        "segment",
    )
    t_s: float
    stationary: bool
    calibrated: bool
    segment: int
    _values: FloatArray  # pos (3), vel (3), euler (3), unaided_s, pos_std_m (3)
    _max_unaided_s: float

    @property
    def pos_w_m(self) -> FloatArray:
        return self._values[0:3]

    @property
    def vel_w_mps(self) -> FloatArray:
        return self._values[3:6]

    @property
    def euler_rad(self) -> FloatArray:
        return self._values[6:9]

    @property
    def unaided_s(self) -> float:
        return float(self._values[9])

    @property
    def pos_std_m(self) -> FloatArray:
        return self._values[10:13]

    @property
    def valid(self) -> bool:
        return bool(self._values[9] <= self._max_unaided_s)

    def _asdict(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in self._fields}

    def __repr__(self) -> str:
        return "NavState(" + ", ".join(f"{k}={v!r}" for k, v in self._asdict().items()) + ")"


def state_of(
    t: float, values: FloatArray, stationary: bool, calibrated: bool, segment: int, max_unaided_s: float
) -> NavState:
    """A NavState without a Python ``__init__`` call (the per-sample path)."""
    st = _new(NavState)
    st.t_s = t
    st._values = values
    st.stationary = stationary
    st.calibrated = calibrated
    st.segment = segment
    st._max_unaided_s = max_unaided_s
    return st


_new = object.__new__


class NavChunk(NamedTuple):
    """The estimates after each sample of a chunk: as :class:`NavState`, with a leading (m,) axis."""

    t_s: FloatArray
    pos_w_m: FloatArray
    vel_w_mps: FloatArray
    euler_rad: FloatArray
    stationary: BoolArray
    calibrated: BoolArray
    unaided_s: FloatArray
    pos_std_m: FloatArray
    valid: BoolArray
    segment: IntArray


def uncalibrated_chunk(t_s: FloatArray, segment: int) -> NavChunk:
    m = t_s.size
    nan = np.full((m, 3), np.nan)
    no = np.zeros(m, bool)
    return NavChunk(
        t_s,
        nan,
        nan.copy(),
        nan.copy(),
        no,
        no.copy(),
        np.full(m, np.nan),
        nan.copy(),
        no.copy(),
        np.full(m, segment),
    )


def part_chunk(chunk: NavChunk, rows: slice) -> NavChunk:
    return NavChunk._make(field[rows] for field in chunk)


def concat_chunks(chunks: list[NavChunk]) -> NavChunk:
    if len(chunks) == 1:
        return chunks[0]
    return NavChunk._make(np.concatenate(parts) for parts in zip(*chunks, strict=True))
