"""A Monte Carlo study of the mismatched closed loop: its parameters, the draws of one chunk, one chunk's runs.

A study is N runs split into chunks of ``chunk_size`` runs. Chunk ``c`` draws everything it needs from its own
generator ``numpy.random.default_rng(SeedSequence(seed, spawn_key=(c,)))`` (the ``c``-th child that
``SeedSequence(seed).spawn`` would give), in a fixed order: mass ratio, inertia ratio, control-rate index,
noise seed, initial state. A chunk therefore depends only on ``(study, c)``: results are identical whatever
the number of workers, the order in which chunks finish, or whether a chunk was computed before an
interruption. Its runs are one call of the RK4 batch simulator with a :class:`pvtol_sym.sim.plant.PlantBatch`.

Distributions (all stated in the manifest):

* plant mass ``m_p = m (1 + d_m)``, ``d_m ~ U[-mass_error, +mass_error]``; inertia likewise;
* control rate: uniform over the listed rates (continuous control when none is given);
* noise seed: uniform 64-bit (the noise levels and limits are fixed for the study);
* initial state: ``box`` (the paper's start, hovering at the origin with ``u = m g``, plus independent
  uniform offsets within the half-widths on ``x, x', z, z', theta, theta'``), ``region`` (an altitude error
  ``e`` inside a certified set of ``generated/certificates/*.json``, x channel at rest at the target:
  uniform in the ellipsoid for a quadratic certificate; for an SOS certificate a uniform direction and the
  radius ``extent(d) U^(1/4)``, which is not volume-uniform), or ``file`` (the rows of an ``(M, 8)`` array,
  run ``i`` taking row ``i mod M``).
"""

from __future__ import annotations

import hashlib
import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from pvtol_sym.core.errors import InputError
from pvtol_sym.core.limits import ActuatorLimits
from pvtol_sym.core.params import PAPER_SET_POINT, Params
from pvtol_sym.dynamics import numeric
from pvtol_sym.sim.batch import hold_steps, simulate_batch
from pvtol_sym.sim.plant import NOISE_NAMES, PlantBatch

__all__ = [
    "FORMAT",
    "OUTCOME_COLUMNS",
    "ChunkDraw",
    "InitialStates",
    "StudySpec",
    "chunk_seed",
    "draw_chunk",
    "draw_parameters",
    "run_chunk",
    "run_chunk_table",
]

FORMAT = "pvtol-sym montecarlo study"
VERSION = 1
Array = npt.NDArray[np.float64]
#: Per-run outcome columns of a chunk file (besides the drawn parameters and the initial state).
OUTCOME_COLUMNS = (
    "singular", "t_singular", "limit_hit", "t_limit", "t_first_event", "min_thrust", "peak_tilt",
    "final_error", "final_time",
)
STATE_COLUMNS = ("x0", "dx0", "z0", "dz0", "theta0", "dtheta0", "u0", "du0")
#: Largest study: beyond this the run index (int64) and the chunk count stay fine, but the manifest says so.
MAX_RUNS = 10**10


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@dataclass(frozen=True)
class InitialStates:
    """Where the initial states come from (see the module docstring).

    Build with :meth:`box`, :meth:`region` or :meth:`file`; the loaded data travel with the study to the
    workers, so they need no access to the file.
    """

    kind: str
    half_widths: tuple[float, ...] = (0.0,) * 6
    path: str | None = None
    digest: str | None = None
    certificate: dict[str, Any] | None = field(default=None, repr=False, compare=False)
    states: Array | None = field(default=None, repr=False, compare=False)

    @classmethod
    def box(cls, half_widths: tuple[float, ...] = (0.0,) * 6) -> InitialStates:
        hw = tuple(float(v) for v in half_widths)
        if len(hw) != 6 or not all(math.isfinite(v) and v >= 0 for v in hw):
            raise InputError(f"box half-widths need 6 non-negative numbers ({', '.join(NOISE_NAMES)})")
        return cls("box", hw)

    @classmethod
    def region(cls, path: Path, p: Params) -> InitialStates:
        """A certificate file, checked exactly before use; it must be for the controller's m, g and gains."""
        from fractions import Fraction

        from pvtol_sym.regions.certificates import load, verify

        cert = load(Path(path))
        res = verify(cert)
        if not res.verified:
            raise InputError(f"certificate {path} is not verified (failed: {'; '.join(res.failed)})")
        par = cert["params"]
        mine = {"m": p.m, "g": p.g}
        for key, v in mine.items():
            if Fraction(par[key]["exact"]) != Fraction(v):
                raise InputError(f"certificate {path} is for {key} = {par[key]['float']}, the controller has {v}")
        if [Fraction(k["exact"]) for k in par["k_alt"]] != [Fraction(k) for k in p.k_alt]:
            raise InputError(f"certificate {path} is for other altitude gains than the controller's")
        digest = _sha256(json.dumps(cert, sort_keys=True).encode())
        return cls("region", path=str(path), digest=digest, certificate=cert)

    @classmethod
    def file(cls, path: Path) -> InitialStates:
        """An ``(M, 8)`` array: ``.npy``, or text (``.csv`` / whitespace, ``#`` comments)."""
        path = Path(path)
        try:
            if path.suffix == ".npy":
                arr = np.load(path, allow_pickle=False)
            else:
                arr = np.loadtxt(path, delimiter="," if path.suffix == ".csv" else None, ndmin=2)
        except (OSError, ValueError) as exc:
            raise InputError(f"cannot read initial states from {path}: {exc}") from None
        arr = np.asarray(arr, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != 8 or arr.shape[0] == 0:
            raise InputError(f"{path}: initial states must be an (M, 8) array, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{path}: initial states must be finite")
        return cls("file", path=str(path), digest=_sha256(arr.tobytes()), states=arr)

    def as_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"kind": self.kind}
        if self.kind == "box":
            out["half_widths"] = dict(zip(NOISE_NAMES, self.half_widths, strict=True))
        else:
            out["path"] = Path(self.path or "").name
            out["sha256"] = self.digest
        return out


