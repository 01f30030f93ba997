"""The numba cache of the twin's compiled functions cannot go stale (twin.core.jit): every
function is stamped with one hash of the compiled layers' sources, so a change of any of them
(a layout's generated constants, a function another one inlines) recompiles all of them."""

from __future__ import annotations

import shutil
from pathlib import Path

from twin.core import jit
from twin.hydraulics.orifice import orifice_shape

TWIN = Path(jit.__file__).resolve().parents[1]


def test_the_stamp_follows_every_compiled_source_and_nothing_else(tmp_path):
    root = tmp_path / "twin"
    shutil.copytree(TWIN, root, ignore=shutil.ignore_patterns("__pycache__"))
    base = jit.fingerprint_of(root)
    assert base == jit.code_fingerprint()
    slots = root / "hydraulics" / "slots.py"
    slots.write_text(slots.read_text() + "\n# a regenerated constant\n")
    changed = jit.fingerprint_of(root)
    assert changed != base
    cli = root / "cli.py"  # not compiled, imports nothing the kernels read
    cli.write_text(cli.read_text() + "\n")
    assert jit.fingerprint_of(root) == changed


def test_twin_functions_are_cached_under_the_stamp():
    orifice_shape(1.0e5, 1.0e5)  # compiled (or loaded) once
    locator = orifice_shape._cache._impl._locator  # numba's cache locator of the function
    assert isinstance(locator, jit._Stamped)
    assert locator.get_source_stamp() == jit.code_fingerprint()


def test_compiled_functions_read_names_only_from_stamped_modules():
    """What the stamp covers is enough: every module-level name a compiled function reads that
    comes from another module comes from a compiled module or a generated slots module."""
    import ast

    covered = {p.resolve() for p in jit.compiled_sources(TWIN)}

    def module_file(mod: str) -> Path | None:
        p = TWIN.parent.joinpath(*mod.split("."))
        for c in (p.with_suffix(".py"), p / "__init__.py"):
            if c.exists():
                return c.resolve()
        return None

    bad = []
    for path in covered:
        tree = ast.parse(path.read_text())
        imported = {}
        for node in tree.body:
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("twin"):
                for a in node.names:
                    imported[a.asname or a.name] = node.module
        for node in ast.walk(tree):
            if not isinstance(node, ast.FunctionDef):
                continue
            if not any("njit" in ast.unparse(d) for d in node.decorator_list):
                continue
            for n in ast.walk(node):
                if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load) and n.id in imported:
                    src = module_file(imported[n.id])
                    if src is not None and src not in covered:
                        bad.append(f"{path.name}:{node.name} reads {n.id} of {imported[n.id]}")
    assert not bad, bad
