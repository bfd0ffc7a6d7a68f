"""Packaging that fits an existing environment: ranges in pyproject.toml, exact versions in constraints.txt,
the manifest recording them, the wheel carrying its data, and the project files a user looks for."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from importlib.metadata import version
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.version import Version

from pvtol_sym.outputs.generate import PINNED_TOOLS

from .conftest import run_cli

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def _constraints() -> dict[str, str]:
    pins: dict[str, str] = {}
    for line in (ROOT / "constraints.txt").read_text(encoding="utf-8").splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            name, sep, ver = line.partition("==")
            assert sep, f"constraints.txt: {line!r} is not an exact pin"
            pins[name.strip().lower()] = ver.strip()
    return pins


def _requirements(key: str = "") -> list[Requirement]:
    deps = PYPROJECT["project"]["optional-dependencies"][key] if key else PYPROJECT["project"]["dependencies"]
    return [Requirement(d) for d in deps]


def test_runtime_dependencies_are_ranges_with_lower_bounds() -> None:
    for req in _requirements():
        ops = {s.operator for s in req.specifier}
        assert "==" not in ops and "===" not in ops, f"{req}: exact pin in pyproject.toml (use constraints.txt)"
        assert ">=" in ops, f"{req}: no lower bound"


def test_constraints_pin_exactly_the_tools_the_manifest_records() -> None:
    assert set(_constraints()) == set(PINNED_TOOLS)


def test_constraints_lie_inside_the_declared_ranges() -> None:
    pins = _constraints()
    declared = {r.name.lower(): r for r in _requirements()}
    for name, ver in pins.items():
        if name in declared:  # pillow comes in through matplotlib
            assert declared[name].specifier.contains(ver), f"constraints.txt {name}=={ver} outside {declared[name]}"


def test_committed_manifest_records_the_constrained_versions() -> None:
    manifest = json.loads((ROOT / "generated" / "MANIFEST.json").read_text(encoding="utf-8"))
    assert manifest["tools"] == _constraints(), "regenerate generated/ in an environment installed with constraints.txt"


def test_environment_matches_the_constraints() -> None:
    # test_generated.py compares bytes; this names the package when an environment was installed without -c.
    wrong = {n: version(n) for n, v in _constraints().items() if Version(version(n)) != Version(v)}
    assert not wrong, f"installed {wrong}, constraints.txt pins other versions: pip install -c constraints.txt ..."


def test_docs_extra_is_part_of_dev() -> None:
    docs = {r.name.lower() for r in _requirements("docs")}
    assert {"sphinx", "myst-parser", "numpydoc", "sphinx-mathjax-offline", "selenium"} <= docs
    assert any(r.name == "pvtol-sym" and "docs" in r.extras for r in _requirements("dev"))


def test_readme_and_ci_install_with_the_constraints() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    quick = re.search(r"## Quick start\n\n```sh\n(.*?)```", readme, re.S)
    assert quick, "README.md has no Quick start code block"
    commands = quick.group(1).strip().splitlines()
    assert commands == ['python -m pip install -c constraints.txt -e ".[dev]" && pvtol-sym all', "python -m pytest"]
    docs = re.search(r"## Documentation\n.*?```sh\n(.*?)```", readme, re.S)
    assert docs and docs.group(1).strip() == "python -m sphinx -W --keep-going -b html docs docs/_build/html"
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert 'pip install -c constraints.txt -e ".[dev]"' in ci
    assert docs.group(1).strip() in ci


def test_license_citation_changelog() -> None:
    lic = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert lic.startswith("MIT License") and "pvtol-sym developers" in lic
    assert PYPROJECT["project"]["license"] == {"text": "MIT"}
    yaml = pytest.importorskip("yaml")
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    assert cff["cff-version"] == "1.2.0" and cff["version"] == PYPROJECT["project"]["version"]
    paper = cff["references"][0]
    assert paper["title"] == "PVTOL Exact Linearization Control"
    assert [a["family-names"] for a in paper["authors"]] == ["Cariño Escobar", "Lozano", "Bonilla Estrada"]
    changelog = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    assert "## Unreleased" in changelog and f"## {PYPROJECT['project']['version']} - " in changelog


def test_every_subcommand_help_has_a_description_defaults_and_an_example(capsys: pytest.CaptureFixture[str]) -> None:
    """In this process (the parser is the same; one interpreter start per subcommand cost ~1 s each); the
    command itself is run as a subprocess once, for the first subcommand."""
    from pvtol_sym.cli.main import _build_parser, main

    _, commands = _build_parser()
    assert len(commands) >= 7
    first = next(iter(commands))
    res = run_cli(first, "--help")
    assert res.returncode == 0, res.stderr
    for name in commands:
        with pytest.raises(SystemExit) as stop:
            main([name, "--help"])
        assert stop.value.code == 0
        text = capsys.readouterr().out
        if name == first:
            assert text == res.stdout
        assert "Defaults:" in text or "default" in text.split("options:")[0].lower(), f"{name}: no defaults"
        assert re.search(r"^examples?:\n  pvtol-sym " + re.escape(name), text, re.M), f"{name}: no example"


def test_wheel_ships_the_type_marker_and_the_data(tmp_path: Path) -> None:
    # Built from a copy: setuptools writes build/ and *.egg-info next to the sources.
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, src / name)
    shutil.copytree(ROOT / "pvtol_sym", src / "pvtol_sym", ignore=shutil.ignore_patterns("__pycache__"))
    res = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path / "dist"), str(src)],
        capture_output=True, text=True, timeout=600,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    wheel = next((tmp_path / "dist").glob("pvtol_sym-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "pvtol_sym/py.typed" in names
    assert "pvtol_sym/symbolic/data/paper_equations.toml" in names
    templates = "pvtol_sym/codegen/c_templates/"
    assert {templates + "pvtol_controller.c", templates + "pvtol_controller.h"} <= names
