"""The package layout: no import cycles, no module over 500 lines, layers depend one way, light import.

Every ``import imunav...`` / ``from imunav... import`` in a module counts as an edge, at module level
and inside functions alike (a lazy import is still a dependency); imports under ``if TYPE_CHECKING:``
do not (they never run). This is what ``../shared/tools/check_layout.py`` checks, plus the layer
contract below, so CI keeps the layout.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PKG = SRC / "imunav"
MAX_LINES = 500

#: Layers, lowest first; a module may import its own layer and lower ones only. Entries are the first
#: component under ``imunav`` (``kalman`` covers ``imunav.kalman.*``); ``imunav`` is the package's
#: ``__init__`` (the public API). Edit here when a module is added, moved or renamed.
LAYERS: tuple[tuple[str, frozenset[str]], ...] = (
    (
        "core",
        frozenset(
            {
                "_types",
                "_numba",
                "errors",
                "records",
                "frames",
                "calibrate",
                "stationary",
                "graph_detector",
                "candidates",
                "runs",
                "zvc",
                "strapdown",
                "bias",
                "kalman",
                "navbuffer",
                "navloop",
                "pipeline",
                "settings",
                "methods",
                "presets",
                "streaming",
                "navstate",
                "eskf_stream",
                "gaps",
                "quality",
                "noise",
                "validity",
                "plausibility",
                "drag",
                "dragfit",
            }
        ),
    ),
    # sim: simulated logs are a data source, and sim.io writes them through writers
    ("readers+writers", frozenset({"readers", "writers", "_floattext", "sim"})),
    ("evaluation", frozenset({"evaluate"})),
    ("public API", frozenset({"imunav"})),
    ("report+apps", frozenset({"report", "apps", "warmup"})),
    ("cli", frozenset({"cli", "cli_checks", "cli_fleet", "cli_compare", "cli_drag"})),
)

#: Modules ``import imunav`` must not load: heavy or optional, imported inside the functions that
#: need them.
HEAVY = ("scipy.signal", "matplotlib", "rosbags", "pyulog", "pymavlink", "dask", "distributed")


def _modules() -> dict[str, Path]:
    out = {}
    for p in sorted(PKG.rglob("*.py")):
        rel = p.relative_to(SRC).with_suffix("")
        name = ".".join(rel.parts)
        out[name.removesuffix(".__init__")] = p
    return out


MODULES = _modules()


def _imports(module: str, path: Path) -> Iterator[tuple[str, int]]:
    """(imported imunav module, line) for every import in ``path`` outside ``if TYPE_CHECKING:``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip: set[int] = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.If) and "TYPE_CHECKING" in ast.unparse(n.test):
            skip |= {id(x) for b in n.body for x in ast.walk(b)}
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    for n in ast.walk(tree):
        if id(n) in skip:
            continue
        names: list[str] = []
        if isinstance(n, ast.Import):
            names = [a.name for a in n.names]
        elif isinstance(n, ast.ImportFrom):
            base = n.module or ""
            if n.level:
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - n.level + 1] + ([base] if base else []))
            names = [base] + [f"{base}.{a.name}" for a in n.names]
        for imported in names:
            if imported.split(".")[0] != "imunav":
                continue
            name = imported
            while name and name not in MODULES:  # `from imunav.x import func` -> imunav.x
                name = name.rpartition(".")[0]
            if name and name != module and not module.startswith(name + "."):
                yield name, n.lineno


def _graph() -> dict[str, dict[str, int]]:
    return {m: dict(_imports(m, p)) for m, p in MODULES.items()}


GRAPH = _graph()


def _cycles(graph: dict[str, dict[str, int]]) -> list[frozenset[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[frozenset[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(frozenset(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def _layer(module: str) -> int:
    key = "imunav" if module == "imunav" else module.split(".")[1]
    for rank, (_name, members) in enumerate(LAYERS):
        if key in members:
            return rank
    raise KeyError(key)


def test_the_checker_sees_function_level_imports() -> None:
    # cli imports readers only inside its command functions: it must still be an edge
    assert "imunav.readers" in GRAPH["imunav.cli"]
    assert "imunav.report.reproduce" in GRAPH["imunav.cli"]


def test_no_import_cycles() -> None:
    cycles = [sorted(c) for c in _cycles(GRAPH)]
    assert not cycles, f"import cycles: {cycles}"


def test_no_module_over_500_lines() -> None:
    lines = {m: len(p.read_text(encoding="utf-8").splitlines()) for m, p in MODULES.items()}
    long = {m: n for m, n in lines.items() if n > MAX_LINES}
    assert not long, f"modules over {MAX_LINES} lines: {long}"


def test_every_module_has_a_layer() -> None:
    missing = sorted({m for m in MODULES if m != "imunav" and m.split(".")[1] not in _members()})
    assert not missing, f"add these to a layer in tests/test_layout.py LAYERS: {missing}"


def _members() -> set[str]:
    return {k for _name, members in LAYERS for k in members}


def test_layers_depend_one_way() -> None:
    bad = []
    for m, targets in GRAPH.items():
        for target, line in targets.items():
            low, high = _layer(m), _layer(target)
            if high > low:
                bad.append(f"{m} (line {line}, {LAYERS[low][0]}) imports {target} ({LAYERS[high][0]})")
    assert not bad, "lower layer imports a higher one:\n" + "\n".join(sorted(bad))


def _loaded_by_import_imunav() -> set[str]:
    code = "import sys, imunav; print('\\n'.join(sorted(sys.modules)))"
    env_path = str(SRC)
    out = subprocess.run(
        [sys.executable, "-c", f"import sys; sys.path.insert(0, {env_path!r}); {code}"],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    ).stdout
    return set(out.split())


@pytest.fixture(scope="module")
def loaded() -> set[str]:
    """Every module in sys.modules after ``import imunav`` in a fresh interpreter."""
    return _loaded_by_import_imunav()


@pytest.mark.parametrize("heavy", HEAVY)
def test_import_imunav_stays_light(loaded: set[str], heavy: str) -> None:
    assert "imunav.pipeline" in loaded  # the import worked and brought the core in
    hits = sorted(m for m in loaded if m == heavy or m.startswith(heavy + "."))
    assert not hits, f"`import imunav` loads {hits[:5]}"


def test_every_navsettings_field_type_is_exported() -> None:
    """A NavSettings can be built from ``imunav`` alone: each of its settings records is exported
    (issue 8's public API; ``EskfSettings``, ``ValiditySettings`` and ``PlausibilitySettings`` were not)."""
    import dataclasses

    import imunav

    missing = []
    for f in dataclasses.fields(imunav.NavSettings):
        kind = type(getattr(imunav.NavSettings(), f.name))
        if dataclasses.is_dataclass(kind) and getattr(imunav, kind.__name__, None) is not kind:
            missing.append(kind.__name__)
    assert not missing, f"NavSettings fields whose type `imunav` does not export: {missing}"
    assert set(imunav.__all__) <= set(dir(imunav))
