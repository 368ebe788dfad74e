"""Namelist parameter files (``NAME.in``, ``NAME.setup``): schemas, reading, validation, writing.

A schema is ``{group: {key: Key}}``. Files are Fortran namelists read with f90nml; since
f90nml accepts anything (typo keys, strings for numbers; docs/building.md), every value is checked
here against its Key, and errors name the file, group and key and say what was expected
(with a "did you mean" for misspelt names). Files are written with a comment per key
(meaning, units, allowed values), fully resolved, like PHANTOM's ``.in`` files.
"""

from __future__ import annotations

import datetime
import difflib
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import f90nml

from grsph.variants import ENERGY_VARIABLES, EOS, KERNELS, METRICS, VISCOSITIES

Values = dict[str, dict[str, Any]]


class ParamError(ValueError):
    """A parameter file or command-line setting that does not fit its schema."""


@dataclass(frozen=True)
class Key:
    """One parameter: default, one-line doc, units, and the allowed values."""

    default: Any
    doc: str
    units: str = ""
    lo: float | None = None  #: smallest allowed value (inclusive unless lo_open)
    hi: float | None = None  #: largest allowed value (inclusive)
    choices: tuple | None = None  #: the only allowed values
    multi: bool = False  #: accepts a list of values
    lo_open: bool = False

    @property
    def kind(self) -> type:
        value = self.default[0] if self.multi else self.default
        return type(value)

    def allowed(self) -> str:
        """The allowed values in words, for comments and error messages."""
        if self.choices is not None:
            return " | ".join(str(c) for c in self.choices)
        lo = "" if self.lo is None else f"{self.lo:g} {'<' if self.lo_open else '<='} "
        hi = "" if self.hi is None else f" <= {self.hi:g}"
        kind = {float: "real", int: "integer", bool: "logical", str: "string"}[self.kind]
        rng = f"{lo}{'x' if (lo or hi) else ''}{hi}"
        body = f"{kind}{', ' + rng if rng else ''}"
        return f"list of {body}" if self.multi else body


Schema = dict[str, dict[str, Key]]

# --- the run-time (.in) schema --------------------------------------------------------------

METRIC_GROUP: dict[str, Key] = {
    "metric": Key("schwarzschild", "spacetime", choices=tuple(METRICS)),
    "mass1": Key(
        1.0,
        "black-hole mass (sets the code unit of length GM/c^2)",
        "code units",
        lo=0.0,
        lo_open=True,
    ),
    "spin": Key(
        0.0, "dimensionless spin a/M (0 in minkowski and schwarzschild)", "", lo=-1.0, hi=1.0
    ),
}

