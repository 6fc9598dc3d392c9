"""Rotor-drag rows of the real-data suite (issue 10): each EuRoC flight with drag fitted on the OTHER.

For V1_01 the model is fitted on V1_02 (its state ground truth, first 40 s of IMU) and for V1_02 on
V1_01 (Vicon poses, velocity by central differences), with :func:`imunav.dragfit.fit_drag`; then
``eskf`` runs with ``--drag`` alone and with ``--vertical-prior 0.5`` (indoor flights: the height
changes slowly). The rows sit beside raw / kf-zvc / eskf of the same flight in ``eval_real.md``.
:mod:`imunav.apps.suite` passes in its own per-method runner and evaluation, so these rows are made
exactly as the others.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from imunav.apps.suite_table import SuiteRow, skipped_rows
from imunav.kalman.eskf import EskfSettings
from imunav.readers import read, read_truth
from imunav.settings import NavSettings

#: (dataset, IMU file, truth file) of the two EuRoC flights, relative to the data folder.
EUROC: dict[str, tuple[str, str]] = {
    "euroc_V1_01": ("euroc_V1_01_easy/imu0_data.csv", "euroc_V1_01_easy/groundtruth_20hz_tum.txt"),
    "euroc_V1_02": (
        "euroc_V1_02_medium/imu0_data_first40s.csv",
        "euroc_V1_02_medium/state_groundtruth_estimate0_data.csv",
    ),
}
#: Vertical-speed prior of the second drag row, m/s.
VERTICAL_PRIOR_MPS = 0.5
#: Row labels (method column).
DRAG_ROWS: tuple[str, ...] = ("eskf+drag", f"eskf+drag+vz{VERTICAL_PRIOR_MPS:g}")
#: Static period used (SOURCES.md: the flights rest on the ground 0-3.5 s), s.
STATIC_S = 3.0

#: ``per_method(base, log, work, variants=...)`` of :mod:`imunav.apps.suite` (bound to its context).
PerMethod = Callable[..., Iterator[SuiteRow]]


def euroc_drag_rows(
    data_dir: Path, per_method: PerMethod, evaluated: Callable[[Any], Any], methods: Sequence[str]
) -> Iterator[SuiteRow]:
    """The drag rows of both EuRoC flights (skipped when ``eskf`` is not among ``methods``)."""
    from imunav.dragfit import fit_drag

    for name, (imu, gt) in EUROC.items():
        other = next(k for k in EUROC if k != name)
        paths = [data_dir / p for p in (imu, gt, *EUROC[other])]
        group = f"{name}_drag"
        if "eskf" not in methods:
            yield from skipped_rows(group, group, DRAG_ROWS, "eskf is not among the methods")
            continue
        if missing := [p for p in paths if not p.is_file()]:
            yield from skipped_rows(group, group, DRAG_ROWS, f"missing {missing[0]}")
            continue
        model = fit_drag(read(paths[2]), read_truth(paths[3]), vehicle=f"EuRoC {other}")
        log, truth = read(paths[0]), read_truth(paths[1])
        t0 = float(log.t_s[0])
        fit = model.fit
        base = SuiteRow(
            dataset=group,
            group=group,
            method="",
            status="ok",
            imu_file=imu,
            truth=f"as {name}",
            alignment="origin-yaw",
            notes=f"drag fitted on {other}: mu {model.drag_per_s.round(3).tolist()} 1/s, lever arm "
            f"{model.lever_arm_b_m.round(3).tolist()} m, R^2 {fit['r2_xy']}; calibrated on 0-{STATIC_S:g} s",
        )
        variants = []
        for label, vertical in zip(DRAG_ROWS, (None, VERTICAL_PRIOR_MPS), strict=True):
            settings = NavSettings(eskf=EskfSettings(drag=model, vertical_prior_mps=vertical))
            variants.append((label, "eskf", {"settings": settings, "static": (t0, t0 + STATIC_S)}))
        yield from per_method(replace(base), log, evaluated(truth), variants=variants)
