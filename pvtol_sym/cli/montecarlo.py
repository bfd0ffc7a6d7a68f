"""``pvtol-sym montecarlo`` and the plant options of ``pvtol-sym simulate`` (issue 12).

``register(sub, commands, vehicle)`` adds the command to the parser of :mod:`pvtol_sym.cli.main`;
``vehicle`` is main's ``(add_params, params_from_args)`` pair, passed in so that this module never imports
main (the import graph stays acyclic). :func:`add_plant_options` / :func:`plant_from_args` are shared by both
commands; :func:`simulate_plant` runs ``simulate`` with a plant model or replays a study run (``--from-run``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pvtol_sym.core.errors import InputError
from pvtol_sym.core.limits import ActuatorLimits
from pvtol_sym.core.params import PAPER_SET_POINT, Params

__all__ = [
    "PLANT_OPTIONS",
    "add_plant_options",
    "cmd_montecarlo",
    "limits_from_args",
    "plant_from_args",
    "plant_requested",
    "register",
    "simulate_plant",
]

Command = Callable[[argparse.Namespace], int]
#: The ``dest`` of every plant option (``plant_requested`` tests them).
PLANT_OPTIONS = ("plant_mass", "plant_inertia", "mass_error", "inertia_error", "thrust_min", "thrust_max",
                 "torque_max", "tilt_max", "rate_max", "control_rate", "noise", "noise_seed", "wind")


def _number(text: str | None, name: str) -> float | None:
    if text is None:
        return None
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"{name} must be a number, got {text!r}") from None
    if not math.isfinite(v):
        raise InputError(f"{name} must be finite, got {text!r}")
    return v


def _numbers(text: str | None, name: str, counts: tuple[int, ...]) -> list[float] | None:
    if text is None:
        return None
    try:
        vals = [float(t) for t in text.split(",")]
    except ValueError:
        raise InputError(f"{name}: expected comma-separated numbers, got {text!r}") from None
    if len(vals) not in counts or not all(math.isfinite(v) for v in vals):
        want = " or ".join(str(c) for c in counts)
        raise InputError(f"{name}: expected {want} finite comma-separated numbers, got {text!r}")
    return vals


def add_plant_options(ap: argparse.ArgumentParser, *, study: bool = False) -> None:
    """The plant, limit and sampling options (``study``: errors are ranges and rates a list)."""
    g = ap.add_argument_group("plant apart from the controller (issue 12; default: the controller's model)")
    if not study:
        g.add_argument("--plant-mass", default=None, metavar="KG", help="plant mass m_p [kg]")
        g.add_argument("--plant-inertia", default=None, metavar="KGM2", help="plant inertia J_p [kg m^2]")
        g.add_argument("--mass-error", default=None, metavar="R",
                       help="plant mass m (1 + R) (instead of --plant-mass)")
        g.add_argument("--inertia-error", default=None, metavar="R", help="plant inertia J (1 + R)")
        g.add_argument("--control-rate", default=None, metavar="HZ", help="sampled controller with a zero-order hold")
        g.add_argument("--noise-seed", default=None, metavar="S", help="seed of the measurement noise (default 0)")
    else:
        g.add_argument("--mass-error", default="0", metavar="R",
                       help="plant mass drawn uniformly in m [1 - R, 1 + R] (default 0)")
        g.add_argument("--inertia-error", default="0", metavar="R",
                       help="plant inertia drawn uniformly in J [1 - R, 1 + R] (default 0)")
        g.add_argument("--control-rate", default=None, metavar="HZ[,HZ...]",
                       help="sampled controller; with a list, each run draws one rate uniformly (default continuous)")
    g.add_argument("--thrust-min", default=None, metavar="N",
                   help="thrust saturation floor [N] (default 0 with --thrust-max)")
    g.add_argument("--thrust-max", default=None, metavar="N", help="thrust saturation [N]")
    g.add_argument("--torque-max", default=None, metavar="NM", help="torque saturation |tau| [N m]")
    g.add_argument("--tilt-max", default=None, metavar="DEG", help="report |theta| above this as a limit hit")
    g.add_argument("--rate-max", default=None, metavar="DEG/S", help="report |theta'| above this as a limit hit")
    g.add_argument("--noise", default=None, metavar="S|6 numbers",
                   help="measurement noise standard deviation on x,x',z,z',theta,theta' (one for all, or six)")
    g.add_argument("--wind", default=None, metavar="FX,FZ", help="constant wind force [N]")


def plant_requested(args: argparse.Namespace) -> bool:
    """True when any plant option or ``--from-run`` was given to ``simulate``."""
    return getattr(args, "from_run", None) is not None or any(
        getattr(args, k, None) is not None for k in PLANT_OPTIONS
    )


def limits_from_args(args: argparse.Namespace) -> ActuatorLimits:
    lo = _number(args.thrust_min, "thrust-min")
    hi = _number(args.thrust_max, "thrust-max")
    return ActuatorLimits.from_degrees(
        thrust_min=lo if lo is not None or hi is None else 0.0,
        thrust_max=hi,
        tilt_max_deg=_number(args.tilt_max, "tilt-max"),
        torque_max=_number(args.torque_max, "torque-max"),
        rate_max_deg=_number(args.rate_max, "rate-max"),
    )


def _noise(args: argparse.Namespace) -> tuple[float, ...]:
    vals = _numbers(args.noise, "noise", (1, 6))
    if vals is None:
        return (0.0,) * 6
    return tuple(vals * 6 if len(vals) == 1 else vals)


def _wind(args: argparse.Namespace) -> tuple[float, float]:
    vals = _numbers(args.wind, "wind", (2,))
    return (0.0, 0.0) if vals is None else (vals[0], vals[1])


def plant_from_args(args: argparse.Namespace, p: Params) -> Any:
    """The :class:`pvtol_sym.sim.plant.Plant` of ``simulate``'s options."""
    from pvtol_sym.sim.plant import Plant

    if args.plant_mass is not None and args.mass_error is not None:
        raise InputError("give either --plant-mass or --mass-error, not both")
    if args.plant_inertia is not None and args.inertia_error is not None:
        raise InputError("give either --plant-inertia or --inertia-error, not both")
    me = _number(args.mass_error, "mass-error")
    ie = _number(args.inertia_error, "inertia-error")
    for name, v in (("mass-error", me), ("inertia-error", ie)):
        if v is not None and v <= -1:
            raise InputError(f"{name} must be greater than -1 (a positive plant), got {v:g}")
    mass = p.m * (1 + me) if me is not None else _number(args.plant_mass, "plant-mass")
    inertia = p.J * (1 + ie) if ie is not None else _number(args.plant_inertia, "plant-inertia")
    seed = 0
    if args.noise_seed is not None:
        try:
            seed = int(args.noise_seed)
        except ValueError:
            raise InputError(f"noise-seed must be a whole number, got {args.noise_seed!r}") from None
    return Plant(
        mass=mass,
        inertia=inertia,
        limits=limits_from_args(args),
        control_rate=_number(args.control_rate, "control-rate"),
        noise=_noise(args),  # type: ignore[arg-type]
        noise_seed=seed,
        wind=_wind(args),
    )


