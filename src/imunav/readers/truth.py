"""Ground-truth readers: TUM pose files, EuRoC state / Vicon csv, ANSFL (DJI RTK) GT csv.

All return a :class:`~imunav.records.GroundTruth` with quaternions in imunav's (w, x, y, z) order.

TUM ``t x y z qx qy qz qw`` (evo's order, scalar last) -> ``quat_wxyz = (qw, qx, qy, qz)``.

EuRoC ``#timestamp [ns], p_RS_R_x [m] .., q_RS_w [] .., v_RS_R_x [m s^-1] .., b_w_RS_S_x [rad s^-1] ..,
b_a_RS_S_x [m s^-2] ..``: position, attitude (scalar first already), velocity and the true sensor
biases; columns found by name (the Vicon csv has only p and q).

imunav's own trajectory csv (:func:`imunav.writers.write_csv`, the simulator's ``truth.csv``):
``t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,roll_rad,pitch_rad,yaw_rad[,stationary]``.

ANSFL ``time, ..., compass_heading, pitch, roll [deg], ..., North, East, Down [m]``: NED relative
to the segment start and DJI attitude of the FRD body in NED. Converted to a z-up world with
x = East, y = North, z = Up (ENU), and the body to FLU: ``rot_wb = R_enu_ned @ R_ned_frd @ R_frd_flu``
with ``R_ned_frd = Rz(heading) Ry(pitch) Rx(roll)``. The evaluation aligns the initial yaw anyway,
so the choice of East for x only fixes a rotation about z.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Final

import numpy as np
from scipy.spatial.transform import Rotation

from imunav.errors import ReaderError, RecordError, SettingsError
from imunav.frames import euler_to_quat_wxyz, euler_to_rotation
from imunav.readers.common import warn
from imunav.readers.csvlog import Header, header_table, is_blank, read_header, split_unit
from imunav.readers.euroc import TRUTH_CANDIDATES, find_in_folder
from imunav.readers.fastcsv import Table, parse_table
from imunav.records import FloatArray, GroundTruth

R_ENU_NED: Final = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
R_FRD_FLU: Final = np.diag([1.0, -1.0, -1.0])

_EUROC_GROUPS: Final = {
    "p": ("p_RS_R_x", "p_RS_R_y", "p_RS_R_z"),
    "q": ("q_RS_w", "q_RS_x", "q_RS_y", "q_RS_z"),
    "v": ("v_RS_R_x", "v_RS_R_y", "v_RS_R_z"),
    "bw": ("b_w_RS_S_x", "b_w_RS_S_y", "b_w_RS_S_z"),
    "ba": ("b_a_RS_S_x", "b_a_RS_S_y", "b_a_RS_S_z"),
}
_ANSFL: Final = ("time", "compass_heading", "pitch", "roll", "North", "East", "Down")


def read_truth(path: str | Path) -> GroundTruth:
    """Read a ground-truth file (TUM, EuRoC state/Vicon csv or folder, ANSFL GT csv, imunav csv).

    Parameters
    ----------
    path : path-like
        The file, or a EuRoC folder (``mav0/state_groundtruth_estimate0/data.csv`` inside).

    Returns
    -------
    GroundTruth
        ``t_s`` (n,) s in the file's clock, ``pos_w_m`` (n, 3) m, ``quat_wxyz`` (n, 4) of ``rot_wb``,
        and, where the file has them, ``vel_w_mps`` and the true sensor biases.

    Raises
    ------
    ReaderError
        Missing/empty file, unknown layout (names the columns found), bad values.
    """
    if not isinstance(path, str | os.PathLike):
        raise SettingsError(f"expected a file or folder path (str or Path), got {type(path).__name__}")
    source = Path(path)
    if source.is_dir():
        source = find_in_folder(source, TRUTH_CANDIDATES, "a EuRoC ground truth csv")
    if not source.exists():
        raise ReaderError(f"{source}: no such file")
    try:
        data = source.read_bytes()
    except OSError as err:
        raise ReaderError(f"{source}: cannot read ({err.strerror or err})") from err
    if is_blank(data):
        raise ReaderError(f"{source}: file is empty")
    first = _first_line(data)
    try:
        if "p_RS_R_x" in first:
            return _read_euroc(source, data)
        if all(k in first for k in ("North", "East", "Down")):
            return _read_ansfl(source, data)
        if first.startswith("t_s,") and "x_m" in first:
            return _read_imunav_csv(source, data)
        return _read_tum(source, data)
    except RecordError as err:
        raise ReaderError(f"{source}: {err}") from err


def _first_line(data: bytes) -> str:
    for raw in data.split(b"\n", 20)[:20]:
        if raw.strip():
            return raw.decode("utf-8", "replace")
    return ""


def _columns(source: Path, data: bytes) -> tuple[dict[str, int], Any]:
    header = read_header(data, source)
    index = {split_unit(n)[0].strip(): i for i, n in enumerate(header.names)}
    index.update({n: i for i, n in enumerate(header.names)})  # "t_s" as written, not "t" + unit
    return index, header


def _table(source: Path, data: bytes, header: Header, cols: list[int]) -> Table:
    table = header_table(data, header, cols, source)
    bad = ~np.isfinite(table.values)
    if bad.any():
        k, c = (int(i) for i in np.argwhere(bad)[0])
        raise ReaderError(
            f"{source}: line {int(table.lines[k])}, column {header.names[cols[c]]!r} is not finite"
        )
    return table


def _emit(table: Table) -> list[str]:
    notes: list[str] = []
    for note in table.warnings:
        warn(note, notes)
    return notes


def _check_time(source: Path, t_s: FloatArray, table: Table) -> None:
    steps = np.diff(t_s)
    if steps.size and not np.all(steps > 0):
        k = int(np.argmax(steps <= 0)) + 1
        what = "repeats the time" if steps[k - 1] == 0 else "goes back in time"
        raise ReaderError(
            f"{source}: line {int(table.lines[k])} {what} ({float(t_s[k])!r} after {float(t_s[k - 1])!r})"
        )


def _read_tum(source: Path, data: bytes) -> GroundTruth:
    first = _first_line(data).strip()
    start, line_no = 0, 1
    if first.startswith("#"):  # a comment header (evo writes none, others do)
        start = data.index(b"\n") + 1 if b"\n" in data else len(data)
        line_no = 2
    fields = first.lstrip("#").split()
    numeric = not first.startswith("#")
    if numeric and len(fields) != 8:
        raise ReaderError(
            f"{source}: not a known ground-truth layout: expected TUM 't x y z qx qy qz qw' "
            "(8 numbers a line), "
            f"EuRoC state csv or ANSFL GT csv; first line: {first[:80]!r}"
        )
    delim = "," if "," in first else " "
    names = ["t", "x", "y", "z", "qx", "qy", "qz", "qw"]
    table = parse_table(
        data, start, line_no, ncols=8, wanted=list(range(8)), names=names, delim=delim, source=source
    )
    if table.values.shape[0] == 0:
        raise ReaderError(f"{source}: no poses")
    v = table.values
    if not np.all(np.isfinite(v)):
        k = int(np.argwhere(~np.isfinite(v))[0][0])
        raise ReaderError(f"{source}: line {int(table.lines[k])} has a non-finite value")
    _check_time(source, v[:, 0], table)
    quat = v[:, [7, 4, 5, 6]]  # TUM qx qy qz qw -> imunav (w, x, y, z)
    return GroundTruth(
        v[:, 0], v[:, 1:4], quat, meta={"source": str(source), "format": "tum", "warnings": _emit(table)}
    )


def _read_euroc(source: Path, data: bytes) -> GroundTruth:
    index, header = _columns(source, data)
    t_col = next((i for n, i in index.items() if n.lstrip("#").strip().startswith("timestamp")), None)
    groups = {g: [index.get(n) for n in names] for g, names in _EUROC_GROUPS.items()}
    if t_col is None or None in groups["p"]:
        raise ReaderError(
            f"{source}: EuRoC ground truth needs #timestamp and p_RS_R_x/y/z; found {header.names}"
        )
    present = {g: [int(i) for i in cols if i is not None] for g, cols in groups.items() if None not in cols}
    cols = [t_col] + [c for g in present.values() for c in g]
    table = _table(source, data, header, cols)
    v = table.values
    t_s = v[:, 0] / 1e9  # EuRoC stamps are ns
    _check_time(source, t_s, table)
    out: dict[str, FloatArray] = {}
    j = 1
    for g, gcols in present.items():
        out[g] = v[:, j : j + len(gcols)]
        j += len(gcols)
    return GroundTruth(
        t_s,
        out["p"],
        out.get("q"),
        vel_w_mps=out.get("v"),
        gyro_bias_b_radps=out.get("bw"),
        accel_bias_b_mps2=out.get("ba"),
        meta={
            "source": str(source),
            "format": "euroc",
            "frame": "EuRoC R (Vicon/Leica world, z up); body = sensor S",
            "warnings": _emit(table),
        },
    )


def ned_attitude_to_quat_wxyz(
    heading_deg: FloatArray, pitch_deg: FloatArray, roll_deg: FloatArray
) -> FloatArray:
    """Quaternions (w, x, y, z) of ``rot_wb`` (ENU world, FLU body) from NED heading/pitch/roll, deg, (n,)."""
    euler = np.radians(np.column_stack([roll_deg, pitch_deg, heading_deg]))
    rot = Rotation.from_matrix(R_ENU_NED) * euler_to_rotation(euler) * Rotation.from_matrix(R_FRD_FLU)
    return np.asarray(np.roll(rot.as_quat(), 1, axis=-1), dtype=np.float64)


def _read_ansfl(source: Path, data: bytes) -> GroundTruth:
    index, header = _columns(source, data)
    missing = [n for n in _ANSFL if n not in index]
    if missing:
        raise ReaderError(f"{source}: ANSFL GT csv lacks {missing}; found {header.names}")
    table = _table(source, data, header, [index[n] for n in _ANSFL])
    v = table.values
    _check_time(source, v[:, 0], table)
    north, east, down = v[:, 4], v[:, 5], v[:, 6]
    pos = np.column_stack([east, north, -down])
    quat = ned_attitude_to_quat_wxyz(v[:, 1], v[:, 2], v[:, 3])
    return GroundTruth(
        v[:, 0],
        pos,
        quat,
        meta={
            "source": str(source),
            "format": "ansfl",
            "frame": "NED converted to ENU (x East, y North, z Up); body FRD converted to FLU",
            "warnings": _emit(table),
        },
    )


_IMUNAV_COLS: Final = (
    "t_s",
    "x_m",
    "y_m",
    "z_m",
    "vx_mps",
    "vy_mps",
    "vz_mps",
    "roll_rad",
    "pitch_rad",
    "yaw_rad",
)


def _read_imunav_csv(source: Path, data: bytes) -> GroundTruth:
    index, header = _columns(source, data)
    missing = [n for n in _IMUNAV_COLS if n not in index]
    if missing:
        raise ReaderError(f"{source}: imunav trajectory csv lacks {missing}; found {header.names}")
    table = _table(source, data, header, [index[n] for n in _IMUNAV_COLS])
    v = table.values
    _check_time(source, v[:, 0], table)
    return GroundTruth(
        v[:, 0],
        v[:, 1:4],
        euler_to_quat_wxyz(v[:, 7:10]),
        vel_w_mps=v[:, 4:7],
        meta={"source": str(source), "format": "imunav-csv", "warnings": _emit(table)},
    )
