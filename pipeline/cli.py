"""The `pipeline` command line (docs/spec.md, "The command line"). Exit status: 0 done, 2 bad spec or usage,
3 `verify --strict` found a requirement not verified, 1 anything else."""

from __future__ import annotations

import argparse
import gc
import importlib
import os
import signal
import sys
from contextlib import contextmanager
from typing import Any, Callable, Iterator, NoReturn

from pipeline.errors import RUN_ERRORS, USAGE_ERRORS, SpecError
from pipeline.execute import interrupts
from pipeline.execute.tasks import start_warmup

NOT_VERIFIED = 3  # `verify --strict`: a requirement refuted or undecided
EPILOG = ("The spec format, the result store and these commands: docs/spec.md in the repository. "
          f"Exit status: 0 done, 2 a bad spec or usage (nothing written), {NOT_VERIFIED} `verify --strict` found "
          "a requirement refuted or undecided, 1 anything else (an interrupted run included: run it again "
          "to resume).")


def parser() -> argparse.ArgumentParser:
    """The argument parser with one sub-command per stage a user touches."""
    p = argparse.ArgumentParser(prog="pipeline", description="Monte Carlo robustness studies of the "
                                "descent vehicle's flight controllers.", epilog=EPILOG)
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = sub.add_parser("run", help="run what the store is missing; print a summary table",
                         description="Run every run of SPEC that its store lacks (resuming an interrupted "
                                     "study), then print a summary per case.")
    run.add_argument("spec", metavar="SPEC", help="study spec (TOML)")
    run.add_argument("--store", metavar="DIR", help="result store (default: data/<study name>)")
    run.add_argument("--jobs", type=positive, default=2, metavar="N",
                     help="threads or worker processes on this machine (default 2)")
    run.add_argument("--backend", choices=("threads", "loky", "dask"), default="threads",
                     help="threads: threads of this process (the kernel releases the GIL); loky: worker "
                          "processes on this machine; dask: an existing dask.distributed cluster")
    run.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="the dask scheduler (with --backend dask)")
    run.add_argument("--quiet", action="store_true", help="no progress bar (or lines, off a terminal)")
    run.add_argument("--rerun-stale", action="store_true",
                     help="the store holds rows of another code version: set them aside (STORE/stale/) "
                          "and redo them")

    exp = sub.add_parser("expand", help="list cases and run count; run nothing",
                         description="Print the cases of SPEC, its run count and estimated compute time.")
    exp.add_argument("spec", metavar="SPEC")
    exp.add_argument("--jobs", type=positive, default=2, metavar="N", help="threads or workers for the time estimate")

    st = sub.add_parser("status", help="done / missing / diverged / errors of a store",
                        description="Count the runs of STORE by state and report unreadable chunks.")
    st.add_argument("store", metavar="STORE")

    for name, short, long in (
            ("analyze", "statistical tables and stability margins",
             "Write STORE/analysis/summary.csv, margins.parquet and the other tables."),
            ("report", "figures and a readable report",
             "Analyze STORE, draw its figures and write STORE/analysis/report.md.")):
        an = sub.add_parser(name, help=short, description=long)
        an.add_argument("store", metavar="STORE")
        an.add_argument("--jobs", type=positive, default=2, metavar="N", help="processes for the margins")
        if name == "report":
            an.add_argument("--baseline", metavar="BASE", help="a baseline store: the report adds what changed "
                                                               "against it (compare) and each requirement's verdict")

    cs = sub.add_parser("check-step", help="how far the metrics move at a coarser dynamics rate",
                        description="Fly K sampled runs of SPEC at its dynamics rate and at 1/2, 1/5 and 1/10 "
                                    "of it; print each metric's largest relative change and name the coarsest "
                                    "rate within the tolerance. Stores nothing.")
    cs.add_argument("spec", metavar="SPEC")
    cs.add_argument("--sample", type=positive, default=8, metavar="K", help="runs to sample (default 8)")
    cs.add_argument("--tolerance", type=positive_float, default=1e-4, metavar="T",
                    help="largest relative change allowed on every metric (default 1e-4)")
    cs.add_argument("--jobs", type=positive, default=2, metavar="N", help="threads (default 2)")

    cp = sub.add_parser("compare", help="what changed between two stores of the same question",
                        description="Per case both stores hold and per metric: both means (of the runs that ended "
                                    "ok) and the change CAND - BASE with its 95% interval; P(fail) in each and the "
                                    "interval of their change. Paired by replicate when the frozen specs share seed "
                                    "and dispersions. Writes compare.csv and compare.png.")
    cp.add_argument("base", metavar="BASE", help="the baseline store")
    cp.add_argument("cand", metavar="CAND", help="the candidate store")
    cp.add_argument("--out", metavar="DIR", help="where compare.csv and compare.png go (default CAND/analysis)")

    vf = sub.add_parser("verify", help="each requirement verified, refuted or undecided; --strict: exit 3 "
                                       "unless all are verified",
                        description="Judge every requirement of STORE's study per case at its confidence and write "
                                    "STORE/analysis/verification.csv. Exit 0; with --strict, exit 3 when any "
                                    "requirement is refuted or undecided (a CI gate).")
    vf.add_argument("store", metavar="STORE")
    vf.add_argument("--strict", action="store_true", help="exit 3 unless every requirement is verified")
    vf.add_argument("--reliability", type=fraction, metavar="R", help="P(success) to verify (default: the "
                    "spec's [verify] reliability, 0.99)")
    vf.add_argument("--confidence", type=fraction, metavar="C", help="confidence of every verdict (default: "
                    "the spec's [verify] confidence, 0.95)")
    vf.add_argument("--jobs", type=positive, default=2, metavar="N", help="processes for the margins")

    cm = sub.add_parser("check-margins", help="each loop's gain margin beside its flown edge of stability",
                        description="Fly K sampled plants of SPEC as test hovers, scale one gain group at a "
                                    "time and bisect where the flown vehicle loses stability; print that edge "
                                    "beside the loops' predicted gain margins. Stores nothing.")
    cm.add_argument("spec", metavar="SPEC")
    cm.add_argument("--sample", type=positive, default=4, metavar="K", help="plants to sample (default 4)")
    cm.add_argument("--jobs", type=positive, default=2, metavar="N", help="threads (default 2)")

    rp = sub.add_parser("replay", help="re-simulate one run, check it, keep its trace",
                        description="Fly RUN_ID of STORE again, check its metrics bit for bit against the "
                                    "stored row and write its trace to STORE/traces/.")
    rp.add_argument("store", metavar="STORE")
    rp.add_argument("run_id", metavar="RUN_ID")
    rp.add_argument("--hz", type=positive, metavar="N", help="trace rate (default: the spec's [traces] hz; "
                    "the dynamics rate gives every step)")
    return p


