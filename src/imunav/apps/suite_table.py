"""The real-data suite's rows, its markdown table (``eval_real.md``) and JSON (``eval_real.json``).

:class:`SuiteRow` is one dataset x method result, :class:`SuiteResult` all of them;
:func:`suite_markdown` renders the table (ANSFL segments summarised per group by their medians)
and the dataset notes with :func:`imunav.report.document.markdown_table`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from imunav.errors import ImuNavError
from imunav.evaluate.metrics import ERROR_AFTER_S
from imunav.report.document import markdown_table

Status = Literal["ok", "skipped", "failed"]
HORIZONS_S: tuple[float, ...] = (1.0, 5.0, 10.0, 30.0)
#: Horizons also shown with the velocity error re-initialised at each window start.
REINIT_HORIZONS_S: tuple[float, ...] = (5.0, 10.0)


@dataclass(frozen=True)
class SuiteRow:
    """One dataset x method result.

    Attributes
    ----------
    dataset : str
        Short name (``euroc_V1_01``, ``xio_short_walk``, ``ansfl_straight_path_1`` ...).
    group : str
        Rows of one group are summarised together in the markdown (ANSFL segments).
    method : str
    status : {"ok", "skipped", "failed"}
    imu_file, truth, alignment, notes : str
        Which file, which reference, which alignment, and what to know to read the numbers.
    metrics : dict
        Plain-Python metrics (report ``as_dict()`` plus dataset-specific ones such as
        ``loop_closure_m`` and ``published_m``); empty when not ok.
    reason : str
        Why a row was skipped or failed.
    seconds : float
        Wall time of the row (reading + navigating + evaluating), s.
    """

    dataset: str
    group: str
    method: str
    status: Status
    imu_file: str = ""
    truth: str = ""
    alignment: str = ""
    notes: str = ""
    metrics: dict[str, Any] = field(default_factory=dict)
    reason: str = ""
    seconds: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        """Plain-Python view for JSON."""
        return {
            "dataset": self.dataset,
            "group": self.group,
            "method": self.method,
            "status": self.status,
            "imu_file": self.imu_file,
            "truth": self.truth,
            "alignment": self.alignment,
            "notes": self.notes,
            "metrics": self.metrics,
            "reason": self.reason,
            "seconds": self.seconds,
        }


@dataclass(frozen=True)
class SuiteResult:
    """All rows of a suite run and the files written."""

    rows: tuple[SuiteRow, ...]
    markdown_path: Path
    json_path: Path
    data_dir: Path

    def by_status(self, status: Status) -> tuple[SuiteRow, ...]:
        """Rows with that status."""
        return tuple(r for r in self.rows if r.status == status)

    def row(self, dataset: str, method: str) -> SuiteRow:
        """The row of one dataset and method (KeyError when absent)."""
        for r in self.rows:
            if r.dataset == dataset and r.method == method:
                return r
        raise KeyError(f"no row {dataset!r} / {method!r}")

    def as_dict(self) -> dict[str, Any]:
        """Plain-Python view for JSON."""
        return {"data_dir": str(self.data_dir), "rows": [r.as_dict() for r in self.rows]}


def _fmt(x: Any, spec: str = ".3f") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return format(x, spec)


def _drift_cell(metrics: dict[str, Any], horizon: float, reinit: bool = False) -> str:
    for d in metrics.get("drift", []):
        if abs(d["horizon_s"] - horizon) < 1e-9:
            if reinit:
                return f"{_fmt(d['median_vel_reinit_m'], '.2f')} / {_fmt(d['p90_vel_reinit_m'], '.2f')}"
            return f"{d['median_m']:.2f} / {d['p90_m']:.2f}"
    return "-"


def _after_cell(metrics: dict[str, Any]) -> str:
    after = metrics.get("error_after_m") or {}
    return " / ".join(_fmt(after.get(f"{h:g}"), ".2f") for h in ERROR_AFTER_S)


def _cells(r: SuiteRow) -> list[str]:
    m = r.metrics
    if "loop_closure_m" in m:
        return [
            _fmt(m["duration_s"], ".1f"),
            _fmt(m["stationary_pct"], ".0f"),
            "-",
            f"**{m['loop_closure_m']:.3f}** loop closure ({m['loop_closure_pct_of_walk']:.1f} % of "
            f"~{m['walk_length_m']:g} m)",
            "-",
            "-",
            "-",
            "-",
            "-",
            "-",
            *["-"] * (len(HORIZONS_S) + len(REINIT_HORIZONS_S)),
            "-",
            f"published {m['published_m']:.3f} m",
        ]
    acc = " / ".join(_fmt(a, ".1f") for a in m.get("accuracy_pct", [None] * 3))
    att = m.get("att_rmse_deg")
    bias = m.get("gyro_bias_rmse_b_radps")
    pct = m.get("end_point_error_pct")
    epe = f"{m['end_point_error_m']:.3f}" + (f" ({pct:.1f} %)" if pct is not None else "")
    return [
        _fmt(m["duration_s"], ".1f"),
        _fmt(m["stationary_pct"], ".0f"),
        _fmt(m["truth_path_length_m"], ".1f"),
        epe,
        acc,
        _fmt(m["ate_m"], ".3f"),
        _after_cell(m),
        _fmt(m.get("tilt_rmse_deg"), ".2f"),
        _fmt(m.get("vel_h_rmse_mps"), ".2f"),
        "-" if att is None else f"{att[2]:.2f}",
        *[_drift_cell(m, h) for h in HORIZONS_S],
        *[_drift_cell(m, h, reinit=True) for h in REINIT_HORIZONS_S],
        "-" if bias is None else " / ".join(f"{math.degrees(b):.3f}" for b in bias),
        "",
    ]


_HEADER = [
    "dataset",
    "method",
    "status",
    "span (s)",
    "still %",
    "truth path (m)",
    "end-point err (m)",
    "accuracy x/y/z (%)",
    "ATE (m)",
    "error at +10 s / +30 s (m)",
    "roll/pitch (tilt) RMSE (deg)",
    "horizontal velocity RMSE (m/s)",
    "yaw RMSE (deg)",
    *[f"drift {h:g} s med / p90 (m)" for h in HORIZONS_S],
    *[f"drift {h:g} s, velocity re-init, med / p90 (m)" for h in REINIT_HORIZONS_S],
    "gyro bias RMSE x/y/z (deg/s)",
    "reference / reason",
]


def _group_summary(rows: list[SuiteRow]) -> list[str]:
    """One line per method for a group of segments: medians over the segments that ran."""
    ok = [r for r in rows if r.status == "ok"]
    bad = [r for r in rows if r.status != "ok"]
    if not ok:
        return ["-"] * (len(_HEADER) - 4) + ["; ".join(sorted({r.reason for r in bad}))[:200]]

    def med(key: str, sub: int | None = None) -> float | None:
        vals = []
        for r in ok:
            v = r.metrics.get(key)
            if sub is not None and v is not None:
                v = v[sub]
            if v is not None:
                vals.append(float(v))
        return float(np.median(vals)) if vals else None

    def med_after(h: float) -> float | None:
        vals = [r.metrics.get("error_after_m", {}).get(f"{h:g}") for r in ok]
        vals = [v for v in vals if v is not None]
        return float(np.median(vals)) if vals else None

    def drift(h: float, reinit: bool = False) -> str:
        med_v, p90_v = [], []
        suffix = "_vel_reinit_m" if reinit else "_m"
        for r in ok:
            for d in r.metrics.get("drift", []):
                if abs(d["horizon_s"] - h) < 1e-9 and d["median" + suffix] is not None:
                    med_v.append(d["median" + suffix])
                    p90_v.append(d["p90" + suffix])
        return f"{np.median(med_v):.2f} / {np.median(p90_v):.2f}" if med_v else "-"

    epe, pct = med("end_point_error_m"), med("end_point_error_pct")
    acc = " / ".join(_fmt(med("accuracy_pct", k), ".1f") for k in range(3))
    return [
        _fmt(med("duration_s"), ".1f"),
        _fmt(med("stationary_pct"), ".0f"),
        _fmt(med("truth_path_length_m"), ".1f"),
        f"{_fmt(epe)} ({_fmt(pct, '.1f')} %)",
        acc,
        _fmt(med("ate_m")),
        " / ".join(_fmt(med_after(h), ".2f") for h in ERROR_AFTER_S),
        _fmt(med("tilt_rmse_deg"), ".2f"),
        _fmt(med("vel_h_rmse_mps"), ".2f"),
        _fmt(med("att_rmse_deg", 2), ".2f"),
        *[drift(h) for h in HORIZONS_S],
        *[drift(h, reinit=True) for h in REINIT_HORIZONS_S],
        "-",
        f"median of {len(ok)} segments" + (f"; {len(bad)} failed" if bad else ""),
    ]


def short_error(err: BaseException) -> str:
    """``TypeName: first line of the message`` (at most 300 characters), for a row's reason."""
    text = str(err).strip().splitlines()[0] if str(err).strip() else ""
    return f"{type(err).__name__}: {text}"[:300]


