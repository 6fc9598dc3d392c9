"""Streaming navigation: :class:`Navigator`, sample by sample or chunk by chunk, with the batch numbers.

The navigator is causal. It first buffers samples until the static period at the start is known
(the rule of :func:`imunav.calibrate.find_static_period`, applied to what has arrived), then runs
the causal kernel of :mod:`imunav.navloop` -- the kernel ``navigate(log, causal=True)`` runs --
one sample or one chunk at a time, carrying its buffer (every stage's state: filters, detector
sums and ring buffer) between calls. Memory is O(1): the detector window and, until calibration, the buffer
(bounded by ``StaticSettings.max_duration_s``, or by a larger chunk handed to it at once).

What is returned
----------------
Before calibration
    ``calibrated=False``, NaN position, velocity and attitude, ``stationary=False``.
    Calibration ends at the first check (every ``check_every`` samples, and at the end of every
    :meth:`Navigator.update_many` chunk) at which the rule has decided: motion detected after the
    minimum static period, or ``max_duration_s`` reached. :meth:`Navigator.backfill` then gives
    the outputs of every sample that was returned uncalibrated.
After calibration
    ``calibrated=True`` and the outputs of ``navigate(log, causal=True)`` for that sample (equal to
    ~1e-12; bit-identical for the same float inputs). Those differ from the offline
    ``navigate(log)`` by what needs the future: centred windows, the gyro bias trend between
    stationary periods and the linear velocity detrending (§2.3), and the window sizes (from
    the static period's median step instead of the whole log's).

Validity and gaps
    Every output carries ``unaided_s``, ``pos_std_m`` and ``valid`` (:mod:`imunav.validity`, the
    numbers of ``navigate(log, causal=True)``). A step longer than ``settings.max_gap_periods``
    median sample periods (:mod:`imunav.gaps`) is never integrated across: the navigator records the gap
    (:attr:`Navigator.gaps`), starts a new segment (``segment`` counts them from 0) and
    calibrates again from the sample after the gap, as a new navigator would.

For a log whose median step over the first ``max_duration_s`` differs from the whole log's
median step enough to change a window's rounding, the static period found by the navigator can
differ from the batch one (the batch rule sizes its window from the whole log).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from imunav import navbuffer, navloop, pipeline
from imunav._numba import entry_point
from imunav._types import FloatArray
from imunav.calibrate import StaticSettings, calibrate, find_static_period
from imunav.errors import RecordError, SettingsError
from imunav.eskf_stream import EskfStream
from imunav.kalman import motion_gravity_counts
from imunav.methods import DEFAULT_METHOD, get_method, resolve_method
from imunav.navstate import NavChunk, NavState, concat_chunks, part_chunk, state_of, uncalibrated_chunk
from imunav.records import Calibration, ImuLog
from imunav.settings import NavSettings
from imunav.stationary import window_samples

__all__ = ["NavChunk", "NavState", "Navigator"]


def _scalar_time(t_s: object) -> float:
    """A sample time as a float, or RecordError."""
    try:
        return float(t_s)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise RecordError(f"expected t_s as a number of seconds, got {t_s!r}") from None


_FLOAT64 = np.dtype(np.float64)


def _vector3(name: str, value: ArrayLike) -> FloatArray:
    """``value`` as a float64 (3,) array, or RecordError naming what was received.

    The fast path (a float64 1-d ndarray, any stride: the kernel checks the length and reads the
    elements through the strides) costs three attribute reads; anything else is converted.
    """
    if type(value) is np.ndarray and value.dtype is _FLOAT64 and value.ndim == 1:
        return value
    try:
        arr = np.ascontiguousarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise RecordError(f"expected {name} as 3 numbers, got {value!r}") from None
    if arr.shape != (3,):
        raise RecordError(f"expected {name} of shape (3,), got shape {arr.shape}")
    return arr


def _check_sample(t: float, gyro: FloatArray, accel: FloatArray) -> None:
    """RecordError for a sample the kernel refused: a shape other than (3,) or a non-finite value."""
    for name, v in (("gyro_b_radps", gyro), ("accel_b_mps2", accel)):
        if v.shape != (3,):
            raise RecordError(f"expected {name} of shape (3,), got shape {v.shape}")
    if not (math.isfinite(t) and np.all(np.isfinite(gyro)) and np.all(np.isfinite(accel))):
        raise RecordError(f"non-finite sample at t={t}: gyro {gyro.tolist()}, accel {accel.tolist()}")


def _one_state(c: NavChunk, segment: int, max_unaided_s: float) -> NavState:
    """The NavState of a one-sample chunk."""
    values = np.concatenate([c.pos_w_m[0], c.vel_w_mps[0], c.euler_rad[0], c.unaided_s[:1], c.pos_std_m[0]])
    return state_of(
        float(c.t_s[0]), values, bool(c.stationary[0]), bool(c.calibrated[0]), segment, max_unaided_s
    )


class Navigator:
    """Causal navigation, one sample (:meth:`update`) or one chunk (:meth:`update_many`) at a time.

    Parameters
    ----------
    method : str
        A method of :func:`imunav.pipeline.navigate` (see :mod:`imunav.methods`; default
        ``"auto"``: the settings' ``default_method``). ``eskf`` runs
        :class:`imunav.eskf_stream.EskfStream`: the error-state filter, causal (no smoother),
        one chunk at a time (a sample costs tens of microseconds there, not ~2).
    settings : NavSettings, optional
    check_every : int, optional
        While calibrating, how many samples pass between two checks of the static-period rule
        (default: a quarter of the minimum static period, at least 16).

    Examples
    --------
    >>> nav = Navigator()                                   # doctest: +SKIP
    >>> for t, w, f in samples:                             # doctest: +SKIP
    ...     est = nav.update(t, w, f)                       # NavState
    """

    def __init__(
        self,
        method: str = DEFAULT_METHOD,
        settings: NavSettings | None = None,
        *,
        check_every: int | None = None,
    ) -> None:
        self._settings = settings or NavSettings()
        self._method = get_method(resolve_method(method, self._settings.default_method))
        if check_every is not None and check_every < 1:
            raise SettingsError(f"check_every must be >= 1, got {check_every}")
        self._check_every = check_every
        self._static: StaticSettings = self._settings.static
        self._max_unaided_s = self._settings.validity.max_unaided_s
        self._t_last = -np.inf
        self._segment = 0
        self._gaps: list[tuple[float, float]] = []
        self._restart()

    def _restart(self) -> None:
        """Back to calibrating (a new navigator, or a new segment after a gap)."""
        self._buf_t = np.empty(1024)
        self._buf_g = np.empty((1024, 3))
        self._buf_a = np.empty((1024, 3))
        self._n_buf = 0
        self._next_check = 0
        self._max_step_s = np.inf  # a longer step is a gap; known once calibrated
        self._state: FloatArray | None = None
        self._one: Callable[..., int] | None = None  # the compiled per-sample step, once calibrated
        self._eskf: EskfStream | None = None  # method "eskf": its chunked filter, once calibrated
        self._out: FloatArray = np.zeros(13)
        self._token: FloatArray = np.empty(0)
        self._calibration: Calibration | None = None
        self._backfill: NavChunk | None = None

    # ---- public ---------------------------------------------------------------------------

    @property
    def calibrated(self) -> bool:
        """True once the static period is known and navigation runs."""
        return self._state is not None

    @property
    def calibration(self) -> Calibration | None:
        """The calibration of the static period (None until calibrated)."""
        return self._calibration

    @property
    def gaps(self) -> list[tuple[float, float]]:
        """``(t_before_s, t_after_s)`` of every gap so far; each started a new segment."""
        return list(self._gaps)

    @property
    def motion_gravity(self) -> dict[str, int] | None:
        """Gravity looks in motion the gyro filters accepted and the gate refused in the current
        segment (``GyroKfSettings.motion_gravity``, kf methods; as ``Trajectory.meta["motion_gravity"]``);
        None when the option is off, for other methods, or until calibrated."""
        if self._state is None or not (self._method.kalman and self._settings.gyro_kf.motion_gravity):
            return None
        return motion_gravity_counts(navbuffer.block(self._state, navbuffer.B_GS))

    def backfill(self) -> NavChunk | None:
        """Outputs of the current segment's samples returned uncalibrated (None until calibrated)."""
        return self._backfill

    def update(self, t_s: float, gyro_b_radps: ArrayLike, accel_b_mps2: ArrayLike) -> NavState:
        """Process one sample: time (s), body rate (3,) rad/s, specific force (3,) m/s^2.

        Raises RecordError (and leaves the navigator as it was) for a time that does not
        increase, a shape other than (3,), or a non-finite value.
        """
        t = _scalar_time(t_s)
        gyro = _vector3("gyro_b_radps", gyro_b_radps)
        accel = _vector3("accel_b_mps2", accel_b_mps2)
        if not t > self._t_last:
            if not math.isfinite(t):
                raise RecordError(f"non-finite time t_s={t}")
            raise RecordError(f"t_s must be strictly increasing: got t={t} after t={self._t_last}")
        if t - self._t_last > self._max_step_s:  # a gap after a calibrated sample (inf before)
            _check_sample(t, gyro, accel)
            self._gap(t)
        if self._eskf is not None:  # one sample as a chunk of one (the filter has no scalar entry)
            _check_sample(t, gyro, accel)
            self._t_last = t
            c = self._run(np.array([t]), gyro.reshape(1, 3).copy(), accel.reshape(1, 3).copy())
            return _one_state(c, self._segment, self._max_unaided_s)
        if self._one is None:
            _check_sample(t, gyro, accel)
            if t - self._t_last > self._step_limit():  # a gap while calibrating
                self._gap(t)
            self._t_last = t
            c = self._calibrating(np.array([t]), gyro.reshape(1, 3), accel.reshape(1, 3), False)
            return _one_state(c, self._segment, self._max_unaided_s)
        code = self._one(self._token, self._state, t, gyro, accel)
        if code < 0:  # the kernel checks shape and finiteness first and leaves its state untouched
            _check_sample(t, gyro, accel)
        self._t_last = t
        return state_of(t, self._out.copy(), code == 1, True, self._segment, self._max_unaided_s)

    def update_many(self, t_s: ArrayLike, gyro_b_radps: ArrayLike, accel_b_mps2: ArrayLike) -> NavChunk:
        """Process a chunk: times (m,), body rates (m, 3), specific forces (m, 3)."""
        t = np.ascontiguousarray(t_s, dtype=np.float64)
        gyro = np.ascontiguousarray(gyro_b_radps, dtype=np.float64)
        accel = np.ascontiguousarray(accel_b_mps2, dtype=np.float64)
        m = t.size if t.ndim == 1 else -1
        if t.ndim != 1 or gyro.shape != (m, 3) or accel.shape != (m, 3):
            got = f"{t.shape}, {gyro.shape}, {accel.shape}"
            raise RecordError(f"expected shapes t (m,), gyro (m, 3), accel (m, 3), got {got}")
        if m == 0:
            return uncalibrated_chunk(t, self._segment)
        if not (np.all(np.isfinite(gyro)) and np.all(np.isfinite(accel)) and np.all(np.isfinite(t))):
            raise RecordError("non-finite value in the chunk")
        if not (t[0] > self._t_last and np.all(t[1:] > t[:-1])):
            raise RecordError("t_s must be strictly increasing (also across chunks)")
        parts: list[NavChunk] = []
        lo = 0
        while lo < m:
            hi = self._gap_free(t, lo)
            if hi == lo:  # a gap before t[lo]: a new segment starts there
                self._gap(float(t[lo]))
                continue
            self._t_last = float(t[hi - 1])
            if self._state is None:
                parts.append(self._calibrating(t[lo:hi], gyro[lo:hi], accel[lo:hi], True))
            else:
                parts.append(self._run(t[lo:hi], gyro[lo:hi], accel[lo:hi]))
            lo = hi
        return concat_chunks(parts)

    # ---- internals --------------------------------------------------------------------------

    def _gap(self, t: float) -> None:
        """A gap before ``t``: record it and start a new segment (calibrating again)."""
        self._gaps.append((self._t_last, t))
        self._segment += 1
        self._restart()

    def _step_limit(self) -> float:
        """The longest step that is not a gap: a few periods of the static period once calibrated,
        else of the mean step of what has been buffered (inf before two samples)."""
        if self._state is not None or self._n_buf < 2:
            return self._max_step_s
        n = self._n_buf
        return self._settings.max_gap_periods * float(self._buf_t[n - 1] - self._buf_t[0]) / (n - 1)

    def _gap_free(self, t: FloatArray, lo: int) -> int:
        """End of the gap-free run of ``t[lo:]``: the index of the first sample after a gap, or len(t)."""
        if self._state is not None:
            steps = np.diff(t[lo:], prepend=self._t_last)
            big = np.flatnonzero(steps > self._max_step_s)
            return lo + int(big[0]) if big.size else t.size
        # calibrating: each step against the mean step of the samples before it (as update() does)
        n = self._n_buf
        head = np.concatenate([self._buf_t[:n], t[lo:]])
        k = np.arange(n, head.size)
        ok = k >= 2
        limit = np.full(k.size, np.inf)
        limit[ok] = self._settings.max_gap_periods * (head[k[ok] - 1] - head[0]) / (k[ok] - 1)
        steps = head[k] - head[np.maximum(k - 1, 0)]
        big = np.flatnonzero(steps > limit)
        return lo + int(big[0]) if big.size else t.size

    def _run(self, t: FloatArray, gyro: FloatArray, accel: FloatArray) -> NavChunk:
        if self._state is None:
            raise RuntimeError("_run before calibration")  # internal: callers check calibrated
        if self._eskf is not None:
            return self._eskf.run(t, gyro, accel, self._segment)
        o = pipeline.run_causal(self._token, self._state, t, gyro, accel)
        ok = np.ones(t.size, dtype=np.bool_)
        valid = self._settings.validity.valid(o.unaided_s)
        return NavChunk(
            t,
            o.pos_w,
            o.vel_w,
            o.euler_rad,
            o.still,
            ok,
            o.unaided_s,
            o.pos_std_w,
            valid,
            np.full(t.size, self._segment),
        )

    def _append(self, t: FloatArray, gyro: FloatArray, accel: FloatArray) -> None:
        need = self._n_buf + t.size
        if need > self._buf_t.size:
            size = max(need, 2 * self._buf_t.size)
            self._buf_t = np.resize(self._buf_t, size)
            self._buf_g = np.resize(self._buf_g, (size, 3))
            self._buf_a = np.resize(self._buf_a, (size, 3))
        self._buf_t[self._n_buf : need] = t
        self._buf_g[self._n_buf : need] = gyro
        self._buf_a[self._n_buf : need] = accel
        self._n_buf = need

    def _calibrating(self, t: FloatArray, gyro: FloatArray, accel: FloatArray, whole_chunk: bool) -> NavChunk:
        n_before = self._n_buf
        self._append(t, gyro, accel)
        if not whole_chunk and self._n_buf < self._next_check:
            return uncalibrated_chunk(t, self._segment)
        log = self._decided()
        if log is None:
            return uncalibrated_chunk(t, self._segment)
        # calibrate exactly as navigate(log, causal=True) does, then run the buffer through the kernel
        calib = calibrate(log, None, self._static)
        cal_hi = int(np.searchsorted(log.t_s, calib.stop_s, side="right"))
        self._calibration = calib
        self._max_step_s = self._settings.max_gap_periods * float(
            np.median(np.diff(log.t_s[: max(cal_hi, 2)]))
        )
        if self._method.eskf:
            self._eskf = EskfStream(log, calib, self._settings, cal_hi)
            self._state = np.empty(0)  # calibrated (the filter's state lives in the stream)
            return self._after_calibration(log, n_before)
        self._token, self._state = pipeline.causal_buffer(log, calib, self._method, self._settings, cal_hi)
        nav_block = navbuffer.block(self._state, navbuffer.B_NAV)
        self._out = nav_block[navbuffer.N_OUT : navbuffer.N_VOUT + 4]
        any_stride = np.zeros(6)[::2]  # the entry point for float64 1-d arrays of any layout
        self._one = entry_point(navloop.causal_one, self._token, self._state, 0.0, any_stride, any_stride)
        return self._after_calibration(log, n_before)

    def _after_calibration(self, log: ImuLog, n_before: int) -> NavChunk:
        """Run the buffered samples, keep the backfill, return the outputs of the current chunk."""
        everything = self._run(log.t_s, log.gyro_b_radps, log.accel_b_mps2)
        self._backfill = part_chunk(everything, slice(0, n_before))
        self._buf_t = np.empty(0)
        self._buf_g = self._buf_a = np.empty((0, 3))
        self._n_buf = 0
        return part_chunk(everything, slice(n_before, None))

    def _decided(self) -> ImuLog | None:
        """The buffer as a log once the static-period rule has decided, else None (next check set)."""
        n = self._n_buf
        t = self._buf_t[:n]
        st = self._static
        t0 = t[0]
        if t[-1] < t0 + st.min_duration_s or n < 3:
            self._next_check = n + 16
            return None
        log = ImuLog(t.copy(), self._buf_g[:n].copy(), self._buf_a[:n].copy(), {"source": "Navigator"})
        if t[-1] >= t0 + st.max_duration_s:
            return log  # the whole head is here: the rule decides (or raises CalibrationError)
        n_min = int(np.searchsorted(t, t0 + st.min_duration_s))
        every = self._check_every or max(16, n_min // 4)
        self._next_check = n + every
        w = window_samples(t, st.detector.window_s)
        if n < n_min + w:
            return None
        _lo, hi = find_static_period(log, st)  # raises CalibrationError when the start is not quiet
        return log if hi < n else None  # motion found: the period is known
