"""Command-line entry points (thin: argument parsing, then library calls)."""

from __future__ import annotations

import argparse
import signal
import sys
import traceback
from pathlib import Path

from grsph import setups
from grsph.core import GrsphError
from grsph.dump import DumpError, os_reason
from grsph.params import ParamError
from grsph.runlock import LockError

#: what a user can cause (bad input, a busy prefix, a full disk, a failing step): one line each;
#: anything else is a bug in grsph, and keeps its traceback
EXPECTED = (ParamError, DumpError, GrsphError, LockError, OSError)


def _fail(prog: str, exc: BaseException, debug: bool = False) -> int:
    """Report ``exc`` in one line (its traceback too with --debug); exit status 1."""
    if debug:
        traceback.print_exception(exc)
    if isinstance(exc, OSError) and exc.filename is not None:
        text = f"{exc.filename}: {os_reason(exc)}"
    else:
        text = str(exc)
    print(f"{prog}: error: {text}", file=sys.stderr)
    return 1


def _debug_flag(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("--debug", action="store_true", help="show the traceback of an error")


def setup_main(argv: list[str] | None = None) -> int:
    """grsph-setup NAME [--set key=value ...] [--list]."""
    ap = argparse.ArgumentParser(
        prog="grsph-setup", description="Write NAME.setup, NAME_00000.h5 and NAME.in for a scene."
    )
    ap.add_argument("scene", nargs="?", help="scene name (see --list)")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="change a .setup key (also group.key=value); repeatable",
    )
    ap.add_argument("--list", action="store_true", help="list the scenes and what each is for")
    ap.add_argument("--dir", default=".", help="directory to write into (default: here)")
    ap.add_argument("--prefix", help="file-name prefix (default: the scene name)")
    _debug_flag(ap)
    args = ap.parse_args(argv)
    if args.list or not args.scene:
        for name, summary in setups.summaries().items():
            print(f"{name:12s} {summary}")
        return 0 if args.list else 2
    from grsph.scene import setup

    try:
        files = setup(args.scene, args.set, args.dir, args.prefix)
    except (*EXPECTED, ValueError) as exc:
        return _fail("grsph-setup", exc, args.debug)
    for warning in files.warnings:
        print(f"grsph-setup: warning: {warning}", file=sys.stderr)
    print(
        f"wrote {files.setupfile}, {files.dumpfile} and {files.infile}; now run: grsph-run {files.infile}"
    )
    return 0


def run_main(argv: list[str] | None = None) -> int:
    """grsph-run NAME.in [--from DUMP] [--overwrite]."""
    ap = argparse.ArgumentParser(prog="grsph-run", description="Evolve a run described by NAME.in.")
    ap.add_argument("infile", help="run-time parameter file NAME.in")
    ap.add_argument(
        "--from",
        dest="restart",
        metavar="DUMP",
        help="restart from this dump instead of &run dumpfile (output still goes to the .in's prefix)",
    )
    ap.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the dumps of a finished run that this run would write over",
    )
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    _debug_flag(ap)
    args = ap.parse_args(argv)
    from grsph.run import RunError, run

    try:
        result = run(args.infile, args.restart, progress=not args.quiet, overwrite=args.overwrite)
    except (*EXPECTED, RunError) as exc:
        _fail("grsph-run", exc, args.debug)
        last = getattr(exc, "last_dump", None)  # set once the run was under way
        if last is not None:
            print(
                f"grsph-run: the last good dump, {last}, is intact; once the problem is "
                f"fixed, continue with: grsph-run {args.infile} --from {last}",
                file=sys.stderr,
            )
        return 1
    last = result.last_dump
    rate = result.steps_this_run / result.integration_time if result.integration_time > 0 else 0.0
    share = result.integration_time / result.walltime if result.walltime > 0 else 0.0
    if result.stopped_by:
        how = " (a second signal: within one step)" if result.stopped_at_once else ""
        print(
            f"grsph-run: stopped by {result.stopped_by}{how} at t = {result.time:.8g}; final dump "
            f"{last}; continue with: grsph-run {args.infile} --from {last}",
            file=sys.stderr,
        )
        return 128 + signal.Signals[result.stopped_by].value  # the shell's code for the signal
    if result.emptied:
        print(
            f"grsph-run: no particle left at t = {result.time:.8g} (all accreted); the run ends "
            f"here, before tmax",
            file=sys.stderr,
        )
    print(
        f"{'ended' if result.emptied else 'reached'} t = {result.time:.8g}: {result.outputs} "
        f"outputs, {len(result.dumps)} full dumps (last {last}) in {result.walltime:.3g} s; "
        f"integration {rate:.3g} particle-steps/s, {100 * share:.0f} % of the time (the rest: "
        "dumps, .ev)"
    )
    return 0


def plot_main(argv: list[str] | None = None) -> int:
    """grsph-plot DUMP [-o PNG]."""
    ap = argparse.ArgumentParser(
        prog="grsph-plot",
        description="Draw a run up to DUMP: test-particle paths and conservation, SPH profiles along x, against r for the bondi scene, the torus against FM, or (--accretion) the accretion history.",
    )
    ap.add_argument(
        "dump", help="last dump to include (orbit_00100.h5), or a run name (orbit: its latest dump)"
    )
    ap.add_argument("-o", "--output", help="PNG file (default: DUMP with .png)")
    ap.add_argument(
        "--exact",
        action="store_true",
        help="SPH dumps: draw the scene's exact solution over the profiles",
    )
    ap.add_argument(
        "--accretion",
        action="store_true",
        help="draw the accreted mass, the accretion rate and the energy drift from the run's .ev file",
    )
    _debug_flag(ap)
    args = ap.parse_args(argv)
    from grsph.apps.plot import accretion_figure, dump_figure, exact_note, gas_dump_to_draw
    from grsph.dump import latest_dump

    try:
        named = Path(args.dump).is_file()
        dump = Path(args.dump) if named else latest_dump(args.dump)
        if args.accretion:
            out = accretion_figure(
                dump, args.output or dump.with_name(dump.stem + "_accretion.png")
            )
        else:
            dump, note = gas_dump_to_draw(dump, named)
            if args.exact:
                note = "; ".join(filter(None, (note, exact_note(dump)))) or None
            if note:
                print(f"grsph-plot: note: {note}", file=sys.stderr)
            out = dump_figure(dump, args.output or dump.with_suffix(".png"), exact=args.exact)
    except EXPECTED as exc:
        return _fail("grsph-plot", exc, args.debug)
    print(f"wrote {out}")
    return 0


def bench_main(argv: list[str] | None = None) -> int:
    """grsph-bench [-o docs/benchmarks.md]."""
    ap = argparse.ArgumentParser(
        prog="grsph-bench", description="Measure speed against error; write a Markdown report."
    )
    ap.add_argument("-o", "--output", default="docs/benchmarks.md")
    args = ap.parse_args(argv)
    from grsph.apps.bench import main

    main(Path(args.output))
    return 0
