"""The layout of docs/architecture.md holds: imports run one way, with no cycle, function-level imports too."""

from __future__ import annotations

import ast
from pathlib import Path

from pvtol_sym.core import layers


def test_no_cycle_and_no_upward_import() -> None:
    assert layers.problems() == []


def test_every_module_is_in_a_layer() -> None:
    mods = layers.modules()
    assert len(mods) > 40
    assert {layers.layer_of(m) for m in mods} <= set(layers.LAYERS)


def test_checker_sees_function_level_imports_and_cycles(tmp_path: Path) -> None:
    # A fake package with an upward import hidden inside a function, closing a cycle: both must be reported.
    pkg = tmp_path / "pvtol_sym"
    for sub in ("core", "sim"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "core" / "a.py").write_text("def f():\n    from pvtol_sym.sim import b\n    return b\n")
    (pkg / "sim" / "b.py").write_text("from pvtol_sym.core import a\n")
    found = layers.problems(pkg)
    assert any("pvtol_sym.core.a:2 imports pvtol_sym.sim.b" in p and "higher layer" in p for p in found), found
    assert any(p.startswith("import cycle:") for p in found), found


def test_dynamics_stays_independent_of_symbolic() -> None:
    # The numeric models are the cross-check of the symbolic derivation: they must not share code with it.
    for mod, path in layers.modules().items():
        if layers.layer_of(mod) == "dynamics":
            for node in ast.walk(ast.parse(path.read_text())):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
                if isinstance(node, ast.ImportFrom):
                    names = [node.module or "", *(f"{node.module}.{a.name}" for a in node.names)]
                assert not any(n.startswith(("sympy", "pvtol_sym.symbolic")) for n in names), (mod, names)
