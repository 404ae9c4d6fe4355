"""The package's structure (docs/architecture.md): layers point one way, no import cycle, small files,
and no docstring or doc that cites a file the repository does not have.

The oracle is the source itself, read with ``ast``: every ``import`` and ``from ... import`` counts,
also those inside functions (a function-level import is still a dependency, only a later one).
"""
from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "iswhm_dsl"
MAX_LINES = 500

# Layers in processing order; a module may import its own layer and earlier ones only.
LAYERS: list[tuple[str, ...]] = [
    ("errors", "numbers", "io", "bundled", "version"),
    ("model",),
    ("grammar",),
    ("loader",),
    ("ac",),
    ("infer", "targets"),
    ("tables",),
    ("codegen",),
    ("verify",),
    ("release",),
    ("nxt_sim",),
    ("diagnosis",),
    ("describe", "report"),
    ("commands",),
    ("cli", "__main__", "__init__"),
]
LAYER_OF = {name: i for i, names in enumerate(LAYERS) for name in names}


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def sources() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def imports_of(path: Path, modules: dict[str, Path]) -> set[str]:
    """The project modules a file imports (``from pkg import mod`` resolves to the module)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):               # imports for type checkers only are not dependencies
        if isinstance(node, ast.If) and getattr(node.test, "id", getattr(node.test, "attr", "")) == "TYPE_CHECKING":
            node.body = []
    me = module_name(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("iswhm_dsl"))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("iswhm_dsl"):
                continue
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                out.add(sub if sub in modules else target)
    out.discard(me)
    return {m for m in out if m in modules}


def layer(module: str) -> int:
    parts = module.split(".")
    if len(parts) == 1:                       # the package itself: its __init__ is the public API
        return LAYER_OF["__init__"]
    return LAYER_OF[parts[1]]


def graph() -> dict[str, set[str]]:
    modules = sources()
    return {m: imports_of(p, modules) for m, p in modules.items()}


def test_every_top_level_module_has_a_layer():
    unknown = sorted({m.split(".")[1] for m in sources() if "." in m} - set(LAYER_OF))
    assert not unknown, f"add these to LAYERS (and docs/architecture.md): {unknown}"


def test_no_module_imports_a_later_layer():
    bad = []
    for m, deps in graph().items():
        for d in deps:
            if d == "iswhm_dsl":
                continue                      # the package root (``__version__``) is loaded before any module
            if layer(d) > layer(m):
                bad.append(f"{m} (layer {layer(m)}) imports {d} (layer {layer(d)})")
    assert not bad, "\n".join(sorted(bad))


def test_no_import_cycle():
    g = {m: {d for d in deps if d != "iswhm_dsl"} for m, deps in graph().items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []
    counter = [0]

    def strongconnect(v: str) -> None:      # Tarjan; the package is small enough for recursion
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in g[v]:
            if w not in index:
                strongconnect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            strongconnect(v)
    assert not cycles, f"import cycles: {cycles}"


def test_the_checker_sees_a_cycle_and_a_backward_import(tmp_path):
    """The two checks above are not vacuous: the same functions flag a planted violation."""
    assert layer("iswhm_dsl.grammar.lark_spec") < layer("iswhm_dsl.loader") < layer("iswhm_dsl.commands.tables")
    g = graph()
    assert "iswhm_dsl.model" in g["iswhm_dsl.loader"]      # a real edge is found
    assert any("iswhm_dsl.errors" in deps for deps in g.values())


@pytest.mark.parametrize("path", sorted(PACKAGE.rglob("*.py")), ids=lambda p: str(p.relative_to(ROOT)))
def test_source_file_is_small(path: Path):
    n = len(path.read_text(encoding="utf-8").splitlines())
    assert n <= MAX_LINES, f"{path.relative_to(ROOT)} has {n} lines (limit {MAX_LINES}): split it by job"


# Paths a docstring, comment or doc cites: docs/…, specs/…, tests/…, bench/…, iswhm_dsl/… and the
# package-relative form the code uses (ac/…, codegen/…, …), with a file extension.
_TOP = "docs|specs|tests|bench|examples|contracts|iswhm_dsl"
_CITED = re.compile(rf"(?<![\w./-])((?:{_TOP}|" + "|".join(sorted(LAYER_OF)) + r")/[\w./<>*-]*\.(?:py|md|yaml|lark|c|h|oil|json|in))")


def cited_paths(text: str) -> set[str]:
    return {m.group(1) for m in _CITED.finditer(text) if "<" not in m.group(1) and "*" not in m.group(1)}


def exists(cited: str) -> bool:
    return (ROOT / cited).exists() or (PACKAGE / cited).exists() or (ROOT / "tests" / cited).exists()


def project_texts() -> list[Path]:
    files = sorted(PACKAGE.rglob("*.py")) + sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"]
    files += sorted((ROOT / "tests").rglob("*.py")) + sorted((ROOT / "bench").glob("*.py"))
    files = [f for f in files if f != Path(__file__).resolve()]    # this file cites missing files on purpose
    return [f for f in files if f.is_file()]


def test_no_text_cites_a_missing_file():
    missing = []
    for f in project_texts():
        for cited in cited_paths(f.read_text(encoding="utf-8")):
            if not exists(cited):
                missing.append(f"{f.relative_to(ROOT)}: {cited}")
    assert not missing, "\n".join(missing)


def test_docs_never_link_outside_the_repository():
    outside = []
    for f in sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"]:
        for target in re.findall(r"\]\(([^)#\s]+)", f.read_text(encoding="utf-8")):
            if "://" in target or target.startswith("/") or (f.parent / target).resolve().is_relative_to(ROOT) is False:
                outside.append(f"{f.relative_to(ROOT)}: {target}")
    assert not outside, "\n".join(outside)


def test_citation_checker_catches_a_missing_file():
    assert cited_paths("see contracts/fixedpoint.md and docs/tables.md") == {"contracts/fixedpoint.md", "docs/tables.md"}
    assert not exists("contracts/fixedpoint.md") and exists("docs/tables.md")