@dataclass(frozen=True)
class StudySpec:
    """Everything that defines a study; two studies with equal :meth:`manifest` have identical results.

    Parameters
    ----------
    params : Params
        The controller's model and gains.
    runs, chunk_size, seed : int
    mass_error, inertia_error : float
        Relative half-widths of the uniform plant mass and inertia (in [0, 1)).
    control_rates : tuple of float
        Rates [Hz] drawn uniformly; empty: continuous control.
    limits : ActuatorLimits
    noise : 6 floats
        Measurement noise standard deviations (needs control rates).
    wind : 2 floats
        Constant force [N].
    initial : InitialStates
    target : (x_d, z_d)
    t_final, dt : float
        Horizon and RK4 step [s].
    """

    params: Params
    runs: int
    chunk_size: int = 2000
    seed: int = 0
    mass_error: float = 0.0
    inertia_error: float = 0.0
    control_rates: tuple[float, ...] = ()
    limits: ActuatorLimits = field(default_factory=ActuatorLimits)
    noise: tuple[float, ...] = (0.0,) * 6
    wind: tuple[float, float] = (0.0, 0.0)
    initial: InitialStates = field(default_factory=InitialStates.box)
    target: tuple[float, float] = PAPER_SET_POINT
    t_final: float = 25.0
    dt: float = 0.01

    def __post_init__(self) -> None:
        for name in ("runs", "chunk_size", "seed"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer):
                raise InputError(f"{name.replace('_', '-')} must be a whole number, got {v!r}")
        if not 1 <= self.runs <= MAX_RUNS:
            raise InputError(f"runs must be between 1 and {MAX_RUNS:g}, got {self.runs}")
        if self.chunk_size < 1:
            raise InputError(f"chunk-size must be at least 1, got {self.chunk_size}")
        if self.seed < 0:
            raise InputError(f"seed must be a non-negative integer, got {self.seed}")
        for name in ("mass_error", "inertia_error"):
            v = float(getattr(self, name))
            if not math.isfinite(v) or not 0 <= v < 1:
                raise InputError(f"{name.replace('_', '-')} must lie in [0, 1) (a relative half-width), got {v!r}")
            object.__setattr__(self, name, v)
        rates = tuple(float(r) for r in self.control_rates)
        if any(not math.isfinite(r) or r <= 0 for r in rates):
            raise InputError(f"control rates must be positive finite numbers [Hz], got {self.control_rates!r}")
        object.__setattr__(self, "control_rates", tuple(sorted(set(rates))))  # one order for the manifest
        for name in ("t_final", "dt"):
            v = getattr(self, name)
            if not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
                raise InputError(f"{name.replace('_', '-')} must be a positive number of seconds, got {v!r}")
        if self.dt > self.t_final:
            raise InputError(f"dt = {self.dt:g} s is longer than t_final = {self.t_final:g} s")
        hold_steps(np.array(rates), self.dt)  # every rate must be a whole number of steps
        noise = tuple(float(v) for v in self.noise)
        if len(noise) != 6 or not all(math.isfinite(v) and v >= 0 for v in noise):
            raise InputError(f"noise needs 6 non-negative standard deviations ({', '.join(NOISE_NAMES)})")
        if any(noise) and not rates:
            raise InputError("measurement noise needs a control rate (it is drawn at the sample instants)")
        object.__setattr__(self, "noise", noise)
        wind = tuple(float(v) for v in self.wind)
        if len(wind) != 2 or not all(math.isfinite(v) for v in wind):
            raise InputError("wind needs 2 finite numbers (f_x, f_z) [N]")
        object.__setattr__(self, "wind", wind)

    @property
    def n_chunks(self) -> int:
        return -(-self.runs // self.chunk_size)

    def chunk_runs(self, c: int) -> range:
        """Global run indices of chunk ``c``."""
        return range(c * self.chunk_size, min(self.runs, (c + 1) * self.chunk_size))

    def manifest(self) -> dict[str, Any]:
        """The study parameters as JSON; a resumed study must match it exactly."""
        return {
            "format": FORMAT,
            "version": VERSION,
            "params": self.params.as_dict(),
            "runs": self.runs,
            "chunk_size": self.chunk_size,
            "chunks": self.n_chunks,
            "seed": self.seed,
            "seeding": "chunk c: numpy default_rng(SeedSequence(seed, spawn_key=(c,))); draws in the order "
                       "mass ratio, inertia ratio, rate index, noise seed, initial state",
            "mass_error": self.mass_error,
            "inertia_error": self.inertia_error,
            "control_rates": list(self.control_rates),
            "limits": self.limits.as_json(),
            "noise": dict(zip(NOISE_NAMES, self.noise, strict=True)),
            "wind": list(self.wind),
            "initial": self.initial.as_json(),
            "target": list(self.target),
            "t_final": self.t_final,
            "dt": self.dt,
        }


def chunk_seed(spec: StudySpec, c: int) -> np.random.SeedSequence:
    """The seed of chunk ``c``: ``SeedSequence(seed, spawn_key=(c,))``."""
    return np.random.SeedSequence(spec.seed, spawn_key=(c,))


@dataclass(frozen=True)
class ChunkDraw:
    """The random inputs of one chunk's runs."""

    run: npt.NDArray[np.int64]
    mass_ratio: Array
    inertia_ratio: Array
    control_rate: Array
    noise_seed: npt.NDArray[np.uint64]
    s0: Array


def _sample_region(cert: dict[str, Any], rng: np.random.Generator, n: int) -> Array:
    from pvtol_sym.core.exact import parse_fraction
    from pvtol_sym.regions.certificates import extent

    g = rng.standard_normal((n, 4))
    d = g / np.linalg.norm(g, axis=1, keepdims=True)
    rad = rng.uniform(0.0, 1.0, n) ** 0.25
    if cert["kind"] == "quadratic":
        pm = np.array([[float(parse_fraction(x, "P")) for x in row] for row in cert["P"]])
        level = float(parse_fraction(cert["level"], "level"))
        chol = np.linalg.cholesky(pm)  # P = L L^T; e = sqrt(level) L^-T y for y uniform in the unit ball
        y = d * rad[:, None]
        # Shrink by 1e-12 so that rounding never puts a point outside the certified set.
        return np.asarray(np.linalg.solve(chol.T, (math.sqrt(level) * (1 - 1e-12) * y).T).T)
    ext = np.array([extent(cert, di) for di in d])
    return np.asarray(d * (ext * rad * (1 - 1e-12))[:, None])


def draw_parameters(
    rng: np.random.Generator, n: int, mass_error: float, inertia_error: float, rates: tuple[float, ...]
) -> tuple[Array, Array, Array, npt.NDArray[np.uint64]]:
    """The first four draws of a chunk: mass ratio, inertia ratio, control rate (NaN: continuous), noise seed."""
    mr = 1.0 + rng.uniform(-mass_error, mass_error, n)
    ir = 1.0 + rng.uniform(-inertia_error, inertia_error, n)
    rate = np.asarray(rates)[rng.integers(0, len(rates), n)] if rates else np.full(n, np.nan)
    seeds = rng.integers(0, 2**64 - 1, n, dtype=np.uint64, endpoint=True)
    return mr, ir, rate, seeds


def draw_chunk(spec: StudySpec, c: int) -> ChunkDraw:
    """The draws of chunk ``c`` (see the module docstring for the order and the distributions)."""
    if not 0 <= c < spec.n_chunks:
        raise InputError(f"chunk {c} is outside the study's 0..{spec.n_chunks - 1}")
    runs = np.arange(spec.chunk_runs(c).start, spec.chunk_runs(c).stop, dtype=np.int64)
    n = runs.size
    rng = np.random.default_rng(chunk_seed(spec, c))
    mr, ir, rate, seeds = draw_parameters(rng, n, spec.mass_error, spec.inertia_error, spec.control_rates)
    p = spec.params
    init = spec.initial
    if init.kind == "box":
        s0 = np.tile(numeric.hover_state(p), (n, 1))
        s0[:, :6] += rng.uniform(-1.0, 1.0, (n, 6)) * np.asarray(init.half_widths)
    elif init.kind == "region":
        assert init.certificate is not None
        e = _sample_region(init.certificate, rng, n)
        s0 = numeric.hover_initial_state(p, e, *spec.target)
    else:
        assert init.states is not None
        s0 = init.states[runs % init.states.shape[0]].copy()
    return ChunkDraw(runs, mr, ir, rate, seeds, s0)


def _plants(spec: StudySpec, d: ChunkDraw) -> PlantBatch:
    p = spec.params
    n = d.run.size
    return PlantBatch(
        mass=p.m * d.mass_ratio,
        inertia=p.J * d.inertia_ratio,
        control_rate=d.control_rate,
        wind=np.tile(np.asarray(spec.wind, dtype=float), (n, 1)),
        noise_seed=d.noise_seed,
        limits=spec.limits,
        noise=np.asarray(spec.noise, dtype=float),
    )


def run_chunk_table(spec: StudySpec, c: int) -> Any:
    """Run chunk ``c``; return its ``pyarrow.Table`` (schema metadata: the manifest, the chunk and its seed)."""
    import pyarrow as pa

    d = draw_chunk(spec, c)
    p = spec.params
    ref = numeric.hover_reference(*spec.target)
    b = simulate_batch(p, d.s0, ref, spec.t_final, spec.dt, plant=_plants(spec, d), progress=False)
    assert b.limit_hit is not None and b.t_limit is not None
    fs = b.final_state
    final_error = np.hypot(fs[:, 0] - spec.target[0], fs[:, 2] - spec.target[1])
    cols: dict[str, Any] = {
        "run": d.run,
        "chunk": np.full(d.run.size, c, dtype=np.int64),
        "mass_ratio": d.mass_ratio,
        "inertia_ratio": d.inertia_ratio,
        "mass": p.m * d.mass_ratio,
        "inertia": p.J * d.inertia_ratio,
        "control_rate": d.control_rate,
        "noise_seed": d.noise_seed,
    }
    for i, name in enumerate(STATE_COLUMNS):
        cols[name] = d.s0[:, i]
    cols.update(
        singular=b.singular,
        t_singular=b.t_singular,
        limit_hit=b.limit_hit,
        t_limit=b.t_limit,
        t_first_event=np.fmin(b.t_singular, b.t_limit),
        min_thrust=b.min_thrust,
        peak_tilt=b.theta_max_abs,
        final_error=final_error,
        final_time=b.final_time,
    )
    ss = chunk_seed(spec, c)
    meta = {
        "pvtol-sym-study": json.dumps(spec.manifest(), sort_keys=True),
        "chunk": str(c),
        "chunk_seed": json.dumps({"entropy": int(ss.entropy), "spawn_key": list(ss.spawn_key)}),  # type: ignore[arg-type]
    }
    return pa.table(cols).replace_schema_metadata(meta)


def run_chunk(spec: StudySpec, c: int) -> tuple[int, bytes]:
    """Run chunk ``c`` and return ``(c, Parquet bytes)``: the task a worker executes (the client writes)."""
    import pyarrow.parquet as pq

    buf = io.BytesIO()
    pq.write_table(run_chunk_table(spec, c), buf, compression="zstd")
    return c, buf.getvalue()
