"""Hostile input: every third-party reader ends in bounded time with the project's error (issue 11).

The hang tests run the read in a child process with a deadline, so a regression fails the test
instead of hanging the suite.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
#: A bad file must be refused within this (the child's import of imunav + numba takes ~1-3 s here).
DEADLINE_S = 60.0


def read_in_child(path: Path) -> tuple[int, str]:
    """(exit code, stderr) of ``imunav.readers.read(path)`` in a fresh interpreter; fails past the deadline.

    Exit 0: read; 3: an ImuNavError (stderr holds its line); anything else: another exception escaped.
    """
    code = (
        "import sys\n"
        "from imunav.errors import ImuNavError\n"
        "from imunav.readers import read\n"
        "try:\n"
        f"    read({str(path)!r})\n"
        "except ImuNavError as err:\n"
        "    print(type(err).__name__, err, file=sys.stderr)\n"
        "    sys.exit(3)\n"
    )
    env = {"PYTHONPATH": str(ROOT / "src"), "PATH": "/usr/bin:/bin", "NUMBA_CACHE_DIR": "/tmp/numba-cache"}
    try:
        done = subprocess.run(
            [sys.executable, "-c", code],
            capture_output=True,
            text=True,
            timeout=DEADLINE_S,
            env=env,
            check=False,
        )
    except subprocess.TimeoutExpired:
        pytest.fail(f"reading {path.name} did not end within {DEADLINE_S} s (hang)")
    return done.returncode, done.stderr


ULOG_MAGIC = b"ULog\x01\x12\x35"


@pytest.mark.parametrize("byte", [b"0", b"w", b"\xff"])
def test_ulog_magic_then_repeated_byte_ends(tmp_path: Path, byte: bytes) -> None:
    """Issue 11.1: pyulog loops for ever on these (each claims messages longer than what is left)."""
    pytest.importorskip("pyulog")
    path = tmp_path / "junk.ulg"
    path.write_bytes(ULOG_MAGIC + byte * 100_000)
    rc, err = read_in_child(path)
    assert rc == 3, err
    assert "ReaderError" in err
    assert "junk.ulg: not a readable ULog" in err


@pytest.mark.parametrize(
    ("name", "magic"),
    [("junk.bag", b"#ROSBAG V2.0\n"), ("junk.db3", b"SQLite format 3\x00"), ("junk.mcap", b"\x89MCAP0\r\n")],
)
@pytest.mark.parametrize("byte", [b"\x00", b"0", b"\xff"])
def test_bag_magic_then_repeated_byte_ends(tmp_path: Path, name: str, magic: bytes, byte: bytes) -> None:
    """rosbags (ROS 1, sqlite3, mcap) on a magic followed by junk: one ReaderError, in bounded time."""
    pytest.importorskip("rosbags")
    path = tmp_path / name
    path.write_bytes(magic + byte * 100_000)
    rc, err = read_in_child(path)
    assert rc == 3, err
    assert "ReaderError" in err