def simulate_plant(args: argparse.Namespace, p: Params) -> int:
    """``pvtol-sym simulate`` with plant options, or ``--from-run FILE ROW``."""
    from pvtol_sym.sim import simulate as sim
    from pvtol_sym.sim import trajectories as tr

    if args.from_run is not None:
        return _replay_run(args)
    if args.from_claim is not None or args.counterexample is not None:
        raise InputError("plant options do not apply to counterexample replays (--from-claim/--counterexample)")
    plant = plant_from_args(args, p)
    sc = tr.scenario(args.scenario, p)
    ref: tr.Trajectory = sc.reference
    if args.target is not None:
        if args.scenario != "paper":
            raise InputError("--target only applies to --scenario paper (a set-point)")
        x_d, z_d = _numbers(args.target, "--target", (2,)) or [0.0, 0.0]
        ref = tr.SetPoint(x_d, z_d)
    s0: Any = sc.s0 if args.initial_state is None else _numbers(args.initial_state, "--initial-state", (8,))
    t_final = sc.t_final if args.t_final is None else args.t_final
    res = sim.simulate(p, s0, ref, t_final, dt=args.dt, feedforward=not args.no_feedforward, u_eps=args.u_eps,
                       plant=plant)
    return _report_run(args, p, res, f"{sc.name}: {ref.describe()}; plant {_plant_line(plant, p)}")


