"""Units of IMU columns: recognising them in headers and user flags, and converting to SI.

Three kinds of column have a unit that matters: time (``s``, ``ms``, ``us``, ``ns``), angular rate
(``rad/s``, ``deg/s``) and specific force (``m/s2``, ``g``). A unit is taken from the file when it is
written there, else from the user (CLI ``--time-units --gyro-units --accel-units``); it is never
guessed. :func:`plausibility_warnings` only *flags* values that look like another unit.
"""

from __future__ import annotations

import math
import re
from typing import Final, Literal

import numpy as np

from imunav.errors import UnitsError
from imunav.frames import STANDARD_GRAVITY_MPS2
from imunav.records import FloatArray

Kind = Literal["time", "gyro", "accel"]

#: Canonical unit -> factor to SI (s, rad/s, m/s^2).
TIME_UNITS: Final = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
#: Time is converted by division (``ns / 1e9`` is correctly rounded, ``ns * 1e-9`` is not).
TIME_DIVISORS: Final = {"s": 1.0, "ms": 1e3, "us": 1e6, "ns": 1e9}
GYRO_UNITS: Final = {"rad/s": 1.0, "deg/s": math.pi / 180.0}
#: ``g`` is standard gravity (9.80665 m/s^2), the convention of IMU data sheets.
ACCEL_UNITS: Final = {"m/s2": 1.0, "g": STANDARD_GRAVITY_MPS2}

FACTORS: Final[dict[str, dict[str, float]]] = {"time": TIME_UNITS, "gyro": GYRO_UNITS, "accel": ACCEL_UNITS}
FLAGS: Final = {"time": "--time-units", "gyro": "--gyro-units", "accel": "--accel-units"}
KWARGS: Final = {"time": "time_units", "gyro": "gyro_units", "accel": "accel_units"}

# Spellings seen in headers, after _squash() (lower case, no spaces, µ->u, ²->2, ^ removed).
_ALIASES: Final[dict[str, dict[str, str]]] = {
    "time": {
        **dict.fromkeys(("s", "sec", "secs", "second", "seconds"), "s"),
        **dict.fromkeys(("ms", "msec", "millisecond", "milliseconds"), "ms"),
        **dict.fromkeys(("us", "usec", "microsecond", "microseconds"), "us"),
        **dict.fromkeys(("ns", "nsec", "nanosecond", "nanoseconds"), "ns"),
    },
    "gyro": {
        **dict.fromkeys(("rad/s", "rads-1", "rad*s-1", "rad.s-1", "radps", "rad/sec", "rps"), "rad/s"),
        **dict.fromkeys(
            ("deg/s", "degs-1", "deg*s-1", "deg.s-1", "dps", "degps", "deg/sec", "degree/s", "degrees/s"),
            "deg/s",
        ),
    },
    "accel": {
        **dict.fromkeys(("m/s2", "ms-2", "m*s-2", "m.s-2", "mps2", "m/s/s", "m/sec2"), "m/s2"),
        **dict.fromkeys(("g", "gs", "g0", "gee"), "g"),
    },
}


def _squash(text: str) -> str:
    t = text.strip().lower().replace("µ", "u").replace("μ", "u").replace("²", "2").replace("°", "deg")
    return re.sub(r"[\s^]", "", t)


def canonical_unit(kind: Kind, text: str) -> str | None:
    """Canonical unit of ``kind`` spelled ``text`` (``"rad s^-1"`` -> ``"rad/s"``), or None if unknown."""
    return _ALIASES[kind].get(_squash(text))


def user_unit(kind: Kind, value: str | None) -> str | None:
    """Check a unit given by the user (None = not given); raise UnitsError if it is not known."""
    if value is None:
        return None
    unit = canonical_unit(kind, value)
    if unit is None:
        choices = " or ".join(FACTORS[kind])
        raise UnitsError(f"unknown {FLAGS[kind]} {value!r}: use {choices}")
    return unit


def missing_units_message(path: object, missing: dict[Kind, str]) -> str:
    """One line naming the flags to give, e.g. ``... give --gyro-units rad/s|deg/s``."""
    parts = [f"{what} ({FLAGS[kind]} {'|'.join(FACTORS[kind])})" for kind, what in missing.items()]
    return f"{path}: cannot tell the units of " + ", ".join(parts) + " from the header; give the flags"


def unit_hint(kind: Kind, other: str, units: dict[str, str], sources: dict[str, str]) -> str:
    """What to do when ``kind`` looks like unit ``other``: a flag only where a flag can change the unit.

    A unit written in the header cannot be overridden (the flag would contradict it), and a bag or
    ULog fixes its units, so there the message points at the file instead of at a flag.
    """
    origin = sources.get(kind, "user")
    if origin == "header":
        return f"the header says {units.get(kind)}: check the file"
    if origin in {"message", "ulog"}:
        return f"the {origin} format fixes {units.get(kind)}: check the recording"
    return f"if the file is in {other}, give {FLAGS[kind]} {other}"


def plausibility_warnings(
    t_s: FloatArray,
    gyro_b_radps: FloatArray,
    accel_b_mps2: FloatArray,
    units: dict[str, str],
    sources: dict[str, str] | None = None,
) -> list[str]:
    """Messages for data that look like another unit than the one used (flags only, nothing changed).

    Parameters
    ----------
    t_s : (n,) float64
        Times after conversion, s.
    gyro_b_radps, accel_b_mps2 : (n, 3) float64
        Rates and specific forces after conversion to SI.
    units : dict
        The canonical units used for ``time``, ``gyro``, ``accel``.
    sources : dict, optional
        Where each unit came from (``header``, ``user``, ``layout ...``, ``message``, ``ulog``): a
        flag is suggested only where a flag can change the unit (not against a header or a bag).
    """
    sources = sources or {}

    def hint(kind: Kind, other: str) -> str:
        return unit_hint(kind, other, units, sources)

    out: list[str] = []
    step = max(1, t_s.size // 100_000)  # a flag needs no more than 1e5 samples
    a = accel_b_mps2[::step]
    g_med = float(np.median(np.sqrt(a[:, 0] ** 2 + a[:, 1] ** 2 + a[:, 2] ** 2)))
    if 0.5 * STANDARD_GRAVITY_MPS2 > g_med > 0.05 * STANDARD_GRAVITY_MPS2:
        out.append(
            f"median |accel| is {g_med:.3g} m/s^2 after reading it as {units['accel']}: " + hint("accel", "g")
        )
    elif g_med > 3.0 * STANDARD_GRAVITY_MPS2:
        out.append(
            f"median |accel| is {g_med:.3g} m/s^2 after reading it as {units['accel']}: "
            + hint("accel", "m/s2")
        )
    w_max = float(np.max(np.abs(gyro_b_radps)))
    if w_max > 40.0:  # 2000 deg/s (the largest usual MEMS range) is 34.9 rad/s
        out.append(
            f"max |gyro| is {w_max:.3g} rad/s after reading it as {units['gyro']} "
            "(beyond any MEMS gyro range): " + hint("gyro", "deg/s")
        )
    dt = float(np.median(np.diff(t_s[: 100_000 + 1])))
    if dt > 1.0 or dt < 1e-5:
        origin = sources.get("time", "user")
        check = "check --time-units" if origin not in {"header", "message", "ulog"} else "check the file"
        out.append(
            f"median time step is {dt:.3g} s after reading time as {units['time']} "
            f"(an IMU samples at 1 Hz..100 kHz): {check}"
        )
    return out
