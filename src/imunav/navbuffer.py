"""The navigation buffer: every stage's parameters and state in one float64 array, and the method token.

Each stage owns the layout of its blocks (index constants in its module: ``DP_*``/``DS_*`` in
:mod:`imunav.stationary`, ``GP_*``/``G_*``/``AP_*``/``A_*`` in :mod:`imunav.kalman.kernels`,
``SD_*``/``LP_*``/``LS_*`` in :mod:`imunav.strapdown`, ``ZP_*``/``ZS_*`` in :mod:`imunav.zvc`);
this module only says where each block starts (a header of (start, stop) pairs) and holds the
composer's own small block (``N_*``). The kernels hand every stage the buffer and its block's
offset, never a view: a view (which shares the buffer's reference count) used on only some paths
keeps numba from pruning the reference counting of every array in the loop, two atomic
operations per array per sample.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from imunav._numba import kernel
from imunav._types import FloatArray
from imunav.kalman.kernels import ACCEL_PARAMS_SIZE, ACCEL_STATE_SIZE, GYRO_PARAMS_SIZE, GYRO_STATE_SIZE
from imunav.methods import Method
from imunav.settings import NavSettings
from imunav.stationary import DETECTOR_PARAMS_SIZE, detector_code
from imunav.strapdown import STRAPDOWN_STATE_SIZE

# ---- the composer's own block: switches, constants, per-run state -------------------------------
N_LITERAL_ACCEL, N_DB_TH, N_GRAV, N_MU0, N_CALHI, N_MINLEN = 3, 7, 8, 9, 12, 13
# state: onset count, the stationary run's specific-force sum (3) and count, the last outputs
# (pos, vel, euler) and validity (unaided_s, pos_std_m (3)) of the streaming step, the
# dead-banded velocity (3), its position (3), time, started
N_RUN, N_TS, N_TN, N_OUT, N_VOUT = 14, 15, 18, 19, 28
N_DBV, N_DBP, N_DBT, N_DBSTARTED = 32, 35, 38, 39
NAV_SIZE = 40

#: The method's stages, as bits of a code that the kernels see as the ndim - 1 of a zero-size
#: ``token`` array (:func:`method_token`): numba compiles (and caches) one version of each kernel
#: per method, with the stages the method does not run removed from the loop (and the bit
#: ``stationary.S_ENERGY`` = 16 when the rest detector is one of Skog's).
S_KALMAN, S_LOWPASS, S_LITERAL, S_ZVC = 1, 2, 4, 8
#: The paper filters' gravity aiding in motion (``GyroKfSettings.motion_gravity``, opt-in).
S_MOTION = 32


def method_token(method: Method, settings: NavSettings, *, detector: bool = True) -> NDArray[np.float64]:
    """The zero-size array whose number of dimensions tells the kernels which stages run.

    ``detector``: the kernel runs the rest detector's step (the causal ones; the offline pass B
    gets the mask made before), so Skog's statistics are compiled in when the settings ask.
    """
    code = S_KALMAN * method.kalman + S_LOWPASS * method.lowpass + S_ZVC * method.zvc
    if method.zvc and settings.zvc.mode == "literal":
        code += S_LITERAL
    if detector:
        code += detector_code(settings.stationary)  # Skog's rest statistics
    if method.kalman and settings.gyro_kf.motion_gravity:
        code += S_MOTION
    assert code < 64, "a token has at most 64 dimensions (NumPy 2)"
    return np.empty((0,) * (1 + code))


@kernel(inline="always")
def switches(token: NDArray[np.float64]) -> tuple[bool, bool, bool, bool]:
    """(kalman, lowpass, literal Alg. 2, ZVC) from the token's type: constants once compiled."""
    code = token.ndim - 1
    return (code & S_KALMAN) != 0, (code & S_LOWPASS) != 0, (code & S_LITERAL) != 0, (code & S_ZVC) != 0


@kernel(inline="always")
def motion_switch(token: NDArray[np.float64]) -> bool:
    """Gravity aiding in motion in the gyro filters (``S_MOTION``): a constant once compiled."""
    return ((token.ndim - 1) & S_MOTION) != 0