def _plant_line(plant: Any, p: Params) -> str:
    m, j = plant.masses(p)
    parts = [f"m_p = {m:.6g} kg ({100 * (m / p.m - 1):+.3g} %)",
             f"J_p = {j:.6g} kg m^2 ({100 * (j / p.J - 1):+.3g} %)"]
    parts.append("continuous control" if plant.control_rate is None else f"ZOH at {plant.control_rate:g} Hz")
    lim = plant.limits
    if lim.any:
        parts.append("limits " + ", ".join(f"{k} = {v:g}" for k, v in lim.as_json().items() if v is not None))
    if any(plant.noise):
        parts.append(f"noise {','.join(f'{v:g}' for v in plant.noise)} (seed {plant.noise_seed})")
    if any(plant.wind):
        parts.append(f"wind ({plant.wind[0]:g}, {plant.wind[1]:g}) N")
    return "; ".join(parts)


def _report_run(args: argparse.Namespace, p: Params, res: Any, title: str, extra: dict[str, Any] | None = None) -> int:
    from pvtol_sym.sim import simulate as sim

    summary = sim.summarize_plant(res)
    if extra:
        summary.update(extra)
    if args.plot is not None:
        from pvtol_sym.outputs import figures

        figures.plot_overview(p, res, Path(args.plot), title=f"{title}; {res.summary()}")
    if args.json:
        print(json.dumps(summary, indent=2, sort_keys=True, allow_nan=False))
        return 0
    print(title)
    print(res.summary())
    st = summary["settling_time"]
    print(
        f"u in [{summary['u_min']:.6g}, {summary['u_max']:.6g}] N, max |theta| = {summary['theta_max_abs']:.6g} rad, "
        f"settling time (2 % band) = {'not settled' if st is None else f'{st:.4f} s'}, "
        f"limit hit: {'no' if res.t_limit is None else f'yes, first at t = {res.t_limit:.4g} s'}"
    )
    print("final state [x, x', z, z', theta, theta', u, u'] = " + ", ".join(f"{v:.6g}" for v in summary["final_state"]))
    if extra:
        for k, v in extra.items():
            print(f"{k}: {json.dumps(v, sort_keys=True)}")
    if args.plot is not None:
        print(f"wrote {args.plot}")
    return 0


def _replay_run(args: argparse.Namespace) -> int:
    from pvtol_sym.sim import simulate as sim
    from pvtol_sym.studies.replay import load_run

    path, row = args.from_run
    try:
        row_i = int(row)
    except ValueError:
        raise InputError(f"--from-run ROW must be a whole number, got {row!r}") from None
    run = load_run(Path(path), row_i)
    res = sim.simulate(run.params, run.s0, run.reference, run.t_final, dt=run.dt, plant=run.plant)
    title = (f"study run {run.run} (chunk {run.chunk}, row {run.row}) of {path}; "
             f"plant {_plant_line(run.plant, run.params)}")
    return _report_run(args, run.params, res, title, {"recorded": run.recorded, "replay_agrees": run.agrees(res)})


# --- montecarlo --------------------------------------------------------------------------------------------


def _whole(text: str, name: str, minimum: int) -> int:
    try:
        v = int(text)
    except ValueError:
        raise InputError(f"{name} must be a whole number, got {text!r}") from None
    if v < minimum:
        raise InputError(f"{name} must be at least {minimum}, got {v}")
    return v


