"""``imunav batch``: navigate many logs (a fleet, a campaign, a sweep) on a Dask cluster.

Inputs are files, folders (searched recursively) or globs. A folder that is one recording (a ROS 2
bag with ``metadata.yaml``, a EuRoC folder with ``[mav0/]imu0/data.csv``) is one input; below
other folders every file with a log suffix (:data:`LOG_SUFFIXES`) is an input, also when it turns
out to be broken (it becomes an error row); other files (yaml, md, png, ...) are not inputs.

The work runs on ``dask.distributed``: a ``LocalCluster`` of worker processes, or an existing
cluster at ``scheduler`` (``tcp://host:8786``). Each task gets a path, reads the log itself, and
writes ``OUT/<relative path>[.<setting=value,...>].tum`` and a JSON summary next to it (the JSON
last, by rename, so that its presence means the outputs are complete). The client rewrites
``OUT/summary.csv`` and ``OUT/summary.md`` (by rename, always consistent) after every result.
A rerun skips the inputs whose JSON is newer than the input and was made with the same method,
preset and settings.
"""

from __future__ import annotations

import contextlib
import csv
import glob
import io
import json
import logging
import os
import sys
import time
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final, TextIO

from imunav.apps.sweep import Override, apply, grid, parse_sets, tag
from imunav.errors import ImuNavWarning, SettingsError

#: Suffixes of the log formats ``read()`` knows (``.db3``/``.mcap`` count outside a bag folder).
LOG_SUFFIXES: Final = (".csv", ".csv.gz", ".bag", ".ulg", ".tlog", ".db3", ".mcap")
COLUMNS: Final = (
    "input",
    "status",
    "error",
    "format",
    "samples",
    "duration_s",
    "rate_hz",
    "method",
    "final_x_m",
    "final_y_m",
    "final_z_m",
    "distance_m",
    "stationary_share",
    "warnings",
    "wall_s",
)


# ---- inputs -----------------------------------------------------------------------------------


def is_recording_folder(folder: Path) -> bool:
    """True for a folder that is one recording: a ROS 2 bag or a EuRoC (``mav0``) folder."""
    from imunav.readers.euroc import is_euroc_folder

    return (folder / "metadata.yaml").is_file() or is_euroc_folder(folder)


def _has_log_suffix(path: Path) -> bool:
    name = path.name.lower()
    return any(name.endswith(s) for s in LOG_SUFFIXES)


def _walk(folder: Path) -> Iterator[Path]:
    if is_recording_folder(folder):
        yield folder
        return
    for root, dirs, files in os.walk(folder):
        here = Path(root)
        keep = []
        for d in sorted(dirs):
            if is_recording_folder(here / d):
                yield here / d
            elif not d.startswith("."):
                keep.append(d)
        dirs[:] = keep
        yield from (here / f for f in sorted(files) if _has_log_suffix(here / f))


def find_inputs(items: Sequence[str]) -> list[Path]:
    """The inputs named by files, folders and globs, each once, in a stable order.

    Raises
    ------
    SettingsError
        A name that is neither an existing path nor a glob that matches, or no input at all.
    """
    found: dict[Path, None] = {}
    for item in items:
        p = Path(item)
        if p.exists():
            matches = [p]
        elif glob.has_magic(item):
            matches = [Path(m) for m in sorted(glob.glob(item, recursive=True))]
            if not matches:
                raise SettingsError(f"{item}: the pattern matches nothing")
        else:
            raise SettingsError(f"{item}: no such file or folder")
        for m in matches:
            for x in _walk(m) if m.is_dir() else ([m] if _has_log_suffix(m) else []):
                found.setdefault(x.resolve(), None)
    if not found:
        raise SettingsError(f"no log found in {' '.join(items)} (looked for {', '.join(LOG_SUFFIXES)})")
    return list(found)


def relative_names(paths: Sequence[Path]) -> list[str]:
    """Names of the inputs relative to the deepest folder holding them all (unique by construction)."""
    base = Path(os.path.commonpath([str(p.parent) for p in paths]))
    return [p.relative_to(base).as_posix() for p in paths]


