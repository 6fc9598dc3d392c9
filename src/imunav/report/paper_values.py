"""The paper's own numbers (Lasmadi et al. 2017): the only constants of the reproduction report.

:data:`PAPER` holds every number the report compares with, keyed ``experiment.quantity``, each
with the section it is printed in. The helpers below derive from these numbers only (what the
paper's LPF finals or KF roll drift imply); nothing here is computed from a simulation.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from imunav.evaluate import paper_accuracy_pct


@dataclass(frozen=True)
class PaperValue:
    """One number printed in the paper, with where it is printed and what it is."""

    value: float
    section: str
    what: str


def _table1() -> dict[str, PaperValue]:
    # Q = beta = 0.00617^e, R = k cov(a_i); then final X, Y (m), RMSE X, Y (m), accuracy X, Y (%)
    rows = (
        (0.25, 1, 3.5436, 2.0508, 0.0626, 0.0394, 22.82, -5.08),
        (0.5, 1, 2.6569, 0.4743, 0.0246, 0.0197, 67.15, 47.43),
        (1.0, 1, 2.0102, 0.7610, 3.8355e-04, 0.0090, 99.49, 76.1),
        (1.0, 10, 1.9625, 0.9624, 0.0014, 0.0014, 98.12, 96.24),
        (1.0, 100, 1.9491, 0.9311, 0.0019, 0.0026, 97.45, 93.11),
        (1.0, 1000, 1.9451, 0.8964, 0.0021, 0.0039, 94.51, 89.64),
    )
    names = ("beta_exponent", "k", "final_x_m", "final_y_m", "rmse_x_m", "rmse_y_m", "acc_x_pct", "acc_y_pct")
    out = {"table1.beta_base": PaperValue(0.00617, "Table 1, §3.3", "base of Q = beta")}
    for r, row in enumerate(rows, start=1):
        for name, value in zip(names, row, strict=True):
            out[f"table1.r{r}.{name}"] = PaperValue(float(value), "Table 1", f"row {r}: {name}")
    return out


#: Every number of the paper that the report compares with, keyed ``experiment.quantity``.
PAPER: Mapping[str, PaperValue] = MappingProxyType(
    {
        # §3.1 static test, Fig. 3 (a): raw gyro amplitude range per axis, rad/s
        "static.gyro_min_x_radps": PaperValue(-0.0020, "§3.1", "raw gyro X minimum"),
        "static.gyro_max_x_radps": PaperValue(0.0026, "§3.1", "raw gyro X maximum"),
        "static.gyro_min_y_radps": PaperValue(-0.0067, "§3.1", "raw gyro Y minimum"),
        "static.gyro_max_y_radps": PaperValue(0.0061, "§3.1", "raw gyro Y maximum"),
        "static.gyro_min_z_radps": PaperValue(-0.0060, "§3.1", "raw gyro Z minimum"),
        "static.gyro_max_z_radps": PaperValue(0.0069, "§3.1", "raw gyro Z maximum"),
        "static.gyro_compensated_radps": PaperValue(0.0, "§3.1, Fig. 3 (b)", "compensated gyro, all axes"),
        "static.accel_compensated_xy_mps2": PaperValue(0.0, "§3.1, Fig. 4 (b)", "compensated accel X, Y"),
        "static.accel_compensated_z_mps2": PaperValue(9.812, "§3.1, Fig. 4 (b)", "compensated accel Z"),
        # §3.2 roll test, Fig. 5 (c, d)
        "roll.angle_deg": PaperValue(46.0, "§3.2", "roll angle of the test"),
        "roll.kf_final_error_deg": PaperValue(4.8615, "§3.2", "final roll error, KF"),
        "roll.kfzvc_final_error_deg": PaperValue(1.9050, "§3.2", "final roll error, KF-ZVC"),
        "roll.kfzvc_final_rad": PaperValue(0.8361, "§3.2", "final roll estimate, KF-ZVC"),
        "roll.iteration_a": PaperValue(160, "§3.2", "iteration where drift starts"),
        "roll.kf_at_a_rad": PaperValue(0.0110, "§3.2", "KF roll at iteration 160, rad"),
        "roll.kf_at_a_deg": PaperValue(0.6303, "§3.2", "KF roll at iteration 160, deg as printed"),
        "roll.kfzvc_at_a_rad": PaperValue(0.00024, "§3.2", "KF-ZVC roll at iteration 160, rad"),
        "roll.kfzvc_at_a_deg": PaperValue(0.0014, "§3.2", "KF-ZVC roll at iteration 160, deg as printed"),
        "roll.iteration_b": PaperValue(645, "§3.2", "second iteration quoted"),
        "roll.kf_at_b_rad": PaperValue(0.0459, "§3.2", "KF roll at iteration 645, rad"),
        "roll.kf_at_b_deg": PaperValue(2.6299, "§3.2", "KF roll at iteration 645, deg as printed"),
        "roll.kfzvc_at_b_rad": PaperValue(0.0100, "§3.2", "KF-ZVC roll at iteration 645, rad"),
        "roll.kfzvc_at_b_deg": PaperValue(0.0573, "§3.2", "KF-ZVC roll at iteration 645, deg as printed"),
        # §3.3 translation test, Fig. 6
        "translation.samples": PaperValue(713, "§3.3", "samples in the test"),
        "translation.dt_s": PaperValue(0.01, "§3.3", "sampling interval"),
        "translation.cov_samples": PaperValue(200, "§3.3", "samples of cov(a_i)"),
        "translation.true_x_m": PaperValue(2.0, "§3.3", "true final X"),
        "translation.true_y_m": PaperValue(1.0, "§3.3", "true final Y"),
        "translation.lpf_x_m": PaperValue(35.8510, "§3.3", "final X by LPF"),
        "translation.lpf_y_m": PaperValue(17.9774, "§3.3", "final Y by LPF"),
        "translation.kf_x_m": PaperValue(1.9625, "§3.3", "final X by KF (with compensation)"),
        "translation.kf_y_m": PaperValue(0.9624, "§3.3", "final Y by KF (with compensation)"),
        "translation.kf_acc_x_pct": PaperValue(98.12, "§3.3", "KF-X accuracy"),
        "translation.kf_acc_y_pct": PaperValue(96.24, "§3.3", "KF-Y accuracy"),
        **_table1(),
    }
)


def paper(key: str) -> float:
    """The paper's number ``key`` of :data:`PAPER`."""
    return PAPER[key].value


