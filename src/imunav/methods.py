"""Navigation methods registered by name, side by side (``--method`` in the CLI).

Each method is a set of switches over the same stages, so the pipeline reads the same for all:

=========  =========================================================================
raw        calibrated strapdown integration (exact rotation increments), no filtering
lpf        the paper's low-pass baseline: Butterworth on gyro and accel, then as raw
kf         the paper's per-axis Kalman filters, no stationary compensation (predict only)
kf-zvc     the full paper method: filters + stationary detection (Alg. 1) + ZVC (Alg. 2)
           + offline linear detrending (the paper's)
eskf       beyond the paper: a 15-state error-state Kalman filter; the rest candidates of Alg. 1
           are accepted only when the body is still by the filter's own state (rate = bias,
           specific force = gravity) and its velocity prediction agrees (chi-squared gates), then
           zero-velocity, zero-rate and gravity-direction updates; gravity aiding in motion with
           acceleration rejection; RTS-smoothed offline (imunav.kalman.eskf) (the default)
=========  =========================================================================

``auto`` (:data:`DEFAULT_METHOD`) is the settings' ``default_method``: ``eskf`` (the ``foot``
preset's with its stance settings, :data:`imunav.presets.FOOT_ESKF`). It does not look at the
log: the CLI chooses the preset from the log first (:func:`imunav.presets.choose_preset`), the
library takes the settings it is given.
``kf-zvc`` stays the paper's method, reproducible exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

from imunav.errors import SettingsError


@dataclass(frozen=True)
class Method:
    """Which stages a method runs."""

    name: str
    description: str
    lowpass: bool = False
    kalman: bool = False
    zvc: bool = False
    detrend: bool = False
    eskf: bool = False


METHODS: dict[str, Method] = {
    m.name: m
    for m in (
        Method("raw", "calibrated strapdown integration, no filtering"),
        Method("lpf", "low-pass filtered strapdown integration (the paper's baseline)", lowpass=True),
        Method("kf", "per-axis Kalman filters without stationary compensation", kalman=True),
        Method(
            "kf-zvc",
            "per-axis Kalman filters + stationary detection + ZVC + linear detrending (the paper)",
            kalman=True,
            zvc=True,
            detrend=True,
        ),
        Method(
            "eskf",
            "error-state Kalman filter, innovation-gated rest updates, gravity aiding, RTS smoother",
            eskf=True,
        ),
    )
}

#: What ``navigate()``, the ``Navigator`` and the CLI run when no method is named.
DEFAULT_METHOD = "auto"
#: The method of the paper (Lasmadi et al. 2017), what ``imunav reproduce`` runs.
PAPER_METHOD = "kf-zvc"


def resolve_method(name: str, default_method: str) -> str:
    """``name``, or ``default_method`` (the settings') for ``"auto"``."""
    return default_method if name == DEFAULT_METHOD else name


def get_method(name: str) -> Method:
    """The method called ``name``; SettingsError lists the known ones otherwise."""
    try:
        return METHODS[name]
    except KeyError:
        raise SettingsError(f"unknown method {name!r}; choose one of {', '.join(METHODS)}") from None
