"""Library errors are the project's error types (issue 11.9): bad arguments raise SettingsError."""

from __future__ import annotations

from pathlib import Path

import pytest

from imunav.errors import ImuNavError, SettingsError
from imunav.readers import read, read_truth
from imunav.records import GroundTruth
from imunav.writers import write_tum_truth


@pytest.mark.parametrize("bad", [None, 3, 2.5, b"imu.csv"])
def test_read_with_a_non_path_is_a_settings_error(bad: object) -> None:
    """Before: TypeError from pathlib."""
    for reader in (read, read_truth):
        with pytest.raises(SettingsError, match=r"expected a file or folder path"):
            reader(bad)  # type: ignore[arg-type]


def test_tum_truth_without_attitude_is_a_project_error(tmp_path: Path) -> None:
    import numpy as np

    truth = GroundTruth(np.arange(3.0), np.zeros((3, 3)))
    with pytest.raises(ImuNavError, match=r"has no quat_wxyz"):
        write_tum_truth(truth, tmp_path / "gt.tum")
