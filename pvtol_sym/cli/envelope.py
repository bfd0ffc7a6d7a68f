"""``pvtol-sym envelope`` and ``pvtol-sym design``: certified flight envelopes under actuator limits (issue 11).

Registered from :func:`pvtol_sym.cli.main._build_parser` by :func:`register`, which receives the shared
vehicle-option helpers (importing them from ``main`` here would close an import cycle).
"""

from __future__ import annotations

import argparse
import json
import warnings
from collections.abc import Callable
from fractions import Fraction
from pathlib import Path
from typing import Any

from pvtol_sym.core.errors import InputError
from pvtol_sym.core.limits import ActuatorLimits
from pvtol_sym.core.params import Params

__all__ = ["register"]

Command = Callable[[argparse.Namespace], int]
_D = {"thrust_min": 2.65, "thrust_max": 35.3, "tilt_max": 30.0, "torque_max": 4.0}  # = regions.envelope.DEFAULT_LIMITS


def _opt_number(text: str) -> str | None:
    return None if text.strip().lower() in ("none", "off") else text


def _limit_options(ap: argparse.ArgumentParser) -> None:
    g = ap.add_argument_group("limits (defaults: the paper's 1.8 kg vehicle, docs/envelope.md; 'none' unsets one)")
    g.add_argument("--thrust-min", type=_opt_number, default=str(_D["thrust_min"]), metavar="N",
                   help="thrust floor [N] (default %(default)s: 15 %% of the hover thrust m g = 17.66 N)")
    g.add_argument("--thrust-max", type=_opt_number, default=str(_D["thrust_max"]), metavar="N",
                   help="thrust ceiling [N] (default %(default)s: thrust-to-weight ratio 2)")
    g.add_argument("--tilt-max", type=_opt_number, default=str(_D["tilt_max"]), metavar="DEG",
                   help="|theta| bound [deg] (default %(default)s)")
    g.add_argument("--torque-max", type=_opt_number, default=str(_D["torque_max"]), metavar="NM",
                   help="|tau| bound [N m] (default %(default)s: 0.25 m arms x half the thrust range)")
    g.add_argument("--rate-max", type=_opt_number, default=None, metavar="DEG/S",
                   help="|theta'| bound [deg/s] (default none)")
    ap.add_argument("--directions", type=int, default=64, metavar="N",
                    help="falsification directions for the certified/limit ratios (default %(default)s; 0: skip)")
    ap.add_argument("--validate", type=int, default=0, metavar="N",
                    help="fly N boundary points of each certified set in the nonlinear loop (default 0; 10000 for "
                         "the issue's check)")
    ap.add_argument("--json", action="store_true", help="machine-readable report")
    ap.add_argument("--out", default=None, metavar="DIR", help="write the certificates and the report here")
    ap.add_argument("--quiet", action="store_true", help="no progress lines")


def limits_from_args(args: argparse.Namespace) -> ActuatorLimits:
    """Validated :class:`ActuatorLimits` from the options (InputError naming the option)."""
    return ActuatorLimits.from_degrees(
        thrust_min=args.thrust_min, thrust_max=args.thrust_max, tilt_max_deg=args.tilt_max,
        torque_max=args.torque_max, rate_max_deg=args.rate_max,
    )


def _counts(args: argparse.Namespace) -> None:
    if args.directions < 0 or args.validate < 0:
        raise InputError("--directions and --validate must be >= 0")


def _progress(args: argparse.Namespace) -> Callable[[str], None] | None:
    """Stage notes through :class:`pvtol_sym.core.progress.Progress` (stderr; silent with --quiet)."""
    from pvtol_sym.core.progress import Progress

    if args.quiet:
        return None
    bar = Progress(None, args.command, unit="stage")
    return lambda msg: bar.update(note=msg)


def _write(out: Path, certs: dict[str, dict[str, Any]], report: dict[str, Any], prefix: str) -> list[Path]:
    from pvtol_sym.core.io import write_json

    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, cert in sorted(certs.items()):
        path = out / f"{prefix}_{name}.json"
        write_json(path, cert)
        written.append(path)
    path = out / f"{prefix}_report.json"
    write_json(path, report)
    written.append(path)
    return written


def _lines(rep: dict[str, Any]) -> list[str]:
    out = [f"gains k_tra = {rep['gains']['k_tra']}, k_alt = {rep['gains']['k_alt']}"]
    for name, c in sorted(rep["certificates"].items()):
        verdict = "verified exactly" if c["verified"] else "NOT VERIFIED"
        out.append(f"  {name:7s} ellipsoid: {verdict}; "
                   f"log10 volume {c['log10_volume']:.4f}, ball radius {c['ball_radius']:.4f} ({c['method']})")
    out.append("  binding limits (largest level each allows, volume ellipsoid): "
               + ", ".join(f"{k} {v:.5g}" for k, v in rep["certificate"]["binding_levels"].items()))
    r = rep.get("ratios") or {}
    if r:
        out.append(f"  certified/limit over {r['n_directions']} directions: min {r['ratio_min']:.4f}, median "
                   f"{r['ratio_median']:.4f}, max {r['ratio_max']:.4f}; "
                   f"{r['unbounded_directions']} directions without a limit found")
    for name, v in sorted((rep.get("validation") or {}).items()):
        parts = [f"x{s}: {d['reached']}/{v['n']} reach a limit (max use {d['max_use']:.4f})"
                 for s, d in v["scales"].items()]
        out.append(f"  validation {name}: " + "; ".join(parts))
    return out


