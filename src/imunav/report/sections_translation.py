"""Reproduction report, part 2: §3.3 translation, Table 1 regenerated, the differences and the method.

See :mod:`imunav.report.sections` for the conventions (one ``section_*`` per heading, numbers from
the :class:`~imunav.report.sections.Context`).
"""

from __future__ import annotations

import math

import numpy as np

from imunav.evaluate import paper_accuracy_pct
from imunav.frames import STANDARD_GRAVITY_MPS2
from imunav.report.document import Document
from imunav.report.experiments import RATE_HZ, TABLE1_GRID, TRANSLATION_VARIANTS
from imunav.report.paper_values import (
    kf_rate_radps,
    lpf_offsets_mps2,
    paper,
    paper_acc_txt,
    paper_lpf_end_error_m,
)
from imunav.report.sections import Context, fmt_num
from imunav.sim import SensorErrors


def section_translation(d: Document, c: Context) -> None:
    st = c.st
    tx, ty = paper("translation.true_x_m"), paper("translation.true_y_m")
    d.h(2, "§3.3 Translation test")
    d.p(
        f"{int(st.mean('translation.samples'))} samples at {st.mean('translation.rate_hz'):.0f} Hz "
        f"(paper: {int(paper('translation.samples'))} at {1 / paper('translation.dt_s'):.0f} Hz), "
        f"(0, 0) → ({tx:g}, {ty:g}) m. Final position (last minus first position per world axis) and the "
        "paper's accuracy `100·(1 - |final - true| / |true|)` (`imunav.evaluate.paper_accuracy_pct`; the "
        "paper's accuracy columns are recomputed the same way from its finals)."
    )
    paper_cells = {
        "lpf": ("translation.lpf_x_m", "translation.lpf_y_m"),
        "kf-zvc": ("translation.kf_x_m", "translation.kf_y_m"),
    }
    rows = []
    for v in TRANSLATION_VARIANTS:
        pre = f"translation.{v}"
        if v in paper_cells:
            kx, ky = paper_cells[v]
            px, py = f"{paper(kx):.4f}", f"{paper(ky):.4f}"
            pax, pay = paper_acc_txt(kx, "translation.true_x_m"), paper_acc_txt(ky, "translation.true_y_m")
        else:
            px = py = pax = pay = "—"
        rows.append(
            [
                f"`{v}`",
                px,
                st.ms(f"{pre}.final_x"),
                py,
                st.ms(f"{pre}.final_y"),
                pax,
                st.ms(f"{pre}.acc_x", ".2f"),
                pay,
                st.ms(f"{pre}.acc_y", ".2f"),
                f"{st.one(f'{pre}.final_x')} / {st.one(f'{pre}.final_y')}",
            ]
        )
    d.table(
        [
            "method",
            "paper X (m)",
            "ours X (m)",
            "paper Y (m)",
            "ours Y (m)",
            "paper acc. X (%)",
            "ours acc. X (%)",
            "paper acc. Y (%)",
            "ours acc. Y (%)",
            f"seed {c.figure_seed} X / Y (m)",
        ],
        rows,
    )
    same = max(
        float(
            np.max(np.abs(st.values[f"translation.kf.final_{a}"] - st.values[f"translation.raw.final_{a}"]))
        )
        for a in ("x", "y")
    )
    d.p(
        "Rows: `lpf` is the paper's LPF baseline as the package runs it (calibrated: gyro bias removed, "
        "levelled, gravity from the static mean, then a Butterworth low-pass); `lpf (no calibration)` is "
        "our reading of the paper's LPF: the same low-pass with gravity removed as the nominal "
        f"{STANDARD_GRAVITY_MPS2} m/s², no levelling and no bias removal; `kf` is the filters without ZVC "
        f"(without measurements they only predict: `kf` and `raw` differ by at most {same:.1e} m); "
        '`kf-zvc` is the paper\'s "KF" with compensation; `kf-zvc (tilt held)` is a diagnostic variant '
        "(the gyro filter holds roll and pitch at rest instead of measuring them from the gravity "
        "direction; see the differences below)."
    )
    T, ax_off, ay_off = lpf_offsets_mps2()
    g = STANDARD_GRAVITY_MPS2
    tilt_x, tilt_y = math.degrees(math.asin(ax_off / g)), math.degrees(math.asin(ay_off / g))
    d.p(
        f"**What the paper's LPF numbers imply.** Over T = {int(paper('translation.samples'))} x "
        f"{paper('translation.dt_s')} s = {T:.2f} s a constant acceleration offset a moves the end by "
        f"0.5·a·T²; the paper's LPF finals need a ≈ 2·{paper('translation.lpf_x_m')}/{T:.2f}² = "
        f"{ax_off:.2f} m/s² on X and 2·{paper('translation.lpf_y_m')}/{T:.2f}² = {ay_off:.2f} m/s² on Y "
        f"(ignoring the true {tx:g} / {ty:g} m): gravity leaking through an unlevelled tilt of about "
        f"{tilt_x:.1f}° / {tilt_y:.1f}°, or an uncompensated accelerometer bias that large. Our simulated "
        f"sensor is level with accelerometer biases of std {SensorErrors.paper().accel.bias_sigma[0]:g} "
        "m/s², so even the uncalibrated LPF stays far below that."
    )
    d.img(
        c.figures["fig6"],
        "Fig. 6 - (a, b) acceleration X / Y raw (dotted) vs filtered and compensated (solid), (c) position "
        f"per axis LPF vs KF, (d) XY path of the KF vs the reference (seed {c.figure_seed})",
    )