#: The blocks of the navigation buffer, in order (``B_*`` index this tuple). The fixed-size
#: blocks come first, at offsets known when the kernels compile (``O_*``): stores into one block
#: then provably miss the others, so the loop keeps the parameters in registers. The detector's
#: ring (its size depends on the window) and the optional stages follow.
BLOCK_NAMES = (
    "nav",
    "detector_p",
    "gyro_p",
    "gyro_s",
    "accel_p",
    "accel_s",
    "strapdown",
    "detector_s",
    "lowpass_p",
    "lowpass_s",
    "alg2_rate_p",
    "alg2_rate_s",
    "alg2_accel_p",
    "alg2_accel_s",
    "validity_p",
    "validity_s",
)
B_NAV, B_DP, B_GP, B_GS, B_AP, B_AS, B_SD, B_DS = range(8)
B_LP, B_LS, B_ZGP, B_ZGS, B_ZAP, B_ZAS, B_VP, B_VS = range(8, 16)
HEADER = 2 * len(BLOCK_NAMES)
FIXED_SIZES = {
    "nav": NAV_SIZE,
    "detector_p": DETECTOR_PARAMS_SIZE,
    "gyro_p": GYRO_PARAMS_SIZE,
    "gyro_s": GYRO_STATE_SIZE,
    "accel_p": ACCEL_PARAMS_SIZE,
    "accel_s": ACCEL_STATE_SIZE,
    "strapdown": STRAPDOWN_STATE_SIZE,
}
#: float64 values per 64-byte cache line: every block starts on a line of a line-aligned buffer, so
#: a block's placement does not depend on the sizes of the blocks before it (adding the validity
#: blocks moved the detector's ring by 19 values and cost 15 % of the causal kernel's speed).
LINE = 8


def _line(n: int) -> int:
    """``n`` rounded up to a whole cache line."""
    return -(-n // LINE) * LINE


O_NAV = _line(HEADER)
O_DP = _line(O_NAV + NAV_SIZE)
O_GP = _line(O_DP + DETECTOR_PARAMS_SIZE)
O_GS = _line(O_GP + GYRO_PARAMS_SIZE)
O_AP = _line(O_GS + GYRO_STATE_SIZE)
O_AS = _line(O_AP + ACCEL_PARAMS_SIZE)
O_SD = _line(O_AS + ACCEL_STATE_SIZE)
O_DS = _line(O_SD + STRAPDOWN_STATE_SIZE)


class Blocks:
    """Builds the navigation buffer from each stage's parameter and state arrays."""

    def __init__(self, **blocks: FloatArray) -> None:
        unknown = set(blocks) - set(BLOCK_NAMES)
        if unknown:
            raise KeyError(f"unknown blocks {sorted(unknown)}")
        self.blocks = {name: blocks.get(name, np.zeros(0)) for name in BLOCK_NAMES}
        for name, size in FIXED_SIZES.items():
            if self.blocks[name].size != size:
                raise ValueError(f"block {name} must hold {size} values, got {self.blocks[name].size}")

    def pack(self) -> FloatArray:
        """One float64 buffer, 64-byte aligned: (start, stop) of every block, then the blocks,
        each starting on a cache line (the fixed ones at ``O_*``)."""
        starts, at = [], HEADER
        for name in BLOCK_NAMES:
            starts.append(_line(at))
            at = starts[-1] + self.blocks[name].size
        raw = np.zeros(at + LINE)
        lead = (-raw.ctypes.data // raw.itemsize) % LINE  # np.zeros is 16-byte aligned
        buf = raw[lead : lead + at]
        for i, name in enumerate(BLOCK_NAMES):
            a, size = starts[i], self.blocks[name].size
            buf[2 * i], buf[2 * i + 1] = a, a + size
            buf[a : a + size] = self.blocks[name]
        return buf


def block(buf: FloatArray, i: int) -> FloatArray:
    """Block ``i`` of a navigation buffer (a view)."""
    return buf[int(buf[2 * i]) : int(buf[2 * i + 1])]


@kernel(inline="always")
def offsets(buf: NDArray[np.float64]) -> tuple[int, ...]:
    """The start of every block (``B_*`` order): constants for the fixed blocks, the header's for the rest.

    Stages get the shared buffer and their block's offset, never a view: a view (which shares the
    buffer's reference count) used on only some paths keeps numba from pruning the reference
    counting of every array in the loop, two atomic operations per array per sample.
    """
    return (
        O_NAV,
        O_DP,
        O_GP,
        O_GS,
        O_AP,
        O_AS,
        O_SD,
        O_DS,
        int(buf[2 * B_LP]),
        int(buf[2 * B_LS]),
        int(buf[2 * B_ZGP]),
        int(buf[2 * B_ZGS]),
        int(buf[2 * B_ZAP]),
        int(buf[2 * B_ZAS]),
        int(buf[2 * B_VP]),
        int(buf[2 * B_VS]),
    )