def _cmd_envelope(args: argparse.Namespace, params_from_args: Callable[[argparse.Namespace], Params]) -> int:
    from pvtol_sym.regions.envelope import compute_envelope

    p = params_from_args(args)
    lim = limits_from_args(args)
    _counts(args)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # cvxpy's "may be inaccurate": the exact check decides
        env = compute_envelope(p, lim, n_directions=args.directions, n_validate=args.validate, progress=_progress(args))
    rep = env.as_json()
    tubes_ok = True
    if args.tubes:
        from pvtol_sym.regions.envelope_tube import tube_certificate, validate_tube
        from pvtol_sym.sim import trajectories as tr

        rep["tubes"] = {}
        for name in ("circle", "figure8", "transition"):
            ref = tr.scenario(name, p).reference
            tc = tube_certificate(p, lim, ref, env.certificates["volume"])
            tubes_ok = tubes_ok and tc.check.verified
            rep["tubes"][name] = tc.as_json()
            if args.validate > 0:
                rep["tubes"][name]["validation"] = validate_tube(p, lim, tc, ref, n=args.validate)
    files = _write(Path(args.out), env.certificates, rep, "envelope") if args.out else []
    if args.json:
        print(json.dumps(rep, indent=2, sort_keys=True, allow_nan=False))
    else:
        print("\n".join(_lines(rep)))
        hover = float(Fraction(env.certificates["volume"]["level"]))
        for name, t in sorted(rep.get("tubes", {}).items()):
            v = t.get("validation")
            verdict = "verified exactly" if t["verified"] else "NOT VERIFIED"
            line = (f"  tube along {name}: {verdict}, level {t['level']:.6g} (hover {hover:.6g}), "
                    f"ball {t['ball_radius']:.4f}")
            if v:
                line += f"; {v['reached']}/{v['n']} boundary runs reach a limit (max use {v['max_use']:.4f})"
            print(line)
        for f in files:
            print(f"wrote {f}")
    return 0 if all(c.verified for c in env.checks.values()) and tubes_ok else 1


def _cmd_design(args: argparse.Namespace, params_from_args: Callable[[argparse.Namespace], Params]) -> int:
    from pvtol_sym.core.io import write_json
    from pvtol_sym.regions.envelope_design import design_gains

    p = params_from_args(args)
    lim = limits_from_args(args)
    _counts(args)
    alpha = None if args.pole_bound is None else float(args.pole_bound)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        d = design_gains(p, lim, alpha=alpha, n_directions=args.directions, n_validate=args.validate,
                         progress=_progress(args))
    rep = d.as_json()
    files: list[Path] = []
    if args.out:
        files = _write(Path(args.out), d.designed.certificates, rep, "design")
        for name, cert in sorted(d.paper.certificates.items()):  # the comparison's certificates too
            path = Path(args.out) / f"given_{name}.json"
            write_json(path, cert)
            files.append(path)
        gains = Path(args.out) / "gains.json"
        write_json(gains, gains_file(d.params))
        files.append(gains)
    if args.plot:
        files.append(_plot(args, {"paper (88)": d.paper, "designed": d.designed}))
        if d.designed.validation:
            files.append(_plot_worst(args, d.designed))
    if args.json:
        print(json.dumps(rep, indent=2, sort_keys=True, allow_nan=False))
    else:
        print("designed:")
        print("\n".join(_lines(rep)))
        cmp = rep["compared_to_paper"]
        print(f"compared with the given gains: volume x{cmp['volume_ratio']:.4g}, ball x{cmp['ball_ratio']:.4g}; "
              f"slowest pole {rep['pole_bound']['slowest_pole_designed']:.6g} (bound -{rep['pole_bound']['alpha']:g}, "
              f"exact check {'passed' if rep['pole_bound']['exact_check'] else 'FAILED'})")
        for k, s in rep["section4"].items():
            st = s["settling_time"]
            print(f"section 4 run, {k} gains: settling time {'not settled' if st is None else f'{st:.3f} s'}, "
                  f"peak tilt {s['theta_max_abs_deg']:.3f} deg, thrust in [{s['u_min']:.4g}, {s['u_max']:.4g}] N")
        for f in files:
            print(f"wrote {f}")
    return 0 if all(c.verified for c in d.designed.checks.values()) else 1