RUN_SCHEMA: Schema = {
    "run": {
        "dumpfile": Key("", "dump to start (or restart) from"),
        "tmax": Key(1000.0, "end time", "GM/c^3", lo=0.0),
        "dtmax": Key(
            10.0,
            "time between outputs (a .ev row each; the step before an output is shortened to land on "
            "it, so with adaptive steps dtmax changes the step sequence, though not its accuracy)",
            "GM/c^3",
            lo=0.0,
            lo_open=True,
        ),
        "nfulldump": Key(
            1,
            "write a full dump (NAME_NNNNN.h5, numbered by output) every nfulldump outputs, and "
            "at the end",
            "",
            lo=1,
            hi=1_000_000,
        ),
        "traj": Key(
            False,
            "record every particle's x, p_i and h at every output in NAME.traj (for test "
            "particles: grsph-plot draws their paths from it)",
        ),
    },
    "metric": METRIC_GROUP,
    "eos": {
        "ieos": Key(
            11,
            "equation of state: " + ", ".join(f"{i} = {v.doc}" for i, v in EOS.items()),
            choices=tuple(EOS),
        ),
        "gamma": Key(5.0 / 3.0, "adiabatic index (ieos = 2)", "", lo=1.0, hi=3.0, lo_open=True),
    },
    "kernel": {
        "kernel": Key("quintic", "SPH kernel", choices=tuple(KERNELS)),
    },
    "density": {
        "hfact": Key(
            1.0,
            "h = hfact (m/rho*)^(1/d): "
            + ", ".join(f"{k.hfact:g} {k.name}" for k in KERNELS.values()),
            "",
            lo=0.5,
            hi=3.0,
        ),
        "tolh": Key(
            1e-4,
            "relative tolerance on h in the density iteration",
            "",
            lo=0.0,
            hi=0.1,
            lo_open=True,
        ),
        "weight": Key(
            "auto",
            "weight of the density sum: lapse (alpha^2: no bias from the steep rho* at a "
            "Boyer-Lindquist horizon), none, or auto (lapse in schwarzschild and kerr, none "
            "elsewhere)",
            choices=("auto", "lapse", "none"),
        ),
    },
    "cons2prim": {
        "ien_type": Key("entropy", "evolved energy variable", choices=tuple(ENERGY_VARIABLES)),
    },
    "viscosity": {
        "viscosity": Key(
            "standard",
            "velocity jump the viscosity sees: "
            + "; ".join(f"{v.name}: {v.doc}" for v in VISCOSITIES.values())
            + " (one more neighbour pass per force: docs/benchmarks.md gives the cost)",
            choices=tuple(VISCOSITIES),
        ),
        "alpha": Key(1.0, "artificial viscosity", "", lo=0.0, hi=10.0),
        "alphau": Key(0.1, "artificial conductivity", "", lo=0.0, hi=10.0),
        "beta": Key(
            1.0,
            "factor on the approach speed in the signal speed (1 = Liptai & Price 2019)",
            "",
            lo=0.0,
            hi=10.0,
        ),
    },
    "timestep": {
        "C_cour": Key(0.3, "Courant factor", "", lo=0.0, hi=1.0, lo_open=True),
        "C_force": Key(
            0.25,
            "force timestep factor; metric force: >= 100/C_force steps per local orbit",
            "",
            lo=0.0,
            hi=10.0,
            lo_open=True,
        ),
        "dtfixed": Key(
            0.0,
            "fixed timestep (0 = off): test particles' instead of C_force, the SPH step's instead of the Courant step",
            "GM/c^3",
            lo=0.0,
        ),
        "ind_timesteps": Key(
            False,
            "individual timesteps: each particle on its own step dtmax/2^n (SPH fluids)",
        ),
        "limiter": Key(
            True,
            "individual timesteps: wake particles whose step is > 2x a neighbour's (Saitoh & Makino 2009)",
        ),
        "tolv": Key(
            1e-2,
            "predictor-corrector of the SPH step: force again while max|p - p_pred|^2 > tolv <p^2> (PHANTOM's)",
            "",
            lo=0.0,
            hi=1.0,
            lo_open=True,
        ),
    },
    "leapfrog": {
        "iorder": Key(
            2, "order of the integrator: 2 = leapfrog, 4 = Yoshida triple jump", choices=(2, 4)
        ),
        "ptol": Key(
            1e-13,
            "relative tolerance of the implicit momentum step",
            "",
            lo=0.0,
            hi=1e-3,
            lo_open=True,
        ),
        "xtol": Key(
            1e-13,
            "relative tolerance of the implicit position step",
            "",
            lo=0.0,
            hi=1e-3,
            lo_open=True,
        ),
        "itsmax": Key(50, "maximum iterations of each implicit step", "", lo=1, hi=1000),
    },
    "gravity": {
        "selfgravity": Key(
            False,
            "Newtonian self-gravity of the gas, added to the SPH forces in any metric (3D, no "
            "periodic directions)",
        ),
        "tree_accuracy": Key(
            0.5,
            "opening angle of the gravity tree (PHANTOM's name); smaller is more accurate and "
            "dearer, 0 = direct summation",
            "",
            lo=0.0,
            hi=1.0,
        ),
    },
    "accretion": {
        "accradius1": Key(
            0.0,
            "accretion radius (metric r); 0 = none, possible only where the horizon is regular "
            "(kerrschild, minkowski); in Boyer-Lindquist metrics it must exceed r_+ "
            "(grsph-setup writes 1.05 r_+)",
            "GM/c^2",
            lo=0.0,
        ),
    },
}

#: each group of the .in file and the core module that owns it (src/fortran/...): what
#: grsph.run.configure_core sends where
GROUP_DOCS: dict[str, str] = {
    "run": "job control (grsph-run)",
    "metric": "the spacetime (metric/metric.f90)",
    "eos": "equation of state (matter/eos.f90)",
    "kernel": "SPH kernel (sph/kernel.f90)",
    "density": "density and smoothing length (sph/density.f90)",
    "cons2prim": "evolved energy variable (matter/cons2prim.f90)",
    "viscosity": "artificial viscosity and conductivity (sph/viscosity.f90)",
    "timestep": "timestep control (integrate/timestep.f90, integrate/block_steps.f90)",
    "leapfrog": "the implicit leapfrog of the metric force (integrate/step_leapfrog.f90)",
    "gravity": "self-gravity of the gas (gravity/selfgravity.f90)",
    "accretion": "accretion onto the black hole (integrate/evolve.f90)",
}