def _mtime(path: Path) -> float:
    if path.is_file():
        return path.stat().st_mtime
    times = [path.stat().st_mtime]
    for root, _dirs, files in os.walk(path):
        times += [(Path(root) / f).stat().st_mtime for f in files]
    return max(times)


# ---- one task (runs on a worker) -------------------------------------------------------------


def _one_line(err: BaseException) -> str:
    text = " ".join(str(err).split()) or "(no message)"
    text = f"{type(err).__name__}: {text}"
    return text if len(text) <= 300 else text[:297] + "..."


def _atomic_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)


def _guess_format(path: str) -> str:
    try:
        from imunav.readers import detect_format

        return detect_format(path)[0]
    except Exception:  # the file is what is broken: say what its suffix claims
        return Path(path).suffix.lstrip(".").lower()


def run_job(job: dict[str, Any]) -> dict[str, Any]:
    """Read, navigate and write one input (on a worker); return its summary row. Never raises.

    ``job`` holds ``path``, ``input`` (its relative name), ``tum``, ``json`` (output paths),
    ``method``, ``preset``, ``causal`` and ``override`` (``[[key, value], ...]``).
    """
    from imunav import navigate, read, write
    from imunav.apps.summary import run_summary
    from imunav.presets import choose_preset, get_preset
    from imunav.writers import to_jsonable

    t0 = time.perf_counter()
    override: Override = tuple((k, v) for k, v in job["override"])
    row: dict[str, Any] = dict.fromkeys(COLUMNS, "") | {"input": job["input"], "method": job["method"]}
    row |= dict(override)
    tum, summary = Path(job["tum"]), None
    tum.parent.mkdir(parents=True, exist_ok=True)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ImuNavWarning)  # the readers keep them in meta["warnings"]
            log = read(job["path"])
            preset = job["preset"] or choose_preset(log)[0]  # no --preset: from the log, as `run`
            settings = apply(get_preset(preset), override)
            traj = navigate(log, job["method"], settings, causal=job["causal"])
        row["method"] = traj.method  # what "auto" resolved to
        summary = run_summary(log, traj)
        tmp = tum.with_name(f".{tum.name}.tmp{os.getpid()}.tum")
        write(traj, tmp)
        tmp.replace(tum)
        x, y, z = summary["final_pos_w_m"]
        row |= {
            "status": "ok",
            "format": summary["format"] or "",
            "samples": summary["samples"],
            "duration_s": round(summary["duration_s"], 6),
            "rate_hz": round(summary["rate_hz"], 3),
            "final_x_m": x,
            "final_y_m": y,
            "final_z_m": z,
            "distance_m": summary["distance_m"],
            "stationary_share": summary["stationary_share"],
            "warnings": " | ".join(summary["warnings"])[:500],
        }
    except Exception as err:  # every failure of one input is its row, never the batch's crash
        tum.unlink(missing_ok=True)
        row |= {"status": "error", "error": _one_line(err), "format": _guess_format(job["path"])}
    row["wall_s"] = round(time.perf_counter() - t0, 3)
    signature = {k: job[k] for k in ("method", "preset", "causal", "override")}
    record = {"row": row, "job": signature, "summary": summary}
    _atomic_text(Path(job["json"]), json.dumps(to_jsonable(record), indent=1, allow_nan=True) + "\n")
    return row


# ---- the table ----------------------------------------------------------------------------------


