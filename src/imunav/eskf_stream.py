"""The error-state filter chunk by chunk: what ``Navigator(method="eskf")`` runs.

Every piece carries its state between chunks, so any split of a log gives the numbers of
``navigate(log, "eskf", causal=True)``: the causal rest detector (Alg. 1's trailing window,
:func:`imunav.stationary.detect_kernel`, then the onset rule,
:func:`imunav.runs.onset_chunk_kernel`), the turn-in-place detector (the same on level-frame
rates, :func:`imunav.candidates.turn_detect_kernel`, with its own window and onset run), the
filter (:func:`imunav.kalman.eskf.eskf_filter`, state in, state out; no smoother: that needs the
future) and the validity clock on its accepted rest updates, turns and drag-aided flight
(:func:`imunav.validity.validity_kernel`).
"""

from __future__ import annotations

import numpy as np

from imunav._types import FloatArray
from imunav.candidates import (
    detector_windows,
    level_rotation,
    rest_codes,
    turn_detect_kernel,
    turn_detector_params,
)
from imunav.kalman.eskf import (
    eskf_filter,
    initial_state,
    params_array,
    rest_and_aided,
    settings_from_calibration,
)
from imunav.navstate import NavChunk
from imunav.records import Calibration, ImuLog
from imunav.runs import onset_chunk_kernel
from imunav.settings import NavSettings
from imunav.stationary import (
    detect_kernel,
    detector_params,
    detector_state,
    detector_token,
)
from imunav.validity import validity_kernel, validity_params, validity_state

__all__ = ["EskfStream"]


class EskfStream:
    """The causal error-state filter of one calibrated segment, fed chunk by chunk.

    Parameters
    ----------
    log : ImuLog
        The samples buffered until calibration ended (their median step sizes the detector).
    calib : Calibration
    settings : NavSettings
    cal_hi : int
        Index of the first sample after the static period in ``log``.
    """

    def __init__(self, log: ImuLog, calib: Calibration, settings: NavSettings, cal_hi: int) -> None:
        s = settings
        self._calib = calib
        self._eskf = s.eskf if s.eskf_noise == "given" else settings_from_calibration(calib, s.eskf)
        w, self._min_len = detector_windows(log.t_s, s, cal_hi, True)
        self._dp = detector_params(calib, s.stationary, w)
        self._token = detector_token(s.stationary)
        self._ds = detector_state(w)
        # the turn-in-place detector (imunav.candidates): same rule, level-frame rates, vertical free
        self._turn = self._eskf.turn_rest
        self._turn_dp = turn_detector_params(calib, s.stationary, w)
        self._rot_lb = level_rotation(calib)
        self._turn_ds = detector_state(w)
        self._cal_hi = cal_hi
        self._k = 0  # global index of the next sample
        self._run = np.zeros(1)  # the onset rules' run lengths
        self._turn_run = np.zeros(1)
        self._filter = initial_state(calib, self._eskf)
        self._params = params_array(self._eskf, calib)
        self._vp = validity_params(calib, s.validity)
        self._vs = validity_state()
        self._validity = s.validity

    def run(self, t_s: FloatArray, gyro_b: FloatArray, accel_b: FloatArray, segment: int) -> NavChunk:
        """The estimates after each sample of a chunk (times (m,), readings (m, 3), float64)."""
        m = t_s.size
        raw = np.empty(m, dtype=np.bool_)
        detect_kernel(self._token, gyro_b, accel_b, self._dp, self._ds, raw)
        still = np.empty(m, dtype=np.bool_)
        onset_chunk_kernel(raw, self._min_len, self._k, self._cal_hi, self._run, still)
        turn = None
        if self._turn:
            turn_detect_kernel(self._token, gyro_b, accel_b, self._rot_lb, self._turn_dp, self._turn_ds, raw)
            turn = np.empty(m, dtype=np.bool_)
            onset_chunk_kernel(raw, self._min_len, self._k, self._cal_hi, self._turn_run, turn)
        self._k += m
        codes = rest_codes(still, turn)
        out = eskf_filter(
            t_s, gyro_b, accel_b, codes, self._calib, self._eskf, state=self._filter, params=self._params
        )
        self._filter = out.state
        accepted, aided = rest_and_aided(out.rest_flag)
        unaided, budget = np.empty(m), np.empty((m, 3))
        validity_kernel(self._vp, 0, self._vs, 0, t_s, aided, unaided, budget)
        return NavChunk(
            t_s,
            out.pos_w_m,
            out.vel_w_mps,
            out.euler_rad,
            accepted,
            np.ones(m, dtype=np.bool_),
            unaided,
            out.pos_std_m,
            self._validity.valid(unaided),
            np.full(m, segment),
        )
