"""``grsph-setup NAME``: write NAME.setup, the initial dump NAME_00000.h5 and NAME.in.

As with PHANTOM's .setup files, an existing NAME.setup is read back (so edits to it take
effect), ``--set key=value`` settings are applied on top, and the resolved file is rewritten.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from grsph import params, setups
from grsph.dump import CODE_UNITS, Dump, dump_name, latest_dump, read_dump, units_cgs, write_dump
from grsph.variants import METRICS


@dataclass
class SetupFiles:
    """The three files a setup writes."""

    setupfile: Path
    infile: Path
    dumpfile: Path
    warnings: list[str] = field(default_factory=list)  #: the scene's (Scene.warnings)
    notes: list[str] = field(default_factory=list)  #: the scene's (Scene.notes)


def run_values(scene_run: dict, dumpfile: str) -> params.Values:
    """The .in values: defaults, overridden by what the scene needs, with the starting dump."""
    raw = {group: dict(keys) for group, keys in scene_run.items()}
    raw.setdefault("run", {})["dumpfile"] = dumpfile
    return params.validate(raw, params.RUN_SCHEMA, "setup")


def setup(
    name: str,
    settings: list[str] | None = None,
    directory: str | Path = ".",
    prefix: str | None = None,
) -> SetupFiles:
    """Build scene ``name`` in ``directory``; files are called ``prefix`` (default: the scene name)."""
    module = setups.get(name)
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise params.ParamError(f"--dir {directory}: exists and is not a directory")
    directory.mkdir(parents=True, exist_ok=True)
    prefix = prefix or name
    setupfile = directory / f"{prefix}.setup"
    if setupfile.is_file():
        values = params.read(setupfile, module.SCHEMA)
    else:
        values = params.defaults(module.SCHEMA)
    values = params.parse_settings(settings or [], module.SCHEMA, values)
    scene = module.make(values, directory)

    dumpfile = dump_name(directory / prefix, 0)
    runvals = run_values(scene.run, dumpfile.name)
    m = runvals["metric"]
    header = {
        "time": 0.0,
        "nstep": 0,
        "metric": m["metric"],
        "mass1": m["mass1"],
        "spin": m["spin"],
        "accradius1": runvals["accretion"]["accradius1"],
        "scene": name,
        **(
            units_cgs(scene.header.get("mbh_msun", 1.0))
            if METRICS[m["metric"]].curved
            else CODE_UNITS
        ),
        **scene.header,
    }
    write_dump(dumpfile, Dump(header, scene.particles, runvals))
    params.write(
        setupfile,
        values,
        module.SCHEMA,
        f"{prefix}.setup: parameters of the '{name}' scene; edit, then re-run 'grsph-setup {name}'",
        module.GROUP_DOCS,
    )
    infile = directory / f"{prefix}.in"
    params.write(
        infile,
        runvals,
        params.RUN_SCHEMA,
        f"{prefix}.in: run-time parameters; run with 'grsph-run {infile.name}'",
    )
    return SetupFiles(setupfile, infile, dumpfile, scene.warnings, scene.notes)


def setup_and_run(name: str, settings: list[str] | None = None, directory: str | Path = "."):
    """Set up scene ``name`` in ``directory``, run it to tmax and return (last dump, RunResult):
    the one-liner behind resolution studies in scripts, tests and benchmarks."""
    from grsph.run import run

    files = setup(name, settings, directory)
    result = run(files.infile, progress=False)
    return read_dump(latest_dump(Path(directory) / name)), result
