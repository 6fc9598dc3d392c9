"""Shared test setup: tests/ on sys.path for the small synthetic helpers."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