#: keys of the earlier .in layout (&hydro, &accuracy), by old group, and the group each moved to
LEGACY_GROUPS: dict[str, dict[str, str]] = {
    "hydro": {
        "kernel": "kernel",
        "hfact": "density",
        "ien_type": "cons2prim",
        "alpha": "viscosity",
        "viscosity": "viscosity",
        "alphau": "viscosity",
        "beta": "viscosity",
    },
    "accuracy": {
        "C_cour": "timestep",
        "C_force": "timestep",
        "tolh": "density",
        "tolv": "timestep",
        "dtfixed": "timestep",
        "iorder": "leapfrog",
        "ptol": "leapfrog",
        "xtol": "leapfrog",
        "itsmax": "leapfrog",
    },
}


def solver_groups(kernel: str, hfact: float, ien_type: str = "entropy", **viscosity: Any) -> Values:
    """The .in groups of a scene's SPH solver: its kernel, hfact, energy variable and the
    &viscosity keys given (alpha, alphau, beta, viscosity)."""
    return {
        "kernel": {"kernel": kernel},
        "density": {"hfact": hfact},
        "cons2prim": {"ien_type": ien_type},
        "viscosity": dict(viscosity),
    }


# --- validation -----------------------------------------------------------------------------


def _did_you_mean(name: str, options: list[str]) -> str:
    close = difflib.get_close_matches(name.lower(), [o.lower() for o in options], n=1, cutoff=0.6)
    if not close:
        return ""
    original = next(o for o in options if o.lower() == close[0])
    return f"; did you mean '{original}'?"


def _check_value(value: Any, key: Key, where: str) -> Any:
    """Convert and range-check one value; raise ParamError naming ``where``."""
    kind = key.kind
    items = value if isinstance(value, list) else [value]
    if isinstance(value, list) and not key.multi:
        raise ParamError(f"{where}: expected one {key.allowed()}, got a list {value!r}")
    out = []
    for item in items:
        if hasattr(item, "item") and not isinstance(item, (list, str)):
            item = item.item()  # numpy scalar -> Python scalar
        if kind is float and isinstance(item, int) and not isinstance(item, bool):
            item = float(item)
        if kind is str and isinstance(item, str):
            item = item.strip()
        if kind is float and isinstance(item, float) and not math.isfinite(item):
            raise ParamError(f"{where}: expected a finite {key.allowed()}, got {item!r}")
        if not isinstance(item, kind) or (kind is int and isinstance(item, bool)):
            raise ParamError(f"{where}: expected {key.allowed()}, got {item!r}")
        if key.choices is not None and item not in key.choices:
            raise ParamError(
                f"{where}: expected one of {key.allowed()}, got {item!r}"
                + (_did_you_mean(item, list(key.choices)) if isinstance(item, str) else "")
            )
        if key.lo is not None and (item < key.lo or (key.lo_open and item == key.lo)):
            raise ParamError(f"{where}: expected {key.allowed()}, got {item!r}")
        if key.hi is not None and item > key.hi:
            raise ParamError(f"{where}: expected {key.allowed()}, got {item!r}")
        out.append(item)
    return out if key.multi else out[0]


def _find(schema: Schema, group: str, key: str, source: str) -> tuple[str, str]:
    groups = {g.lower(): g for g in schema}
    if group.lower() not in groups:
        raise ParamError(
            f"{source}: unknown group &{group}; expected one of "
            f"{', '.join('&' + g for g in schema)}{_did_you_mean(group, list(schema))}"
        )
    g = groups[group.lower()]
    keys = {k.lower(): k for k in schema[g]}
    if key.lower() not in keys:
        every = [k for grp in schema.values() for k in grp]
        raise ParamError(
            f"{source}: unknown key '{key}' in &{g}; expected one of "
            f"{', '.join(schema[g])}{_did_you_mean(key, every)}"
        )
    return g, keys[key.lower()]


def defaults(schema: Schema) -> Values:
    """Every key at its default."""
    return {
        g: {k: (list(key.default) if key.multi else key.default) for k, key in keys.items()}
        for g, keys in schema.items()
    }


def validate(
    raw: dict[str, dict[str, Any]], schema: Schema, source: str, base: Values | None = None
) -> Values:
    """Check raw {group: {key: value}} against the schema, filling missing keys from ``base``
    (or the defaults). Returns a fully resolved copy."""
    values = {g: dict(v) for g, v in (base or defaults(schema)).items()}
    for group, keys in raw.items():
        for key, value in keys.items():
            g, k = _find(schema, group, key, source)
            values[g][k] = _check_value(value, schema[g][k], f"{source}: &{g} {k}")
    return values


