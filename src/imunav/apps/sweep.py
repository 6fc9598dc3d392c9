"""Settings overrides by dotted name (``--set accel_kf.r_factor=1,10,100``) and their grid.

A key is a dotted path through :class:`~imunav.NavSettings`' nested frozen dataclasses
(``stationary.window_s``, ``static.detector.window_s``, ``accel_kf.r_factor``); the values are
converted by the field's type (float, int, bool, str, ``X | None``). The paper's names are
accepted as aliases: ``accel_kf.k`` is the k of R = k cov(a_i) (paper eq. 10), which the code
calls ``accel_kf.r_factor``.
"""

from __future__ import annotations

import dataclasses
import itertools
import types
import typing
from collections.abc import Sequence
from typing import Any, Final

from imunav.errors import SettingsError

#: The paper's names -> the code's (``k`` of eq. 10 is ``AccelKfSettings.r_factor``).
ALIASES: Final = {"accel_kf.k": "accel_kf.r_factor", "gyro_kf.k": "gyro_kf.r_factor"}

Override = tuple[tuple[str, Any], ...]  # ((key, value), ...) in the order the keys were given


def setting_types(settings: Any, prefix: str = "") -> dict[str, Any]:
    """Every leaf setting of a settings dataclass as ``dotted key -> type`` (resolved annotations)."""
    hints = typing.get_type_hints(type(settings))
    out: dict[str, Any] = {}
    for f in dataclasses.fields(settings):
        value = getattr(settings, f.name)
        key = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            out.update(setting_types(value, key + "."))
        else:
            out[key] = hints[f.name]
    return out


def _convert(key: str, kind: Any, text: str) -> Any:
    args = typing.get_args(kind)
    if typing.get_origin(kind) in (typing.Union, types.UnionType) and type(None) in args:
        if text.lower() == "none":
            return None
        rest = [a for a in args if a is not type(None)]
        return _convert(key, rest[0], text) if len(rest) == 1 else text
    if typing.get_origin(kind) is typing.Literal:
        if text not in args:
            raise SettingsError(f"--set {key}: {text!r} is not one of {', '.join(map(str, args))}")
        return text
    try:
        if kind is bool:
            if text.lower() in ("1", "true", "yes", "on"):
                return True
            if text.lower() in ("0", "false", "no", "off"):
                return False
            raise ValueError(text)
        if kind in (int, float, str):
            return kind(text)
    except ValueError:
        raise SettingsError(f"--set {key}: {text!r} is not a {kind.__name__}") from None
    raise SettingsError(f"--set {key}: a {kind} setting cannot be set from the command line")


def parse_sets(items: Sequence[str], settings: Any) -> list[tuple[str, list[Any]]]:
    """``["accel_kf.k=1,10", ...]`` -> ``[("accel_kf.r_factor", [1.0, 10.0]), ...]``, checked.

    Raises
    ------
    SettingsError
        Not ``KEY=V1[,V2...]``, an unknown key (the message lists the valid ones), a value that
        does not convert, or a key given twice.
    """
    known = setting_types(settings)
    out: list[tuple[str, list[Any]]] = []
    for item in items:
        key, sep, values = item.partition("=")
        key = ALIASES.get(key.strip(), key.strip())
        if not sep or not values.strip():
            raise SettingsError(f"--set expects KEY=V1[,V2...], got {item!r}")
        if key not in known:
            raise SettingsError(
                f"--set: unknown setting {key!r}; valid: {', '.join(sorted(known))} "
                f"(aliases: {', '.join(f'{a} = {b}' for a, b in ALIASES.items())})"
            )
        if any(key == k for k, _ in out):
            raise SettingsError(f"--set {key} given twice; give all its values once: {key}=V1,V2")
        out.append((key, [_convert(key, known[key], v.strip()) for v in values.split(",")]))
    return out


def grid(sets: Sequence[tuple[str, list[Any]]]) -> list[Override]:
    """Every combination of the values (the first key varies slowest); ``[()]`` without sets."""
    keys = [k for k, _ in sets]
    return [tuple(zip(keys, combo, strict=True)) for combo in itertools.product(*(v for _, v in sets))]


def apply(settings: Any, override: Override) -> Any:
    """A copy of ``settings`` with the dotted keys replaced (the dataclasses validate the values)."""
    for key, value in override:
        settings = _replace(settings, key.split("."), value)
    return settings


def _replace(obj: Any, path: list[str], value: Any) -> Any:
    head, *rest = path
    new = value if not rest else _replace(getattr(obj, head), rest, value)
    return dataclasses.replace(obj, **{head: new})


def tag(override: Override) -> str:
    """A file-name part for one grid point: ``accel_kf.r_factor=10,stationary.window_s=0.2``."""
    return ",".join(f"{k}={v}" for k, v in override)