def positive(text: str) -> int:
    """A whole number >= 1 (for --jobs)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def fraction(text: str) -> float:
    """A number strictly between 0 and 1 (for --reliability and --confidence)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"must be in (0, 1), got {text}")
    return value


def positive_float(text: str) -> float:
    """A finite number > 0 (for --tolerance)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not (0.0 < value < float("inf")):
        raise argparse.ArgumentTypeError(f"must be > 0 and finite, got {text}")
    return value


@contextmanager
def long_lived() -> Iterator[None]:
    """Run no garbage collection while a command's modules import, then freeze what they made.

    The imports make objects by the tens of thousands that live as long as the
    process; the cyclic collector would traverse them again and again while they
    load, and once more at exit. ``gc.freeze`` puts them out of its reach (and with
    them what cyclic garbage the imports left: a bounded one-off); what the command
    makes afterwards is collected as usual.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        if enabled:
            gc.enable()


def command(module: str, name: str) -> Callable[..., Any]:
    """Function ``name`` of ``pipeline.commands.<module>``, imported only for its command (a
    command's imports are most of its start-up) and, the first time, frozen out of the collector's
    reach (a process that calls ``main`` again, like a test session, freezes nothing more)."""
    path = f"pipeline.commands.{module}"
    if path in sys.modules:
        return getattr(sys.modules[path], name)
    with long_lived():
        return getattr(importlib.import_module(path), name)


def dispatch(args: argparse.Namespace) -> int:
    """Run the chosen command; its exit status."""
    if args.command == "run":
        if (args.backend == "dask") != (args.scheduler is not None):
            raise SpecError("--scheduler", None, "goes with --backend dask, and dask needs a scheduler address")
        with interrupts.handled():
            warming = start_warmup(args.backend, args.jobs)
            try:
                command("run", "run_study")(args.spec, args.store, args.jobs, args.backend, args.scheduler,
                                            args.quiet, args.rerun_stale)
            finally:
                if warming is not None:
                    warming.join()
        return 0
    if args.command == "expand":
        command("expand", "expand_study")(args.spec, args.jobs)
    elif args.command == "status":
        command("status", "store_status")(args.store)
    elif args.command == "analyze":
        command("analyze", "analyze_store")(args.store, args.jobs)
    elif args.command == "report":
        command("report", "report_store")(args.store, args.jobs, baseline=args.baseline)
    elif args.command == "compare":
        command("compare", "compare_stores")(args.base, args.cand, args.out)
    elif args.command == "verify":
        result = command("verify", "verify_store")(args.store, args.reliability, args.confidence, args.jobs)
        return NOT_VERIFIED if args.strict and not result.all_verified else 0
    elif args.command == "check-step":
        command("check_step", "check_step")(args.spec, args.sample, args.tolerance, args.jobs)
    elif args.command == "check-margins":
        command("check_margins", "check_margins")(args.spec, args.sample, args.jobs)
    else:
        return 0 if command("replay", "replay_run")(args.store, args.run_id, args.hz) else 1
    return 0


ARROW_POOL = ("ARROW_DEFAULT_MEMORY_POOL", "system")  # read when pyarrow is first imported


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `pipeline` script."""
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)  # `pipeline ... | head` ends quietly
    # Arrow's default mimalloc pool keeps what a long study's chunks once used; the system
    # allocator gives it back (benchmarks/bench_pipeline.py prints the parent's memory)
    os.environ.setdefault(*ARROW_POOL)
    args = parser().parse_args(argv)
    try:
        return dispatch(args)
    except USAGE_ERRORS as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except RUN_ERRORS as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return interrupted()
    except Exception:
        if interrupts.requested():  # a library's callback made the KeyboardInterrupt another exception
            return interrupted()
        raise


def interrupted() -> int:
    """Say that the command was interrupted (Ctrl-C) and what a rerun does; exit status 1."""
    print("interrupted: finished runs are stored; run the same command to resume", file=sys.stderr)
    return 1


def script() -> NoReturn:
    """The `pipeline` console script (and `python -m pipeline.cli`): ``main``, then exit with its
    status. What the command made is frozen first (``gc.freeze``): the interpreter's last
    collection at exit would otherwise traverse all of it once more, to free nothing."""
    status = main()
    gc.freeze()
    sys.exit(status)


if __name__ == "__main__":
    script()