def _move_legacy_groups(
    raw: dict[str, dict[str, Any]], schema: Schema, source: str, notes: list[str] | None
) -> dict[str, dict[str, Any]]:
    """Keys of the earlier .in layout (LEGACY_GROUPS) moved to the groups that own them now, with
    a note naming the new group of each; a key set in both places is an error."""
    out = {g: dict(k) for g, k in raw.items()}
    for old, moves in LEGACY_GROUPS.items():
        match = next((g for g in out if g.lower() == old), None)
        if match is None or old in schema:
            continue
        keys = out.pop(match)
        moved: dict[str, list[str]] = {}
        for key, value in keys.items():
            new = next((g for k, g in moves.items() if k.lower() == key.lower()), None)
            if new is None:
                raise ParamError(
                    f"{source}: unknown key '{key}' in &{old} (an earlier group; its keys are now in "
                    f"{', '.join(sorted({'&' + g for g in moves.values()}))}){_did_you_mean(key, list(moves))}"
                )
            name = next(k for k in schema[new] if k.lower() == key.lower())
            group = out.setdefault(new, {})
            if any(k.lower() == key.lower() for k in group):
                raise ParamError(f"{source}: {name} is set in both &{old} and &{new}")
            group[name] = value
            moved.setdefault(new, []).append(name)
        if notes is not None and moved:
            where = ", ".join(f"&{g} ({', '.join(ks)})" for g, ks in moved.items())
            notes.append(f"{source}: &{old} is an earlier group; its keys were read into {where}")
    return out


#: what the structure check sees of a namelist: a string, a comment, a group's start or end, an
#: assignment's name (with an optional index), or any other character
_NAMELIST_TOKEN = re.compile(
    r"""'(?:[^']|'')*'?|"(?:[^"]|"")*"?|!.*|[&$](?P<group>[A-Za-z_]\w*)|(?P<end>/)"""
    r"""|(?P<key>[A-Za-z_]\w*(?:\s*\([^)]*\))?)\s*=|\S"""
)


def check_structure(text: str, source: str) -> None:
    """Refuse what f90nml reads without complaint but not as written: a group without its closing
    '/' (f90nml swallows the next group into it), a group or a key given twice (f90nml keeps
    both groups, and the last value of a key), an assignment outside any group."""
    group: str | None = None
    opened = 0
    seen_groups: dict[str, int] = {}
    seen_keys: dict[str, int] = {}
    for lineno, line in enumerate(text.splitlines(), start=1):
        for m in _NAMELIST_TOKEN.finditer(line):
            name = m["group"]
            if name is not None and name.lower() == "end" and group is not None:
                group = None  # the old '&end' terminator
            elif name is not None:
                if group is not None:
                    raise ParamError(
                        f"{source}: line {lineno}: &{group} (opened on line {opened}) has no "
                        f"closing '/' before &{name}"
                    )
                if name.lower() in seen_groups:
                    raise ParamError(
                        f"{source}: line {lineno}: group &{name} appears twice (first on line "
                        f"{seen_groups[name.lower()]}); give each group once"
                    )
                group, opened = name, lineno
                seen_groups[name.lower()] = lineno
                seen_keys = {}
            elif m["end"] and group is not None:
                group = None
            elif m["key"]:
                key = re.sub(r"\s+", "", m["key"]).lower()
                if group is None:
                    raise ParamError(
                        f"{source}: line {lineno}: '{m['key']} =' is outside any group "
                        f"(expected '&group ... /' blocks)"
                    )
                if key in seen_keys:
                    raise ParamError(
                        f"{source}: line {lineno}: &{group} {m['key']} is set twice (first on "
                        f"line {seen_keys[key]}); give each key once"
                    )
                seen_keys[key] = lineno
    if group is not None:
        raise ParamError(f"{source}: &{group} (opened on line {opened}) has no closing '/'")


def read(
    path: str | Path,
    schema: Schema,
    notes: list[str] | None = None,
    required: tuple[str, ...] = (),
) -> Values:
    """Read and validate a namelist file; missing keys take their defaults, except that each group
    in ``required`` must be there. Groups of the earlier .in layout are read into the groups that
    own their keys now, with a line in ``notes``."""
    path = Path(path)
    if not path.is_file():
        raise ParamError(f"{path}: no such parameter file")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ParamError(f"{path}: cannot read ({exc})") from exc
    check_structure(text, str(path))
    try:
        nml = f90nml.reads(text)
    except Exception as exc:  # f90nml raises several types for malformed files
        raise ParamError(f"{path}: not a valid Fortran namelist file ({exc})") from exc
    raw = {group: dict(keys) for group, keys in nml.items()}
    if not raw:
        raise ParamError(f"{path}: no namelist groups found (expected '&group ... /' blocks)")
    if schema is RUN_SCHEMA:
        raw = _move_legacy_groups(raw, schema, str(path), notes)
    missing = [g for g in required if g not in {k.lower() for k in raw}]
    if missing:
        raise ParamError(
            f"{path}: missing group{'s' if len(missing) > 1 else ''} "
            f"{', '.join('&' + g for g in missing)}: a run needs "
            f"{', '.join('&' + g for g in required)} written out (grsph-setup writes every group)"
        )
    return validate(raw, schema, str(path))


