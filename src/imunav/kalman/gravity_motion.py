"""Gravity aiding in motion: the acceleration rejection test and its hover reference (scalar numba).

Both filters that take the accelerometer as a gravity reference in motion (the error-state
filter, on its block means; the paper's gyro filter as an option, per sample) accept a look only
when the specific-force magnitude is near what the accelerometer reads at rest, the idea of
x-io Fusion's acceleration rejection. That reference is not fixed: it is the static period's
|mean f| plus ``dev``, an exponential mean of the world-vertical specific force less it. A
vehicle cannot accelerate up or down for long, so that mean is g plus the accelerometer bias
along the vertical (no a^2 / 2g term, unlike a mean of |f|); a warming accelerometer then does not
end the aiding (simulated 1 h MEMS flight, bias drift 1e-4 m/s^2/s per axis: with a fixed
reference 6 of 20 seeds reached a tilt RMSE of 33-81 deg in the error-state filter).

It follows only while the filter knows its tilt (its horizontal tilt variance at most a limit): a
tilt error phi reads (g + b) cos(phi), so following an unaided, drifting tilt would move the
window away from |f| for good. (Following only accepted looks is not enough either: a drift that
takes |f| to the window's edge then stops the following too.)
"""

from __future__ import annotations

import math

from imunav._numba import fdiv, kernel

#: The defaults both filters' settings take (one place, so they cannot drift apart): the rejection
#: window around the reference, m/s^2 (a horizontal acceleration a changes |f| by about a^2 / 2g,
#: so 0.1 lets a through up to 1.4 m/s^2); the chi-square probability of the look's gate; the
#: reference's time constant, s, and the tilt std up to which it follows, rad (module docstring).
ACCEL_REJECTION_MPS2 = 0.1
MOTION_GATE_PROBABILITY = 0.99
HOVER_TAU_S = 60.0
HOVER_TILT_STD_RAD = 0.05


@kernel(inline="always")
def accel_accepted(
    f0: float, f1: float, f2: float, force_mps2: float, dev_mps2: float, reject_mps2: float
) -> bool:
    """| |f| - (|f_static| + dev) | <= the rejection limit: f may be taken as gravity."""
    return abs(math.sqrt(f0 * f0 + f1 * f1 + f2 * f2) - (force_mps2 + dev_mps2)) <= reject_mps2


@kernel(inline="always")
def follow_hover(
    dev_mps2: float,
    fz_w_mps2: float,
    force_mps2: float,
    dt_s: float,
    tau_s: float,
    tilt_var_rad2: float,
    tilt_var_max_rad2: float,
) -> float:
    """The reference's deviation after ``dt_s`` of world-vertical specific force ``fz_w_mps2``.

    Exponential mean with time constant ``tau_s`` (``inf``: fixed); unchanged while the filter's
    horizontal tilt variance ``tilt_var_rad2`` exceeds ``tilt_var_max_rad2``.
    """
    if tilt_var_rad2 > tilt_var_max_rad2:
        return dev_mps2
    alpha = min(1.0, fdiv(dt_s, tau_s))
    return dev_mps2 + alpha * (fz_w_mps2 - force_mps2 - dev_mps2)
