"""Certificates for the altitude subsystem: JSON files whose every claim is re-checked in exact arithmetic.

A certificate states that a set ``S`` of initial altitude errors ``e = [z - z_d, z' - z_d', z'', z''']``
(constant reference) is invariant under ``e' = A_cl e`` and lies strictly inside the thrust half-space
``c^T e < b`` (see :mod:`pvtol_sym.regions.linear`), so that every trajectory from ``S`` keeps ``u > u_min``; and
that the ball of a stated radius lies inside ``S``. Two kinds:

``quadratic``
    ``S = {e : e^T P e <= level}``. Checks: ``P > 0``; ``A^T P + P A + 2 beta P < 0`` (``beta`` the recorded
    decay rate, 0 for plain invariance); ``level * c^T P^-1 c < b^2`` (the largest value of ``c^T e`` on
    ``S`` is ``sqrt(level c^T P^-1 c)``); ``level I - r^2 P > 0`` (the ball of radius ``r`` is inside).
``sos``
    ``S = {e : V(e / b) <= 1}`` for a form ``V`` of degree ``2d`` with three Gram matrices (all degree-``d``
    monomials as basis) that must reproduce, coefficient by coefficient, ``V - (c^T y)^(2d)``,
    ``-grad V . A y`` and ``gamma |y|^(2d) - V``, and be positive definite; and ``gamma r^(2d) <= 1`` for the
    normalised ball radius ``r`` (the radius in ``e`` is ``b r``).

Every number is a ``"p/q"`` string. A ``checked`` field (the writer's own check results) and ``summary``
(floats) are for the reader only: :func:`verify` ignores them. Floats recorded beside the parameters (the
gains, m, g, u_min) must equal their exact rationals (``Fraction(float)``), the constraint and ``A_cl`` are
re-derived from the parameters,
and anything inconsistent or malformed is rejected as *unreadable* (:class:`CertificateFormatError`, exit 2);
a well-formed file whose mathematics fails is *not verified* (exit 1, naming the failed check). Nothing from
a floating-point solver is trusted: only what passes :func:`verify` is called certified.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from pvtol_sym.core import exact
from pvtol_sym.core.errors import InputError
from pvtol_sym.core.params import Params
from pvtol_sym.regions.checks import CheckResult

__all__ = [
    "FORMAT",
    "VERSION",
    "CertificateFormatError",
    "CheckResult",
    "NotACertificateError",
    "build_quadratic",
    "build_sos",
    "certified_radius",
    "extent",
    "load",
    "members",
    "quadratic_ball_radius",
    "values",
    "verify",
    "verify_file",
    "write",
]

FORMAT = "pvtol-sym altitude certificate"
VERSION = 1
COORDINATES = "e = [z - z_d, z' - z_d', z'', z'''] (constant reference), e' = A_cl e"
#: Significant decimal digits kept when rounding solver output to rationals.
DIGITS = 12

Array = npt.NDArray[np.float64]


class CertificateFormatError(InputError):
    """The file is not a readable, self-consistent certificate (exit status 2)."""


class NotACertificateError(CertificateFormatError):
    """The file is another pvtol-sym output (the region ``summary.json``), not a certificate."""


#: Leading bytes of files users may pass by mistake (``certificates/*`` next to figures), for the message.
_BINARY_SIGNATURES = {b"\x89PNG": "a PNG image", b"%PDF": "a PDF document", b"\x7fELF": "an executable",
                      b"PK\x03\x04": "a zip archive", b"\x1f\x8b": "a gzip archive"}


# --- writing ---------------------------------------------------------------------------------------------


def _fs(q: Fraction) -> str:
    return exact.format_fraction(q)


def _num(x: float) -> dict[str, object]:
    return {"float": float(x), "exact": _fs(exact.frac_from_float(float(x)))}


def _header(p: Params, u_min: float, kind: str, method: str, decay: float) -> dict[str, Any]:
    """The fields every certificate shares; the constraint comes from the SymPy derivation."""
    from pvtol_sym.regions.linear import closed_loop_exact, derive_thrust_constraint

    con = derive_thrust_constraint(p, u_min)
    return {
        "format": FORMAT,
        "version": VERSION,
        "kind": kind,
        "method": method,
        "coordinates": COORDINATES,
        "params": {"m": _num(p.m), "g": _num(p.g), "J": _num(p.J), "k_alt": [_num(k) for k in p.k_alt]},
        "u_min": _num(u_min),
        "constraint": {
            "c": [_fs(x) for x in con.c_exact],
            "b": _fs(con.b_exact),
            "meaning": "c^T e < b along the trajectory implies u > u_min (derived from the flat map, eq 24)",
        },
        "closed_loop": [[_fs(x) for x in row] for row in closed_loop_exact(p)],
        "decay_rate": _fs(exact.round_fraction(decay, 6)) if decay > 0 else "0",
    }


def _round_sym(m: Array) -> exact.Matrix:
    n = m.shape[0]
    q = [[exact.round_fraction(float(m[i, j]), DIGITS) for j in range(n)] for i in range(n)]
    for i in range(n):
        for j in range(i):
            q[i][j] = q[j][i]
    return q


def _round_down(x: Fraction, digits: int = DIGITS) -> Fraction:
    """A short decimal rational ``<= x`` (for levels and radii, which must not be rounded up)."""
    q = exact.round_fraction(float(x), digits)
    while q > x:
        q = exact.round_fraction(float(q) * (1 - 10.0 ** (1 - digits)), digits)
    return q


def build_quadratic(
    p: Params, p_matrix: npt.ArrayLike, u_min: float, method: str, decay: float = 0.0
) -> dict[str, Any]:
    """Round ``P`` to rationals, pick the largest safe level and ball radius, and write the certificate.

    The level is ``b^2 / (c^T P^-1 c)`` computed exactly for the rounded ``P``, shrunk by ``1e-9`` (relative)
    so that the containment is strict; the ball radius squared is ``level / lambda_max(P)`` shrunk likewise.
    The result still has to pass :func:`verify`.
    """
    pm = np.asarray(p_matrix, dtype=float)
    pm = pm / np.max(np.abs(np.linalg.eigvalsh(0.5 * (pm + pm.T))))  # scale only: keep the numbers O(1)
    cert = _header(p, u_min, "quadratic", method, decay)
    pq = _round_sym(pm)
    c = [exact.parse_fraction(s, "c") for s in cert["constraint"]["c"]]
    b = exact.parse_fraction(cert["constraint"]["b"], "b")
    y = exact.solve(pq, c)
    s = sum((ci * yi for ci, yi in zip(c, y, strict=True)), Fraction(0))
    level = _round_down(b * b / s * Fraction(999999999, 1000000000))
    lam = float(np.max(np.linalg.eigvalsh(np.array([[float(x) for x in row] for row in pq]))))
    r2 = _round_down(Fraction(float(level) / lam * (1 - 1e-9)))
    cert["P"] = [[_fs(x) for x in row] for row in pq]
    cert["level"] = _fs(level)
    cert["ball_radius_squared"] = _fs(r2)
    cert["summary"] = {"ball_radius": math.sqrt(float(r2)), "volume": _ellipsoid_volume(pq, level)}
    return cert


def _ellipsoid_volume(pq: exact.Matrix, level: Fraction) -> float:
    det = float(np.linalg.det(np.array([[float(x) for x in row] for row in pq])))
    return math.pi**2 / 2.0 * float(level) ** 2 / math.sqrt(det)


def quadratic_ball_radius(cert: dict[str, Any]) -> float:
    """The certified ball radius of a quadratic certificate (from its exact ``ball_radius_squared``)."""
    return math.sqrt(float(exact.parse_fraction(cert["ball_radius_squared"], "ball_radius_squared")))


def build_sos(p: Params, sol: Any, u_min: float, method: str | None = None) -> dict[str, Any]:
    """Round an :class:`pvtol_sym.regions.sos.SosSolution` and project its Grams exactly (Peyrl-Parrilo).

    ``V`` and ``gamma`` are rounded to :data:`DIGITS` digits; each Gram is rounded, then shifted on each
    monomial's anti-diagonal class by the exact residual divided by the class size (the orthogonal projection
    onto the matrices that reproduce the polynomial), so the identities hold exactly and only positive
    definiteness remains to be checked.
    """
    from pvtol_sym.regions.linear import closed_loop_exact

    cert = _header(p, u_min, "sos", method or f"sos-degree-{sol.degree}", 0.0)
    a = closed_loop_exact(p)
    c = [exact.parse_fraction(s, "c") for s in cert["constraint"]["c"]]
    v: exact.Poly = {t: exact.round_fraction(float(x), DIGITS) for t, x in zip(sol.terms, sol.v, strict=True)}
    v = {k: x for k, x in v.items() if x != 0}
    gamma = exact.round_fraction(sol.gamma * (1 + 1e-9), DIGITS)
    targets = _sos_targets(v, a, c, gamma, sol.degree)
    grams = [_project(_round_sym(q), sol.basis, t) for q, t in zip(sol.grams, targets, strict=True)]
    r = _round_down(Fraction(float(gamma) ** (-1.0 / sol.degree) * (1 - 1e-9)))
    while r**sol.degree * gamma > 1:
        r = _round_down(r * Fraction(999999999, 1000000000))
    cert["scale"] = "y = e / b (b from constraint)"
    cert["degree"] = sol.degree
    cert["gram_basis"] = [list(m) for m in sol.basis]
    cert["V"] = {"terms": [list(t) for t in v], "coeffs": [_fs(x) for x in v.values()]}
    cert["gamma"] = _fs(gamma)
    cert["grams"] = {name: [[_fs(x) for x in row] for row in g] for name, g in zip(_GRAM_NAMES, grams, strict=True)}
    cert["ball_radius_normalised"] = _fs(r)
    cert["sdp_margin"] = f"{sol.eps:g}"  # information only: the Gram margin the SDP was asked for
    b = exact.parse_fraction(cert["constraint"]["b"], "b")
    cert["summary"] = {"ball_radius": float(b * r)}
    return cert


_GRAM_NAMES = ("containment", "decrease", "ball")


def _sos_targets(
    v: exact.Poly, a: exact.Matrix, c: Sequence[Fraction], gamma: Fraction, degree: int
) -> list[exact.Poly]:
    n = len(c)
    cpow = exact.poly_pow(exact.linear_poly(c), degree, n)
    norm2 = exact.poly_add(*[{tuple(2 if j == i else 0 for j in range(n)): Fraction(1)} for i in range(n)])
    npow = exact.poly_pow(norm2, degree // 2, n)
    containment = exact.poly_add(v, exact.poly_scale(Fraction(-1), cpow))
    decrease = exact.poly_scale(Fraction(-1), exact.poly_lie_derivative(v, a))
    ball = exact.poly_add(exact.poly_scale(gamma, npow), exact.poly_scale(Fraction(-1), v))
    return [containment, decrease, ball]


def _project(q: exact.Matrix, basis: Sequence[tuple[int, ...]], target: exact.Poly) -> exact.Matrix:
    classes: dict[tuple[int, ...], list[tuple[int, int]]] = {}
    for i, bi in enumerate(basis):
        for j, bj in enumerate(basis):
            classes.setdefault(tuple(x + y for x, y in zip(bi, bj, strict=True)), []).append((i, j))
    out = [list(row) for row in q]
    for alpha, cells in classes.items():
        resid = target.get(alpha, Fraction(0)) - sum((q[i][j] for i, j in cells), Fraction(0))
        if resid:
            shift = resid / len(cells)
            for i, j in cells:
                out[i][j] += shift
    return out


def write(path: Path, cert: dict[str, Any]) -> None:
    """Write a certificate deterministically (sorted keys)."""
    from pvtol_sym.core.io import write_json

    write_json(path, cert)



# --- reading and checking --------------------------------------------------------------------------------


def load(path: Path) -> dict[str, Any]:
    """Read a certificate file; :class:`CertificateFormatError` if it is not JSON or not an object.

    Binary files get a message naming what they look like; the region ``summary.json`` raises
    :class:`NotACertificateError` (a caller checking a whole folder can skip it).
    """
    try:
        raw = Path(path).read_bytes()
    except IsADirectoryError:
        raise CertificateFormatError(f"{path} is a folder; give the certificate files in it ({path}/*.json)") from None
    except OSError as exc:
        raise CertificateFormatError(f"cannot read certificate {path}: {exc.strerror or exc}") from None
    kind = next((what for sig, what in _BINARY_SIGNATURES.items() if raw.startswith(sig)), None)
    if kind is None and b"\x00" in raw[:4096]:
        kind = "a binary file"
    try:
        text = raw.decode("utf-8") if kind is None else None
    except UnicodeDecodeError:
        text = None
        kind = "not UTF-8 text"
    if text is None:
        raise CertificateFormatError(f"{path} is {kind}, not a certificate (certificates are JSON text files)")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        where = f"line {exc.lineno} column {exc.colno}"
        raise CertificateFormatError(f"{path}: not valid JSON ({exc.msg}: {where})") from None
    if not isinstance(data, dict):
        raise CertificateFormatError(f"{path}: a certificate must be a JSON object")
    if "format" not in data and "results" in data and "exact_limit" in data:
        raise NotACertificateError(
            f"{path} is the region summary (summary.json), not a certificate: it lists the certificates, which "
            "are the other .json files of its folder"
        )
    return data


def _get(d: Any, key: str, where: str = "certificate") -> Any:
    if not isinstance(d, dict) or key not in d:
        raise CertificateFormatError(f"{where}: missing field {key!r}")
    return d[key]


def _frac(text: Any, what: str) -> Fraction:
    try:
        return exact.parse_fraction(text, what)
    except (ValueError, ZeroDivisionError) as exc:
        raise CertificateFormatError(str(exc)) from None


def _matrix(d: Any, n: int, what: str) -> exact.Matrix:
    if not isinstance(d, list) or len(d) != n or any(not isinstance(r, list) or len(r) != n for r in d):
        raise CertificateFormatError(f"{what}: expected a {n}x{n} array of rational strings")
    return [[_frac(x, f"{what}[{i}][{j}]") for j, x in enumerate(row)] for i, row in enumerate(d)]


def _number(d: Any, what: str) -> tuple[float, Fraction]:
    f = _get(d, "float", what)
    q = _frac(_get(d, "exact", what), what)
    if isinstance(f, bool) or not isinstance(f, int | float) or not math.isfinite(float(f)):
        raise CertificateFormatError(f"{what}: 'float' must be a finite number")
    if Fraction(float(f)) != q:
        raise CertificateFormatError(f"{what}: float {f!r} and exact {_fs(q)} disagree (tampered?)")
    return float(f), q


def _common(cert: dict[str, Any]) -> tuple[str, exact.Matrix, list[Fraction], Fraction, Fraction]:
    """Validate the shared fields; return ``(kind, A, c, b, decay)`` re-derived from the parameters."""
    if _get(cert, "format") != FORMAT:
        raise CertificateFormatError(f"not a {FORMAT!r} file (format = {cert.get('format')!r})")
    if _get(cert, "version") != VERSION:
        raise CertificateFormatError(f"unsupported certificate version {cert.get('version')!r}")
    kind = _get(cert, "kind")
    if kind not in ("quadratic", "sos"):
        raise CertificateFormatError(f"unknown certificate kind {kind!r}")
    params = _get(cert, "params")
    _, m = _number(_get(params, "m", "params"), "params.m")
    _, g = _number(_get(params, "g", "params"), "params.g")
    gains = _get(params, "k_alt", "params")
    if not isinstance(gains, list) or len(gains) != 4:
        raise CertificateFormatError("params.k_alt: expected 4 gains")
    k = [_number(x, f"params.k_alt[{i}]")[1] for i, x in enumerate(gains)]
    _, u_min = _number(_get(cert, "u_min"), "u_min")
    if m <= 0 or g <= 0:
        raise CertificateFormatError("params: m and g must be positive")
    if not 0 <= u_min < m * g:
        raise CertificateFormatError("u_min must lie in [0, m g)")
    con = _get(cert, "constraint")
    cvec = _get(con, "c", "constraint")
    if not isinstance(cvec, list) or len(cvec) != 4:
        raise CertificateFormatError("constraint.c: expected 4 rational strings")
    c = [_frac(x, f"constraint.c[{i}]") for i, x in enumerate(cvec)]
    b = _frac(_get(con, "b", "constraint"), "constraint.b")
    # The constraint is not data: it follows from the parameters (altitude.derive_thrust_constraint).
    if c != [0, 0, -1, 0] or b != g - u_min / m:
        raise CertificateFormatError(
            "constraint does not match the one derived from m, g, u_min (c = -e_3, b = g - u_min/m): tampered?"
        )
    a_rec = _matrix(_get(cert, "closed_loop"), 4, "closed_loop")
    a: exact.Matrix = [[Fraction(1 if j == i + 1 else 0) for j in range(4)] for i in range(4)]
    a[3] = [-x for x in k]
    if a_rec != a:
        raise CertificateFormatError("closed_loop does not match the companion matrix of params.k_alt: tampered?")
    decay = _frac(_get(cert, "decay_rate"), "decay_rate")
    if decay < 0:
        raise CertificateFormatError("decay_rate must be >= 0")
    return kind, a, c, b, decay


def verify(cert: dict[str, Any]) -> CheckResult:
    """Re-check a certificate from scratch in exact arithmetic.

    Nothing from the solver is trusted: the matrix, level and constraint are read as rationals and every
    condition (symmetry, positive definiteness, the Lyapunov or SOS identity, containment in the thrust
    half-space, the claimed ball) is decided exactly.

    Parameters
    ----------
    cert : dict
        A certificate as written by :func:`write` (``generated/certificates/*.json``, parsed).

    Returns
    -------
    CheckResult
        ``verified`` (every check passed), ``checks`` (name, passed, detail) and ``failed`` (the names of
        the checks that did not pass).

    Examples
    --------
    >>> from pvtol_sym.regions.analysis import analyse
    >>> cert = analyse(Params(), sos_degrees=(), sos_volume_degrees=(), volume_samples=0).by_name("ball").cert
    >>> verify(cert).verified
    True
    >>> forged = {**cert, "ball_radius_squared": "61"}  # claim a larger ball than the level set holds
    >>> verify(forged).failed
    ['ball of radius^2 = ball_radius_squared inside the level set']

    Raises
    ------
    CertificateFormatError
        Missing or malformed fields, or parameters inconsistent with the recorded constraint or ``A_cl``.
    """
    if not isinstance(cert, dict):
        raise CertificateFormatError("a certificate must be a JSON object")
    from pvtol_sym.regions import envelope_certificate

    if cert.get("format") == envelope_certificate.FORMAT:  # issue 11: full-state envelope certificates
        return envelope_certificate.verify(cert)
    kind, a, c, b, decay = _common(cert)
    if kind == "quadratic":
        return _verify_quadratic(cert, a, c, b, decay)
    return _verify_sos(cert, a, c, b, decay)


def _verify_quadratic(
    cert: dict[str, Any], a: exact.Matrix, c: list[Fraction], b: Fraction, decay: Fraction
) -> CheckResult:
    pm = _matrix(_get(cert, "P"), 4, "P")
    level = _frac(_get(cert, "level"), "level")
    r2 = _frac(_get(cert, "ball_radius_squared"), "ball_radius_squared")
    res = CheckResult("quadratic")
    sym = all(pm[i][j] == pm[j][i] for i in range(4) for j in range(4))
    if not res.add("P symmetric", sym):
        return res
    pd = exact.is_positive_definite(pm)
    if not res.add("P positive definite", pd, "all LDL^T pivots > 0" if pd else "a pivot is <= 0"):
        return res
    at = exact.mat_transpose(a)
    lyap = exact.mat_add(exact.mat_mul(at, pm), exact.mat_mul(pm, a))
    lyap = exact.mat_add(lyap, exact.mat_scale(2 * decay, pm))
    nd = exact.is_positive_definite(exact.mat_scale(Fraction(-1), lyap))
    res.add("A^T P + P A + 2 decay P negative definite", nd, f"decay = {_fs(decay)}")
    y = exact.solve(pm, c)
    s = sum((ci * yi for ci, yi in zip(c, y, strict=True)), Fraction(0))
    inside = level > 0 and b > 0 and level * s < b * b
    res.add("level set strictly inside c^T e < b", inside, "level * c^T P^-1 c < b^2")
    shifted = [[level * (i == j) - r2 * pm[i][j] for j in range(4)] for i in range(4)]
    ball = r2 > 0 and exact.is_positive_definite(shifted)
    res.add("ball of radius^2 = ball_radius_squared inside the level set", ball, "level I - r^2 P > 0")
    return res


def _exponents(d: Any, what: str, degree: int) -> list[tuple[int, ...]]:
    if not isinstance(d, list):
        raise CertificateFormatError(f"{what}: expected a list of exponent lists")
    out = []
    for i, e in enumerate(d):
        if (
            not isinstance(e, list)
            or len(e) != 4
            or any(isinstance(x, bool) or not isinstance(x, int) or x < 0 for x in e)
            or sum(e) != degree
        ):
            raise CertificateFormatError(f"{what}[{i}]: expected 4 non-negative integers summing to {degree}")
        out.append(tuple(e))
    if len(set(out)) != len(out):
        raise CertificateFormatError(f"{what}: repeated monomial")
    return out


def _verify_sos(
    cert: dict[str, Any], a: exact.Matrix, c: list[Fraction], b: Fraction, decay: Fraction
) -> CheckResult:
    from pvtol_sym.regions.sos import monomials

    if decay != 0:
        raise CertificateFormatError("sos certificates do not claim a decay rate (decay_rate must be 0)")

    degree = _get(cert, "degree")
    if isinstance(degree, bool) or not isinstance(degree, int) or degree not in (2, 4, 6, 8):
        raise CertificateFormatError("degree must be 2, 4, 6 or 8")
    basis = _exponents(_get(cert, "gram_basis"), "gram_basis", degree // 2)
    if sorted(basis) != sorted(monomials(4, degree // 2)):
        raise CertificateFormatError("gram_basis must be all monomials of degree d (so z(y) != 0 for y != 0)")
    vd = _get(cert, "V")
    terms = _exponents(_get(vd, "terms", "V"), "V.terms", degree)
    coeffs = _get(vd, "coeffs", "V")
    if not isinstance(coeffs, list) or len(coeffs) != len(terms):
        raise CertificateFormatError("V.coeffs: one rational string per term")
    v = {t: _frac(x, f"V.coeffs[{i}]") for i, (t, x) in enumerate(zip(terms, coeffs, strict=True))}
    v = {t: x for t, x in v.items() if x != 0}
    gamma = _frac(_get(cert, "gamma"), "gamma")
    r = _frac(_get(cert, "ball_radius_normalised"), "ball_radius_normalised")
    gd = _get(cert, "grams")
    grams = [_matrix(_get(gd, name, "grams"), len(basis), f"grams.{name}") for name in _GRAM_NAMES]
    res = CheckResult("sos")
    targets = _sos_targets(v, a, c, gamma, degree)
    labels = {
        "containment": "V - (c^T y)^2d",
        "decrease": "-grad V . A y",
        "ball": "gamma |y|^2d - V",
    }
    for name, q, target in zip(_GRAM_NAMES, grams, targets, strict=True):
        ident = exact.gram_polynomial(basis, q) == target
        res.add(f"{name}: z^T Q z == {labels[name]} (every coefficient)", ident)
        pd = exact.is_positive_definite(q)
        res.add(f"{name}: Gram matrix positive definite", pd, "all LDL^T pivots > 0" if pd else "a pivot is <= 0")
    res.add("ball: gamma r^2d <= 1", r > 0 and gamma * r**degree <= 1, f"r = {_fs(r)} (radius in e: b r)")
    return res


def verify_file(path: Path) -> CheckResult:
    """Read a certificate file and re-check it exactly (:func:`load` then :func:`verify`).

    Parameters
    ----------
    path : Path
        A certificate file, e.g. ``generated/certificates/sos-6.json``.

    Returns
    -------
    CheckResult
        As :func:`verify`.

    Raises
    ------
    CertificateFormatError
        (an :class:`~pvtol_sym.core.errors.InputError`) If the file cannot be read, is not JSON, or is not a
        self-consistent certificate.

    Examples
    --------
    >>> import tempfile
    >>> from pvtol_sym.regions.analysis import analyse
    >>> cert = analyse(Params(), sos_degrees=(), sos_volume_degrees=(), volume_samples=0).by_name("paper").cert
    >>> folder = Path(tempfile.mkdtemp())
    >>> write(folder / "paper.json", cert)
    >>> res = verify_file(folder / "paper.json")
    >>> res.kind, res.verified
    ('quadratic', True)
    >>> import shutil; shutil.rmtree(folder)
    """
    return verify(load(path))


def certified_radius(cert: dict[str, Any]) -> float:
    """The ball radius (in ``e``) a certificate claims; meaningful only once :func:`verify` passed."""
    if cert.get("kind") == "quadratic":
        return quadratic_ball_radius(cert)
    b = exact.parse_fraction(cert["constraint"]["b"], "b")
    return float(b * exact.parse_fraction(cert["ball_radius_normalised"], "ball_radius_normalised"))


# --- floating-point evaluation (sampling, plots) ----------------------------------------------------------------


def members(cert: dict[str, Any], e: npt.ArrayLike) -> npt.NDArray[np.bool_]:
    """Floating-point membership of points ``(N, 4)`` in a certificate's set (for sampling and plots)."""
    e = np.atleast_2d(np.asarray(e, dtype=float))
    return np.asarray(values(cert, e) <= 1.0, dtype=bool)


def values(cert: dict[str, Any], e: npt.ArrayLike) -> Array:
    """The certificate's function scaled so that the set is ``{value <= 1}``."""
    e = np.atleast_2d(np.asarray(e, dtype=float))
    if cert["kind"] == "quadratic":
        pm = np.array([[float(_frac(x, "P")) for x in row] for row in cert["P"]])
        level = float(_frac(cert["level"], "level"))
        return np.asarray(np.einsum("ni,ij,nj->n", e, pm, e) / level)
    b = float(_frac(cert["constraint"]["b"], "b"))
    y = e / b
    terms = np.array(cert["V"]["terms"], dtype=int)
    coeffs = np.array([float(_frac(x, "V")) for x in cert["V"]["coeffs"]])
    pows = np.stack([y**k for k in range(int(terms.max()) + 1)])  # (degree + 1, N, 4)
    mon = np.ones((terms.shape[0], y.shape[0]))
    for i in range(y.shape[1]):
        mon *= pows[terms[:, i], :, i]
    return np.asarray(coeffs @ mon)

def extent(cert: dict[str, Any], d: Array) -> float:
    """``sup {s : s d in S}`` for a certified set S (star-shaped about 0: ellipsoid or sublevel set of a form)."""
    val = float(values(cert, d[None, :])[0])
    if val <= 0:
        return math.inf
    return val ** (-1.0 / (2 if cert["kind"] == "quadratic" else int(cert["degree"])))
