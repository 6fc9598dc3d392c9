"""Rotor-drag model of a multirotor (issue 10): the record, its YAML file, and the kernel parameters.

Model (Leishman, Macdonald, Beard and McLain 2014, "Quadrotors and accelerometers", IEEE Control
Systems 34(1); the linear term of PX4 EKF2's ``EKF2_MCOEF`` drag fusion): a rotor moving through
still air at velocity ``v`` is pushed back in its own plane, so the specific force at the centre of
mass (CoM), in the rotor frame ``r`` (z along the thrust), is

    f_cm_r = (-mu_x v_r,x, -mu_y v_r,y, T),     v_r = rot_rb (rot_wb^T v_w - omega x r_b)

with ``T`` the thrust per unit mass (unknown, so the z row is not a measurement). The IMU sits at
the lever arm ``r_b`` from the CoM (IMU frame) and measures ``f_b = rot_br f_cm_r + alpha x r_b +
omega x (omega x r_b) + ba``. So the rotor-plane components of the IMU's specific force, less the
lever-arm terms and the bias, measure the horizontal velocity in the body -- the aiding that keeps
a flying multirotor's drift bounded without a rest. The model has no wind (indoor flights) and no
quadratic (ballistic) term.

Frames: ``rotor_axes_b`` holds the rotor axes in the IMU frame as COLUMNS (x_r, y_r, z_r), i.e.
``rot_br``; ``v_b = rot_br v_r``. EuRoC's IMU is mounted with its x axis ~20 deg from the thrust
axis: fitting drag on the IMU's own axes mixes thrust into the "drag" axes.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from imunav.errors import SettingsError
from imunav.records import FloatArray

__all__ = ["DragModel", "read_drag_yaml", "write_drag_yaml"]


def _vector(name: str, value: Any, n: int) -> FloatArray:
    try:
        arr = np.array(value, dtype=np.float64).ravel()
    except (TypeError, ValueError) as err:
        raise SettingsError(f"drag model: {name} must be {n} numbers, got {value!r}") from err
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise SettingsError(f"drag model: {name} must be {n} finite numbers, got {value!r}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class DragModel:
    """A fitted rotor-drag model.

    Attributes
    ----------
    drag_per_s : (2,)
        mu_x, mu_y: specific force per unit velocity along the rotor x and y axes, 1/s (> 0).
    rotor_axes_b : (3, 3)
        ``rot_br``: columns are the rotor x, y and thrust axes in the IMU frame (orthonormal, det 1).
    lever_arm_b_m : (3,)
        IMU position relative to the CoM, IMU frame, m.
    drag_std_mps2 : float
        Std of one drag measurement (block mean over the filter's covariance period): the model
        error (downwash, wind, unmodelled thrust tilt), m/s^2.
    vehicle : str
        Free text: the airframe the model was fitted on.
    fit : mapping
        What the fit reported (R^2, residual std, flight, cross-check): documentation only.
    """

    drag_per_s: FloatArray
    rotor_axes_b: FloatArray = field(default_factory=lambda: np.eye(3))
    lever_arm_b_m: FloatArray = field(default_factory=lambda: np.zeros(3))
    drag_std_mps2: float = 0.2
    vehicle: str = ""
    fit: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        mu = _vector("drag_per_s", self.drag_per_s, 2)
        if not np.all(mu > 0.0) or np.any(mu > 10.0):
            raise SettingsError(f"drag model: drag_per_s must be in (0, 10] 1/s, got {mu.tolist()}")
        object.__setattr__(self, "drag_per_s", mu)
        axes = _vector("rotor_axes_b", self.rotor_axes_b, 9).reshape(3, 3)
        if np.max(np.abs(axes.T @ axes - np.eye(3))) > 1e-6 or np.linalg.det(axes) < 0.0:
            raise SettingsError("drag model: rotor_axes_b must be a rotation (orthonormal columns, det +1)")
        object.__setattr__(self, "rotor_axes_b", axes)
        arm = _vector("lever_arm_b_m", self.lever_arm_b_m, 3)
        if np.any(np.abs(arm) > 2.0):
            raise SettingsError(f"drag model: lever_arm_b_m beyond 2 m: {arm.tolist()}")
        object.__setattr__(self, "lever_arm_b_m", arm)
        if not (math.isfinite(self.drag_std_mps2) and self.drag_std_mps2 > 0.0):
            raise SettingsError(
                f"drag model: drag_std_mps2 must be finite and > 0, got {self.drag_std_mps2!r}"
            )

    @property
    def thrust_axis_b(self) -> FloatArray:
        """The rotor z axis (thrust direction) in the IMU frame."""
        return np.asarray(self.rotor_axes_b[:, 2], dtype=np.float64)


_HEADER = """\
# imunav rotor-drag model (imunav calibrate-drag); read by --drag.
# Model: in the rotor frame, the specific force at the centre of mass is (-mu_x v_x, -mu_y v_y, thrust),
# v = body velocity relative to still air; the IMU adds alpha x r + omega x (omega x r) and its bias.
# drag_per_s: [mu_x, mu_y], 1/s.  rotor_axes_b: rows of rot_br (columns = rotor x, y, thrust axis in the
# IMU frame).  lever_arm_b_m: IMU position relative to the centre of mass, IMU frame, m.
# drag_std_mps2: std of one block-mean drag measurement, m/s^2.  fit: what the fit measured (not read).
"""


def _fmt(values: Any) -> str:
    return "[" + ", ".join(f"{float(v):.9g}" for v in np.ravel(values)) + "]"


def _plain(value: Any) -> Any:
    """YAML-safe plain types of a fit report (numpy scalars / arrays to floats / lists)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def write_drag_yaml(model: DragModel, path: str | Path) -> Path:
    """Write ``model`` as a commented, human-readable YAML file; returns the path."""
    import io

    from ruamel.yaml import YAML

    lines = [_HEADER.rstrip("\n")]
    lines.append(f"vehicle: {json.dumps(model.vehicle)}")  # a JSON string is a YAML double-quoted scalar
    lines.append(f"drag_per_s: {_fmt(model.drag_per_s)}")
    lines.append("rotor_axes_b:")
    for row in model.rotor_axes_b:
        lines.append(f"  - {_fmt(row)}")
    lines.append(f"lever_arm_b_m: {_fmt(model.lever_arm_b_m)}")
    lines.append(f"drag_std_mps2: {model.drag_std_mps2:.6g}")
    text = "\n".join(lines) + "\n"
    if model.fit:
        buf = io.StringIO()
        yaml = YAML(typ="safe", pure=True)
        yaml.default_flow_style = None
        yaml.dump({"fit": _plain(model.fit)}, buf)
        text += buf.getvalue()
    out = Path(path)
    out.write_text(text, encoding="utf-8")
    return out


def read_drag_yaml(path: str | Path) -> DragModel:
    """The :class:`DragModel` of a file written by :func:`write_drag_yaml` (or by hand).

    Required: ``drag_per_s``; optional: ``rotor_axes_b`` (identity), ``lever_arm_b_m`` (zero),
    ``drag_std_mps2`` (0.2), ``vehicle``, ``fit``.

    Raises
    ------
    SettingsError
        Unreadable, not YAML, not a mapping, or a value out of range.
    """
    from ruamel.yaml import YAML
    from ruamel.yaml.error import YAMLError

    try:
        data: Any = YAML(typ="safe", pure=True).load(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as err:
        raise SettingsError(f"{path}: cannot read the drag model: {err}") from err
    except YAMLError as err:
        raise SettingsError(f"{path}: not valid YAML: {' '.join(str(err).split())}") from err
    if not isinstance(data, dict) or "drag_per_s" not in data:
        raise SettingsError(
            f"{path}: expected a YAML mapping with drag_per_s (imunav calibrate-drag writes one)"
        )
    unknown = set(data) - {"vehicle", "drag_per_s", "rotor_axes_b", "lever_arm_b_m", "drag_std_mps2", "fit"}
    if unknown:
        raise SettingsError(f"{path}: unknown drag model keys {sorted(unknown)}")
    std = data.get("drag_std_mps2", 0.2)
    if isinstance(std, bool) or not isinstance(std, int | float):
        raise SettingsError(f"{path}: drag_std_mps2 must be a number, got {std!r}")
    fit = data.get("fit", {})
    try:
        return DragModel(
            drag_per_s=data["drag_per_s"],
            rotor_axes_b=data.get("rotor_axes_b", np.eye(3).tolist()),
            lever_arm_b_m=data.get("lever_arm_b_m", [0.0, 0.0, 0.0]),
            drag_std_mps2=float(std),
            vehicle=str(data.get("vehicle", "") or ""),
            fit=fit if isinstance(fit, dict) else {},
        )
    except SettingsError as err:
        raise SettingsError(f"{path}: {err}") from err