@dataclass
class SummaryTable:
    """``summary.csv`` and ``summary.md``, rewritten (by rename) after every row."""

    out: Path
    setting_keys: list[str]
    rows: dict[tuple[str, str], dict[str, Any]] = field(default_factory=dict)
    skipped: int = 0
    interrupted: int = 0

    @property
    def columns(self) -> list[str]:
        """The issue's columns, then one per swept setting."""
        return [*COLUMNS, *self.setting_keys]

    @property
    def failed(self) -> list[dict[str, Any]]:
        """The error rows."""
        return [r for r in self.sorted_rows() if r["status"] != "ok"]

    def sorted_rows(self) -> list[dict[str, Any]]:
        """Rows ordered by input, then settings."""
        return [self.rows[k] for k in sorted(self.rows)]

    def add(self, row: dict[str, Any], key: str, write: bool = True) -> None:
        """Add (or replace) the row of one job and rewrite the files."""
        self.rows[row["input"], key] = row
        if write:
            self.write()

    def write(self) -> None:
        """Write both files (each complete, by rename)."""
        buf = io.StringIO()
        w = csv.DictWriter(buf, self.columns, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        w.writerows(self.sorted_rows())
        self.out.mkdir(parents=True, exist_ok=True)
        _atomic_text(self.out / "summary.csv", buf.getvalue())
        _atomic_text(self.out / "summary.md", self.markdown())

    def markdown(self) -> str:
        """The table as markdown, with a line of counts (and the failed inputs) on top."""
        rows = self.sorted_rows()
        bad = self.failed
        head = [
            "# imunav batch",
            "",
            f"{len(rows)} runs: {len(rows) - len(bad)} ok, {len(bad)} failed"
            + (f", {self.skipped} reused from a previous run" if self.skipped else "")
            + (f"; interrupted with {self.interrupted} not run" if self.interrupted else "")
            + ".",
        ]
        if bad:
            names = dict.fromkeys(r["input"] for r in bad)
            head += ["", "Failed: " + ", ".join(f"`{name}`" for name in names)]
        cols = ["input", *self.setting_keys, "status", "format", "samples", "duration_s", "method"]
        cols += ["final_x_m", "final_y_m", "final_z_m", "distance_m", "stationary_share", "wall_s", "error"]
        lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
        for r in rows:
            cells = [_cell(r.get(c, "")) for c in cols]
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join([*head, "", *lines, ""])


def _cell(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v).replace("|", "\\|")


# ---- the batch ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class BatchResult:
    """What a batch did: the table, how many ran, were reused and failed."""

    table: SummaryTable
    ran: int
    skipped: int
    failed: int
    interrupted: bool

    @property
    def exit_code(self) -> int:
        """0 when every input is ok, 1 when some failed."""
        return 1 if self.failed else 0


def _jobs(
    paths: Sequence[Path], out: Path, method: str, preset: str | None, causal: bool, grid_: Sequence[Override]
) -> list[dict[str, Any]]:
    jobs = []
    for path, rel in zip(paths, relative_names(paths), strict=True):
        for override in grid_:
            stem = out / (rel + (f".{tag(override)}" if override else ""))
            jobs.append(
                {
                    "path": str(path),
                    "input": rel,
                    "tum": str(stem) + ".tum",
                    "json": str(stem) + ".json",
                    "method": method,
                    "preset": preset,
                    "causal": causal,
                    "override": [list(kv) for kv in override],
                }
            )
    return jobs


def _previous(job: dict[str, Any]) -> dict[str, Any] | None:
    """The row of a complete earlier run of the same job that is newer than its input, else None."""
    js = Path(job["json"])
    try:
        record = json.loads(js.read_text(encoding="utf-8"))
        if js.stat().st_mtime <= _mtime(Path(job["path"])):
            return None
    except (OSError, ValueError):
        return None
    from imunav.writers import to_jsonable

    signature = {k: job[k] for k in ("method", "preset", "causal", "override")}
    row = record.get("row")
    # the job as run_job wrote it: through to_jsonable, so an inf setting reads back as null
    if record.get("job") != json.loads(json.dumps(to_jsonable(signature))) or not isinstance(row, dict):
        return None
    if row.get("status") == "ok" and not Path(job["tum"]).is_file():
        return None
    return row


@contextlib.contextmanager
def dask_client(workers: int, scheduler: str | None) -> Iterator[Any]:
    """A client of the cluster at ``scheduler``, or of a new LocalCluster of ``workers`` processes."""
    import dask.distributed

    dd: Any = dask.distributed  # partly untyped; keep mypy strict elsewhere
    Client, LocalCluster = dd.Client, dd.LocalCluster
    if scheduler:
        with Client(scheduler) as client:
            yield client
        return
    with warnings.catch_warnings():
        # no dashboard; its health-check server moves to a free port when 8787 is taken, and says so
        warnings.filterwarnings("ignore", message=r"Port \d+ is already in use", category=UserWarning)
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        )
    with cluster, Client(cluster) as client:
        yield client


