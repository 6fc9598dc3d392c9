"""All settings of a navigation run in one frozen record: :class:`NavSettings`.

Each stage module owns its settings dataclass (units in the field names or docstrings, the
paper's defaults where it gives them); this module only gathers them, so that no stage has to
import the composer (:mod:`imunav.pipeline`). Named sets for kinds of motion are in
:mod:`imunav.presets`, methods in :mod:`imunav.methods`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from imunav.calibrate import StaticSettings
from imunav.errors import SettingsError
from imunav.gaps import MAX_GAP_PERIODS
from imunav.kalman.eskf import EskfSettings
from imunav.kalman.models import AccelKfSettings, GyroKfSettings
from imunav.methods import Method, get_method
from imunav.plausibility import PlausibilitySettings
from imunav.stationary import StationarySettings
from imunav.strapdown import LpfSettings
from imunav.validity import ValiditySettings
from imunav.zvc import ZvcSettings

__all__ = [
    "AccelKfSettings",
    "EskfSettings",
    "GyroKfSettings",
    "LpfSettings",
    "NavSettings",
    "PlausibilitySettings",
    "StaticSettings",
    "StationarySettings",
    "ValiditySettings",
    "ZvcSettings",
]


@dataclass(frozen=True)
class NavSettings:
    """All stage settings, with the paper's defaults where it gives them.

    Attributes
    ----------
    static : StaticSettings
        Finding and checking the static period (calibration, paper §2.2-2.3).
    stationary : StationarySettings
        The rest detector (paper Alg. 1).
    gyro_kf, accel_kf : GyroKfSettings, AccelKfSettings
        The per-axis Kalman filters (paper eq. 4-7, 8-11).
    zvc : ZvcSettings
        Zero-velocity compensation (paper Alg. 2) and detrending.
    lpf : LpfSettings
        The low-pass baseline (paper §3.3).
    eskf : EskfSettings
        The error-state filter (``method="eskf"``); its noise comes from the static period
        unless ``eskf_noise="given"``.
    eskf_noise : {"static", "given"}
        ``"static"``: the noise densities from the static period's variances; ``"given"``: as in
        ``eskf`` (e.g. from a Kalibr imu.yaml: :func:`imunav.kalman.eskf.settings_from_kalibr`).
    max_gap_periods : float
        A step longer than this many median sample periods is a gap, never integrated across
        (:mod:`imunav.gaps`): ``navigate`` ends the trajectory there, the Navigator starts a new segment.
    validity : ValiditySettings
        How long a solution stays valid without a rest update, and the error budget of
        ``Trajectory.pos_std_m`` (:mod:`imunav.validity`).
    default_method : str
        What ``method="auto"`` (the default of ``navigate``, the ``Navigator`` and the CLI) runs:
        ``eskf`` (:mod:`imunav.methods`).
    """

    static: StaticSettings = field(default_factory=StaticSettings)
    stationary: StationarySettings = field(default_factory=StationarySettings)
    gyro_kf: GyroKfSettings = field(default_factory=GyroKfSettings)
    accel_kf: AccelKfSettings = field(default_factory=AccelKfSettings)
    zvc: ZvcSettings = field(default_factory=ZvcSettings)
    lpf: LpfSettings = field(default_factory=LpfSettings)
    eskf: EskfSettings = field(default_factory=EskfSettings)
    eskf_noise: Literal["static", "given"] = "static"
    max_gap_periods: float = MAX_GAP_PERIODS
    validity: ValiditySettings = field(default_factory=ValiditySettings)
    plausibility: PlausibilitySettings = field(default_factory=PlausibilitySettings)
    default_method: str = "eskf"

    def __post_init__(self) -> None:
        get_method(self.default_method)  # SettingsError for an unknown name
        if not (isinstance(self.max_gap_periods, int | float) and self.max_gap_periods > 1.0):
            raise SettingsError(
                f"max_gap_periods must be a number > 1 (median periods), got {self.max_gap_periods!r}"
            )


def aiding_text(m: Method, s: NavSettings) -> str:
    """What bounds the method's drift under these settings, for the summary."""
    if m.eskf:
        text = "error-state filter: gated rest updates (zero velocity and rate, gravity direction)"
        if s.eskf.drag is not None:
            text += "; in the air, rotor drag (horizontal velocity in the rotor plane)"
        if s.eskf.vertical_prior_mps is not None:
            text += f"; in the air, a vertical-speed prior ({s.eskf.vertical_prior_mps:g} m/s)"
        return text
    motion = m.kalman and s.gyro_kf.motion_gravity
    if m.zvc:
        text = "rest updates: zero velocity and the tilt from gravity while stationary"
        return text + ("; in motion, the tilt from gravity when |f| is near g" if motion else "")
    if motion:
        return "gyro filters: the tilt from gravity when |f| is near g (no position or velocity aiding)"
    return "none: inertial integration unaided since the end of calibration (drift grows without bound)"
