"""Pictures of a dump's gas on a pixel grid: column integrals and cross sections of any field
(the sums of src/fortran/render/render.f90), seen along an axis or from a rotated view.

A particle stands for the coordinate volume m/rho* (rho* the kernel-summed density), so that
``rho`` in a column gives the integral of the rest-mass density along the line of sight and
``rhostar`` the coordinate mass per area. Other fields in a column are averaged along the line
of sight weighted by rest mass (splash's density-weighted projection); cross sections of them
are normalised by the sum of the weights (Shepard), the densities are not. Units: code units
(G = c = M = 1 for a black-hole scene), or cgs from the dump's udist, umass and utime.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grsph import core
from grsph.dump import Dump, DumpError

#: field -> (label, (mass, length, time) exponents of its code unit, density-like)
FIELDS: dict[str, tuple[str, tuple[float, float, float], bool]] = {
    "rho": (r"$\rho$", (1, -3, 0), True),
    "rhostar": (r"$\rho^*$", (1, -3, 0), True),
    "u": (r"$u$", (0, 2, -2), False),
    "pr": (r"$P$", (1, -1, -2), False),
    "lorentz": (r"Lorentz factor $\Gamma$", (0, 0, 0), False),
    "v": (r"$|v|$", (0, 1, -1), False),
    "vr": (r"$v_r$", (0, 1, -1), False),
    "entropy": (r"$K = P/\rho^\gamma$", (0, 0, 0), False),  # exponents set from gamma below
}
AXES = ("x", "y", "z")


def field_units(field: str, gamma: float) -> tuple[float, float, float]:
    """(mass, length, time) exponents of a field's code unit (entropy's depend on gamma)."""
    if field == "entropy":
        return (1 - gamma, 3 * gamma - 1, -2)
    return FIELDS[field][1]


def view_basis(axis: str = "z", azimuth: float = 0.0, inclination: float = 0.0) -> np.ndarray:
    """Rows: the picture's horizontal and vertical directions and the line of sight (towards
    the viewer), for a view along ``axis`` turned by ``azimuth`` about the line of sight's axis
    and then tipped by ``inclination`` about the picture's horizontal (degrees)."""
    if axis not in AXES:
        raise ValueError(f"axis must be one of {AXES}, not {axis!r}")
    k = AXES.index(axis)
    e = np.eye(3)
    basis = np.array([e[(k + 1) % 3], e[(k + 2) % 3], e[k]])
    a, i = np.radians(azimuth), np.radians(inclination)
    turn = np.array([[np.cos(a), np.sin(a), 0], [-np.sin(a), np.cos(a), 0], [0, 0, 1]])
    tip = np.array([[1, 0, 0], [0, np.cos(i), np.sin(i)], [0, -np.sin(i), np.cos(i)]])
    return tip @ turn @ basis


def basis_along(direction: np.ndarray) -> np.ndarray:
    """A view with its line of sight along ``direction`` (towards the viewer): the picture's
    horizontal is perpendicular to it and to z (x if it is z), its vertical completes the triad."""
    los = np.asarray(direction, dtype=float)
    los = los / np.linalg.norm(los)
    horizontal = np.cross([0.0, 0.0, 1.0], los)
    if np.linalg.norm(horizontal) < 1e-8:
        horizontal = np.array([1.0, 0.0, 0.0]) * np.sign(los[2])
    horizontal /= np.linalg.norm(horizontal)
    return np.array([horizontal, np.cross(los, horizontal), los])


@dataclass
class Picture:
    """A rendered image (ny, nx), its extent (x0, x1, y0, y1) in code units and its labels."""

    image: np.ndarray
    extent: tuple[float, float, float, float]
    label: str
    unit: str
    xlabel: str
    ylabel: str
    time: float
    section: bool


