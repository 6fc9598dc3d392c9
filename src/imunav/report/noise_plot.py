"""Allan-deviation figures: one log-log plot per sensor, the three axes and their fitted lines."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from imunav.noise import BIAS_INSTABILITY_FACTOR, AllanCurve, AxisNoise, NoiseResult

_COLOURS = ("tab:red", "tab:green", "tab:blue")
_SENSORS = (
    ("gyro", "gyroscope", "rad/s", "rad/s/√Hz", "rad/s²/√Hz"),
    ("accel", "accelerometer", "m/s²", "m/s²/√Hz", "m/s³/√Hz"),
)


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _draw_axis(
    ax: Any, curve: AllanCurve, fit: AxisNoise, colour: str, label: str, units: tuple[str, str]
) -> None:
    tau = curve.tau_s
    ax.loglog(tau, curve.adev, color=colour, lw=1.4, label=f"{label}")
    style = {"color": colour, "lw": 0.9, "alpha": 0.8}
    white_style = "--" if fit.found["white"] else ":"
    rw_style = "--" if fit.found["random_walk"] else ":"
    ax.loglog(tau, fit.white / np.sqrt(tau), white_style, **style, label=f"N = {fit.white:.3g} {units[0]}")
    ax.loglog(
        tau,
        fit.random_walk * np.sqrt(tau / 3.0),
        rw_style,
        **style,
        label=f"K = {fit.random_walk:.3g} {units[1]}",
    )
    ax.plot(
        [fit.tau_bias_instability_s],
        [fit.bias_instability * BIAS_INSTABILITY_FACTOR],
        "o",
        mfc="none",
        color=colour,
        label=f"B = {fit.bias_instability:.3g}",
    )
    for name, marker in (("white", 1.0), ("random_walk", 3.0)):
        if name in fit.regions_s and fit.regions_s[name][0] <= marker <= tau[-1]:
            value = fit.white if name == "white" else fit.random_walk
            ax.plot([marker], [value], "x", color=colour, ms=6)


def plot_allan(result: NoiseResult, out_dir: str | Path) -> list[Path]:
    """Write ``allan_gyro.png`` and ``allan_accel.png`` into ``out_dir``; return their paths.

    Solid: the overlapping Allan deviation of x, y, z. Dashed: the fitted -1/2 (white noise N,
    read at tau = 1 s, marked x) and +1/2 (random walk K, read at tau = 3 s) lines; dotted where the
    region was not found (the value is then a bound). Circle: the minimum (0.664 B).
    """
    plt = _pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for key, title, unit, n_unit, k_unit in _SENSORS:
        curves: tuple[AllanCurve, ...] = getattr(result, f"{key}_curves")
        fits: tuple[AxisNoise, ...] = getattr(result, key)
        fig, ax = plt.subplots(figsize=(7.5, 5.5))
        for j, (curve, fit) in enumerate(zip(curves, fits, strict=True)):
            _draw_axis(ax, curve, fit, _COLOURS[j], "xyz"[j], (n_unit, k_unit))
        lo = min(float(c.adev.min()) for c in curves)
        hi = max(float(c.adev.max()) for c in curves)
        ax.set_ylim(lo / 3.0, hi * 3.0)
        ax.set_xlabel("τ [s]")
        ax.set_ylabel(f"Allan deviation [{unit}]")
        ax.set_title(f"{title}: {result.duration_s / 3600:.2g} h at {result.rate_hz:.4g} Hz")
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=7, ncol=3)
        fig.tight_layout()
        path = out / f"allan_{key}.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        paths.append(path)
    return paths
