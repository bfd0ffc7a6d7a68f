"""The ``pvtol-sym`` command line.

Every sub-command takes the vehicle options (``--mass`` ...); bad input ends with one line on stderr and exit
status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NoReturn

from pvtol_sym.core.errors import EXIT_INPUT, EXIT_SOLVER, InputError, SolverError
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
    print(f"regenerating {out}/ ...")
    regenerate(out, p, jobs=args.jobs)
    from pvtol_sym.verify.record import Claim, summary_table

    # the claims stage ran in a worker process: read its report instead of verifying a second time
    doc = json.loads((out / "claims.json").read_text(encoding="utf-8"))
    print()
    print(summary_table([Claim(**rec) for rec in doc["claims"]], brief=True))
    return 0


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

    files = write_library(params_from_args(args), Path(args.out))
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

    p = params_from_args(args)
    cx = None
    if args.from_claim is not None or args.counterexample is not None:
        if args.from_claim is not None and args.counterexample is not None:
            raise InputError("give either --from-claim or --counterexample, not both")
        cx = _load_counterexample(p, args.from_claim, args.counterexample)
        res = simulate.replay_counterexample(p, cx)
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
    st = summary["settling_time"]
    print(
        f"u in [{summary['u_min']:.6g}, {summary['u_max']:.6g}] N, max |theta| = {summary['theta_max_abs']:.6g} rad, "
        f"settling time (2 % band) = {'not settled' if st is None else f'{st:.4f} s'}"
    )
    print("final state [x, x', z, z', theta, theta', u, u'] = " + ", ".join(f"{v:.6g}" for v in summary["final_state"]))
    if args.plot is not None:
        print(f"wrote {args.plot}")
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
    return 0


def _cmd_check_certificate(args: argparse.Namespace) -> int:
    from pvtol_sym.regions.certificates import verify_file

    res = verify_file(Path(args.file))
    for name, ok, detail in res.checks:
        print(f"{'pass' if ok else 'FAIL'}  {name}" + (f"  ({detail})" if detail else ""))
    if res.verified:
        print(f"{args.file}: verified ({res.kind} certificate, every check exact)")
        return 0
    print(f"{args.file}: NOT verified: failed {'; '.join(res.failed)}")
    return 1


Command = Callable[[argparse.Namespace], int]


def _positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if n <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return n


def _build_parser() -> tuple[argparse.ArgumentParser, dict[str, Command]]:
    ap = _Parser(prog="pvtol-sym", description=__doc__.splitlines()[0] if __doc__ else None)
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)
    commands: dict[str, Command] = {}

    a = sub.add_parser("all", help="regenerate everything under generated/ and print the verification summary")
    a.add_argument("--out", default=str(DEFAULT_OUT), help="output folder (default %(default)s)")
    a.add_argument("--quiet", action="store_true", help="no progress lines")
    a.add_argument("--jobs", type=int, default=None, metavar="N", help="worker processes (default: up to 2)")
    _add_params(a)
    commands["all"] = _cmd_all

    v = sub.add_parser("verify", help="check every numbered equation and claim of the paper")
    v.add_argument("--json", action="store_true", help="machine-readable report")
    v.add_argument("--full", action="store_true", help="print printed/derived forms and details too")
    v.add_argument("--claim", action="append", metavar="ID", help="only this claim (repeatable), e.g. thm3")
    v.add_argument("--quiet", action="store_true", help="no progress lines")
    _add_params(v)
    commands["verify"] = _cmd_verify

    c = sub.add_parser("codegen", help="write the embeddable C controller library (generated/c/)")
    c.add_argument("--out", default=str(DEFAULT_OUT / "c"), help="output folder (default %(default)s)")
    _add_params(c)
    commands["codegen"] = _cmd_codegen

    b = sub.add_parser("bench", help="time the generated C controller against hand-written C, CasADi and numpy")
    b.add_argument("--calls", type=_positive_int, default=50_000, help="C calls per timing (default %(default)s)")
    b.add_argument("--repeats", type=_positive_int, default=201, help="timings per variant (default %(default)s)")
    b.add_argument("--cc", default=None, help="C compiler (default: cc, gcc or clang on PATH)")
    _add_params(b)
    commands["bench"] = _cmd_bench

    sm = sub.add_parser("simulate", help="fly the closed loop: the paper's Section 4 scenario, tracking, replays")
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
    _add_params(sm)
    commands["simulate"] = _cmd_simulate


    r = sub.add_parser("region", help="certified regions of the altitude subsystem vs the exact limit")
    r.add_argument("--json", action="store_true", help="machine-readable report")
    r.add_argument("--u-min", default="0", help="thrust floor u_min [N] (default %(default)s: the singularity)")
    r.add_argument("--objective", choices=["ball", "volume", "direction"], default=None,
                   help="quadratic SDP objective (default: ball and volume)")
    r.add_argument("--direction", default=None, metavar="a,b,c,d", help="error direction for --objective direction")
    r.add_argument("--decay", default="0", help="required decay rate of the quadratic certificates [1/s]")
    r.add_argument("--samples", type=int, default=20000, help="Monte Carlo samples for the volume ratios")
    r.add_argument("--lyapunov-q", default=None, metavar="a,b,c,d",
                   help="diagonal of Q in eq (39) for the paper's construction (default 1,1,1,1)")
    _add_params(r)
    commands["region"] = _cmd_region

    c = sub.add_parser("check-certificate", help="re-check a certificate file exactly (exit 0/1/2)")
    c.add_argument("file", help="a certificates/*.json file")
    commands["check-certificate"] = _cmd_check_certificate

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


def main(argv: Sequence[str] | None = None) -> int:
    ap, commands = _build_parser()
    args = ap.parse_args(argv)
    try:
        return commands[args.command](args)
    except InputError as exc:
        print(f"pvtol-sym: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except SolverError as exc:
        print(f"pvtol-sym: solver error: {exc}", file=sys.stderr)
        return EXIT_SOLVER


if __name__ == "__main__":
    sys.exit(main())