def _plot(args: argparse.Namespace, envs: dict[str, Any]) -> Path:
    import numpy as np

    from pvtol_sym.outputs.envelope_figures import plot_envelope_slices
    from pvtol_sym.regions.envelope import envelope_slice

    n = args.plot_grid
    grids = ((("theta", "z'"), np.linspace(-36, 36, n), np.linspace(-15, 15, n)),
             (("x'", "z"), np.linspace(-25, 25, n), np.linspace(-60, 60, n)))
    prog = _progress(args)
    slices = {}
    for label, env in envs.items():
        if prog is not None:
            prog(f"slices for the {label} gains ({2 * n * n} nonlinear runs)")
        slices[label] = [envelope_slice(env, names, xs, ys) for names, xs, ys in grids]
    return plot_envelope_slices(slices, Path(args.plot), title="certified envelope (solid) vs nonlinear limit "
                                "(dashed; grey: reached by the paper's gains)")


def _plot_worst(args: argparse.Namespace, env: Any) -> Path:
    """Replay the worst boundary run and the worst run from 10 % outside (volume certificate)."""
    from pvtol_sym.outputs.envelope_figures import plot_replays
    from pvtol_sym.regions.envelope import limit_run

    val = env.validation["volume"]["scales"]
    reps = [limit_run(env.params, env.limits, val[s]["worst_error"], f"x{s} boundary")
            for s in ("1", "1.1") if s in val]
    path = Path(args.plot).with_name(Path(args.plot).stem + "_worst.png")
    return plot_replays(reps, path, title="worst validation runs of the designed gains' volume certificate "
                        "(dotted: limits)")


GAINS_FORMAT = "pvtol-sym gains"


def gains_file(p: Params) -> dict[str, Any]:
    """The gains file read by ``pvtol-sym codegen --gains-from``."""
    return {"format": GAINS_FORMAT, "version": 1, "k_tra": list(p.k_tra), "k_alt": list(p.k_alt),
            "vehicle": {"m": p.m, "J": p.J, "g": p.g}}


def read_gains_file(path: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``(k_tra, k_alt)`` from a gains file (InputError when unreadable; Params then checks stability)."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"cannot read gains file {path}: {exc.strerror}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"gains file {path} is not JSON: {exc}") from None
    if not isinstance(data, dict) or data.get("format") != GAINS_FORMAT:
        raise InputError(f"gains file {path}: not a {GAINS_FORMAT!r} file")
    out = []
    for key in ("k_tra", "k_alt"):
        v = data.get(key)
        if not isinstance(v, list) or len(v) != 4 or any(
            isinstance(x, bool) or not isinstance(x, int | float) for x in v
        ):
            raise InputError(f"gains file {path}: {key} must be a list of 4 numbers")
        out.append(tuple(float(x) for x in v))
    return out[0], out[1]


def register(
    sub: Any, commands: dict[str, Command], add_params: Callable[[argparse.ArgumentParser], None],
    params_from_args: Callable[[argparse.Namespace], Params],
) -> None:
    """Add the ``envelope`` and ``design`` sub-commands."""
    e = sub.add_parser(
        "envelope", help="certified full-state flight envelope under thrust/tilt/torque limits",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="From which full states can the controller be switched on so that thrust, tilt and torque stay\n"
                    "within their limits for all time? A quadratic certificate on the 8 flat error states, checked\n"
                    "exactly, its union with the volume/ball sets, and a falsified outer estimate (docs/envelope.md).\n"
                    "Defaults: the paper's vehicle and gains (88); limits 2.65-35.3 N thrust, 30 deg tilt,\n"
                    "4 N m torque.",
        epilog="example:\n  pvtol-sym envelope --tilt-max 20 --torque-max 2 --json --out envelope/")
    _limit_options(e)
    e.add_argument("--tubes", action="store_true",
                   help="also certify tubes along the circle, figure-eight and transition references")
    add_params(e)
    commands["envelope"] = lambda a: _cmd_envelope(a, params_from_args)
    d = sub.add_parser(
        "design", help="gains whose certified envelope is largest (vs the given gains)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Choose K_tra and K_alt to make the certified envelope largest under the same limits, with the\n"
                    "slowest closed-loop pole at least as fast as a bound; the designed gains' envelope is\n"
                    "re-certified exactly and compared with the given gains' (volume and inscribed ball).\n"
                    "Defaults: the limits of `envelope`; pole bound that of the paper's gains (88), 0.2597 1/s.",
        epilog="example:\n  pvtol-sym design --out design/ --json && pvtol-sym codegen --gains-from design/gains.json")
    _limit_options(d)
    d.add_argument("--plot", default=None, metavar="PNG", help="also draw envelope slices (physical units)")
    d.add_argument("--plot-grid", type=int, default=41, metavar="N", help="grid points per slice axis (default 41)")
    d.add_argument("--pole-bound", default=None, metavar="RATE",
                   help="slowest closed-loop pole at least this fast [1/s] (default: the paper's gains', 0.259699)")
    add_params(d)
    commands["design"] = lambda a: _cmd_design(a, params_from_args)