def _initial(args: argparse.Namespace, p: Params) -> Any:
    from pvtol_sym.studies.montecarlo import InitialStates

    kind, _, path = args.initial.partition(":")
    if kind == "box":
        hw = _numbers(args.box, "box", (6,)) if args.box is not None else [0.0] * 6
        return InitialStates.box(tuple(hw or ()))
    if args.box is not None:
        raise InputError("--box only applies to --initial box")
    if kind == "region" and path:
        return InitialStates.region(Path(path), p)
    if kind == "file" and path:
        return InitialStates.file(Path(path))
    raise InputError(f"--initial must be box, region:FILE or file:FILE, got {args.initial!r}")


def cmd_montecarlo(args: argparse.Namespace, p: Params) -> int:
    """Run (or resume) a study, summarise it, draw the two figures."""
    from pvtol_sym.studies.montecarlo import StudySpec
    from pvtol_sym.studies.runner import run_study
    from pvtol_sym.studies.summary import summarize_study

    runs = _whole(args.runs, "runs", 1)
    workers = None if args.workers is None else _whole(args.workers, "workers", 1)
    target = _numbers(args.target, "target", (2,)) if args.target is not None else list(PAPER_SET_POINT)
    assert target is not None
    rates = _numbers(args.control_rate, "control-rate", tuple(range(1, 65))) if args.control_rate else []
    spec = StudySpec(
        params=p,
        runs=runs,
        chunk_size=_whole(args.chunk_size, "chunk-size", 1),
        seed=_whole(args.seed, "seed", 0),
        mass_error=_number(args.mass_error, "mass-error") or 0.0,
        inertia_error=_number(args.inertia_error, "inertia-error") or 0.0,
        control_rates=tuple(rates or ()),
        limits=limits_from_args(args),
        noise=_noise(args),
        wind=_wind(args),
        initial=_initial(args, p),
        target=(target[0], target[1]),
        t_final=_number(args.t_final, "t-final") or 0.0,
        dt=_number(args.dt, "dt") or 0.0,
    )
    out = Path(args.out)
    run = run_study(spec, out, workers=workers, scheduler=args.scheduler, serial=args.serial)
    summary = summarize_study(spec, out)
    from pvtol_sym.core.io import write_json

    data = summary.as_json()
    data.update(
        chunks=run.chunks,
        chunks_computed=run.computed,
        chunks_skipped=run.skipped,
        workers=run.workers,
        scheduler=run.scheduler,
        out=str(out),
        seconds=run.seconds,
    )
    if args.certify:
        from pvtol_sym.studies.robust import robust_certificate

        if spec.mass_error == 0:
            raise InputError("--certify needs --mass-error R > 0 (the interval m [1 - R, 1 + R] to certify)")
        cert = robust_certificate(p, p.m * (1 - spec.mass_error), p.m * (1 + spec.mass_error), z_d=spec.target[1])
        data["certified"] = {k: v for k, v in cert.as_json().items() if k != "P"} | {
            "assumes": "continuous control, exact inertia, no saturation, noise or wind; altitude subsystem"}
    write_json(out / "summary.json", {k: v for k, v in data.items() if k not in ("seconds", "workers", "scheduler")}
               | {"manifest": spec.manifest()})
    figs: list[Path] = []
    if not args.no_plots:
        from pvtol_sym.outputs.study_figures import write_study_figures

        figs = write_study_figures(summary, out)
    if args.json:
        print(json.dumps(data, indent=2, sort_keys=True, allow_nan=False))
        return 0
    f = summary.failures
    print(f"{summary.runs} runs in {run.chunks} chunks ({run.computed} computed, {run.skipped} resumed) on "
          f"{run.workers} worker(s) in {run.seconds:.1f} s -> {out}/")
    for name in ("singularity", "limit", "any"):
        lo, hi = f[name].bounds
        print(f"  {name:<11} {f[name].k:>8} failures  p = {f[name].estimate:.4g}  95 % CP [{lo:.3g}, {hi:.3g}]")
    print(f"  min thrust {summary.min_thrust:.4g} N, peak tilt {summary.peak_tilt:.4g} rad (statistical)")
    if "certified" in data:
        c = data["certified"]
        lo_m, hi_m = c["mass_interval"]
        verdict = (f"ball of radius {c['ball_radius']:.4g} of initial altitude errors, paper's start "
                   f"{'certified' if c['paper_start'] else 'not certified'}") if c["verified"] else "nothing certified"
        print(f"  certified (exact, continuous control, exact inertia, no limits) for m_p in [{lo_m:.4g}, {hi_m:.4g}] "
              f"kg: {verdict}")
    for fig in figs:
        print(f"wrote {fig}")
    return 0


