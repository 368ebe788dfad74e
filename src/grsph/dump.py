"""HDF5 dumps in the PHANTOM-HDF5 layout (``header/``, ``particles/``, ``sinks/``) plus the GR
fields and every run parameter; documented in docs/dumps.md.

Files are written to ``NAME.tmp`` and renamed, so a dump on disk is always complete. Arrays
are stored in float64 (h too, unlike PHANTOM's float32), so that a run restarted from a dump
continues bit for bit.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from grsph.particles import FLUID, NTYPES, Particles

FORMAT_VERSION = 1
FILEIDENT = "FT:grsph:0.1.0 (gr)"
_DUMP_NAME = re.compile(r"^(?P<prefix>.+)_(?P<num>\d{5})\.h5$")


class DumpError(ValueError):
    """A file that is not a readable grsph dump."""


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
    prefix = Path(prefix)
    found = sorted(prefix.parent.glob(f"{prefix.name}_[0-9][0-9][0-9][0-9][0-9].h5"))
    if not found:
        raise DumpError(f"no dumps {prefix}_NNNNN.h5 found")
    return found[-1]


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


def units_cgs(mbh_msun: float) -> dict[str, float]:
    """udist, umass, utime (cgs) for code units G = c = M = 1 with M = mbh_msun solar masses."""
    gg, c, msun = 6.672041e-8, 2.997924e10, 1.9891e33  # PHANTOM's cgs values
    umass = mbh_msun * msun
    udist = gg * umass / c**2
    return {"udist": udist, "umass": umass, "utime": udist / c, "umagfd": 1.0}


def write_dump(path: str | Path, dump: Dump) -> Path:
    """Write ``dump`` atomically to ``path``."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    p = dump.particles
    with h5py.File(tmp, "w") as f:
        hdr = f.create_group("header")
        standard = {
            "fileident": FILEIDENT,
            "grsph_format_version": FORMAT_VERSION,
            "nparttot": p.n,
            "ntypes": NTYPES,
            "npartoftype": p.npartoftype,
            "massoftype": p.massoftype,
            "nptmass": 0,
            "ndustsmall": 0,
            "ndustlarge": 0,
            "idust": 7,
            "hfact": 1.2,
            "gamma": 1.0,
            "ieos": 11,
            **units_cgs(1.0),
        }
        for key, value in {**standard, **dump.header}.items():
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
            for key, value in keys.items():
                g.create_dataset(key, data=value)
        f.flush()
        os.fsync(f.id.get_vfd_handle())
    tmp.replace(path)
    return path


def _value(ds: h5py.Dataset) -> Any:
    value = ds[()]
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.ndarray):
        return value
    return value.item() if hasattr(value, "item") else value


def read_dump(path: str | Path) -> Dump:
    """Read a grsph dump: ``d.header`` (with ``time``, ``udist``...), ``d.xyz`` and the other arrays,
    ``d.params`` (the run parameters it was written with)."""
    path = Path(path)
    if not path.is_file():
        raise DumpError(f"{path}: no such dump")
    try:
        with h5py.File(path, "r") as f:
            if "header" not in f or "particles" not in f:
                raise DumpError(f"{path}: not a grsph dump (no header/ or particles/ group)")
            header = {k: _value(v) for k, v in f["header"].items()}
            version = header.get("grsph_format_version")
            if version != FORMAT_VERSION:
                raise DumpError(
                    f"{path}: dump format version {version}, this grsph reads {FORMAT_VERSION}"
                )
            parts = f["particles"]
            fluid = {name: parts[name][()] for name in FLUID if name in parts} or None
            p = Particles(
                parts["xyz"][()],
                parts["vxyz"][()],
                parts["pxyz"][()],
                parts["h"][()],
                parts["itype"][()],
                header["massoftype"],
                fluid,
            )
            params = {
                g: {k: _value(v) for k, v in grp.items()} for g, grp in f.get("params", {}).items()
            }
    except OSError as exc:
        raise DumpError(f"{path}: cannot read as HDF5 ({exc})") from exc
    for g in params.values():
        for k, v in g.items():
            if isinstance(v, np.ndarray):
                g[k] = v.tolist()
    return Dump(header, p, params)