class Progress:
    """One line on a terminal: ``[#####.....] 37/120 done, 3 failed, ETA 1m20s``."""

    def __init__(self, total: int, stream: TextIO | None) -> None:
        self.total, self.done, self.failed = total, 0, 0
        self.stream = stream if stream is not None and stream.isatty() else None
        self.t0 = time.monotonic()

    def step(self, ok: bool) -> None:
        """Count one finished task and redraw."""
        self.done += 1
        self.failed += not ok
        if self.stream is None:
            return
        width = 30
        fill = round(width * self.done / max(self.total, 1))
        rate = self.done / max(time.monotonic() - self.t0, 1e-9)
        eta = (self.total - self.done) / rate
        self.stream.write(
            f"\r[{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} done, "
            f"{self.failed} failed, ETA {int(eta // 60)}m{int(eta % 60):02d}s "
        )
        if self.done == self.total:
            self.stream.write("\n")
        self.stream.flush()


def run_batch(
    inputs: Sequence[str],
    out: str | Path,
    *,
    method: str = "auto",
    preset: str | None = None,
    workers: int = 2,
    scheduler: str | None = None,
    sets: Sequence[str] = (),
    causal: bool = False,
    progress: TextIO | None = sys.stderr,
) -> BatchResult:
    """Run every input (times every grid point of ``sets``) and write the outputs and the table.

    Parameters
    ----------
    inputs : sequence of str
        Files, folders or globs (see the module docstring).
    out : path-like
        Output folder.
    method, preset : str
        As ``imunav run --method/--preset`` (``preset`` None: chosen per input from its motion,
        :func:`imunav.presets.choose_preset`; the table's method column says what ran).
    workers : int
        Worker processes of the LocalCluster (ignored with ``scheduler``).
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:8786``).
    sets : sequence of str
        ``"key=v1,v2"`` settings overrides (:mod:`imunav.apps.sweep`); their grid is run over
        every input and each key becomes a column.
    causal : bool
        Navigate with past samples only (``imunav run --causal``).
    progress : text stream, optional
        Where the progress bar goes (only drawn on a terminal).

    Returns
    -------
    BatchResult

    Raises
    ------
    SettingsError
        No input found, a missing path, an unknown method, preset or setting (usage errors).
    KeyboardInterrupt
        After cancelling the tasks and writing the table of what finished.
    """
    from imunav.methods import get_method, resolve_method
    from imunav.presets import get_preset

    get_method(resolve_method(method, get_preset(preset or "quad").default_method))
    if scheduler is None and workers < 1:
        raise SettingsError(f"--workers must be >= 1, got {workers}")
    parsed = parse_sets(sets, get_preset(preset or "quad"))
    grid_ = grid(parsed)
    for point in grid_:
        apply(get_preset(preset or "quad"), point)  # a value the settings refuse is a usage error, now
    out = Path(out)
    jobs = _jobs(find_inputs(inputs), out, method, preset, causal, grid_)
    table = SummaryTable(out, [k for k, _ in parsed])
    todo = []
    for job in jobs:
        row = _previous(job)
        if row is None:
            todo.append(job)
        else:
            table.add(row, tag(_override(job)), write=False)
    table.skipped = len(jobs) - len(todo)
    table.write()
    bar = Progress(len(todo), progress)
    if not todo:
        return BatchResult(table, 0, table.skipped, len(table.failed), False)
    with dask_client(workers, scheduler) as client:
        futures = {client.submit(run_job, job, pure=False): job for job in todo}
        import dask.distributed

        as_completed: Any = dask.distributed.as_completed  # untyped in distributed
        finished = 0
        try:
            for fut in as_completed(list(futures)):
                job = futures[fut]
                try:
                    row = fut.result()
                except Exception as err:  # the worker died (KilledWorker) or the task could not run
                    row = dict.fromkeys(COLUMNS, "") | {"input": job["input"], "method": job["method"]}
                    row |= dict(_override(job)) | {"status": "error", "error": _one_line(err)}
                table.add(row, tag(_override(job)))
                finished += 1
                bar.step(row["status"] == "ok")
        except KeyboardInterrupt:
            client.cancel(list(futures))
            table.interrupted = len(todo) - finished
            table.write()
            raise
    return BatchResult(table, len(todo), table.skipped, len(table.failed), False)


def _override(job: dict[str, Any]) -> Override:
    return tuple((k, v) for k, v in job["override"])
