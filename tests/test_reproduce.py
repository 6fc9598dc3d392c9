"""The reproduction report: computed (not copied) numbers, the paper's accuracy check, the files."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from imunav.evaluate import paper_accuracy_pct
from imunav.report.experiments import progress_bar
from imunav.report.reproduce import PAPER, ReproductionResult, paper, reproduce
from imunav.sim import SensorErrors, simulate

FIGURES = ("fig3_static_gyro.png", "fig4_static_accel.png", "fig5_roll.png", "fig6_translation.png")


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> tuple[ReproductionResult, ReproductionResult]:
    """The same small report for two different seed sets."""
    a = reproduce(tmp_path_factory.mktemp("a"), seeds=3, progress=False)
    b = reproduce(tmp_path_factory.mktemp("b"), seeds=(3, 4, 5), progress=False, figure_seed=3)
    return a, b


def _table_row(md: str, first_cell: str) -> str:
    rows = [line for line in md.splitlines() if line.startswith(f"| {first_cell} |")]
    assert rows, f"no table row starting with {first_cell!r}"
    return rows[0]


def test_paper_accuracy_formula_reproduces_the_papers_own_numbers() -> None:
    acc_x = paper_accuracy_pct(paper("translation.kf_x_m"), paper("translation.true_x_m"))
    acc_y = paper_accuracy_pct(paper("translation.kf_y_m"), paper("translation.true_y_m"))
    assert acc_x is not None
    assert acc_y is not None
    assert acc_x == pytest.approx(paper("translation.kf_acc_x_pct"), abs=0.01)  # 98.125 printed 98.12
    assert acc_y == pytest.approx(paper("translation.kf_acc_y_pct"), abs=0.01)  # 96.24
    assert acc_x == pytest.approx(98.12, abs=0.01)
    assert acc_y == pytest.approx(96.24, abs=0.01)


PAPER_TEXT = (
    Path(__file__).resolve().parents[1].parent
    / "shared"
    / "paper"
    / "lasmadi2017-inertial-navigation-quadrotor-kf-drift-compensation.txt"
)


def _printed_forms(value: float) -> set[str]:
    """How a number may be printed exactly (decimals, shortest, exponent, 1/n); no rounded forms."""
    forms = {f"{value:.{d}f}" for d in range(6)} | {repr(value), f"{value:g}", f"{value:.4e}"}
    exact = {f for f in forms if float(f) == value}
    if 0 < value < 1 and (1 / value).is_integer():  # Table 1's exponents, printed (0.00617)^{1/4}
        exact.add(f"1/{int(1 / value)}")
    return exact | {f.replace("-", "\N{MINUS SIGN}") for f in exact}


def test_every_paper_constant_is_printed_in_the_paper() -> None:
    """Each number of PAPER appears in the paper's text as a whole number token (a transcription check).

    A typo in a constant (1.9652 for 1.9625) is not found. Small integers (k = 1, 10) are weak checks.
    """
    if not PAPER_TEXT.is_file():
        pytest.skip(f"paper text {PAPER_TEXT} not present")
    text = PAPER_TEXT.read_text(encoding="utf-8")

    def printed(value: float) -> bool:
        return any(re.search(rf"(?<![\d.]){re.escape(f)}(?!\d)", text) for f in _printed_forms(value))

    assert all(v.section and v.what for v in PAPER.values())
    missing = {k: v.value for k, v in PAPER.items() if not printed(v.value)}
    assert not missing, f"not printed in the paper: {missing}"
    assert not printed(1.9652)  # the check can fail: a transposed Table 1 / §3.3 number is absent


def test_paper_scenarios_have_713_samples_at_100_hz() -> None:
    log, truth = simulate("paper-translation", rate_hz=100.0, errors=SensorErrors.paper(), seed=0)
    assert len(log) == paper("translation.samples") == 713
    assert log.rate_hz == pytest.approx(1 / paper("translation.dt_s"))
    assert truth.pos_w_m[-1, :2] == pytest.approx(
        [paper("translation.true_x_m"), paper("translation.true_y_m")]
    )


def test_files_exist_and_html_embeds_the_figures(runs: tuple[ReproductionResult, ReproductionResult]) -> None:
    res = runs[0]
    assert res.report_md.is_file()
    assert res.report_html.is_file()
    assert sorted(p.name for p in res.figures) == sorted(FIGURES)
    md = res.report_md.read_text(encoding="utf-8")
    page = res.report_html.read_text(encoding="utf-8")
    for name in FIGURES:
        path = res.out_dir / name
        assert path.is_file()
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"]({name})" in md
    assert page.count('src="data:image/png;base64,') == len(FIGURES)
    assert not re.search(r'src="(?!data:)', page)  # self-contained: no external images
    assert "<table>" in page
    assert "Table 1 regenerated" in page


def test_report_states_seeds_and_representative_run(
    runs: tuple[ReproductionResult, ReproductionResult],
) -> None:
    a, b = runs
    assert a.seeds == (0, 1, 2)
    assert a.figure_seed == 0
    md_a, md_b = a.report_md.read_text(encoding="utf-8"), b.report_md.read_text(encoding="utf-8")
    assert "Monte-Carlo seeds: 3 (0..2)" in md_a
    assert "seed 0" in md_a
    assert "Monte-Carlo seeds: 3 (3..5)" in md_b
    assert "seed 3" in md_b


def test_tables_are_computed_not_copied(runs: tuple[ReproductionResult, ReproductionResult]) -> None:
    a, b = runs
    md_a, md_b = a.report_md.read_text(encoding="utf-8"), b.report_md.read_text(encoding="utf-8")
    for key in (
        "translation.kf-zvc.final_x",
        "translation.lpf.final_y",
        "roll.kf-zvc.final_error_deg",
        "table1.r1.rmse_x",
        "static.raw_gyro.max_y",
    ):
        assert a.summary[key] != b.summary[key], key
    for row in ("`kf-zvc`", "`lpf`", "0.00617^(1/4)", "final roll error, KF-ZVC (deg)", "raw gyro Y (rad/s)"):
        assert _table_row(md_a, row) != _table_row(md_b, row), row
    # the paper's own cells are the same constants in both
    assert "| 1.9625 |" in _table_row(md_a, "`kf-zvc`")
    assert "| 1.9625 |" in _table_row(md_b, "`kf-zvc`")
    # ours are not the paper's numbers
    assert a.summary["translation.kf-zvc.final_x"] != pytest.approx(paper("translation.kf_x_m"), abs=1e-3)


def test_targets_and_direction_of_the_paper(runs: tuple[ReproductionResult, ReproductionResult]) -> None:
    a, _b = runs
    names = {t.name: t for t in a.targets}
    assert names["translation kf-zvc accuracy X (%) >= paper"].met
    assert names["translation kf-zvc accuracy Y (%) >= paper"].met
    assert names["roll kf-zvc final error (deg) < paper"].met
    # kf-zvc beats the uncalibrated LPF by far, as the paper's KF beats its LPF
    assert (
        a.summary["translation.lpf (no calibration).end_error_xy"]
        > 10 * a.summary["translation.kf-zvc.end_error_xy"]
    )
    md = a.report_md.read_text(encoding="utf-8")
    assert "Done-when targets" in md
    assert "**met**" in md


def test_report_flags_the_papers_table1_typo(runs: tuple[ReproductionResult, ReproductionResult]) -> None:
    md = runs[0].report_md.read_text(encoding="utf-8")
    assert "row 6 X: printed 94.51 %, its final gives 97.2" in md


def test_seed_arguments_are_checked(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="seeds"):
        reproduce(tmp_path, seeds=0, progress=False)
    with pytest.raises(ValueError, match="distinct"):
        reproduce(tmp_path, seeds=(1, 1), progress=False)


def test_progress_bar_goes_to_stderr(capsys: pytest.CaptureFixture[str]) -> None:
    progress_bar(1, 2, True)
    progress_bar(2, 2, True)
    progress_bar(1, 2, False)
    out, err = capsys.readouterr()
    assert out == ""
    assert "1/2 seeds" in err
    assert "2/2 seeds" in err
    assert err.endswith("\n")