def parse_settings(settings: list[str], schema: Schema, base: Values) -> Values:
    """Apply command-line 'key=value' or 'group.key=value' settings (values parsed as in a namelist)."""
    raw: dict[str, dict[str, Any]] = {}
    for item in settings:
        if "=" not in item:
            raise ParamError(f"--set {item!r}: expected key=value")
        name, text = (s.strip() for s in item.split("=", 1))
        if "." in name:
            group, key = name.split(".", 1)
        else:
            owners = [g for g, keys in schema.items() if name.lower() in (k.lower() for k in keys)]
            if not owners:
                every = [k for grp in schema.values() for k in grp]
                raise ParamError(
                    f"--set {item!r}: unknown key '{name}'{_did_you_mean(name, every)}"
                )
            if len(owners) > 1:
                raise ParamError(f"--set {item!r}: '{name}' is in several groups; write group.key")
            group, key = owners[0], name
        g, k = _find(schema, group, key, f"--set {item!r}")
        quoted = text[:1] in ("'", '"')
        if schema[g][k].kind is str and not schema[g][k].multi and not quoted:
            text = repr(text)  # a string key takes the text as it is (a path, a word with digits)
        nml = f90nml.reads(f"&g\n v = {_as_namelist_text(text)}\n/\n")
        raw.setdefault(group, {})[key] = nml["g"]["v"]
    return validate(raw, schema, "command line", base)


def _as_namelist_text(text: str) -> str:
    """Quote a bare word so f90nml reads it as a string (spin=0.9 stays a number, orbit=eccentric a word)."""
    try:
        f90nml.reads(f"&g\n v = {text}\n/\n")["g"]["v"]
    except Exception:
        return repr(text)
    words = [w.strip() for w in text.split(",")]
    if all(
        w and (w[0].isalpha() and w.lower() not in (".true.", ".false.", "t", "f", "true", "false"))
        for w in words
    ):
        return ", ".join(repr(w) for w in words)
    return text


def _format(value: Any) -> str:
    if isinstance(value, list):
        return ", ".join(_format(v) for v in value)
    if isinstance(value, bool):
        return ".true." if value else ".false."
    if isinstance(value, str):
        return "'" + value.replace("'", "''") + "'"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def write(
    path: str | Path,
    values: Values,
    schema: Schema,
    title: str,
    group_docs: dict[str, str] | None = None,
) -> None:
    """Write a fully resolved, commented namelist file (atomically)."""
    path = Path(path)
    docs = {**GROUP_DOCS, **(group_docs or {})}
    stamp = datetime.datetime.now().strftime("%Y-%m-%d %H:%M")
    lines = [
        f"! {title}",
        f"! written by grsph on {stamp}; every key is shown, with its default if not set",
        "",
    ]
    for g, keys in schema.items():
        lines.append(f"! {docs.get(g, g)}")
        lines.append(f"&{g}")
        width = max(len(f"{k} = {_format(values[g][k])}") for k in keys)
        for k, key in keys.items():
            assignment = f"{k} = {_format(values[g][k])}"
            units = f" [{key.units}]" if key.units else ""
            lines.append(f"    {assignment:<{width}}    ! {key.doc}{units}; {key.allowed()}")
        lines.append("/")
        lines.append("")
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("\n".join(lines))
    tmp.replace(path)


def markdown_table(schema: Schema, group_docs: dict[str, str] | None = None) -> str:
    """A Markdown table of every key: group, name, default, units, allowed values and meaning."""
    docs = {**GROUP_DOCS, **(group_docs or {})}
    rows = ["| group | key | default | units | allowed | meaning |", "|---|---|---|---|---|---|"]
    for g, keys in schema.items():
        for k, key in keys.items():
            default = _format(list(key.default) if key.multi else key.default)
            allowed = key.allowed().replace("|", "\\|")
            rows.append(
                f"| &{g} ({docs.get(g, g)}) | `{k}` | `{default}` | {key.units} | {allowed} | {key.doc} |"
            )
    return "\n".join(rows)
