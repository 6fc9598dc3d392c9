"""Instructions per sample of ``navigate()``, counted by valgrind's callgrind: now against an older revision.

Timings on this shared VM spread by 10-50 % between calls (``bench/ab_inprocess.py``: pair ratios
of 0.46-1.7 on a busy day), which hides a change of a few per cent. An instruction count does not
depend on the machine's load: the same code, inputs and environment give the same count. It is a
proxy, not a time (a latency-bound loop can absorb independent instructions, a cache miss costs
none), so a change is measured by both: the count for its size, the in-process A/B for its time::

    python bench/instructions.py 30f8fd0             # kf-zvc, offline and causal
    python bench/instructions.py HEAD~1 --method eskf

Each revision runs in its own process under ``valgrind --tool=callgrind --instr-atstart=no``; the
process compiles (or loads) its kernels and warms up uninstrumented, switches the counting on
(``callgrind_control -i on``), calls ``navigate`` ``--calls`` times on the ``bench/ab.py`` log of
``--n`` samples, and switches it off. The whole call is counted: the kernels, libm, and the
Python around them (validation, calibration, plausibility checks, the trajectory record), and
the few thousand instructions of the process's wait for ``callgrind_control -i off``. An
older revision is exported as ``bench/ab_inprocess.py`` does (``out/ab/<rev>``). Needs valgrind
(every machine of this project has it); about 2 minutes per revision and mode once compiled.
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _child(package_dir: str, package: str, method: str, causal: bool, n: int, calls: int) -> None:
    """Inside valgrind: warm up, count ``calls`` navigate calls, stop counting (``calls`` 0: the
    native warm-up run that compiles the kernels first, outside valgrind)."""
    warnings.simplefilter("ignore")
    if package_dir:
        sys.path.insert(0, package_dir)
    sys.path.insert(0, str(ROOT / "bench"))
    from ab import _log

    pipeline = importlib.import_module(f"{package}.pipeline")
    records = importlib.import_module(f"{package}.records")
    base = _log(n)
    log = records.ImuLog(base.t_s, base.gyro_b_radps, base.accel_b_mps2)
    pipeline.navigate(log, method, causal=causal)  # compiled (or loaded) and warm, not counted
    if calls == 0:
        return

    def control(flag: str) -> None:
        # valgrind serves the request while this process runs, so poll instead of blocking in wait()
        proc = subprocess.Popen(
            ["callgrind_control", "-i", flag, str(os.getpid())], stdout=subprocess.DEVNULL
        )
        while proc.poll() is None:
            time.sleep(0.05)

    control("on")
    for _ in range(calls):
        pipeline.navigate(log, method, causal=causal)
    control("off")


def mode_name(causal: bool) -> str:
    return "causal" if causal else "offline"


def _count(package_dir: str, package: str, method: str, causal: bool, n: int, calls: int) -> int:
    """Instructions counted in the child for one revision and mode."""
    child = [
        sys.executable,
        __file__,
        "--child",
        package_dir,
        package,
        method,
        "causal" if causal else "offline",
    ]
    subprocess.run([*child, str(n), "0"], check=True)  # compile natively (under valgrind: ~10x slower)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        cmd = ["valgrind", "--tool=callgrind", "--instr-atstart=no", f"--callgrind-out-file={out}.%p"]
        subprocess.run(
            [*cmd, *child, str(n), str(calls)],
            check=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        counts = [
            re.search(r"^totals: (\d+)", path.read_text(errors="replace"), flags=re.M)
            for path in Path(tmp).glob("callgrind.out.*")
        ]
        if not counts or not all(counts):
            raise SystemExit(f"callgrind wrote no totals for {package or 'imunav'} ({mode_name(causal)})")
        return sum(int(found.group(1)) for found in counts if found)


def main() -> None:
    """Print instructions per sample for both revisions and both modes, and their ratio."""
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        package_dir, package, method, mode, n, calls = sys.argv[2:8]
        _child(package_dir, package, method, mode == "causal", int(n), int(calls))
        return
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("rev", help="the older revision (any git revision)")
    parser.add_argument("--method", default="kf-zvc")
    parser.add_argument("--n", type=int, default=200_000, help="samples per call (default 2e5)")
    parser.add_argument("--calls", type=int, default=2, help="counted navigate calls (default 2)")
    args = parser.parse_args()
    if shutil.which("valgrind") is None or shutil.which("callgrind_control") is None:
        raise SystemExit("bench/instructions.py needs valgrind (apt install valgrind)")
    sys.path.insert(0, str(ROOT / "bench"))
    from ab_inprocess import export

    old_dir = str(export(args.rev))
    samples = args.n * args.calls
    for mode, causal in (("offline", False), ("causal", True)):
        old = _count(old_dir, "imunav_ab", args.method, causal, args.n, args.calls)
        now = _count("", "imunav", args.method, causal, args.n, args.calls)
        print(
            f"{args.method} {mode:8s} {args.rev}: {old / samples:7.1f} instructions/sample, now:"
            f" {now / samples:7.1f}; now/old {now / old:.3f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
