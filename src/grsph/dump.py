"""HDF5 dumps in the PHANTOM-HDF5 layout (``header/``, ``particles/``, ``sinks/``) plus the GR
fields and every run parameter; documented in docs/dumps.md.

Files are written to ``NAME.tmp`` and renamed, so a dump on disk is always complete; a write
that fails (full disk, file-size limit, read-only directory) removes its ``.tmp`` and raises
DumpError naming the file and the reason. Arrays are stored in float64 (h too, unlike PHANTOM's
float32), so that a run restarted from a dump continues bit for bit. A dump is checked as it is
read: every dataset and header key a run needs, arrays of one length, finite values, positive
masses and, for gas, positive rho* and entropy; each fault is a DumpError naming the dataset.
"""

from __future__ import annotations

import errno
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from grsph.particles import FLUID, FLUID_DTYPE, NTYPES, VECTORS, Particles

FORMAT_VERSION = 2  #: 2: the run parameters as attributes of params/GROUP (1: as datasets)
READABLE_VERSIONS = (1, 2)
FILEIDENT = "FT:grsph:0.1.0 (gr)"
_DUMP_NAME = re.compile(r"^(?P<prefix>.+)_(?P<num>\d{5})\.h5$")


class DumpError(ValueError):
    """A file that is not a readable grsph dump, or a dump that cannot be written."""


def os_reason(exc: BaseException) -> str:
    """The reason of a failed file operation in a few words: the strerror of its errno (h5py puts
    the errno in its message, sometimes only in the exception the one raised replaced), else the
    first line of the message."""
    chain: BaseException | None = exc
    while chain is not None:
        code = getattr(chain, "errno", None)
        if not code:
            m = re.search(r"errno = (\d+)", str(chain))
            code = int(m[1]) if m else None
        if code:
            limit = " (a file-size limit: ulimit -f)" if code == errno.EFBIG else ""
            return os.strerror(code) + limit
        chain = chain.__cause__ or chain.__context__
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


def dump_name(prefix: str | Path, num: int) -> Path:
    """NAME_00000.h5 style file name."""
    return Path(f"{prefix}_{num:05d}.h5")


def split_dump_name(path: str | Path) -> tuple[Path, int]:
    """(prefix, number) of a dump file name such as run/orbit_00012.h5."""
    path = Path(path)
    m = _DUMP_NAME.match(path.name)
    if not m:
        raise DumpError(f"{path}: dump names must look like NAME_00012.h5")
    return path.with_name(m["prefix"]), int(m["num"])


def latest_dump(prefix: str | Path) -> Path:
    """The highest-numbered dump PREFIX_NNNNN.h5."""
    found = dump_numbers(prefix)
    if not found:
        raise DumpError(f"no dumps {prefix}_NNNNN.h5 found")
    return found[max(found)]


@dataclass
class Dump:
    """A dump in memory: header scalars (with units), particle arrays and run parameters."""

    header: dict[str, Any]
    particles: Particles
    params: dict[str, dict[str, Any]] = field(default_factory=dict)

    @property
    def time(self) -> float:
        """Simulation time [GM/c^3]."""
        return float(self.header["time"])

    def __getattr__(self, name: str) -> np.ndarray:
        # d.xyz, d.vxyz, d.pxyz, d.h, d.itype, d.mass: the particle arrays
        if name in ("header", "particles", "params"):
            raise AttributeError(name)
        try:
            return getattr(self.particles, name)
        except AttributeError:
            raise AttributeError(f"Dump has no field {name!r}") from None


CODE_UNITS = {"udist": 1.0, "umass": 1.0, "utime": 1.0, "umagfd": 1.0}
"""The header units of a Minkowski scene: code units (c = 1, lengths in the scene's own unit), so
that a reader converting to cgs (plonk) leaves the values as they are."""


GG_CGS, C_CGS, MSUN_CGS = 6.672041e-8, 2.997924e10, 1.9891e33  #: PHANTOM's G, c and M_sun (cgs)


def units_cgs(mbh_msun: float | None = None, umass_g: float | None = None) -> dict[str, float]:
    """udist, umass, utime (cgs) for code units G = c = M = 1 with M = mbh_msun solar masses (or
    umass_g grams)."""
    umass = umass_g if umass_g is not None else float(mbh_msun) * MSUN_CGS
    udist = GG_CGS * umass / C_CGS**2
    return {"udist": udist, "umass": umass, "utime": udist / C_CGS, "umagfd": 1.0}


