"""The public API of ``pvtol_sym``: what it exports, that importing it stays cheap, and its runnable examples."""

from __future__ import annotations

import doctest
import importlib
import importlib.metadata
import inspect
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import pvtol_sym

from .conftest import run_cli

ROOT = Path(__file__).resolve().parent.parent

#: The modules whose docstrings carry the API's examples; each must have at least one and all must pass.
DOCTEST_MODULES = (
    "pvtol_sym",
    "pvtol_sym.core.params",
    "pvtol_sym.core.limits",
    "pvtol_sym.symbolic.derivation",
    "pvtol_sym.verify.claims",
    "pvtol_sym.sim.simulate",
    "pvtol_sym.regions.analysis",
    "pvtol_sym.regions.linear",
    "pvtol_sym.regions.certificates",
    "pvtol_sym.codegen.library",
)


def test_every_exported_name_resolves() -> None:
    for name in pvtol_sym.__all__:
        assert getattr(pvtol_sym, name) is not None, name
    assert set(pvtol_sym.__all__) <= set(dir(pvtol_sym))
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        pvtol_sym.nope  # noqa: B018


def test_exports_are_the_working_objects() -> None:
    from pvtol_sym.codegen.library import write_library
    from pvtol_sym.regions import certificates
    from pvtol_sym.regions.analysis import analyse

    assert pvtol_sym.analyse is analyse
    assert pvtol_sym.write_library is write_library
    assert pvtol_sym.verify_certificate is certificates.verify
    assert pvtol_sym.verify_certificate_file is certificates.verify_file
    assert issubclass(pvtol_sym.InputError, ValueError)


def test_every_exported_function_has_numpydoc_sections() -> None:
    for name in pvtol_sym.__all__:
        obj = getattr(pvtol_sym, name)
        if not inspect.isfunction(obj):
            continue
        doc = inspect.getdoc(obj) or ""
        wanted = ["Returns\n-------", "Examples\n--------"]
        if inspect.signature(obj).parameters:
            wanted.append("Parameters\n----------")
        missing = [w.split("\n")[0] for w in wanted if w not in doc]
        assert not missing, f"{name}: docstring lacks {', '.join(missing)}"


def test_import_is_cheap() -> None:
    # A fresh interpreter: the heavy libraries load only when a function that needs them is first used.
    code = (
        "import json, sys\n"
        "heavy = ('sympy', 'cvxpy', 'casadi', 'scipy', 'matplotlib', 'numpy')\n"
        "import pvtol_sym\n"
        "after_import = [m for m in heavy if m in sys.modules]\n"
        "pvtol_sym.Params()\n"
        "after_params = [m for m in heavy if m in sys.modules]\n"
        "print(json.dumps([pvtol_sym.__file__, after_import, after_params]))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    where, after_import, after_params = json.loads(out.stdout)
    assert Path(where).resolve() == ROOT / "pvtol_sym" / "__init__.py"  # this tree, not another install
    assert after_import == []
    assert after_params == ["numpy"]  # Params needs numpy, not SymPy


def test_version_is_single_sourced() -> None:
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["version"]
    assert pvtol_sym.__version__ == importlib.metadata.version("pvtol-sym") == declared


def test_version_option() -> None:
    res = run_cli("--version")
    assert res.returncode == 0
    assert res.stdout.strip() == f"pvtol-sym {pvtol_sym.__version__}"


def test_verify_claim_selects_one_and_rejects_unknown_ids(claims) -> None:  # type: ignore[no-untyped-def]
    c = pvtol_sym.verify_claim("thm3")
    assert c == claims["thm3"]
    assert c.status == "refuted"
    with pytest.raises(pvtol_sym.InputError, match=r"unknown claim id 'nope'; known: .*thm3"):
        pvtol_sym.verify_claim("nope")


@pytest.mark.parametrize("module", DOCTEST_MODULES)
def test_docstring_examples(module: str) -> None:
    mod = importlib.import_module(module)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    tests = [t for t in finder.find(mod, module) if t.examples]
    assert tests, f"{module} has no docstring examples"
    for t in tests:
        runner.run(t)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {module} (output above)"