def paper_lpf_end_error_m() -> float:
    tx, ty = paper("translation.true_x_m"), paper("translation.true_y_m")
    return math.hypot(paper("translation.lpf_x_m") - tx, paper("translation.lpf_y_m") - ty)


def paper_end_error_ratio() -> float:
    tx, ty = paper("translation.true_x_m"), paper("translation.true_y_m")
    lpf = math.hypot(paper("translation.lpf_x_m") - tx, paper("translation.lpf_y_m") - ty)
    kf = math.hypot(paper("translation.kf_x_m") - tx, paper("translation.kf_y_m") - ty)
    return lpf / kf


def kf_rate_radps() -> float:
    """The rate error the paper's KF roll drift implies (rad over samples at rest), rad/s."""
    return paper("roll.kf_at_b_rad") / (paper("roll.iteration_b") * paper("translation.dt_s"))


def lpf_offsets_mps2() -> tuple[float, float, float]:
    """T and the constant accelerations that give the paper's LPF finals in T: 2 d / T^2."""
    T = paper("translation.samples") * paper("translation.dt_s")
    return T, 2 * paper("translation.lpf_x_m") / T**2, 2 * paper("translation.lpf_y_m") / T**2


def paper_acc_txt(est_key: str, true_key: str) -> str:
    a = paper_accuracy_pct(paper(est_key), paper(true_key))
    return "—" if a is None else f"{a:.2f}"


__all__ = [
    "PAPER",
    "PaperValue",
    "kf_rate_radps",
    "lpf_offsets_mps2",
    "paper",
    "paper_acc_txt",
    "paper_end_error_ratio",
    "paper_lpf_end_error_m",
]