def write_dump(path: str | Path, dump: Dump) -> Path:
    """Write ``dump`` atomically to ``path``; on failure nothing is left and DumpError says why."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        _write_hdf5(tmp, dump)
        tmp.replace(path)
    except (OSError, RuntimeError) as exc:  # h5py raises OSError, and RuntimeError on a close
        tmp.unlink(missing_ok=True)
        raise DumpError(f"{path}: cannot write the dump: {os_reason(exc)}") from exc
    return path


def _write_hdf5(tmp: Path, dump: Dump) -> None:
    p = dump.particles
    with h5py.File(tmp, "w") as f:
        hdr = f.create_group("header")
        counts = {  # from the particles themselves, whatever a header carried over says
            "fileident": FILEIDENT,
            "grsph_format_version": FORMAT_VERSION,
            "nparttot": p.n,
            "ntypes": NTYPES,
            "npartoftype": p.npartoftype,
            "massoftype": p.massoftype,
        }
        from_params = {  # the run's own values, whatever a header carried over says
            key: dump.params[group][key]
            for group, key in (("eos", "gamma"), ("eos", "ieos"), ("density", "hfact"))
            if key in dump.params.get(group, {})
        }
        standard = {
            "nptmass": 0,
            "ndustsmall": 0,
            "ndustlarge": 0,
            "idust": 7,
            "hfact": 1.2,
            "gamma": 1.0,
            "ieos": 11,
            **units_cgs(1.0),
        }
        for key, value in {**standard, **dump.header, **from_params, **counts}.items():
            hdr.create_dataset(key, data=value)
        parts = f.create_group("particles")
        parts.create_dataset("xyz", data=p.xyz)
        parts.create_dataset("vxyz", data=p.vxyz)
        parts.create_dataset("pxyz", data=p.pxyz)
        parts.create_dataset("h", data=p.h)
        parts.create_dataset("itype", data=p.itype)
        for name, arr in (p.fluid or {}).items():
            parts.create_dataset(name, data=arr)
        f.create_group("sinks")
        prm = f.create_group("params")
        for group, keys in dump.params.items():
            g = prm.create_group(group)
            for key, value in keys.items():  # attributes: a tenth of a dataset's cost to write
                g.attrs[key] = value
        f.flush()
        os.fsync(f.id.get_vfd_handle())


def _plain(value: Any) -> Any:
    """A value read from HDF5 as Python's: str for bytes, arrays as they are, scalars unwrapped."""
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.ndarray):
        return value
    return value.item() if hasattr(value, "item") else value


def _value(ds: h5py.Dataset) -> Any:
    return _plain(ds[()])


def read_dump(path: str | Path) -> Dump:
    """Read a grsph dump: ``d.header`` (with ``time``, ``udist``...), ``d.xyz`` and the other arrays,
    ``d.params`` (the run parameters it was written with). Raises DumpError naming the file and
    the dataset for anything a run could not start from (module header)."""
    path = Path(path)
    if not path.is_file():
        raise DumpError(f"{path}: no such dump")
    try:
        with h5py.File(path, "r") as f:
            if "header" not in f or "particles" not in f:
                raise DumpError(f"{path}: not a grsph dump (no header/ or particles/ group)")
            header = {k: _value(v) for k, v in f["header"].items()}
            version = header.get("grsph_format_version")
            if version not in READABLE_VERSIONS:
                raise DumpError(
                    f"{path}: dump format version {version}, this grsph reads "
                    f"{', '.join(map(str, READABLE_VERSIONS))}"
                )
            for key in REQUIRED_HEADER:
                if key not in header:
                    raise DumpError(f"{path}: header/{key} is missing")
            parts = f["particles"]
            arrays = {name: parts[name][()] for name in (*BASE_ARRAYS, *FLUID) if name in parts}
            params = {  # attributes (format 2), datasets (format 1)
                g: {
                    **{k: _value(v) for k, v in grp.items()},
                    **{k: _plain(v) for k, v in grp.attrs.items()},
                }
                for g, grp in f.get("params", {}).items()
            }
    except OSError as exc:
        raise DumpError(f"{path}: cannot read as HDF5 ({os_reason(exc)})") from exc
    p = _particles(path, header, arrays)
    for g in params.values():
        for k, v in g.items():
            if isinstance(v, np.ndarray):
                g[k] = v.tolist()
    return Dump(header, p, params)


#: header keys and particle datasets every dump must hold (the fluid's: particles.FLUID, if any)
REQUIRED_HEADER = ("time", "nparttot", "massoftype")
BASE_ARRAYS = (*VECTORS, "h", "itype")
#: fluid fields a dump may lack (dumps written before the field existed): read as zeros
OPTIONAL_FLUID = ("phi", "ibin")