def field_values(d: Dump, field: str) -> np.ndarray:
    """The per-particle values of ``field`` (code units) in dump d."""
    p = d.particles
    fl = p.fluid
    if field in ("rho", "u", "pr"):
        return fl["dens" if field == "rho" else field]
    if field == "rhostar":
        return fl["rhostar"]
    if field == "v":
        return np.linalg.norm(p.vxyz, axis=1)
    if field == "vr":
        r = np.linalg.norm(p.xyz, axis=1)
        return np.einsum("ij,ij->i", p.xyz, p.vxyz) / np.where(r > 0, r, 1.0)
    if field == "entropy":
        return fl["pr"] / fl["dens"] ** float(d.header["gamma"])
    if field == "lorentz":
        # Gamma = alpha U^0 (the normal observer's), U^0 = rho*/(sqrt(-g) rho), alpha^2 = -1/g^tt
        with core.saved_settings():
            core.set_metric(
                str(d.header["metric"]), float(d.header["mass1"]), float(d.header["spin"])
            )
            _, gcon, sqrtg = core.metric_at(p.xyz)
        alpha = 1.0 / np.sqrt(-gcon[:, 0, 0])
        return alpha * fl["rhostar"] / (sqrtg * fl["dens"])
    raise ValueError(f"unknown field {field!r}; choose from {', '.join(FIELDS)}")


def periodic_images(
    d: Dump, along: np.ndarray, xyz: np.ndarray, h: np.ndarray, *arrays: np.ndarray
) -> tuple[np.ndarray, ...]:
    """xyz, h and the per-particle ``arrays`` with the periodic images of the particles whose
    support crosses a face of the box added, for the periodic directions with ``along`` set."""
    periodic = (np.asarray(d.header.get("periodic", np.zeros(3))) != 0) & along
    if not periodic.any():
        return (xyz, h, *arrays)
    xmin, xmax = np.asarray(d.header["xmin"], float), np.asarray(d.header["xmax"], float)
    with core.saved_settings():
        core.set_kernel(str(d.params["kernel"]["kernel"]), 3)
        radkern = core.kernel_values(np.zeros(1))[2]
    columns = [xyz, h[:, None], *(a[:, None] for a in arrays)]
    table = np.hstack(columns)
    for k in np.flatnonzero(periodic):
        size = xmax[k] - xmin[k]
        reach = radkern * table[:, 3]
        low = table[table[:, k] - reach < xmin[k]].copy()
        high = table[table[:, k] + reach > xmax[k]].copy()
        low[:, k] += size
        high[:, k] -= size
        table = np.vstack([table, low, high])
    return (table[:, :3], *(np.ascontiguousarray(table[:, 3 + i]) for i in range(1 + len(arrays))))


def _unit_text(dims: tuple[float, float, float], cgs: bool) -> str:
    """The colour bar's unit: g cm^-2 s^... in cgs, or 'code units'."""
    if not any(dims):
        return ""
    if not cgs:
        return "code units"
    parts = []
    for name, e in zip(("g", "cm", "s"), dims, strict=True):
        if e:
            parts.append(name if e == 1 else f"{name}$^{{{e:g}}}$")
    return " ".join(parts)


