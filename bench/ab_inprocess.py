"""In-process A/B of ``navigate()`` against an older revision: both in one Python process.

Two processes run one after the other on a shared VM differ by 10-30 % for the same code (memory
placement, neighbours' load), which hides a 5 % change. Here the older revision's package is
exported (``git archive``) under another name, ``imunav_ab``, and imported beside the current one;
the two are then called alternately on the same log, so each pair of calls sees the same machine.
The ratio of each pair is the measurement; the median over the pairs is printed::

    python bench/ab_inprocess.py 30f8fd0            # the hand-fused kernels before the rewrite
    python bench/ab_inprocess.py HEAD~1 --pairs 11  # the change just made

The export and its numba cache stay in ``out/ab/<rev>`` (compiled once, reused). Only the API
both revisions have is used: ``ImuLog`` and ``navigate(log, method, causal=...)``.
"""

from __future__ import annotations

import argparse
import importlib
import re
import statistics
import subprocess
import sys
import tarfile
import time
import warnings
from io import BytesIO
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

from ab import _log  # noqa: E402
from imunav.pipeline import navigate  # noqa: E402


def export(rev: str) -> Path:
    """``src/imunav`` of ``rev`` as the package ``imunav_ab`` under ``out/ab/<rev>``; its folder."""
    sha = subprocess.run(
        ["git", "-C", str(ROOT), "rev-parse", "--short", rev], check=True, capture_output=True, text=True
    ).stdout.strip()
    home = ROOT / "out" / "ab" / sha
    pkg = home / "imunav_ab"
    if not pkg.is_dir():
        tar = subprocess.run(
            ["git", "-C", str(ROOT), "archive", sha, "src/imunav"], check=True, capture_output=True
        )
        with tarfile.open(fileobj=BytesIO(tar.stdout)) as archive:
            archive.extractall(home, filter="data")
        (home / "src" / "imunav").rename(pkg)
        (home / "src").rmdir()
        for path in pkg.rglob("*.py"):
            text = path.read_text(encoding="utf-8")
            text = re.sub(r"\bimunav\.", "imunav_ab.", text)
            text = re.sub(r"^(\s*)from imunav import", r"\1from imunav_ab import", text, flags=re.M)
            text = re.sub(r"^(\s*)import imunav$", r"\1import imunav_ab", text, flags=re.M)
            path.write_text(text.replace('"imunav', '"imunav_ab'), encoding="utf-8")
    return home


def main() -> None:
    """Print, per mode, both rates (median) and the median of the per-pair speed ratios."""
    parser = argparse.ArgumentParser()
    parser.add_argument("rev", help="the older revision (any git revision)")
    parser.add_argument("--pairs", type=int, default=9, help="alternating call pairs per mode (default 9)")
    parser.add_argument("--method", default="kf-zvc")
    args = parser.parse_args()
    sys.path.insert(0, str(export(args.rev)))
    warnings.simplefilter("ignore")
    old_pipeline = importlib.import_module("imunav_ab.pipeline")
    old_records = importlib.import_module("imunav_ab.records")
    log = _log()
    old_log = old_records.ImuLog(log.t_s, log.gyro_b_radps, log.accel_b_mps2)
    n = len(log)
    for mode, causal in (("offline", False), ("causal", True)):
        a = old_pipeline.navigate(old_log, args.method, causal=causal)  # compiled and warm
        b = navigate(log, args.method, causal=causal)
        diff = float(np.max(np.abs(a.pos_w_m - b.pos_w_m)))
        old_s, new_s = [], []
        for _ in range(args.pairs):
            t0 = time.perf_counter()
            old_pipeline.navigate(old_log, args.method, causal=causal)
            t1 = time.perf_counter()
            navigate(log, args.method, causal=causal)
            t2 = time.perf_counter()
            old_s.append(t1 - t0)
            new_s.append(t2 - t1)
        ratios = [o / x for o, x in zip(old_s, new_s, strict=True)]
        print(
            f"{args.method} {mode:8s} {args.rev}: {n / statistics.median(old_s) / 1e6:5.2f} M/s, now:"
            f" {n / statistics.median(new_s) / 1e6:5.2f} M/s; now/old speed per pair: median"
            f" {statistics.median(ratios):.3f} (range {min(ratios):.3f}-{max(ratios):.3f});"
            f" max |pos diff| {diff:.2g} m"
        )


if __name__ == "__main__":
    main()
