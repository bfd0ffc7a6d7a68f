"""Shared fixtures: the paper's parameters, seeded random generators, the (cached) verification."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pvtol_sym.core.params import Params

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def paper_params() -> Params:
    return Params()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261214)


@pytest.fixture(scope="session")
def claims(paper_params: Params):
    from pvtol_sym.verify.claims import verify_all

    return {c.id: c for c in verify_all(paper_params)}


def run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    """Run ``python -m pvtol_sym ARGS`` as a user would, capturing both streams."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "pvtol_sym", *args], capture_output=True, text=True,
                          cwd=cwd or ROOT, env=env, timeout=900)


def random_states(rng: np.random.Generator, n: int, p: Params) -> np.ndarray:
    """Wide-range extended states with u > 0 (thrust from 1% to 10x hover), angles within (-pi, pi)."""
    s = np.empty((n, 8))
    s[:, 0] = rng.uniform(-50, 50, n)
    s[:, 1] = rng.uniform(-20, 20, n)
    s[:, 2] = rng.uniform(-50, 50, n)
    s[:, 3] = rng.uniform(-20, 20, n)
    s[:, 4] = rng.uniform(-3.1, 3.1, n)
    s[:, 5] = rng.uniform(-10, 10, n)
    s[:, 6] = p.hover_thrust * np.exp(rng.uniform(np.log(0.01), np.log(10.0), n))
    s[:, 7] = rng.uniform(-100, 100, n)
    return s