def skipped_rows(dataset: str, group: str, methods: Sequence[str], reason: str) -> Iterator[SuiteRow]:
    """One ``skipped`` row per method, with the reason."""
    for m in methods:
        yield SuiteRow(dataset=dataset, group=group, method=m, status="skipped", reason=reason)


def suite_json(result: SuiteResult) -> str:
    """``eval_real.json``: every row as plain JSON (numpy scalars and arrays, paths, errors as text)."""
    return json.dumps(result.as_dict(), indent=1, default=_json_default)


def _json_default(obj: object) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, ImuNavError | Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def suite_markdown(rows: Sequence[SuiteRow], data_dir: Path, methods: Sequence[str]) -> str:
    """``eval_real.md``: the results table (one row per dataset x method) and the datasets table."""
    intro = (
        f"Data: `{data_dir}` (see SOURCES.md there). Methods: {', '.join(methods)}. "
        "Metrics: `imunav.evaluate` (origin-yaw alignment unless stated: truth's initial position and "
        "yaw set to ours at the first common sample, roll/pitch never aligned). Drift after h s: our "
        "position change over windows of h s minus the truth's, heading re-initialised at each window "
        "start (not velocity, so it includes the velocity error accumulated before the window); the "
        "'velocity re-init' columns also remove that velocity error at the window start. Windows every "
        "min(h/2, 1 s); medians over segments for the ANSFL groups (per-segment rows in the JSON). "
        "'still %': share of samples the stationary detector (Alg. 1) called at rest. Accuracy: the paper's "
        "100 (1 - |final - true| / |true|) per axis on the final displacement, '-' where |true| < 0.1 m."
    )
    table: list[list[str]] = []
    groups: dict[str, list[SuiteRow]] = {}
    for r in rows:
        groups.setdefault(r.group, []).append(r)
    for group, grows in groups.items():
        if len({r.dataset for r in grows}) > 1:  # a group of segments: one summary line per method
            for m in methods:
                mrows = [r for r in grows if r.method == m]
                status = "ok" if any(r.status == "ok" for r in mrows) else mrows[0].status if mrows else "-"
                table.append([f"{group} (all)", m, status, *_group_summary(mrows)])
            continue
        for r in grows:
            cells = _cells(r) if r.status == "ok" else ["-"] * (len(_HEADER) - 4) + [r.reason]
            if r.status == "ok" and "calibrated on the first" in r.notes:
                cells[-1] = (cells[-1] + "; " if cells[-1] else "") + "static= window (no static period)"
            elif r.status == "ok" and "documented static" in r.notes:
                cells[-1] = (cells[-1] + "; " if cells[-1] else "") + "static= documented 0-3 s"
            table.append([r.dataset, r.method, r.status, *cells])
    datasets: list[list[str]] = []
    seen: set[str] = set()
    for r in rows:
        key = r.group if len({x.dataset for x in groups[r.group]}) > 1 else r.dataset
        if key in seen:
            continue
        seen.add(key)
        notes, imu = r.notes or r.reason, r.imu_file
        if key != r.dataset:
            n = len({x.dataset for x in groups[r.group]})
            imu = f"{n} segments, e.g. {r.imu_file}"
            notes = next((x.notes for x in groups[r.group] if x.notes), notes)
        datasets.append([key, imu, r.truth, r.alignment, notes])
    dataset_header = ["dataset", "IMU file", "truth / reference", "alignment", "notes"]
    parts = [
        "# imunav on real recordings",
        intro,
        markdown_table(_HEADER, table),
        "## Datasets",
        markdown_table(dataset_header, datasets),
    ]
    return "\n\n".join(parts) + "\n"


__all__ = [
    "HORIZONS_S",
    "REINIT_HORIZONS_S",
    "Status",
    "SuiteResult",
    "SuiteRow",
    "short_error",
    "skipped_rows",
    "suite_json",
    "suite_markdown",
]