def section_table1(d: Document, c: Context) -> None:
    st = c.st
    tx, ty = paper("translation.true_x_m"), paper("translation.true_y_m")
    d.h(2, "Table 1 regenerated (kf-zvc on the translation test)")
    d.p(
        f"Q = β, R = k·cov(a_i) ({int(paper('translation.cov_samples'))}-sample static covariance in the "
        f"paper; ours from the automatically found static period). True X / Y = {tx:g} / {ty:g} m. "
        f"Paper: its single run; ours: mean ± std over {c.n} seeds. Our RMSE is that of the position "
        "error per world axis against the simulator's true trajectory over the whole run "
        "(`evaluate(...).pos_rmse_m`, origin and yaw aligned at the first sample)."
    )
    rows = []
    for r, (qlabel, _e, k) in enumerate(TABLE1_GRID, start=1):
        pre = f"table1.r{r}"
        cells = [qlabel, f"{k:g}·cov(a_i)"]
        for name, pfmt, ofmt in (
            ("final_x", ".4f", ".4f"),
            ("final_y", ".4f", ".4f"),
            ("rmse_x", ".4g", ".4f"),
            ("rmse_y", ".4g", ".4f"),
            ("acc_x", ".2f", ".2f"),
            ("acc_y", ".2f", ".2f"),
        ):
            unit = "pct" if name.startswith("acc") else "m"
            cells += [f"{paper(f'{pre}.{name}_{unit}'):{pfmt}}", st.ms(f"{pre}.{name}", ofmt)]
        rows.append(cells)
    head = ["Q = β", "R"]
    for what in ("X (m)", "Y (m)", "RMSE X (m)", "RMSE Y (m)", "acc. X (%)", "acc. Y (%)"):
        head += [f"paper {what}", f"ours {what}"]
    d.table(head, rows)
    r_all = range(1, len(TABLE1_GRID) + 1)
    span_x = np.ptp([st.mean(f"table1.r{r}.final_x") for r in r_all])
    span_y = np.ptp([st.mean(f"table1.r{r}.final_y") for r in r_all])
    span_p = np.ptp([paper(f"table1.r{r}.final_x_m") for r in r_all])
    d.p(
        f"**The grid barely matters in our filter**: over the six rows our mean final X spans "
        f"{span_x:.2e} m and Y {span_y:.2e} m (the paper's X spans {span_p:.2f} m). In our reading of "
        "eq. (8)-(11) the accelerometer filter has a measurement (held position, zero velocity) only "
        "while Alg. 1 says the body is at rest; during the motion it only predicts, so Q and R change "
        "nothing there, and the offline linear detrending afterwards removes what they change at rest. "
        "The paper does not say what its filter measures during the motion; its strong dependence on Q "
        "and R suggests it filtered the acceleration signal itself (R = cov(a_i) is an acceleration "
        "variance), which we cannot reconstruct from the text."
    )
    d.p(
        "**RMSE.** The paper's RMSE values (e.g. 0.0014 m for a run ending 0.04 m off) are far too small "
        "to be the RMSE of a 2 m trajectory against its truth over the whole run, and the paper does not "
        "define them (perhaps an RMSE of a filter residual or of the signal against its filtered "
        "version). Ours is defined above; the two columns are not comparable."
    )
    chk, mismatch = [], []
    for r in r_all:
        cells = [f"row {r}"]
        for ax, true in (("x", tx), ("y", ty)):
            printed = paper(f"table1.r{r}.acc_{ax}_pct")
            again = paper_accuracy_pct(paper(f"table1.r{r}.final_{ax}_m"), true)
            again_f = math.nan if again is None else again
            cells += [f"{printed:.2f}", f"{again_f:.3f}"]
            if not abs(again_f - printed) <= 0.01:
                mismatch.append(
                    f"row {r} {ax.upper()}: printed {printed:.2f} %, its final gives {again_f:.2f} %"
                )
        chk.append(cells)
    d.p("The paper's accuracy columns recomputed from its own final positions with the same formula:")
    d.table(["Table 1", "printed acc. X (%)", "recomputed X", "printed acc. Y (%)", "recomputed Y"], chk)
    tail = ", except " + "; ".join(mismatch) + " (a typo in the paper)." if mismatch else "."
    d.p("All printed accuracies agree with the formula to rounding" + tail)