def _particles(path: Path, header: dict, arrays: dict[str, np.ndarray]) -> Particles:
    """The particles of a dump, after checking what a run relies on (module header)."""
    n = int(header["nparttot"])
    if n <= 0:
        raise DumpError(f"{path}: holds no particles (header/nparttot = {n})")
    fluid_names = [name for name in FLUID if name in arrays]
    if fluid_names:
        for name in OPTIONAL_FLUID:
            arrays.setdefault(name, np.zeros(n, dtype=FLUID_DTYPE[name]))
    needed = [*BASE_ARRAYS, *(FLUID if fluid_names else ())]
    for name in needed:
        if name not in arrays:
            kind = "a fluid dump" if fluid_names else "a dump"
            raise DumpError(
                f"{path}: particles/{name} is missing ({kind} needs {', '.join(needed)})"
            )
        arr = arrays[name]
        shape = (n, 3) if name in VECTORS or FLUID.get(name) == 3 else (n,)
        if arr.shape != shape:
            raise DumpError(
                f"{path}: particles/{name} has shape {arr.shape}, expected {shape} "
                f"(header/nparttot = {n})"
            )
        if arr.dtype.kind == "f" and not np.isfinite(arr).all():
            i = int(np.flatnonzero(~np.isfinite(arr.reshape(n, -1)).all(axis=1))[0])
            raise DumpError(f"{path}: particles/{name} of particle {i} is {arr[i]} (not finite)")
    itype = arrays["itype"]
    if itype.min() < 1 or itype.max() > NTYPES:
        i = int(np.flatnonzero((itype < 1) | (itype > NTYPES))[0])
        raise DumpError(
            f"{path}: particles/itype of particle {i} is {itype[i]}, expected 1..{NTYPES}"
        )
    massoftype = np.asarray(header["massoftype"], dtype=np.float64)
    if massoftype.shape != (NTYPES,):
        raise DumpError(
            f"{path}: header/massoftype has {massoftype.size} entries, expected {NTYPES}"
        )
    for t in np.unique(itype):
        if not (massoftype[t - 1] > 0 and np.isfinite(massoftype[t - 1])):
            raise DumpError(
                f"{path}: header/massoftype[{t - 1}] = {massoftype[t - 1]}: particles of type {t} "
                "need a finite mass > 0"
            )
    h = arrays["h"]
    if (h == 0).any():
        i = int(np.flatnonzero(h == 0)[0])
        raise DumpError(
            f"{path}: particles/h of particle {i} is 0 (expected > 0, or < 0 for an accreted particle)"
        )
    live = h > 0
    if fluid_names:
        ibin = arrays["ibin"]
        checks = [
            ("rhostar", "rho*", "> 0", arrays["rhostar"] > 0),
            ("ibin", "the timestep bin", "in 0..30", (ibin >= 0) & (ibin <= 30)),
        ]
        if header.get("ien_type") == "entropy":
            # K = 0 is cold gas; K < 0 has no meaning, except at round-off: a cold particle's K
            # takes sums of terms that cancel (measured -1e-20 in the cold gas of the blast wave)
            en = arrays["en"]
            floor = -1e-12 * float(np.max(np.abs(en[live]), initial=0.0))
            checks.append(("en", "the entropy K", f">= 0 (to round-off, {floor:.3g})", en >= floor))
        for name, what, bound, good in checks:
            bad = live & ~good
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                raise DumpError(
                    f"{path}: particles/{name} of live particle {i} is {arrays[name][i]}: {what} "
                    f"must be {bound}"
                )
    fluid = {name: arrays[name] for name in FLUID} if fluid_names else None
    return Particles(*(arrays[name] for name in BASE_ARRAYS), massoftype=massoftype, fluid=fluid)


def dump_time(path: str | Path) -> float:
    """The time of a dump, read from its header alone."""
    try:
        with h5py.File(path, "r") as f:
            return float(f["header/time"][()])
    except (OSError, KeyError) as exc:
        raise DumpError(f"{path}: cannot read its time ({os_reason(exc)})") from exc


def dump_numbers(prefix: str | Path) -> dict[int, Path]:
    """The dumps PREFIX_NNNNN.h5 on disk, by number."""
    prefix = Path(prefix)
    found = prefix.parent.glob(f"{prefix.name}_[0-9][0-9][0-9][0-9][0-9].h5")
    return dict(sorted((split_dump_name(path)[1], path) for path in found))