def register(
    sub: Any,
    commands: dict[str, Command],
    vehicle: tuple[Callable[[argparse.ArgumentParser], None], Callable[[argparse.Namespace], Params]] | None = None,
) -> None:
    """Add ``montecarlo`` to ``sub`` (main's sub-parsers) and its handler to ``commands``."""
    add_params, params_from_args = vehicle if vehicle is not None else (None, None)
    mc = sub.add_parser(
        "montecarlo", help="Monte Carlo robustness study (mass/inertia error, limits, sampling) on dask",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="N closed-loop runs of the mismatched loop (plant mass/inertia, saturation, sampled control,\n"
                    "noise, wind) in independent chunks on dask.distributed, written as Parquet as they finish;\n"
                    "failure probabilities with exact Clopper-Pearson bounds; resumable (docs/robustness.md).\n"
                    "Defaults: 1000 runs, seed 0, a local cluster with one worker per core, the paper's vehicle.",
        epilog="example:\n  pvtol-sym montecarlo --runs 20000 --mass-error 0.3 --control-rate 2,10,100 --out study/")
    mc.add_argument("--runs", default="1000", metavar="N", help="number of runs (default %(default)s)")
    mc.add_argument("--seed", default="0", metavar="S", help="study seed (default %(default)s)")
    mc.add_argument("--workers", default=None, metavar="K", help="local cluster size (default: one per core)")
    mc.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="use a running dask scheduler, e.g. tcp://host:8786, instead of a local cluster")
    mc.add_argument("--serial", action="store_true", help="run the chunks in this process, without dask")
    mc.add_argument("--out", default="montecarlo", metavar="PATH", help="study folder (default %(default)s; resumable)")
    mc.add_argument("--chunk-size", default="2000", metavar="N", help="runs per chunk/task (default %(default)s)")
    mc.add_argument("--initial", default="box", metavar="box|region:FILE|file:FILE",
                    help="initial states: a box around the paper's start, a certified set, or an (M, 8) array")
    mc.add_argument("--box", default=None, metavar="6 numbers",
                    help="half-widths on x,x',z,z',theta,theta' for --initial box (default 0: the paper's start)")
    mc.add_argument("--target", default=None, metavar="X,Z", help="set-point (default -1,1.5)")
    mc.add_argument("--t-final", default="25", metavar="S", help="horizon [s] (default %(default)s)")
    mc.add_argument("--dt", default="0.01", metavar="S", help="RK4 step [s] (default %(default)s)")
    mc.add_argument("--json", action="store_true", help="print the summary as JSON")
    mc.add_argument("--no-plots", action="store_true", help="skip the two figures")
    mc.add_argument("--certify", action="store_true",
                    help="also certify the mass interval exactly (common quadratic Lyapunov function; "
                         "docs/robustness.md)")
    add_plant_options(mc, study=True)
    if add_params is not None:
        add_params(mc)

    def handler(args: argparse.Namespace) -> int:
        p = params_from_args(args) if params_from_args is not None else Params()
        return cmd_montecarlo(args, p)

    commands["montecarlo"] = handler


if __name__ == "__main__":  # pragma: no cover
    sys.exit("use: pvtol-sym montecarlo")
