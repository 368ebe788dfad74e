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
    for note in files.notes:
        print(f"grsph-setup: {note}")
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
    _render_flags(ap)
    _debug_flag(ap)
    args = ap.parse_args(argv)
    from grsph.apps.plot import accretion_figure, dump_figure, exact_note, gas_dump_to_draw
    from grsph.dump import latest_dump

    try:
        view = _view(ap, args)
        named = Path(args.dump).is_file()
        if args.movie:
            from grsph.apps.pictures import movie_name, render_movie

            prefix = Path(args.dump)
            out = render_movie(prefix, args.output or movie_name(prefix, view), view)
            print(f"wrote {out}")
            return 0
        dump = Path(args.dump) if named else latest_dump(args.dump)
        if view is not None:
            from grsph.apps.pictures import render_figure

            suffix = f"_{view.field}{'_section' if view.section else ''}.png"
            out = render_figure(dump, args.output or dump.with_name(dump.stem + suffix), view)
        elif args.accretion:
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
    except (*EXPECTED, ValueError) as exc:
        return _fail("grsph-plot", exc, args.debug)
    print(f"wrote {out}")
    return 0


def convert_main(argv: list[str] | None = None) -> int:
    """grsph-convert FILE --to phantom|grsph [-o OUT] [--metric M --spin A --kernel K]."""
    from grsph.variants import KERNELS

    ap = argparse.ArgumentParser(
        prog="grsph-convert",
        description="Convert a grsph dump to PHANTOM's native format (splash, sarracen.read_phantom, PHANTOM) or a PHANTOM GR dump to a grsph dump and the .in that continues it.",
    )
    ap.add_argument("file", help="a grsph dump NAME_00012.h5, or a PHANTOM dump NAME_00012")
    ap.add_argument("--to", required=True, choices=("phantom", "grsph"), help="the format to write")
    ap.add_argument(
        "-o", "--output", help="file to write (default: NAME_00012 or NAME_00012.h5 beside FILE)"
    )
    ap.add_argument(
        "--metric",
        choices=("minkowski", "schwarzschild", "kerr", "kerrschild"),
        help="--to grsph: the spacetime of a PHANTOM dump (PHANTOM does not record it)",
    )
    ap.add_argument("--spin", type=float, help="--to grsph: a/M of the hole (PHANTOM's .in 'a')")
    ap.add_argument(
        "--kernel",
        choices=tuple(KERNELS),
        help="--to grsph: the SPH kernel of the run (default: grsph's record, else PHANTOM's default cubic)",
    )
    _debug_flag(ap)
    args = ap.parse_args(argv)
    from grsph.phantom import convert_to_grsph, convert_to_phantom

    try:
        if args.to == "phantom":
            if args.metric or args.spin is not None or args.kernel:
                ap.error(
                    "--metric, --spin and --kernel are for --to grsph (a grsph dump records them)"
                )
            print(f"wrote {convert_to_phantom(args.file, args.output)}")
        else:
            out, infile = convert_to_grsph(
                args.file, args.output, args.metric, args.spin, args.kernel
            )
            made = (
                f" and {infile}; now run: grsph-run {infile}"
                if infile
                else " (kept the existing .in files)"
            )
            print(f"wrote {out}{made}")
    except (*EXPECTED, ValueError) as exc:
        return _fail("grsph-convert", exc, args.debug)
    return 0


def _render_flags(ap: argparse.ArgumentParser) -> None:
    """grsph-plot's options for rendered pictures and movies."""
    from grsph.render import AXES, FIELDS

    g = ap.add_argument_group("rendered pictures (3D gas)")
    g.add_argument(
        "--render",
        metavar="FIELD",
        choices=tuple(FIELDS),
        help=f"column density (rho, rhostar) or line-of-sight mean, or with --slice a cross section, of FIELD: {', '.join(FIELDS)}",
    )
    g.add_argument("--slice", action="store_true", help="a cross section instead of a column")
    g.add_argument("--axis", default="z", choices=AXES, help="line of sight (default z)")
    g.add_argument(
        "--rotate",
        metavar="AZ,INC",
        help="turn the view by AZ degrees about the axis, then tip it by INC degrees",
    )
    g.add_argument(
        "--depth",
        type=float,
        default=0.0,
        help="--slice: plane's distance along the line of sight from the origin (code units)",
    )
    g.add_argument("--npix", type=int, default=512, help="pixels across the wider side (512)")
    g.add_argument(
        "--extent", metavar="X0,X1,Y0,Y1", help="picture area in code units (default: all the gas)"
    )
    g.add_argument("--limits", metavar="LO,HI", help="colour-bar range (in the bar's units)")
    g.add_argument(
        "--cgs", action="store_true", help="colour bar in cgs (from the dump's udist, umass, utime)"
    )
    scale = g.add_mutually_exclusive_group()
    scale.add_argument(
        "--log", dest="log", action="store_true", default=None, help="log colour scale"
    )
    scale.add_argument("--linear", dest="log", action="store_false", help="linear colour scale")
    g.add_argument(
        "--movie",
        action="store_true",
        help="DUMP is a run name: a movie of all its dumps (mp4 with ffmpeg, else GIF; --render rho by default)",
    )


def _numbers(ap: argparse.ArgumentParser, flag: str, text: str | None, count: int):
    """A comma-separated list of ``count`` numbers given to ``flag``, or None."""
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != count:
        ap.error(f"{flag} wants {count} comma-separated numbers, got {text!r}")
    return values


def _view(ap: argparse.ArgumentParser, args):
    """The rendering asked for by grsph-plot's options, or None for the scene's figure."""
    if args.render is None and not args.movie:
        return None
    from grsph.apps.pictures import View

    if args.npix < 1 or args.npix > 16384:
        ap.error(f"--npix must be between 1 and 16384, got {args.npix}")
    az, inc = _numbers(ap, "--rotate", args.rotate, 2) or (0.0, 0.0)
    return View(
        field=args.render or "rho",
        section=args.slice,
        axis=args.axis,
        npix=args.npix,
        extent=_numbers(ap, "--extent", args.extent, 4),
        depth=args.depth,
        azimuth=az,
        inclination=inc,
        cgs=args.cgs,
        log=args.log,
        limits=_numbers(ap, "--limits", args.limits, 2),
    )


def bench_main(argv: list[str] | None = None) -> int:
    """grsph-bench [-o docs/benchmarks.md] [--only NAME,NAME,...]."""
    ap = argparse.ArgumentParser(
        prog="grsph-bench", description="Measure speed against error; write a Markdown report."
    )
    ap.add_argument("-o", "--output", default="docs/benchmarks.md")
    ap.add_argument(
        "--only",
        default=None,
        help="comma-separated tables to measure again (e.g. shocktubes,slabs,cons2prim), replacing "
        "their sections in the existing report and keeping the others",
    )
    args = ap.parse_args(argv)
    from grsph.apps.bench import main

    main(Path(args.output), args.only.split(",") if args.only else None)
    return 0
