"""The ``pvtol-sym`` command line.

Every sub-command takes the vehicle options (``--mass`` ...); bad input ends with one line on stderr and exit
status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn

from pvtol_sym.cli import montecarlo
from pvtol_sym.core.errors import EXIT_INPUT, EXIT_NOT_VERIFIED, EXIT_SOLVER, InputError, SolverError
from pvtol_sym.core.params import Params, parse_gains
from pvtol_sym.sim import simulate

__all__ = ["main"]

DEFAULT_OUT = Path("generated")
#: ``pvtol_sym.sim.trajectories.SCENARIOS`` (spelt out so building the parser does not import scipy; tested equal).
SIM_SCENARIOS = ("paper", "circle", "figure8", "transition")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        # One line, like every other bad-input message, instead of argparse's usage block.
        self.exit(2, f"pvtol-sym: error: {message} (see pvtol-sym --help)\n")


def _add_params(ap: argparse.ArgumentParser) -> None:
    d = Params()
    g = ap.add_argument_group("vehicle and gains (defaults: the paper's Section 4 and eq 88)")
    g.add_argument("--mass", type=str, default=str(d.m), help="m [kg] (default %(default)s)")
    g.add_argument("--inertia", type=str, default=str(d.J), help="J [kg m^2] (default %(default)s)")
    g.add_argument("--gravity", type=str, default=str(d.g), help="g [m/s^2] (default %(default)s)")
    g.add_argument("--gains-tra", default=",".join(map(str, d.k_tra)), metavar="a,b,c,d",
                   help="gains on the errors of x, x', x'', x''' (default %(default)s)")
    g.add_argument("--gains-alt", default=",".join(map(str, d.k_alt)), metavar="a,b,c,d",
                   help="gains on the errors of z, z', z'', z''' (default %(default)s)")


def params_from_args(args: argparse.Namespace) -> Params:
    """Build validated :class:`Params` from the vehicle options (raises :class:`InputError`)."""
    return Params(
        m=args.mass,  # validated (and converted) by Params
        J=args.inertia,
        g=args.gravity,
        k_tra=parse_gains(args.gains_tra, "gains-tra"),  # type: ignore[arg-type]
        k_alt=parse_gains(args.gains_alt, "gains-alt"),  # type: ignore[arg-type]
    )


def _cmd_all(args: argparse.Namespace) -> int:
    from pvtol_sym.core.progress import set_quiet
    from pvtol_sym.outputs.generate import regenerate

    set_quiet(args.quiet)
    p = params_from_args(args)
    out = Path(args.out)
    if args.check:
        return _check_tree(p, out)
    print(f"regenerating {out}/ ...")
    regenerate(out, p, jobs=args.jobs)
    from pvtol_sym.verify.record import Claim, summary_table

    # the claims stage ran in a worker process: read its report instead of verifying a second time
    doc = json.loads((out / "claims.json").read_text(encoding="utf-8"))
    print()
    print(summary_table([Claim(**rec) for rec in doc["claims"]], brief=True))
    return 0


def _check_tree(p: Params, out: Path) -> int:
    """``all --check``: regenerate into a temporary folder and compare with ``out`` (exit 1 when stale)."""
    import tempfile

    from pvtol_sym.outputs.generate import regenerate
    from pvtol_sym.outputs.tree_diff import compare_trees, read_tree

    if not out.is_dir():
        raise InputError(f"--out {out}: no such folder to check")
    with tempfile.TemporaryDirectory(prefix="pvtol-check-") as tmp:
        fresh = Path(tmp) / "fresh"
        regenerate(fresh, p, log=lambda line: print(line, file=sys.stderr))
        diff = compare_trees(read_tree(fresh), read_tree(out))
    print(diff.report(committed_name=str(out)))
    return 0 if diff.identical else 1


def _cmd_verify(args: argparse.Namespace) -> int:
    from pvtol_sym.core.progress import set_quiet
    from pvtol_sym.verify.claims import check_claim_ids, report_json, summary_table, verify_all

    set_quiet(args.quiet)
    p = params_from_args(args)
    if args.claim:
        check_claim_ids(args.claim)  # before anything is computed: exit 2 at once
    claims = verify_all(p, ids=args.claim or None, progress=True)
    if args.json:
        print(json.dumps(report_json(claims, p), indent=2, sort_keys=True, allow_nan=False))
    else:
        print(summary_table(claims, brief=not args.full))
    return 0


def _cmd_codegen(args: argparse.Namespace) -> int:
    from pvtol_sym.codegen.library import write_library

    p = params_from_args(args)
    if args.gains_from is not None:
        from pvtol_sym.cli.envelope import read_gains_file

        k_tra, k_alt = read_gains_file(args.gains_from)
        p = Params(m=p.m, J=p.J, g=p.g, k_tra=k_tra, k_alt=k_alt)  # type: ignore[arg-type]
    files = write_library(p, Path(args.out))
    for f in files:
        print(f)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from pvtol_sym.codegen.bench import main as bench_main

    return bench_main(params_from_args(args), calls=args.calls, repeats=args.repeats, cc=args.cc)


def _floats(text: str, n: int, name: str) -> list[float]:
    import math

    parts = [t.strip() for t in text.split(",")]
    try:
        vals = [float(t) for t in parts]
    except ValueError:
        raise InputError(f"{name}: expected {n} comma-separated numbers, got {text!r}") from None
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise InputError(f"{name}: expected {n} finite comma-separated numbers, got {text!r}")
    return vals


def _cmd_simulate(args: argparse.Namespace) -> int:
    from pvtol_sym.sim import trajectories as tr
    from pvtol_sym.sim.replay import replay_counterexample

    if montecarlo.plant_requested(args):  # issue 12: plant model, limits, sampled control, study-run replays
        return montecarlo.simulate_plant(args, params_from_args(args))
    p = params_from_args(args)
    cx = None
    if args.from_claim is not None or args.counterexample is not None:
        if args.from_claim is not None and args.counterexample is not None:
            raise InputError("give either --from-claim or --counterexample, not both")
        cx = _load_counterexample(p, args.from_claim, args.counterexample)
        res = replay_counterexample(p, cx).run
        title = f"counterexample {cx.get('id', '')}".strip()
    else:
        sc = tr.scenario(args.scenario, p)
        ref: tr.Trajectory = sc.reference
        if args.target is not None:
            if args.scenario != "paper":
                raise InputError("--target only applies to --scenario paper (a set-point)")
            x_d, z_d = _floats(args.target, 2, "--target")
            ref = tr.SetPoint(x_d, z_d)
        s0 = sc.s0 if args.initial_state is None else _floats(args.initial_state, 8, "--initial-state")
        t_final = sc.t_final if args.t_final is None else args.t_final
        res = simulate.simulate(p, s0, ref, t_final, dt=args.dt, feedforward=not args.no_feedforward, u_eps=args.u_eps)
        title = f"{sc.name}: {ref.describe()}"
    summary = simulate.summarize(res)
    if args.plot is not None:
        from pvtol_sym.outputs import figures

        if cx is not None:
            figures.plot_counterexample(p, cx, res, Path(args.plot))
        else:
            figures.plot_overview(p, res, Path(args.plot), title=f"{title}; {res.summary()}")
    if args.json:
        print(json.dumps(summary, indent=2, sort_keys=True, allow_nan=False))
        return 0
    print(title)
    print(res.summary())
    st, word = summary["settling_time"], summary["settling"]
    if word == "already settled":
        settle = (f"already settled (position error at most {summary['max_position_error']:.2g} m throughout, "
                  f"below the noise floor {summary['settling_noise_floor']:.2g} m)")
    elif word == "settled":
        settle = f"settling time (2 % of the peak error {summary['max_position_error']:.3g} m) = {st:.4f} s"
    else:
        settle = "settling time: not settled within the run"
    print(f"thrust u over the run in [{summary['u_min']:.6g}, {summary['u_max']:.6g}] N, "
          f"max |theta| = {summary['theta_max_abs']:.6g} rad, {settle}")
    print("final state [x, x', z, z', theta, theta', u, u'] = " + ", ".join(f"{v:.6g}" for v in summary["final_state"]))
    if args.plot is not None:
        print(f"wrote {args.plot}")
    if res.status.startswith("solver failed"):
        print(f"pvtol-sym: solver error: the integrator stopped at t = {res.t[-1]:.6g} s: {res.status} "
              "(the vehicle's numbers may overflow double precision)", file=sys.stderr)
        return EXIT_SOLVER
    return 0


def _load_counterexample(p: Params, claim_id: str | None, path: str | None) -> dict[str, object]:
    if path is not None:
        try:
            data = json.loads(Path(path).read_text(encoding="utf-8"))
        except OSError as exc:
            raise InputError(f"cannot read counterexample file {path}: {exc.strerror}") from None
        except json.JSONDecodeError as exc:
            raise InputError(f"counterexample file {path} is not JSON: {exc.msg} at line {exc.lineno}") from None
        if not isinstance(data, dict):
            raise InputError(f"counterexample file {path} must hold a JSON object")
        return data
    from pvtol_sym.verify.claims import verify_all

    claims = verify_all(p)
    ids = [c.id for c in claims]
    for c in claims:
        if c.id == claim_id:
            if not c.counterexample:
                with_cx = [c2.id for c2 in claims if c2.counterexample]
                raise InputError(
                    f"claim {claim_id} has no counterexample; claims with one: {', '.join(with_cx) or 'none'}"
                )
            return {"id": claim_id, **c.counterexample}
    raise InputError(f"unknown claim {claim_id!r}; known: {', '.join(ids)}")


def _float_arg(text: str, name: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise InputError(f"{name} must be a number, got {text!r}") from None


def _cmd_region(args: argparse.Namespace) -> int:
    from pvtol_sym.regions.analysis import analyse
    from pvtol_sym.verify.paper_regions import attach_verdicts

    p = params_from_args(args)
    if args.out is not None:  # refuse a folder holding the user's files before any work
        from pvtol_sym.outputs.stages import check_region_folder

        check_region_folder(Path(args.out))
    direction = None
    if args.direction is not None:
        direction = parse_gains(args.direction, "direction")
        if len(direction) != 4:
            raise InputError(f"direction needs 4 numbers (a,b,c,d), got {len(direction)}")
    q = None
    if args.lyapunov_q is not None:
        qd = parse_gains(args.lyapunov_q, "lyapunov-q")
        if len(qd) != 4 or min(qd) <= 0:
            raise InputError(f"lyapunov-q needs 4 positive numbers (the diagonal of Q), got {args.lyapunov_q!r}")
        q = [[qd[i] if i == j else 0.0 for j in range(4)] for i in range(4)]
    rep = attach_verdicts(analyse(
        p,
        lyapunov_q=q,
        u_min=_float_arg(args.u_min, "u-min"),
        objective=args.objective,
        direction=direction,
        decay=_float_arg(args.decay, "decay"),
        volume_samples=args.samples,
    ))
    if args.json:
        print(json.dumps(rep.as_json(), indent=2, sort_keys=True, allow_nan=False))
    else:
        print("\n".join(rep.summary_lines()))
    if args.out is not None:
        from pvtol_sym.outputs.stages import write_region_certificates

        files = write_region_certificates(rep, Path(args.out))
        # With --json the report is stdout; the file list must not corrupt it.
        print(f"wrote {len(files)} files to {args.out}/ (check them: pvtol-sym check-certificate "
              f"{args.out}/*.json)", file=sys.stderr if args.json else sys.stdout)
    return 0


def _cmd_check_certificate(args: argparse.Namespace) -> int:
    from pvtol_sym.regions.certificates import NotACertificateError, verify_file

    worst = 0
    many = len(args.file) > 1
    checked = 0
    for name in args.file:
        try:
            res = verify_file(Path(name))
        except NotACertificateError as exc:
            if many:  # a folder's summary.json next to its certificates (certificates/*.json)
                print(f"{name}: skipped (the region summary, not a certificate)")
                continue
            raise InputError(str(exc)) from None
        except InputError as exc:
            if not many:
                raise
            print(f"pvtol-sym: error: {exc}", file=sys.stderr)
            worst = max(worst, EXIT_INPUT)
            continue
        checked += 1
        for check, ok, detail in res.checks:
            print(f"{'pass' if ok else 'FAIL'}  {check}" + (f"  ({detail})" if detail else ""))
        if res.verified:
            print(f"{name}: verified ({res.kind} certificate, every check exact)")
        else:
            print(f"{name}: NOT verified: failed {'; '.join(res.failed)}")
            worst = max(worst, EXIT_NOT_VERIFIED)
    if many:
        print(f"{checked} of {len(args.file)} files checked; exit status {worst} "
              "(0 all verified, 1 some not verified, 2 some unreadable)")
    return worst


Command = Callable[[argparse.Namespace], int]


def _count(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}") from None
    if n < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}")
    return n


def _positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if n <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return n


def _package_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("pvtol-sym")  # the one version, pyproject.toml's (pvtol_sym.__version__ reads the same)
    except PackageNotFoundError:
        return "0+unknown"


def _build_parser() -> tuple[argparse.ArgumentParser, dict[str, Command]]:
    ap = _Parser(prog="pvtol-sym", description=__doc__.splitlines()[0] if __doc__ else None)
    ap.add_argument("--version", action="version", version=f"%(prog)s {_package_version()}")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)
    commands: dict[str, Command] = {}

    a = sub.add_parser(
        "all", help="regenerate everything under generated/ and print the verification summary",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Regenerate every committed output (equations, claims report, figures, C library, certificates)\n"
                    "into a fresh folder and swap it in for --out in one step: an error leaves the old tree intact.\n"
                    "Defaults: --out generated, the paper's Section 4 vehicle and gains (88).",
        epilog="example:\n  pvtol-sym all --out /tmp/pvtol-out --mass 1.2 --inertia 0.05")
    a.add_argument("--out", default=str(DEFAULT_OUT), help="output folder (default %(default)s)")
    a.add_argument("--check", action="store_true",
                   help="regenerate into a temporary folder and compare with --out: a diff per stale file, exit 1")
    a.add_argument("--quiet", action="store_true", help="no progress lines")
    a.add_argument("--jobs", type=int, default=None, metavar="N", help="worker processes (default: up to 2)")
    _add_params(a)
    commands["all"] = _cmd_all

    v = sub.add_parser(
        "verify", help="check every numbered equation and claim of the paper",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Compare each printed equation of the paper with the derivation and compute a verdict on\n"
                    "each corollary, theorem and Section 4 observation (confirmed, corrected, conditional,\n"
                    "refuted, unverified). Exit status 0 whatever the verdicts. Defaults: a brief table of all\n"
                    "claims for the paper's vehicle and gains (88).",
        epilog="examples:\n  pvtol-sym verify\n  pvtol-sym verify --claim thm3 --full\n"
               "  pvtol-sym verify --json > claims.json")
    v.add_argument("--json", action="store_true", help="machine-readable report")
    v.add_argument("--full", action="store_true", help="print printed/derived forms and details too")
    v.add_argument("--claim", action="append", metavar="ID", help="only this claim (repeatable), e.g. thm3")
    v.add_argument("--quiet", action="store_true", help="no progress lines")
    _add_params(v)
    commands["verify"] = _cmd_verify

    c = sub.add_parser(
        "codegen", help="write the embeddable C controller library (generated/c/)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Write the C99 controller library (pvtol_controller.c/.h, the CasADi kernels, and\n"
                    "PVTOL_PARAMS_DEFAULT for the given vehicle) into --out, replaced atomically; see\n"
                    "docs/c-api.md. Defaults: --out generated/c, the paper's vehicle and gains (88).",
        epilog="example:\n  pvtol-sym codegen --out my_vehicle_c --mass 1.2 --inertia 0.05")
    c.add_argument("--out", default=str(DEFAULT_OUT / "c"), help="output folder (default %(default)s)")
    c.add_argument("--gains-from", default=None, metavar="FILE",
                   help="take both gain sets from a gains file (pvtol-sym design --out DIR writes DIR/gains.json)")
    _add_params(c)
    commands["codegen"] = _cmd_codegen

    b = sub.add_parser(
        "bench", help="time the generated C controller against hand-written C, CasADi and numpy",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Compile the generated controller (double and float builds) and a hand-written one, time\n"
                    "them on the same inputs in alternating windows, and time CasADi and numpy from Python\n"
                    "(docs/performance.md). Defaults: --calls 50000, --repeats 201, the first of cc, gcc, clang.",
        epilog="example:\n  pvtol-sym bench --calls 20000 --repeats 51 --cc clang")
    b.add_argument("--calls", type=_positive_int, default=50_000, help="C calls per timing (default %(default)s)")
    b.add_argument("--repeats", type=_positive_int, default=201, help="timings per variant (default %(default)s)")
    b.add_argument("--cc", default=None, help="C compiler (default: cc, gcc or clang on PATH)")
    _add_params(b)
    commands["bench"] = _cmd_bench

    sm = sub.add_parser(
        "simulate", help="fly the closed loop: the paper's Section 4 scenario, tracking, replays",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Integrate the nonlinear closed loop (DOP853, rtol = atol = 1e-10) under the corrected law\n"
                    "and summarise the run; it stops if the thrust reaches the singularity u = 0. Defaults: the\n"
                    "paper's Section 4 run (hover at the origin, set-point (-1, 1.5) m, 25 s, output every 0.01 s).",
        epilog="examples:\n  pvtol-sym simulate --plot run.png\n  pvtol-sym simulate --scenario circle --json\n"
               "  pvtol-sym simulate --from-claim thm3")
    sm.add_argument("--scenario", choices=SIM_SCENARIOS, default="paper",
                    help="paper (Section 4 step, default), circle, figure8 or transition")
    sm.add_argument("--t-final", type=_positive_float, default=None, metavar="S",
                    help="horizon [s] (default: 25 for paper, 60 for circle/figure8, 40 for transition)")
    sm.add_argument("--dt", type=_positive_float, default=0.01, metavar="S", help="output spacing [s] (default 0.01)")
    sm.add_argument("--target", default=None, metavar="X,Z", help="set-point for --scenario paper (default -1,1.5)")
    sm.add_argument("--initial-state", default=None, metavar="x,x',z,z',th,th',u,u'",
                    help="initial state (default: the scenario's, hovering at the origin with u = m g)")
    sm.add_argument("--no-feedforward", action="store_true", help="omit the reference's fourth derivatives (as (87))")
    sm.add_argument("--u-eps", type=_positive_float, default=None, metavar="N",
                    help="thrust magnitude treated as the singularity (default 1e-6 m g)")
    sm.add_argument("--from-claim", default=None, metavar="ID", help="replay the counterexample of a refuted claim")
    sm.add_argument("--counterexample", default=None, metavar="FILE",
                    help="replay a counterexample JSON {initial_state, reference, t_fail}")
    sm.add_argument("--plot", default=None, metavar="PNG", help="also write a plot (overview, or thrust for replays)")
    sm.add_argument("--json", action="store_true", help="print the run summary as JSON")
    # issue 12: a plant apart from the controller (mass, inertia, limits, ZOH rate, noise, wind); study replays
    montecarlo.add_plant_options(sm)
    sm.add_argument("--from-run", nargs=2, default=None, metavar=("FILE", "ROW"),
                    help="replay one montecarlo run: a chunk file and its row, or the study folder and the run number")
    _add_params(sm)
    commands["simulate"] = _cmd_simulate


    r = sub.add_parser(
        "region", help="certified regions of the altitude subsystem vs the exact limit",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Compute the exact limit (the largest ball of altitude errors that keeps u > u_min), quadratic\n"
                    "SDP and SOS Lyapunov level sets, each checked in exact arithmetic, and the verdicts on the\n"
                    "paper's regions (76), (82) (docs/regions.md). Defaults: u_min 0, the ball and volume\n"
                    "objectives, no decay, 20000 volume samples, the paper's vehicle and gains (88).",
        epilog="examples:\n  pvtol-sym region\n"
               "  pvtol-sym region --u-min 2 --objective direction --direction 0,0,1,0 --json")
    r.add_argument("--json", action="store_true", help="machine-readable report")
    r.add_argument("--u-min", default="0", help="thrust floor u_min [N] (default %(default)s: the singularity)")
    r.add_argument("--objective", choices=["ball", "volume", "direction"], default=None,
                   help="quadratic SDP objective (default: ball and volume)")
    r.add_argument("--direction", default=None, metavar="a,b,c,d", help="error direction for --objective direction")
    r.add_argument("--decay", default="0", help="required decay rate of the quadratic certificates [1/s]")
    r.add_argument("--samples", type=_count, default=20000,
                   help="Monte Carlo samples for the volume ratios (0 skips them; at most 5000000)")
    r.add_argument("--out", default=None, metavar="DIR",
                   help="also write the verified certificates and summary.json there (for check-certificate)")
    r.add_argument("--lyapunov-q", default=None, metavar="a,b,c,d",
                   help="diagonal of Q in eq (39) for the paper's construction (default 1,1,1,1)")
    _add_params(r)
    commands["region"] = _cmd_region

    c = sub.add_parser(
        "check-certificate", help="re-check certificate files exactly (exit 0/1/2)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Re-check certificate files from scratch in exact rational arithmetic, trusting nothing\n"
                    "computed by a solver. Exit 0 verified, 1 a check failed (named), 2 unreadable or inconsistent;\n"
                    "with several files, the worst of them. A summary.json among them is skipped.\n"
                    "Defaults: none; each file names its own vehicle, so no vehicle options are taken.",
        epilog="example:\n  pvtol-sym check-certificate generated/certificates/*.json")
    c.add_argument("file", nargs="+", help="certificates/*.json files (a summary.json among them is skipped); "
                   "exit status: the worst of them")
    commands["check-certificate"] = _cmd_check_certificate
    montecarlo.register(sub, commands, (_add_params, params_from_args))

    from pvtol_sym.cli import envelope as envelope_cli  # issue 11: envelope and design

    envelope_cli.register(sub, commands, _add_params, params_from_args)
    return ap, commands


def _positive_float(text: str) -> float:
    import math

    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive finite number, got {text!r}")
    return v


#: Exit statuses of an interrupted run (the shell's 128 + signal number).
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143
EXIT_BROKEN_PIPE = 141


class _Terminated(BaseException):
    """Raised by the SIGTERM handler, so that every ``finally``/``except`` cleanup (the atomic writers') runs."""


def _on_sigterm(signum: int, frame: object) -> NoReturn:
    raise _Terminated


def _is_number_list(text: str) -> bool:
    """``-1``, ``-1,1.5``, ``-inf``: a value a user means as numbers, not as an option."""
    if not text.startswith("-") or text.startswith("--") or len(text) < 2:
        return False
    try:
        [float(t) for t in text.split(",")]
    except ValueError:
        return False
    return True


def _attach_negative_values(ap: argparse.ArgumentParser, argv: list[str]) -> list[str]:
    """Glue a negative number (list) to the option before it: ``--target -1,1.5`` -> ``--target=-1,1.5``.

    argparse reads any token that starts with ``-`` as an option, so ``--target -1,1.5`` (the paper's own
    set-point) would fail with "expected one argument". Only options that take one value are joined, and only
    when the next token parses as numbers, so flags and real options are untouched.
    """
    takes_value: set[str] = set()

    def collect(p: argparse.ArgumentParser) -> None:
        for act in p._actions:
            if isinstance(act, argparse._SubParsersAction):
                for subp in act.choices.values():
                    collect(subp)
            elif act.option_strings and act.nargs is None:
                takes_value.update(act.option_strings)

    collect(ap)
    out: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        if tok == "--":  # everything after is positional
            out.extend(argv[i:])
            break
        if tok in takes_value and i + 1 < len(argv) and _is_number_list(argv[i + 1]):
            out.append(f"{tok}={argv[i + 1]}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Run one ``pvtol-sym`` command; returns the exit status.

    0 success, 1 a certificate not verified, 2 bad input (one line saying what to change), 3 a solver failure
    on valid input, 130 Ctrl-C, 141 a closed output pipe, 143 SIGTERM (temporary files removed in every case).
    """
    ap, commands = _build_parser()
    raw = list(sys.argv[1:] if argv is None else argv)
    args = ap.parse_args(_attach_negative_values(ap, raw))
    previous = None
    try:
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread (e.g. main() called from a worker thread): leave SIGTERM alone
        previous = None
    try:
        return commands[args.command](args)
    except InputError as exc:
        print(f"pvtol-sym: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except SolverError as exc:
        print(f"pvtol-sym: solver error: {exc}", file=sys.stderr)
        return EXIT_SOLVER
    except KeyboardInterrupt:
        print("pvtol-sym: interrupted (Ctrl-C); no partial output was kept", file=sys.stderr)
        return EXIT_INTERRUPTED
    except _Terminated:
        print("pvtol-sym: terminated (SIGTERM); no partial output was kept", file=sys.stderr)
        return EXIT_TERMINATED
    except BrokenPipeError:
        # The reader went away (``| head -1``): say nothing, and keep Python from complaining at exit
        # when it flushes the dead stdout.
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return EXIT_BROKEN_PIPE
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
