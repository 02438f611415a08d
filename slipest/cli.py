"""The `slipest` command line: the front door to slipest.models and slipest.codegen."""

from __future__ import annotations

import argparse
import difflib
import os
import sys
from pathlib import Path


class CliError(Exception):
    """A user error: printed as one line, exit code 2."""


class Parser(argparse.ArgumentParser):
    """argparse with errors on one line: the command, what is wrong, the closest option to an unknown
    one, and where the help is (argparse prints the usage block and, for an unknown option of a
    subcommand, the top-level usage)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def unknown_option_error(parser: argparse.ArgumentParser, args, extras: list[str]) -> str:
    """The one line for arguments no (sub)command takes: the first unknown option, with the closest
    option of the subcommand it was given to."""
    sub = _subparsers(parser).get(getattr(args, "command", None), parser)
    options = [o for a in sub._actions for o in a.option_strings]
    word = next((x for x in extras if x.startswith("-")), extras[0])
    name = word.split("=", 1)[0]
    if not name.startswith("-"):
        return f"{sub.prog}: error: unexpected argument {word!r} (see {sub.prog} --help)"
    close = difflib.get_close_matches(name, options, n=1, cutoff=0.7)
    hint = f"; did you mean {close[0]}?" if close else f"; its options: {', '.join(o for o in options if o.startswith('--'))}"
    return f"{sub.prog}: error: unknown option {name}{hint}"


def _subparsers(parser) -> dict:
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction):
            return dict(a.choices)
    return {}


def scenario_lines() -> list[str]:
    """One line per scenario `slipest compare` runs: name, model, noise models, description."""
    from slipest.models import scenarios
    from slipest.models.simulator import catalogue

    lines = []
    for n in scenarios.ALL_SCENARIOS:
        if n in catalogue.SPECS:
            model, desc = catalogue.SPECS[n].kind, catalogue.SPECS[n].description
        else:
            sc = scenarios.make_scenario(n, duration=0.5)
            model, desc = sc.model.name, sc.description
        noise = ",".join(scenarios.valid_noise_models(n))
        lines.append(f"{n:<24s} {model:<13s} noise {noise:<28s} {desc}")
    return lines


def cmd_estimate(args, argv) -> int:
    from slipest import estimate, report

    estimate.estimate(args.log, args.vehicle, estimators=args.estimators, backend=args.backend, out=args.out,
                      argv=argv, progress=report.Progress(), smooth=args.smooth, smooth_lag=args.smooth_lag)
    return 0


def cmd_compare(args, argv) -> int:
    from slipest import compare, report
    from slipest.models import estimators, scenarios

    if args.list_scenarios:
        print("\n".join(scenario_lines()))
        return 0
    names = compare.parse_list(args.scenario, scenarios.ALL_SCENARIOS, "scenario")
    ests = compare.parse_list(args.estimators, estimators.NAMES, "estimator")
    if args.duration is not None and not args.duration > 0:
        raise CliError(f"--duration must be > 0, got {args.duration}")
    report.check_out_dir(Path(args.out))
    if args.seeds is not None:
        from slipest import montecarlo

        seeds = montecarlo.parse_seeds(args.seeds)
        for n in names:      # a bad name/noise combination fails before any task starts
            scenarios.make_scenario(n, noise=args.noise, seed=seeds[0], duration=min(args.duration or 1.0, 1.0))
        print(f"slipest compare: {len(names)} scenario(s) x {len(ests)} estimator(s), noise {args.noise}, "
              f"{len(seeds)} seeds on {args.scheduler}", file=sys.stderr)
        per_seed = montecarlo.run_seeds(names, ests, args.noise, seeds, args.duration, args.scheduler)
        text = montecarlo.report_text(argv, per_seed, args.noise, args.duration)
        report.write_outputs(Path(args.out), {"report.md": lambda p: p.write_text(text),
                                              "seeds.csv": lambda p: p.write_text(montecarlo.seeds_csv(per_seed))})
        print(text)
        print(f"\nreport: {Path(args.out) / 'report.md'}")
        return 0
    if args.scheduler != "local":
        raise CliError("--scheduler: only with --seeds (a Monte Carlo sweep)")
    progress = report.Progress(plan=[e for _ in names for e in ests])  # compare's job order
    print(f"slipest compare: {len(names)} scenario(s) x {len(ests)} estimator(s), noise {args.noise}, "
          f"seed {args.seed}", file=sys.stderr)
    results = compare.run_compare(names, ests, args.noise, args.seed, progress=progress, duration=args.duration)
    text, tables = compare.build_report(results, argv)
    report.write_outputs(Path(args.out), compare.report_files(results, text))
    print(tables)
    print(f"\nreport: {Path(args.out) / 'report.md'}")
    return 0


def cmd_simulate(args, argv) -> int:
    from slipest import simulate

    if args.duration is not None and not args.duration > 0:
        raise CliError(f"--duration must be > 0, got {args.duration}")
    log = simulate.simulate(args.scenario, args.out, fmt=args.format, seed=args.seed, duration=args.duration, argv=argv,
                            wheels=args.wheels, noise=args.noise)
    print(f"slipest simulate: {args.scenario} (seed {args.seed}) written to {args.out}: {log.name}, vehicle.toml, "
          f"truth.csv, report.md")
    print(f"estimate from it: slipest estimate {log} --vehicle {Path(args.out) / 'vehicle.toml'}")
    return 0


def cmd_runtime_path(args, argv) -> int:
    from slipest.codegen import runtime

    folder = runtime.GENERATED_DIR if args.generated else runtime.RUNTIME_DIR
    if not (folder / ("slip_model_types.h" if args.generated else "CMakeLists.txt")).is_file():
        raise CliError(f"{folder}: not found (this slipest was installed without its C runtime)")
    print(folder)
    return 0


def cmd_tune(args, argv) -> int:
    from slipest import tune

    tune.tune(args.log, args.vehicle, estimator=args.estimator, out=args.out, fit_gnss=args.fit_gnss,
              gnss_markov=args.gnss_markov, validate=args.validate or (), leave_one_out=args.leave_one_out,
              scheduler=args.scheduler, force=args.force, max_iter=args.max_iter, argv=argv,
              horizon=args.horizon)
    return 0


def cmd_codegen(args, argv) -> int:
    from slipest.codegen import command

    return command.run(model=args.model, precision=args.precision, out=args.out, check=args.check,
                       estimators=args.estimators, mhe_window=args.mhe_window, smo_profile=args.smo_profile)


def build_parser() -> argparse.ArgumentParser:
    from importlib.metadata import PackageNotFoundError, version

    from slipest.models.estimators import NAMES
    from slipest.models.scenarios import ALL_SCENARIOS

    names = ",".join(NAMES)
    try:
        ver = version("slipest")
    except PackageNotFoundError:
        ver = "unknown (not installed)"
    p = Parser(prog="slipest", description="Wheel-slip estimation for ground vehicles.")
    p.add_argument("--version", action="version", version=f"slipest {ver}")
    sub = p.add_subparsers(dest="command", required=True)
    e = sub.add_parser("estimate", help="estimate wheel slip from a recorded log (CSV or ROS 1/2 bag)")
    e.add_argument("log", help="CSV file, ROS 1 .bag, or ROS 2 bag (folder with metadata.yaml, .mcap, .db3)")
    e.add_argument("--vehicle", required=True, help="vehicle file (TOML): model, geometry, noise, signal mapping")
    e.add_argument("--estimators", default=None, help=f"comma list of {names} (default: every available)")
    e.add_argument("--backend", default="python", help="python (default) or c (the generated C in-process, built with cmake on first use)")
    e.add_argument("--out", default="out/estimate", help="output folder (default out/estimate)")
    e.add_argument("--smooth", action="store_true", help="beside each causal EKF, UKF and MHE estimate an offline one "
                                                         "(RTS smoother; the MHE at a fixed lag)")
    e.add_argument("--smooth-lag", type=int, default=None, metavar="N",
                   help="the MHE's fixed lag in samples (default half its window)")
    e.set_defaults(func=cmd_estimate)
    c = sub.add_parser("compare", help="run EKF/UKF/SMO/MHE on the papers' scenarios and write a report")
    c.add_argument("--scenario", default="all", help="scenario name, comma list, or all (default): "
                                                     f"{', '.join(ALL_SCENARIOS)} (--list-scenarios describes them)")
    c.add_argument("--list-scenarios", action="store_true", help="print each scenario's model, noise models and "
                                                                 "description, and exit")
    c.add_argument("--estimators", default="all", help=f"comma list of {names}, or all (default)")
    c.add_argument("--noise", default="gaussian", help="noise model: gaussian (default), gnss (paper 001), "
                                                       "uniform5 (paper 000), none")
    c.add_argument("--seed", type=int, default=0, help="random seed of the scenarios' noise (default 0)")
    c.add_argument("--duration", type=float, default=None, help="cut each scenario to this many seconds")
    c.add_argument("--out", default="out/compare", help="report folder (default out/compare)")
    c.add_argument("--seeds", default=None, metavar="A:B", help="Monte Carlo: every seed in A..B-1, mean and spread "
                                                                "of every table entry (replaces --seed)")
    c.add_argument("--scheduler", default="local", help="with --seeds: local (Dask's in-process scheduler, default), "
                                                        "serial, or a Dask scheduler's address tcp://host:port")
    c.set_defaults(func=cmd_compare)
    from slipest.models.simulator import SIM_SCENARIOS

    m = sub.add_parser("simulate", help="simulate a vehicle (its own dynamics, not the estimators' model) and write "
                                        "a log, its vehicle file and the truth")
    m.add_argument("scenario", help=f"simulator scenario: {', '.join(SIM_SCENARIOS)}")
    m.add_argument("--out", required=True, help="output folder (log, vehicle.toml, truth.csv, report.md)")
    m.add_argument("--format", default="csv", help="csv (default), ros1 (a .bag) or ros2 (a bag folder)")
    m.add_argument("--seed", type=int, default=0, help="random seed of the sensors' errors (default 0)")
    m.add_argument("--duration", type=float, default=None, help="seconds (default: the scenario's)")
    m.add_argument("--wheels", default="encoder", help="the vehicle file's wheel signals (skid-steer): encoder "
                                                       "(default, the encoders' speeds) or command (the commanded "
                                                       "speeds, kind = \"command\" with the drives' lag_s)")
    m.add_argument("--noise", default="gaussian", help="gaussian (default: white sensor errors), gnss_markov (the GNSS "
                                                       "errors also correlated in time), none")
    m.set_defaults(func=cmd_simulate)
    t = sub.add_parser("tune", help="fit the noise settings to your logs (innovation likelihood, no truth) and "
                                    "write a tuned vehicle file")
    t.add_argument("log", nargs="+", help="logs fitted together (CSV or bags, as estimate reads them)")
    t.add_argument("--vehicle", required=True, help="vehicle file (TOML); its [noise] is the start and the held values")
    t.add_argument("--estimator", default="ekf", help="ekf (default) or ukf: the filter whose likelihood is maximised; "
                                                      "smo: the SMO's gains and cut-off by the pose prediction error")
    t.add_argument("--horizon", type=float, default=None, metavar="S",
                   help="smo: the prediction horizon of its criterion in s (default: the vehicle file's [smo] "
                        "tune_horizon, else 1 s)")
    t.add_argument("--out", default="out/tune", help="output folder (default out/tune): report.md, vehicle.toml, "
                                                     "innovations.png")
    t.add_argument("--fit-gnss", action="store_true", help="fit the GNSS white noise too (default: held at the "
                                                           "vehicle file's physical value)")
    t.add_argument("--gnss-markov", action="store_true", help="add a Gauss-Markov GNSS error state to the model "
                                                              "and fit its std and time constant")
    t.add_argument("--validate", nargs="+", metavar="LOG", help="held-out logs scored with the tuned settings")
    t.add_argument("--leave-one-out", action="store_true", help="also fit to all logs but one, scoring the one left out")
    t.add_argument("--scheduler", default="local", help="local (default: Dask's in-process scheduler), serial, or "
                                                        "the address of a Dask scheduler (tcp://host:port)")
    t.add_argument("--force", action="store_true", help="write the tuned vehicle file even when the fit is degenerate")
    t.add_argument("--max-iter", type=int, default=None, help="iterations at most (default: 60 of IPOPT; smo: "
                                                               "slipest.tune.SMO_MAX_ITER of Nelder-Mead)")
    t.set_defaults(func=cmd_tune)
    g = sub.add_parser("codegen", help="generate the estimators' C for a model into generated/ (or --check it)")
    g.add_argument("--model", required=True,
                   help="built-in model name, all, a comma list, or module.path:attr naming your own ModelSpec "
                        "instance or class (e.g. mypkg.vehicles:tractor)")
    g.add_argument("--precision", default="both", choices=("double", "float", "both"),
                   help="build(s) to generate (default both)")
    g.add_argument("--out", default="generated", help="output folder (default generated)")
    g.add_argument("--estimators", default="default",
                   help="estimators to generate: default (all: ekf, ukf, smo, mhe), all, or a comma list")
    g.add_argument("--mhe-window", default=None, metavar="N",
                   help="default window length N of the MHE in the descriptor (mhe_defaults->N, SLIP_<MODEL>_MHE_N), an "
                        "integer >= 2 (default: the Python MHE runner's, 20); needs the MHE among --estimators")
    g.add_argument("--smo-profile", default=None, choices=("full", "lean"),
                   help="the generated SMO's profile (default full; lean: first-order filters, the Lyapunov "
                        "conditions checked once per check_period by smo_check)")
    g.add_argument("--check", action="store_true",
                   help="compare a fresh generation with --out; exit 1 with a diff if they differ")
    g.set_defaults(func=cmd_codegen)
    r = sub.add_parser("runtime-path", help="print the folder of the C runtime's sources and CMake package "
                                            "(cmake -S \"$(slipest runtime-path)\" -B build)")
    r.add_argument("--generated", action="store_true", help="the generated C folder beside it instead")
    r.set_defaults(func=cmd_runtime_path)
    return p


def os_error_line(e: OSError) -> str:
    """An operating-system error as one line naming the path and what is wrong with it, without the
    "[Errno 17]" of Python's text (a raw message of a library's OSError is kept)."""
    import errno

    from slipest.report import one_line

    if not e.filename:
        return one_line(e.strerror or e)
    path, what = os.fsdecode(e.filename), e.strerror or one_line(e)
    if e.errno == errno.EEXIST and os.path.lexists(path) and not os.path.isdir(path):
        what = "a file is in the way: a folder is needed there (choose another --out or remove the file)"
    elif e.errno == errno.ENOTDIR:
        what = "a part of this path is a file, not a folder (choose another --out)"
    elif e.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        what = f"{e.strerror.lower()}: choose another --out, or a folder you may write to"
    other = f" (and {os.fsdecode(e.filename2)})" if e.filename2 else ""
    return f"{path}{other}: {what}"


#: The last words of an unexpected error: where to send it.
BUG_HINT = ("this is a bug in slipest: please report it with the command line and its input files "
            "(rerun with SLIPEST_TRACEBACK=1 for the traceback)")


def main(argv: list[str] | None = None) -> int:
    """Exit 0 on success, 2 on bad input (one line on stderr), 1 on a bug (one line and where to
    report it), 130 when interrupted. No traceback on any input."""
    from slipest.report import one_line

    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args, extras = parser.parse_known_args(argv)
    if extras:
        print(unknown_option_error(parser, args, extras), file=sys.stderr)
        return 2
    try:
        return args.func(args, argv)
    except OSError as e:
        print(f"slipest: error: {os_error_line(e)}", file=sys.stderr)
        return 2
    except (CliError, ValueError) as e:
        print(f"slipest: error: {one_line(e)}", file=sys.stderr)
        return 2
    except MemoryError:
        print("slipest: error: out of memory (the input is too large for this machine)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("slipest: interrupted; no report written", file=sys.stderr)
        return 130
    except Exception as e:
        if os.environ.get("SLIPEST_TRACEBACK"):
            raise
        print(f"slipest: internal error: {type(e).__name__}: {one_line(e)}; {BUG_HINT}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