def render(
    d: Dump,
    field: str = "rho",
    section: bool = False,
    axis: str = "z",
    npix: int = 512,
    extent: tuple[float, float, float, float] | None = None,
    depth: float = 0.0,
    azimuth: float = 0.0,
    inclination: float = 0.0,
    cgs: bool = False,
    basis: np.ndarray | None = None,
) -> Picture:
    """Render ``field`` of dump d: the column along the line of sight, or (``section``) the cross
    section at distance ``depth`` along it from the origin; ``npix`` pixels across the wider side
    of ``extent`` (picture coordinates; default: the live particles' range). ``basis`` (rows:
    horizontal, vertical, line of sight; basis_along) replaces axis, azimuth and inclination."""
    p = d.particles
    if not p.is_fluid:
        raise DumpError("the dump has no gas to render (test particles only)")
    if field not in FIELDS:
        raise ValueError(f"unknown field {field!r}; choose from {', '.join(FIELDS)}")
    if int(d.header.get("ndim", 3)) != 3:
        raise DumpError(f"rendering needs a 3D dump, not ndim = {d.header['ndim']}")
    live = p.h > 0
    if not live.any():
        raise DumpError("no live gas particle to render (all accreted)")
    turned = basis is not None or azimuth != 0.0 or inclination != 0.0
    basis = view_basis(axis, azimuth, inclination) if basis is None else np.asarray(basis, float)
    mass = p.massoftype[p.itype[live] - 1]
    values = field_values(d, field)[live]
    density_like = FIELDS[field][2]
    volume = mass / p.fluid["rhostar"][live]
    if not section and not density_like:
        weight = volume * p.fluid["dens"][live]  # rest mass: a mass-weighted line-of-sight mean
    else:
        weight = volume
    # periodic images: in the picture's plane for an axis-aligned column (along the line of sight
    # the column crosses the box once), in all three directions for a section; none when rotated
    along = np.ones(3, bool)
    if not section:
        along[AXES.index(axis)] = False
    if turned:
        along[:] = False
    xyz, h, weight, values = periodic_images(d, along, p.xyz[live], p.h[live], weight, values)
    xyz = xyz @ basis.T
    periodic = np.asarray(d.header.get("periodic", np.zeros(3))) != 0
    if extent is None and along.any() and periodic.any():
        # an axis-aligned view of a periodic box: the box itself (its images fill the edges)
        corners = basis @ np.array([d.header["xmin"], d.header["xmax"]], dtype=float).T
        lo, hi = corners.min(axis=1), corners.max(axis=1)
        extent = (lo[0], hi[0], lo[1], hi[1])
    if extent is None:
        lo, hi = xyz[:, :2].min(axis=0), xyz[:, :2].max(axis=0)
        pad = 0.02 * float(max(hi - lo)) or 1.0
        extent = (lo[0] - pad, hi[0] + pad, lo[1] - pad, hi[1] + pad)
    x0, x1, y0, y1 = map(float, extent)
    if not (x1 > x0 and y1 > y0) or npix < 1:
        raise ValueError(f"extent {extent} must have x1 > x0 and y1 > y0, npix {npix} >= 1")
    dpix = max(x1 - x0, y1 - y0) / npix
    nx, ny = max(1, round((x1 - x0) / dpix)), max(1, round((y1 - y0) / dpix))
    x = np.ascontiguousarray(xyz[:, 0])
    y = np.ascontiguousarray(xyz[:, 1])
    z = np.ascontiguousarray(xyz[:, 2])
    with core.saved_settings():
        core.set_kernel(str(d.params["kernel"]["kernel"]), 3)
        with core.fortran_call():
            img, wimg, ierr = core.api.api_render(
                int(section),
                x,
                y,
                z,
                h,
                weight * values,
                weight,
                float(depth),
                x0,
                y0,
                dpix,
                nx,
                ny,
            )
    core.check(ierr, 0, f"render {field}")
    img, wimg = img.T, wimg.T  # (ny, nx), row 0 at y0
    if not density_like:
        with np.errstate(invalid="ignore", divide="ignore"):
            img = np.where(wimg > 0, img / wimg, np.nan)
    gamma = float(d.header.get("gamma", 5 / 3))
    dims = list(field_units(field, gamma))
    if not section and density_like:
        dims[1] += 1  # a column: times length
    dims = tuple(dims)
    factor = 1.0
    if cgs and all(float(d.header[k]) == 1.0 for k in ("udist", "umass", "utime")):
        raise ValueError("this scene is in code units (udist = umass = utime = 1): no cgs to show")
    if cgs:
        u = d.header
        factor = (
            float(u["umass"]) ** dims[0]
            * float(u["udist"]) ** dims[1]
            * float(u["utime"]) ** dims[2]
        )
    label = FIELDS[field][0]
    if not section and density_like:
        label = rf"$\int${label} dz".replace("$$", "")
    elif not section:
        label = f"{label} (mass-weighted along the line of sight)"
    names = [["x", "y", "z"][int(np.argmax(np.abs(b)))] for b in basis[:2]]
    xl, yl = ("x'", "y'") if turned else tuple(names)
    return Picture(
        image=img * factor,
        extent=(x0, x0 + nx * dpix, y0, y0 + ny * dpix),
        label=label,
        unit=_unit_text(dims, cgs),
        xlabel=xl,
        ylabel=yl,
        time=d.time,
        section=section,
    )
