"""PHANTOM's native dump format (the binary files splash and sarracen.read_phantom read), both ways.

The format (PHANTOM's utils_dumpfiles.f90; Price et al. 2018, PASA 35, e031, and PHANTOM's
documentation "dumpfile"): Fortran unformatted sequential records, each framed by its length in
bytes (4-byte markers, native little-endian here):

1. the capture pattern: int 60769, real 60878.0, int 60878, int iversion = 1, int 690706 (it
   tells a reader the sizes of the default int and real: 4 and 8 bytes here);
2. the file identifier, 100 characters ('F' full dump, 'T' tagged; "Phantom" must appear);
3. the header: for each of the 8 data types (int, int*1, int*2, int*4, int*8, real, real*4,
   real*8) a record with the count n, then if n > 0 a record of n 16-character tags and one
   of the n values (an array such as massoftype is one tag repeated);
4. the count of array blocks (2 per MPI block here: particles, sinks), then per block a record
   with its length (int*8) and the number of arrays of each data type (8 ints);
5. per block, the arrays type by type, each a record with its tag and one with its values.

A grsph dump written this way carries what PHANTOM's GR build writes (x, y, z, h, vx, vy, vz, u,
px, py, pz, entropy = the evolved energy variable, "dens prim"; PHANTOM's header with hfact,
massoftype, gamma, the units) plus grsph's own state (rhostar, omega, pr, w, the last forces,
phi, ibin) and header keys (imetric, spin, mass1, accradius1, ien_type, ikernel), which PHANTOM
skips, so that a file converted back restarts exactly. A PHANTOM GR dump, which does not record
its metric, is converted with the metric given by the user and its conserved variables rebuilt
from the primitive ones, as PHANTOM itself does when it starts.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

import numpy as np

from grsph.dump import CODE_UNITS, FILEIDENT, Dump, DumpError, os_reason, units_cgs
from grsph.particles import ITYPE_BOUNDARY, ITYPE_GAS, NTYPES, Particles

LENTAG = 16
LENID = 100
INT1, INT2, IVERSION, INT3 = 60769, 60878, 1, 690706
#: PHANTOM's data types in file order (i_int ... i_real8), as numpy types
DATATYPES: tuple[type[np.generic], ...] = (
    np.int32, np.int8, np.int16, np.int32, np.int64, np.float64, np.float32, np.float64,
)  # fmt: skip
TYPE_NAMES = ("int", "int*1", "int*2", "int*4", "int*8", "real", "real*4", "real*8")
I_INT, I_INT1, I_INT4, I_INT8, I_REAL, I_REAL8 = 0, 1, 3, 4, 5, 7
#: PHANTOM's metric numbers (metric_*.f90: imetric) and energy variables (part.F90: ien_*)
IMETRIC = {"minkowski": 1, "schwarzschild": 2, "kerr": 3, "kerrschild": 4}
IEN_TYPE = {"entropy": 1, "energy": 2}
IKERNEL = {"cubic": 1, "quintic": 2, "wendlandc4": 3}  #: grsph's own numbering (kernel.f90)
#: grsph fluid fields written as extra arrays (tag -> grsph name); fxyz as three arrays
EXTRA_ARRAYS = {
    "rhostar": "rhostar",
    "omega": "omega",
    "pr": "pr",
    "w": "w",
    "den": "den",
    "phi": "phi",
}


@dataclass
class PhantomFile:
    """A PHANTOM dump in memory: its identifier, header entries and particle and sink arrays.

    ``header`` holds (data type, tag, values) in file order; ``arrays``/``sinks`` tag -> (data
    type, values) of block 1 (particles) and block 2 (sinks)."""

    fileident: str
    header: list[tuple[int, str, np.ndarray]] = field(default_factory=list)
    arrays: dict[str, tuple[int, np.ndarray]] = field(default_factory=dict)
    sinks: dict[str, tuple[int, np.ndarray]] = field(default_factory=dict)

    def add(self, itype: int, tag: str, values) -> None:
        """Add header entries (one tag for all of ``values``)."""
        self.header.append((itype, tag, np.atleast_1d(np.asarray(values, DATATYPES[itype]))))

    def value(self, tag: str, default=None):
        """The header value(s) of ``tag``: the first data type that has it, a scalar when one."""
        for _, t, values in self.header:
            if t == tag:
                return values[0] if len(values) == 1 else values
        return default

    def has(self, tag: str) -> bool:
        return any(t == tag for _, t, _ in self.header)


# --- records -------------------------------------------------------------------------------


def _write_record(f: BinaryIO, *parts: bytes) -> None:
    body = b"".join(parts)
    marker = struct.pack("<i", len(body))
    f.write(marker + body + marker)


def _read_record(f: BinaryIO, path: Path, what: str) -> bytes:
    head = f.read(4)
    if len(head) < 4:
        raise DumpError(f"{path}: ends before {what} (truncated PHANTOM dump?)")
    (n,) = struct.unpack("<i", head)
    body = f.read(n)
    tail = f.read(4)
    if n < 0 or len(body) < n or tail != head:
        raise DumpError(f"{path}: record of {what} is damaged (length markers do not match)")
    return body


def _tags(tags: list[str]) -> bytes:
    for t in tags:
        if len(t) > LENTAG or not t.isascii():
            raise DumpError(f"PHANTOM tag {t!r} must be at most {LENTAG} ASCII characters")
    return b"".join(t.ljust(LENTAG).encode("ascii") for t in tags)


def write_phantom(path: str | Path, pf: PhantomFile) -> Path:
    """Write ``pf`` to ``path`` (atomically: NAME.tmp renamed; on failure nothing is left)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "wb") as f:
            _write_record(
                f,
                struct.pack("<i", INT1),
                struct.pack("<d", float(INT2)),
                struct.pack("<iii", INT2, IVERSION, INT3),
            )
            _write_record(f, pf.fileident[:LENID].ljust(LENID).encode("ascii"))
            for k, dtype in enumerate(DATATYPES):
                entries = [(t, v) for i, t, v in pf.header if i == k]
                tags = [t for t, v in entries for _ in v]
                _write_record(f, struct.pack("<i", len(tags)))
                if tags:
                    _write_record(f, _tags(tags))
                    _write_record(
                        f, np.concatenate([v for _, v in entries]).astype(dtype).tobytes()
                    )
            blocks = (pf.arrays, pf.sinks)
            _write_record(f, struct.pack("<i", len(blocks)))
            for block in blocks:
                lengths = {len(v) for _, v in block.values()}
                if len(lengths) > 1:
                    raise DumpError(
                        f"{path}: arrays of one block differ in length: {sorted(lengths)}"
                    )
                nums = [sum(1 for i, _ in block.values() if i == k) for k in range(len(DATATYPES))]
                _write_record(
                    f, struct.pack("<q", lengths.pop() if lengths else 0), struct.pack("<8i", *nums)
                )
            for block in blocks:
                for k, dtype in enumerate(DATATYPES):
                    for tag, (i, values) in block.items():
                        if i == k:
                            _write_record(f, _tags([tag]))
                            _write_record(f, np.ascontiguousarray(values, dtype).tobytes())
        tmp.replace(path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise DumpError(f"{path}: cannot write the PHANTOM dump: {os_reason(exc)}") from exc
    except DumpError:
        tmp.unlink(missing_ok=True)
        raise
    return path


def read_phantom(path: str | Path) -> PhantomFile:
    """Read a PHANTOM full dump (default int of 4 bytes, default real of 8 or 4, this machine's
    byte order, any number of MPI blocks: their particles are joined in order)."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            return _read(f, path)
    except OSError as exc:
        raise DumpError(f"{path}: cannot read: {os_reason(exc)}") from exc


def _read(f: BinaryIO, path: Path) -> PhantomFile:
    head = f.read(4)
    if len(head) < 4 or struct.unpack("<i", head)[0] not in (20, 24):
        raise DumpError(f"{path}: not a PHANTOM dump (no capture pattern at its start)")
    f.seek(0)
    capture = _read_record(f, path, "the capture pattern")
    if len(capture) == 24:
        i1, r1, i2, _iversion, i3 = struct.unpack("<idiii", capture)
        real_default = np.float64
    elif len(capture) == 20:
        i1, r1, i2, _iversion, i3 = struct.unpack("<ifiii", capture)
        real_default = np.float32
    else:
        raise DumpError(f"{path}: not a PHANTOM dump (first record of {len(capture)} bytes)")
    if (i1, i2, i3) != (INT1, INT2, INT3) or r1 != float(INT2):
        raise DumpError(
            f"{path}: not a PHANTOM dump of this machine's byte order (capture pattern {i1}, {r1}, {i2}, {i3})"
        )
    fileident = _read_record(f, path, "the file identifier").decode("ascii", "replace").strip()
    if not fileident.startswith("F"):
        raise DumpError(
            f"{path}: a small dump ({fileident[:2]}: single precision, no velocities or u); convert a full dump"
        )
    if fileident[1:2] != "T":
        raise DumpError(
            f"{path}: an untagged (pre-2016) PHANTOM dump; re-write it with a recent PHANTOM"
        )
    types = list(DATATYPES)
    types[I_REAL] = real_default
    pf = PhantomFile(fileident)
    for k, dtype in enumerate(types):
        (n,) = struct.unpack("<i", _read_record(f, path, f"the {TYPE_NAMES[k]} header count"))
        if n <= 0:
            continue
        raw = _read_record(f, path, f"the {TYPE_NAMES[k]} header tags")
        tags = [
            raw[j * LENTAG : (j + 1) * LENTAG].decode("ascii", "replace").strip() for j in range(n)
        ]
        values = np.frombuffer(_read_record(f, path, f"the {TYPE_NAMES[k]} header values"), dtype)
        if len(values) != n:
            raise DumpError(f"{path}: {n} {TYPE_NAMES[k]} header tags but {len(values)} values")
        j = 0
        while j < n:  # consecutive repeats of a tag are one array (npartoftype, massoftype)
            m = j + 1
            while m < n and tags[m] == tags[j]:
                m += 1
            pf.header.append((k, tags[j], values[j:m].copy()))
            j = m
    (nblockarrays,) = struct.unpack("<i", _read_record(f, path, "the number of array blocks"))
    nmpi = int(pf.value("nblocks", 1))
    if nblockarrays < 1 or nmpi < 1 or nblockarrays % nmpi:
        raise DumpError(f"{path}: {nblockarrays} array blocks for nblocks = {nmpi} MPI blocks")
    per = nblockarrays // nmpi
    for _ in range(nmpi):
        heads = []
        for b in range(per):
            rec = _read_record(f, path, f"the header of array block {b + 1}")
            number, *nums = struct.unpack("<q8i", rec[:40])
            heads.append((number, nums))
        for b, (number, nums) in enumerate(heads):
            target = pf.sinks if b == 1 else pf.arrays  # block 2 holds the sinks (as splash reads)
            for k, dtype in enumerate(types):
                for _ in range(nums[k]):
                    tag = (
                        _read_record(f, path, f"an array tag of block {b + 1}")
                        .decode("ascii", "replace")
                        .strip()
                    )
                    values = np.frombuffer(_read_record(f, path, f"array {tag!r}"), dtype)
                    if len(values) != number:
                        raise DumpError(
                            f"{path}: array {tag!r} has {len(values)} values, its block {number}"
                        )
                    if b == 1 and tag in target:
                        continue  # each MPI block repeats the sinks
                    old = target.get(tag)
                    target[tag] = (
                        k,
                        values.copy() if old is None else np.concatenate([old[1], values]),
                    )
    return pf


# --- grsph dumps <-> PHANTOM files ------------------------------------------------------------


def to_phantom(d: Dump) -> PhantomFile:
    """The PHANTOM file of grsph dump d (GR fields and grsph's extra state included)."""
    hdr, p, prm = d.header, d.particles, d.params
    n = p.n
    pf = PhantomFile(f"FT:Phantom:grsph (hydro+gr): {FILEIDENT}")
    counts = p.npartoftype.astype(np.int64)
    periodic = np.asarray(hdr.get("periodic", np.zeros(3)), int) != 0
    for tag, value in (
        ("nparttot", n), ("ntypes", NTYPES), ("npartoftype", counts), ("nblocks", 1), ("nptmass", 0),
        ("ndustlarge", 0), ("ndustsmall", 0), ("idust", 7), ("idtmax_n", 1), ("idtmax_frac", 0),
        ("idumpfile", 0), ("majorv", 2025), ("minorv", 0), ("microv", 0), ("isink", 0),
        ("imetric", IMETRIC[str(hdr["metric"])]),
        ("ien_type", IEN_TYPE[str(prm.get("cons2prim", {}).get("ien_type", hdr.get("ien_type", "entropy")))]),
        ("ikernel", IKERNEL[str(prm.get("kernel", {}).get("kernel", "cubic"))]),
        ("ndim", int(hdr.get("ndim", 3))), ("periodic", periodic.astype(int)),
    ):  # fmt: skip
        pf.add(I_INT, tag, value)
    for tag, value in (("nparttot", n), ("ntypes", NTYPES), ("npartoftype", counts)):
        pf.add(I_INT8, tag, value)
    pf.add(I_INT4, "iexternalforce", 1)  # PHANTOM's iext_gr
    pf.add(I_INT4, "ieos", int(hdr.get("ieos", 11)))
    ts, visc, eos = prm.get("timestep", {}), prm.get("viscosity", {}), prm.get("eos", {})
    gamma = float(eos.get("gamma", hdr.get("gamma", 5.0 / 3.0)))
    xmin = np.asarray(hdr.get("xmin", np.zeros(3)), float)
    xmax = np.asarray(hdr.get("xmax", np.zeros(3)), float)
    reals = [
        ("time", d.time), ("dtmax", float(prm.get("run", {}).get("dtmax", 0.0))), ("rhozero", 0.0),
        ("hfact", float(hdr.get("hfact", 1.2))), ("tolh", float(prm.get("density", {}).get("tolh", 1e-4))),
        ("C_cour", float(ts.get("C_cour", 0.3))), ("C_force", float(ts.get("C_force", 0.25))),
        ("alpha", float(visc.get("alpha", 1.0))), ("alphau", float(visc.get("alphau", 0.1))),
        ("alphaB", 0.0), ("massoftype", p.massoftype), ("Bextx", 0.0), ("Bexty", 0.0), ("Bextz", 0.0),
        ("dum", 0.0),
    ]  # fmt: skip
    if periodic.any() or "xmin" in hdr:  # PHANTOM reads the box only when it is periodic
        reals += [(t, v) for t, v in zip(("xmin", "xmax", "ymin", "ymax", "zmin", "zmax"),
                                        np.column_stack([xmin, xmax]).ravel(), strict=True)]  # fmt: skip
    reals += [
        ("get_conserv", 1.0), ("mtot_in", 0.0), ("etot_in", 0.0), ("angtot_in", 0.0), ("totmom_in", 0.0),
        ("gamma", gamma), ("RK2", 0.0), ("polyk2", 0.0), ("qfacdisc", 0.75), ("qfacdisc2", 0.75),
        ("cs_min", 0.0), ("spin", float(hdr["spin"])), ("mass1", float(hdr["mass1"])),
        ("accradius1", float(hdr.get("accradius1", 0.0))), ("beta", float(visc.get("beta", 1.0))),
    ]  # fmt: skip
    for tag, value in reals:
        pf.add(I_REAL, tag, value)
    units = {tag: float(hdr.get(tag, CODE_UNITS[tag])) for tag in CODE_UNITS}
    code_units = all(units[t] == 1.0 for t in ("udist", "umass", "utime"))
    if code_units:  # PHANTOM's GR build wants G = c = 1: a mass unit of 1 g, as its srblast
        units = {**units_cgs(umass_g=1.0), "umagfd": units["umagfd"]}
    pf.add(I_INT, "code_units", int(code_units))
    for tag in ("udist", "umass", "utime", "umagfd"):
        pf.add(I_REAL8, tag, units[tag])
    for tag, value in carried_header(hdr).items():
        pf.add(I_INT if np.issubdtype(value.dtype, np.integer) else I_REAL, tag, value)
    a = pf.arrays
    if np.any(p.itype != 1):
        a["itype"] = (I_INT1, p.itype)
    a["iorig"] = (I_INT8, np.arange(1, n + 1, dtype=np.int64))  # PHANTOM's particle IDs
    for k, c in enumerate("xyz"):
        a[c] = (I_REAL, p.xyz[:, k])
    a["h"] = (I_REAL, p.h)  # real*8 (PHANTOM writes real*4 and reads either) so restarts are exact
    for k, c in enumerate("xyz"):
        a[f"v{c}"] = (I_REAL, p.vxyz[:, k])
    fl = p.fluid
    a["u"] = (I_REAL, fl["u"] if fl is not None else np.zeros(n))
    for k, c in enumerate("xyz"):
        a[f"p{c}"] = (I_REAL, p.pxyz[:, k])
    if fl is not None:
        a["entropy"] = (I_REAL, fl["en"])
        a["dens prim"] = (I_REAL, fl["dens"])
        for tag, name in EXTRA_ARRAYS.items():
            a[tag] = (I_REAL, fl[name])
        for k, c in enumerate("xyz"):
            a[f"f{c}"] = (I_REAL, fl["fxyz"][:, k])
        a["ibin"] = (I_INT1, fl["ibin"])
    return pf


#: PHANTOM's own header entries (fill_header, write_headeropts_eos) and grsph's records for them
PHANTOM_KEYS = {
    "nblocks", "idtmax_n", "idtmax_frac", "idumpfile", "majorv", "minorv", "microv", "isink",
    "imetric", "ikernel", "iexternalforce", "dtmax", "rhozero", "tolh", "C_cour", "C_force",
    "alpha", "alphau", "alphaB", "Bextx", "Bexty", "Bextz", "dum", "ymin", "ymax", "zmin",
    "zmax", "get_conserv", "mtot_in", "etot_in", "angtot_in", "totmom_in", "RK2", "polyk2",
    "qfacdisc", "qfacdisc2", "cs_min", "beta",
}  # fmt: skip
#: header keys written from the dump's own meaning (not carried over as they are)
WRITTEN = {
    "nparttot", "ntypes", "npartoftype", "massoftype", "time", "hfact", "gamma", "ieos",
    "ien_type", "metric", "spin", "mass1", "accradius1", "udist", "umass", "utime", "umagfd",
    "ndim", "periodic", "xmin", "xmax", "fileident", "grsph_format_version", "nptmass",
    "ndustsmall", "ndustlarge", "idust", "code_units",
}  # fmt: skip


def carried_header(hdr: dict) -> dict[str, np.ndarray]:
    """The dump's other numeric header entries (dtnext, the bins' clock, the scene's values),
    written as PHANTOM header entries of their own so that the file converts back exactly;
    strings (the scene's name) and keys longer than a tag cannot be."""
    out = {}
    for key, value in hdr.items():
        arr = np.atleast_1d(np.asarray(value))
        if key in WRITTEN or len(key) > LENTAG or arr.ndim != 1 or len(arr) > 64:
            continue
        if np.issubdtype(arr.dtype, np.bool_):
            arr = arr.astype(np.int32)
        if np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating):
            out[key] = arr
    return out


def grsph_header_keys(pf: PhantomFile) -> bool:
    """Whether the file was written by grsph (it then records its metric and energy variable)."""
    return pf.has("imetric") and pf.has("ien_type")


def from_phantom(
    pf: PhantomFile,
    path: Path,
    metric: str | None = None,
    spin: float | None = None,
    kernel: str | None = None,
) -> tuple[dict, Particles, dict[str, dict]]:
    """(header, particles, run settings) of a grsph dump from a PHANTOM file. The metric, spin
    and kernel come from the arguments, else from grsph's keys in the file; a file from PHANTOM
    itself needs ``metric`` (and ``spin`` for Kerr). With grsph's whole state in the file it is
    restored exactly; otherwise p_i, rho* and the energy variable are rebuilt from v, rho, u."""
    from grsph import core

    inv = {v: k for k, v in IMETRIC.items()}
    if metric is None:
        if not pf.has("imetric"):
            raise DumpError(
                f"{path}: a PHANTOM dump does not record its metric: give --metric (and --spin)"
            )
        metric = inv.get(int(pf.value("imetric")))
        if metric is None:
            raise DumpError(
                f"{path}: imetric = {pf.value('imetric')} is not one grsph has ({IMETRIC})"
            )
    if metric not in IMETRIC:
        raise DumpError(f"{path}: unknown metric {metric!r}; expected one of {', '.join(IMETRIC)}")
    spin = float(pf.value("spin", 0.0)) if spin is None else float(spin)
    if kernel is None:
        kernel = {v: k for k, v in IKERNEL.items()}.get(int(pf.value("ikernel", 1)), "cubic")
    a = pf.arrays
    if pf.sinks or int(pf.value("nptmass", 0)) > 0:
        raise DumpError(
            f"{path}: holds {int(pf.value('nptmass', 0))} sink particles; grsph has none (the hole is the metric)"
        )
    for tag in ("x", "y", "z", "h", "vx", "vy", "vz"):
        if tag not in a:
            raise DumpError(f"{path}: PHANTOM dump has no array {tag!r}")
    n = len(a["x"][1])
    massoftype = np.zeros(NTYPES)
    mt = np.atleast_1d(pf.value("massoftype", np.zeros(NTYPES)))
    massoftype[: min(NTYPES, len(mt))] = mt[:NTYPES]
    itype = a["itype"][1].astype(np.int8) if "itype" in a else np.ones(n, np.int8)
    other = sorted(set(np.unique(itype)) - {ITYPE_GAS, ITYPE_BOUNDARY})
    if other:
        raise DumpError(
            f"{path}: particles of itype {other}; grsph has gas (1) and boundary (3) particles only"
        )
    col = lambda *tags: np.column_stack([a[t][1].astype(np.float64) for t in tags])  # noqa: E731
    xyz, vxyz = col("x", "y", "z"), col("vx", "vy", "vz")
    pxyz = col("px", "py", "pz") if all(t in a for t in ("px", "py", "pz")) else np.zeros((n, 3))
    p = Particles(xyz, vxyz, pxyz, a["h"][1].astype(np.float64), itype, massoftype)
    ieos = int(pf.value("ieos", 2))
    gamma = float(pf.value("gamma", 5.0 / 3.0))
    ien_type = {v: k for k, v in IEN_TYPE.items()}.get(int(pf.value("ien_type", 1)), "entropy")
    fluid = ieos != 11
    if fluid:
        if "dens prim" not in a or "u" not in a:
            raise DumpError(
                f"{path}: not a GR dump ('dens prim' and 'u' are missing): grsph reads PHANTOM's GR dumps"
            )
        p.add_fluid()
        f = p.fluid
        f["dens"][:] = a["dens prim"][1]
        f["u"][:] = a["u"][1]
        exact = grsph_header_keys(pf) and all(
            t in a for t in (*EXTRA_ARRAYS, "entropy", "fx", "fy", "fz", "ibin")
        )
        if exact:
            f["en"][:] = a["entropy"][1]
            for tag, name in EXTRA_ARRAYS.items():
                f[name][:] = a[tag][1]
            f["fxyz"][:] = col("fx", "fy", "fz")
            f["ibin"][:] = a["ibin"][1]
        else:
            live = p.h > 0
            f["pr"][:] = (gamma - 1) * f["dens"] * f["u"]
            f["w"][:] = (
                1
                + f["u"]
                + np.where(f["dens"] > 0, f["pr"] / np.where(f["dens"] > 0, f["dens"], 1), 0)
            )
            with core.saved_settings():
                core.set_metric(metric, 1.0, spin)
                core.set_eos(2, gamma)
                sub = {k: np.ascontiguousarray(v[live]) for k, v in f.items() if v.ndim == 1}
                xs, vs, ps = (np.ascontiguousarray(v[live]) for v in (p.xyz, p.vxyz, p.pxyz))
                core.prim2cons(
                    xs, vs, sub["dens"], sub["u"], ien_type, sub["rhostar"], ps, sub["en"]
                )
            p.pxyz[live] = ps
            f["rhostar"][live] = sub["rhostar"]
            f["en"][live] = sub["en"]
    periodic = np.atleast_1d(pf.value("periodic", np.zeros(3, int))).astype(np.int32)
    if not pf.has("periodic") and pf.has("xmin"):
        periodic = np.ones(3, np.int32)  # PHANTOM writes the box only when it is periodic
    header = {
        "time": float(pf.value("time", 0.0)),
        "nstep": 0,
        "metric": metric,
        "mass1": float(pf.value("mass1", 1.0)),
        "spin": spin,
        "accradius1": float(pf.value("accradius1", 0.0)),
        **{t: float(pf.value(t, 1.0)) for t in CODE_UNITS},
        "hfact": float(pf.value("hfact", 1.2)),
        "gamma": gamma,
        "ieos": ieos,
        "ien_type": ien_type,
        "converted_from": f"{path.name} ({pf.fileident[:60].strip()})",
    }
    if int(pf.value("code_units", 0)):  # a scene without physical scale, as grsph wrote it
        header |= CODE_UNITS
    if grsph_header_keys(pf):  # grsph's own entries back as they were
        for itype, tag, values in pf.header:
            if tag not in WRITTEN and tag not in PHANTOM_KEYS:
                value = values.astype(np.int64 if itype in (I_INT, I_INT4, I_INT8) else np.float64)
                header[tag] = value[0] if len(value) == 1 else value
    if fluid:
        header["ndim"] = int(pf.value("ndim", 3))
        header["periodic"] = periodic
        box = pf.has("xmin")
        header["xmin"] = np.array(
            [float(pf.value(t)) if box else 0.0 for t in ("xmin", "ymin", "zmin")]
        )
        header["xmax"] = np.array(
            [float(pf.value(t)) if box else 1.0 for t in ("xmax", "ymax", "zmax")]
        )
    settings = {
        "metric": {"metric": metric, "mass1": header["mass1"], "spin": spin},
        "eos": {"ieos": ieos, "gamma": gamma},
        "accretion": {"accradius1": header["accradius1"]},
    }
    if fluid:
        settings |= {
            "kernel": {"kernel": kernel},
            "density": {"hfact": header["hfact"], "tolh": float(pf.value("tolh", 1e-4))},
            "cons2prim": {"ien_type": ien_type},
            "viscosity": {
                "alpha": float(pf.value("alpha", 1.0)),
                "alphau": float(pf.value("alphau", 0.1)),
                "beta": float(pf.value("beta", 1.0)),
            },
            "timestep": {
                "C_cour": float(pf.value("C_cour", 0.3)),
                "C_force": float(pf.value("C_force", 0.25)),
            },
        }
    dtmax = float(pf.value("dtmax", 0.0))
    if dtmax > 0:
        settings["run"] = {"dtmax": dtmax}
    return header, p, settings


def phantom_name(dump_path: Path) -> Path:
    """PHANTOM's name for a dump: NAME_00012 (no suffix) for NAME_00012.h5."""
    return (
        dump_path.with_suffix("")
        if dump_path.suffix == ".h5"
        else dump_path.with_name(dump_path.name + ".phantom")
    )


def convert_to_phantom(dump_path: str | Path, out: str | Path | None = None) -> Path:
    """Write grsph dump ``dump_path`` as a PHANTOM dump (default name: phantom_name)."""
    from grsph.dump import read_dump

    dump_path = Path(dump_path)
    return write_phantom(out or phantom_name(dump_path), to_phantom(read_dump(dump_path)))


def convert_to_grsph(
    path: str | Path,
    out: str | Path | None = None,
    metric: str | None = None,
    spin: float | None = None,
    kernel: str | None = None,
) -> tuple[Path, Path | None]:
    """Write PHANTOM dump ``path`` as grsph dump ``out`` (default: NAME_NNNNN.h5 beside it, or
    NAME_00000.h5 when the name has no number) and the .in that continues it: NAME.in, or
    NAME-grsph.in when NAME.in exists (PHANTOM's own); returns (dump, .in, or None when both
    exist and are kept)."""
    from grsph import params
    from grsph.dump import Dump, dump_name, write_dump

    path = Path(path)
    pf = read_phantom(path)
    header, particles, settings = from_phantom(pf, path, metric, spin, kernel)
    if out is None:
        stem, _, num = path.name.rpartition("_")
        numbered = stem and num.isdigit()
        out = dump_name(
            path.with_name(stem if numbered else path.name), int(num) if numbered else 0
        )
    out = Path(out)
    prefix = (
        out.name.rpartition("_")[0] if out.name.endswith(".h5") and "_" in out.name else out.stem
    )
    raw: dict[str, dict] = {g: dict(v) for g, v in settings.items()}
    raw.setdefault("run", {})["dumpfile"] = out.name
    raw["run"].setdefault("tmax", header["time"] + 10 * raw["run"].get("dtmax", 10.0))
    values = params.validate(raw, params.RUN_SCHEMA, str(path))
    write_dump(out, Dump(header, particles, values))
    # NAME.in, unless one exists (a PHANTOM run's own .in, or the grsph run's): then NAME-grsph.in
    free = [
        f
        for f in (out.with_name(f"{prefix}.in"), out.with_name(f"{prefix}-grsph.in"))
        if not f.exists()
    ]
    if not free:
        return out, None
    infile = free[0]
    params.write(
        infile,
        values,
        params.RUN_SCHEMA,
        f"{infile.name}: run-time parameters of {path.name} converted from PHANTOM's format; run with 'grsph-run {infile.name}'",
    )
    return out, infile