def section_differences(d: Document, c: Context) -> None:
    st = c.st
    nc = "translation.lpf (no calibration)"
    held = "translation.kf-zvc (tilt held)"
    _T, ax_off, _ay = lpf_offsets_mps2()
    d.h(2, "Where our result differs from the paper's, and why")
    d.ul(
        [
            'The paper\'s data are not public: every "ours" number comes from simulated logs with the '
            "paper's static gyro levels (§3.1) and typical MEMS accelerometer levels. The paper's numbers "
            f"are single runs (its figures too); ours are means over {c.n} seeds with the seed-"
            f"{c.figure_seed} run beside them.",
            f"**LPF.** The paper's LPF ends at {paper('translation.lpf_x_m')} / "
            f"{paper('translation.lpf_y_m')} m; our calibrated `lpf` ends at "
            f"{st.mean('translation.lpf.final_x'):.3f} / {st.mean('translation.lpf.final_y'):.3f} m, "
            "because it removes the bias and levels from the static period before filtering. Our "
            "uncalibrated reading (`lpf (no calibration)`) ends on average "
            f"{st.mean(nc + '.end_error_xy'):.2f} m (std {st.std(nc + '.end_error_xy'):.2f} m) from the "
            "goal, "
            f"against {st.mean('translation.kf-zvc.end_error_xy'):.3f} m for kf-zvc: far worse, but nowhere "
            f"near the paper's {paper_lpf_end_error_m():.1f} m, which needs the "
            f"≈ {ax_off:.1f} m/s² offset computed above, which our level sensor model does not have.",
            f"**Roll KF.** The paper's KF error ({paper('roll.kf_final_error_deg')}°) needs a rate error "
            f"of about {kf_rate_radps():.4f} rad/s that its own static test does not show; our `kf` "
            "removes the calibrated bias, and even without bias compensation our §3.1-level bias only "
            f"gives {st.mean('roll.kf (no bias compensation).final_error_deg'):.2f}°.",
            f"**Roll KF-ZVC.** Our error ({st.mean('roll.kf-zvc.final_error_deg'):.3f}°) is far below the "
            f"paper's {paper('roll.kfzvc_final_error_deg')}°: the simulated sensor has no scale-factor "
            "error, misalignment or bias drift, and the gravity direction re-measures roll at rest after "
            "the turn.",
            f"**Translation KF-ZVC.** Ours: {st.mean('translation.kf-zvc.acc_x'):.2f} % / "
            f"{st.mean('translation.kf-zvc.acc_y'):.2f} % vs the paper's "
            f"{paper('translation.kf_acc_x_pct')} % / {paper('translation.kf_acc_y_pct')} %. Our mean "
            f"finals overshoot ({st.mean('translation.kf-zvc.final_x'):.4f} / "
            f"{st.mean('translation.kf-zvc.final_y'):.4f} m). With the tilt held at rest instead of "
            "measured from the centred window mean of the specific force the overshoot disappears "
            f"({st.mean(held + '.final_x'):.4f} / {st.mean(held + '.final_y'):.4f} m, "
            f"{st.mean(held + '.acc_x'):.2f} % / {st.mean(held + '.acc_y'):.2f} %): near a motion's start "
            "and end the centred window already holds horizontal acceleration, which the gyro filter "
            "takes for tilt (the same happens on noise-free data).",
            "**Table 1.** The paper's strong dependence on Q and R is not reproduced (see above); our "
            "final positions are the same for all six rows to within the spread printed there.",
            "**RMSE.** Not comparable (the paper's definition is unclear; see Table 1).",
        ]
    )
    tx, ty = paper("translation.true_x_m"), paper("translation.true_y_m")
    chk_x = paper_accuracy_pct(paper("translation.kf_x_m"), tx)
    chk_y = paper_accuracy_pct(paper("translation.kf_y_m"), ty)
    d.h(2, "How the numbers are computed")
    d.ul(
        [
            "final X / Y: last minus first position of the navigated trajectory, world frame "
            "(`evaluate(...).final_displacement_m`);",
            "accuracy: `imunav.evaluate.paper_accuracy_pct(final, true)` = 100·(1 - |final - true| / "
            "|true|) with the simulator's true displacement (check on the paper's own numbers: "
            f"{paper('translation.kf_x_m')} for {tx:g} m gives {fmt_num(chk_x or math.nan, '.3f')} %, "
            f"{paper('translation.kf_y_m')} for {ty:g} m gives {fmt_num(chk_y or math.nan, '.3f')} %);",
            "RMSE: root mean square of the position error per world axis over every sample of the run;",
            "roll error: |error about world X| at the last sample (`evaluate(...).final_att_err_deg[0]`);",
            "LPF / KF comparison: ratio of the mean horizontal end-point errors |(final - true)_XY|;",
            f"seeds: `simulate(scenario, rate_hz={RATE_HZ:g}, errors=SensorErrors.paper(), seed=s)` for "
            f"s in {c.seed_txt}; the same seed for all three tests.",
        ]
    )


__all__ = ["section_differences", "section_table1", "section_translation"]
