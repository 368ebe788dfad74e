"""Command-line entry points (thin: argument parsing, then library calls)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from grsph import setups
from grsph.core import GrsphError
from grsph.dump import DumpError
from grsph.params import ParamError


def _fail(prog: str, exc: Exception) -> int:
    print(f"{prog}: error: {exc}", file=sys.stderr)
    return 1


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
    args = ap.parse_args(argv)
    if args.list or not args.scene:
        for name, summary in setups.summaries().items():
            print(f"{name:12s} {summary}")
        return 0 if args.list else 2
    from grsph.scene import setup

    try:
        files = setup(args.scene, args.set, args.dir, args.prefix)
    except (ParamError, ValueError, GrsphError) as exc:
        return _fail("grsph-setup", exc)
    print(
        f"wrote {files.setupfile}, {files.dumpfile} and {files.infile}; now run: grsph-run {files.infile}"
    )
    return 0


def run_main(argv: list[str] | None = None) -> int:
    """grsph-run NAME.in [--from DUMP]."""
    ap = argparse.ArgumentParser(prog="grsph-run", description="Evolve a run described by NAME.in.")
    ap.add_argument("infile", help="run-time parameter file NAME.in")
    ap.add_argument(
        "--from",
        dest="restart",
        metavar="DUMP",
        help="restart from this dump instead of &run dumpfile",
    )
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)
    from grsph.run import run

    try:
        result = run(args.infile, args.restart, progress=not args.quiet)
    except (ParamError, DumpError, GrsphError) as exc:
        print(
            "grsph-run: the last dump written is intact; fix the problem and restart from it "
            "with --from",
            file=sys.stderr,
        )
        return _fail("grsph-run", exc)
    last = result.dumps[-1] if result.dumps else None
    rate = result.nsteps / result.walltime if result.walltime > 0 else 0.0
    if result.stopped_by:
        print(
            f"grsph-run: stopped by {result.stopped_by} at t = {result.time:.8g}; final dump {last}; "
            f"continue with: grsph-run {args.infile} --from {last}",
            file=sys.stderr,
        )
        return 130 if result.stopped_by == "SIGINT" else 143
    print(
        f"reached t = {result.time:.8g}: {len(result.dumps)} dumps (last {last}), "
        f"{result.walltime:.3g} s, {rate:.3g} particle-steps/s"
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
    args = ap.parse_args(argv)
    from grsph.apps.plot import accretion_figure, dump_figure
    from grsph.dump import latest_dump

    try:
        dump = Path(args.dump) if Path(args.dump).is_file() else latest_dump(args.dump)
        out = args.output or dump.with_suffix(".png")
        if args.accretion:
            out = accretion_figure(
                dump, args.output or dump.with_name(dump.stem + "_accretion.png")
            )
        else:
            out = dump_figure(dump, out, exact=args.exact)
    except (DumpError, OSError) as exc:
        return _fail("grsph-plot", exc)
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
