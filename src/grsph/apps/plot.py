"""Pictures from dumps and .ev files (matplotlib, no display needed).

- ``orbit_figure``: the paths of test particles read from a run's dumps (x-y and x-z),
  with the horizon, and the conserved-energy and angular-momentum errors from the .ev file.
- ``accretion_figure``: accreted rest mass and accretion rate against time from the .ev file
  (with the exact rate of the Michel flow for the bondi scene), and the drift of the conserved
  energy with the accreted gas included (without injection).
- ``profile_figure``: rho, v_x, P and u of an SPH dump against x, with the scene's exact
  solution drawn over them when it has one (shock tubes);
- ``radial_figure``: profiles of a spherical flow against r with the exact flow (bondi);
- ``torus_figure``: a meridional slice and the equatorial profile against FM (torus).
``dump_figure`` draws the figure the dump's scene declares (its ``FIGURE``, one of ``FIGURES``).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.colors
import matplotlib.pyplot as plt
import matplotlib.ticker
import numpy as np

from grsph.dump import DumpError, dump_numbers, read_dump, split_dump_name
from grsph.evfile import read_ev, read_trajectory
from grsph.variants import metric


def _plain_log_labels(axis) -> None:
    """Label a log axis 3, 4, 6, 10, 0.006 rather than 3x10^0, 6x10^-3 (matplotlib labels the
    minor ticks too when the axis spans less than a decade or two)."""

    def minor(v: float, _) -> str:
        mantissa = round(v / 10 ** np.floor(np.log10(v)), 6) if v > 0 else 0
        return f"{v:g}" if mantissa in (2, 3, 4, 6) else ""

    axis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(matplotlib.ticker.FuncFormatter(minor))


def _save(fig, out: str | Path) -> Path:
    """Write the figure as a PNG and free it."""
    out = Path(out)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def trajectories(last_dump: str | Path, header: dict) -> tuple[np.ndarray, np.ndarray]:
    """Times (nout,) and positions (nout, npart, 3) up to ``last_dump`` (whose header is
    ``header``): from the run's NAME.traj (every output) when it has one, else from its dumps."""
    prefix, last = split_dump_name(last_dump)
    traj = prefix.with_name(prefix.name + ".traj")
    if traj.is_file():
        t, xyz, _, h = read_trajectory(traj)
        keep = t <= float(header["time"])
        xyz = xyz[keep].copy()
        xyz[h[keep] <= 0] = np.nan  # stop drawing a particle once it is accreted
        return t[keep], xyz
    times, positions = [], []
    for num, path in dump_numbers(prefix).items():
        if num > last:
            break
        d = read_dump(path)
        times.append(d.time)
        pos = d.xyz.copy()
        pos[d.h <= 0] = np.nan
        positions.append(pos)
    return np.array(times), np.array(positions)


def orbit_figure(d, last_dump: str | Path, out: str | Path, exact: bool = False) -> Path:
    """Draw test-particle paths and conservation errors up to last_dump (d: that dump); returns
    the PNG path."""
    header = d.header
    times, xyz = trajectories(last_dump, header)
    prefix, _ = split_dump_name(last_dump)
    ev_path = prefix.with_name(prefix.name + ".ev")
    fig, axes = plt.subplots(1, 3, figsize=(15, 5), constrained_layout=True)
    rh = metric(str(header.get("metric", "minkowski"))).horizon(
        float(header.get("spin", 0.0)), float(header.get("mass1", 1.0))
    )
    planar = np.nanmax(np.abs(xyz[..., 2])) <= 1e-3 * np.nanmax(np.abs(xyz))
    for ax, (i, j, label) in zip(axes[:2], ((0, 1, "y"), (0, 2, "z")), strict=True):
        if planar and j == 2:  # an equatorial run: show r(t) instead of a flat x-z view
            for k in range(xyz.shape[1]):
                ax.plot(times, np.linalg.norm(xyz[:, k], axis=1), lw=0.8)
            ax.set_xlabel("t" + _unit(header, 3))
            ax.set_ylabel("|x|" + _unit(header, 2))
            continue
        for k in range(xyz.shape[1]):
            ax.plot(xyz[:, k, i], xyz[:, k, j], lw=0.8)
            ax.plot(xyz[0, k, i], xyz[0, k, j], "o", ms=3, color="k")
        if rh > 0:
            ax.add_patch(plt.Circle((0, 0), rh, color="k"))
        ax.set_aspect("equal")
        ax.set_xlabel("x" + _unit(header, 2))
        ax.set_ylabel(label + _unit(header, 2))
    axes[0].set_title(
        f"{header.get('metric', '')}, a = {float(header.get('spin', 0)):g}, t = {times[-1]:.6g}"
    )
    ax = axes[2]
    if ev_path.is_file():
        ev = read_ev(ev_path)
        if len(ev["time"]) > 1:
            for name, lab in (("etot", "energy"), ("angmomz", "$L_z$")):
                ref = ev[name][0] if ev[name][0] != 0 else 1.0
                ax.semilogy(ev["time"], np.abs(ev[name] / ref - 1) + 1e-17, label=f"|Δ{lab}/{lab}|")
            ax.legend()
    ax.set_xlabel("t" + _unit(header, 3))
    ax.set_title("conservation (from .ev)")
    return _save(fig, out)


def profile_figure(d, dump_path: str | Path, out: str | Path, exact: bool = True) -> Path:
    """Profiles of a fluid dump d along x, and the exact solution of its scene if there is one."""
    from grsph import setups

    f = d.particles.fluid
    x = d.xyz[:, 0]
    live = (d.h > 0) & (d.itype != 3)
    fields = (
        ("rho", f["dens"], r"$\rho$"),
        ("v", d.vxyz[:, 0], "$v_x$"),
        ("p", f["pr"], "$P$"),
        ("u", f["u"], "$u$"),
    )
    ref = None
    scene = str(d.header.get("scene", ""))
    if exact and scene in setups.SCENES and hasattr(setups.get(scene), "exact_solution"):
        xs = np.linspace(x[live].min(), x[live].max(), 2000)
        ref = setups.get(scene).exact_solution(d.header, xs, d.time)
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True, constrained_layout=True)
    for ax, (key, values, label) in zip(axes.flat, fields, strict=True):
        ax.plot(x[live], values[live], ".", ms=2.5, label="grsph")
        if ref is not None and key in ref:
            ax.plot(xs, ref[key], "k-", lw=0.8, label="exact")
        ax.set_ylabel(label)
    axes[0, 0].legend()
    for ax in axes[1]:
        ax.set_xlabel("x")
    fig.suptitle(f"{Path(dump_path).name}: t = {d.time:.4g}, {int(live.sum())} particles")
    return _save(fig, out)


def radial_figure(d, dump_path: str | Path, out: str | Path, exact: bool = True) -> Path:
    """Profiles of a spherical flow (the bondi scene) against r: rho, dr/dt, u and rho*, each
    particle a point, with the scene's exact solution as a line."""
    from grsph.setups import bondi

    f = d.particles.fluid
    live = (d.h > 0) & (d.itype != 3)
    r = np.linalg.norm(d.xyz, axis=1)
    vr = np.einsum("ni,ni->n", d.vxyz, d.xyz) / r
    fields = (
        ("rho", f["dens"], r"$\rho$"),
        ("drdt", vr, r"$dr/dt$"),
        ("u", f["u"], "$u$"),
        ("rhostar", f["rhostar"], r"$\rho^*$"),
    )
    rs = np.geomspace(r[live].min(), r[live].max(), 400) if live.any() else None
    ref = None
    if exact and rs is not None:
        ref = bondi.exact_solution(d.header, rs, d.time)
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True, constrained_layout=True)
    for ax, (key, values, label) in zip(axes.flat, fields, strict=True):
        ax.plot(r[live], values[live], ".", ms=2.0, label="grsph")
        if ref is not None:
            ax.plot(rs, getattr(ref, key), "k-", lw=0.8, label="exact")
        ax.set_ylabel(label)
        ax.set_xscale("log")
        _plain_log_labels(ax.xaxis)
        # u of the pressureless geodesic shell is zero: a log axis only for positive data
        if key != "drdt" and live.any() and values[live].min() > 0:
            ax.set_yscale("log")
            _plain_log_labels(ax.yaxis)
    axes[0, 0].legend(loc="best")
    for ax in axes[1]:
        ax.set_xlabel("r [M]")
    fig.suptitle(
        f"{Path(dump_path).name}: {d.header['bondi_solution']} flow, {d.header['metric']}, t = {d.time:.4g}, "
        f"{int(live.sum())} gas particles"
    )
    return _save(fig, out)


def blast_figure(d, dump_path: str | Path, out: str | Path, exact: bool = True) -> Path:
    """A 3D blast wave against distance r from its centre: in each of 60 shells the median of
    rho, v_r, P and u over the particles, and the band from the 5th to the 95th percentile (how
    far the shock front is from spherical). There is no exact solution to draw."""
    f = d.particles.fluid
    live = (d.h > 0) & (d.itype != 3)
    centre = 0.5 * (np.asarray(d.header["xmin"]) + np.asarray(d.header["xmax"]))
    dx = d.xyz[live] - centre
    r = np.linalg.norm(dx, axis=1)
    vr = np.einsum("ni,ni->n", d.vxyz[live], dx) / np.maximum(r, 1e-300)
    fields = (
        (f["dens"][live], r"$\rho$"),
        (vr, "$v_r$"),
        (f["pr"][live], "$P$"),
        (f["u"][live], "$u$"),
    )
    edges = np.linspace(0.0, r.max(), 61)
    which = np.clip(np.digitize(r, edges) - 1, 0, 59)
    used = np.unique(which)
    mid = 0.5 * (edges[used] + edges[used + 1])
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True, constrained_layout=True)
    for ax, (values, label) in zip(axes.flat, fields, strict=True):
        q = np.array([np.percentile(values[which == k], (5, 50, 95)) for k in used])
        ax.fill_between(mid, q[:, 0], q[:, 2], alpha=0.3, lw=0, label="5-95 % of particles")
        ax.plot(mid, q[:, 1], "-", lw=1.0, label="median")
        ax.set_ylabel(label)
    axes[0, 0].legend(loc="upper right")
    for ax in axes[1]:
        ax.set_xlabel("distance from the centre r" + _unit(d.header, 2))
    fig.suptitle(
        f"{Path(dump_path).name}: t = {d.time:.4g}, {int(live.sum())} particles in 60 shells"
    )
    return _save(fig, out)


def _unit(header: dict, power: int) -> str:
    """' [GM/c^power]' (2: length, 3: time) in curved spacetime; none in Minkowski, whose runs
    are in the scene's own code unit (c = 1)."""
    curved = metric(str(header.get("metric", "minkowski"))).curved
    return f" [GM/c$^{power}$]" if curved else ""


def torus_figure(d, dump_path: str | Path, out: str | Path, exact: bool = True) -> Path:
    """The torus scene: its meridional slice (particles within |y| < 1 M, coloured by rho) and
    its equatorial density profile against metric r, with the Fishbone-Moncrief solution."""
    from grsph.setups import torus

    f = d.particles.fluid
    live = d.particles.alive
    x, rho = d.xyz[live], f["dens"][live]
    fig, axes = plt.subplots(1, 2, figsize=(13, 5), constrained_layout=True)
    ax = axes[0]
    cut = np.abs(x[:, 1]) < 1.0
    sc = ax.scatter(x[cut, 0], x[cut, 2], c=rho[cut], s=3, cmap="inferno")
    # a colour bar as tall as the (equal-aspect) panel: in an inset of the panel's own axes
    fig.colorbar(sc, cax=ax.inset_axes((1.02, 0.0, 0.04, 1.0)), label=r"$\rho$")
    rh = metric(str(d.header["metric"])).horizon(float(d.header["spin"]), float(d.header["mass1"]))
    ax.add_patch(plt.Circle((0, 0), rh, color="k"))
    ax.set_aspect("equal")
    ax.set_xlabel("x [GM/c$^2$]")
    ax.set_ylabel("z [GM/c$^2$]")
    ax.set_title("meridional slice |y| < 1")
    ax = axes[1]
    r, prof, _ = torus.equatorial_profile(d)
    ax.plot(r, prof, "o", ms=4, label="grsph (median, |z| < 1)")
    if exact:
        rs = np.linspace(float(d.header["torus_rin"]), r[-1] + 1.0, 600)
        fm = torus.exact_density(d.header, rs, np.full(len(rs), np.pi / 2))
        ax.plot(rs, fm, "k-", lw=0.8, label="Fishbone-Moncrief")
    ax.set_xlabel("r [GM/c$^2$]")
    ax.set_ylabel(r"$\rho$ on the equator")
    ax.legend()
    fig.suptitle(
        f"{Path(dump_path).name}: torus, {d.header['metric']}, a = {float(d.header['spin']):g}, "
        f"t = {d.time:.4g} ({d.time / float(d.header['torus_period']):.2f} orbits), {int(live.sum())} particles"
    )
    return _save(fig, out)


def star_figure(d, dump_path: str | Path, out: str | Path, exact: bool = True) -> Path:
    """The star scene: density and pressure of every particle against its distance from the
    star's centre of mass, with the polytrope's equilibrium density as a line."""
    from grsph.setups import star

    f = d.particles.fluid
    live = d.particles.alive
    x = d.xyz[live]
    r = np.linalg.norm(x - x.mean(axis=0), axis=1)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    for ax, (values, label) in zip(axes, ((f["dens"], r"$\rho$"), (f["pr"], "$P$")), strict=True):
        ax.plot(r, values[live], ".", ms=1.5, label="grsph")
        ax.set_xlabel("distance from the centre of mass r" + _unit(d.header, 2))
        ax.set_ylabel(label)
    if exact:
        rs = np.linspace(0.0, float(d.header["star_radius"]), 400)
        axes[0].plot(rs, star.exact_solution(d.header, rs, d.time), "k-", lw=0.8, label="polytrope")
    axes[0].legend()
    tdyn = float(d.header["star_tdyn"])
    fig.suptitle(
        f"{Path(dump_path).name}: n = {float(d.header['star_n']):g} polytrope, t = {d.time:.4g} "
        f"({d.time / tdyn:.2f} dynamical times), {int(live.sum())} particles"
    )
    return _save(fig, out)


def disc_figure(d, dump_path: str | Path, out: str | Path, exact: bool = True) -> Path:
    """A tilted disc: the tilt and the twist of its rings against BL radius at the first dump, a
    middle one and this one, with (exact) the twist a test particle's orbit would have reached
    by now at each radius (precessing at the nodal rate Omega_phi - Omega_theta from the start)."""
    from grsph.setups.disc import exact_nodal_rate, ring_axes

    prefix, last = split_dump_name(dump_path)
    numbers = [n for n in dump_numbers(prefix) if n <= last]
    picks = sorted({numbers[0], numbers[len(numbers) // 2], last})
    rin, rout = float(d.header["disc_rin"]), float(d.header["disc_rout"])
    edges = np.geomspace(rin, rout, 41)
    fig, (at, aw) = plt.subplots(1, 2, figsize=(10, 4))
    first = None
    for num in picks:
        dd = read_dump(dump_numbers(prefix)[num])
        rings = ring_axes(dd, edges)
        ok = rings["count"] >= 20
        first = first if first is not None else rings
        label = f"t = {dd.time:.4g}"
        at.plot(rings["r"][ok], np.degrees(rings["tilt"][ok]), label=label)
        aw.plot(
            rings["r"][ok],
            np.degrees(np.unwrap(rings["twist"][ok] - first["twist"][ok])),
            label=label,
        )
    if exact and first is not None:
        ok = first["count"] >= 20
        aw.plot(first["r"][ok], np.degrees(exact_nodal_rate(first["r"][ok], float(d.header["spin"])) * d.time),
                "k--", label=f"test particles, t = {d.time:.4g}")  # fmt: skip
    for ax, what in ((at, "tilt [deg]"), (aw, "twist since the first dump [deg]")):
        ax.set_xscale("log")
        _plain_log_labels(ax.xaxis)
        ax.set_xlabel("r [M]")
        ax.set_ylabel(what)
        ax.legend(fontsize=8)
    fig.suptitle(
        f"{Path(dump_path).name}: a = {float(d.header['spin']):g}, tilt {float(d.header['disc_tilt']):g} deg"
    )
    fig.tight_layout()
    return _save(fig, out)


def tde_figure(d, dump_path: str | Path, out: str | Path, exact: bool = True) -> Path:
    """A tidal disruption: the debris' column density in its orbital plane and edge-on, the
    distribution of specific orbital energy dM/d(epsilon) (in Delta-epsilon = G M_BH R_*/r_t^2),
    the fallback rate it maps to (Kepler's and geodesic return times) with t^(-5/3), and the .ev's energy."""
    from grsph.apps.pictures import shown
    from grsph.render import basis_along, render
    from grsph.setups.tde import energy_distribution, fallback_rate, orbital_normal

    fig, axes = plt.subplots(2, 2, figsize=(10, 8.5))
    normal = orbital_normal(d)
    face = basis_along(normal)
    edge = np.array([face[0], face[2], -face[1]])  # looking along the plane, the normal up
    live = d.particles.alive
    for ax, basis, what in ((axes[0, 0], face, "orbital plane"), (axes[0, 1], edge, "edge-on")):
        xy = d.xyz[live] @ basis[:2].T
        mid = 0.5 * (xy.min(axis=0) + xy.max(axis=0))
        half = 0.55 * float((xy.max(axis=0) - xy.min(axis=0)).max())
        extent = (mid[0] - half, mid[0] + half, mid[1] - half, mid[1] + half)
        pic = render(d, "rho", npix=300, basis=basis, extent=extent)
        image = shown(pic.image, True)
        vmax = float(image.max()) if image.count() else 1.0
        im = ax.imshow(image, origin="lower", extent=pic.extent, cmap="inferno",
                       norm=matplotlib.colors.LogNorm(vmax * 1e-5, vmax))  # fmt: skip
        fig.colorbar(im, ax=ax, label=r"$\int\rho\,dz$ [code units]")
        if extent[0] < 0 < extent[1] and extent[2] < 0 < extent[3]:
            ax.plot(0, 0, "c+")  # the hole
        ax.set_title(what, fontsize=9)
        ax.set_xlabel("x' [M]")
        ax.set_ylabel("y' [M]")
    x, dmde = energy_distribution(d)
    axes[1, 0].step(x, dmde, where="mid")
    axes[1, 0].set_xlabel(r"$(\epsilon - \epsilon_*)/\Delta\epsilon$")
    axes[1, 0].set_ylabel(r"$dM/d\epsilon$ [$M_*/\Delta\epsilon$]")
    for geodesic, label in ((False, "Kepler return times"), (True, "geodesic return times")):
        t, mdot = fallback_rate(d, geodesic=geodesic)
        ok = mdot > 0
        if not ok.any():
            continue
        axes[1, 1].loglog(t[ok], mdot[ok], label=label)
        if geodesic:
            tp = t[ok][np.argmax(mdot[ok])]
            law = mdot[ok].max() * (t[ok] / tp) ** (-5 / 3)
            axes[1, 1].loglog(t[ok], law, "k--", lw=0.8, label=r"$t^{-5/3}$")
            axes[1, 1].legend(fontsize=8)
    _plain_log_labels(axes[1, 1].xaxis)
    axes[1, 1].set_xlabel("t [GM/c^3]")
    axes[1, 1].set_ylabel(r"$dM/dt$ [$M_*$ c^3/GM]")
    fig.suptitle(f"{Path(dump_path).name}: t = {d.time:.5g}, beta = {float(d.header['tde_beta']):g}, "
                 f"a = {float(d.header['spin']):g}", fontsize=10)  # fmt: skip
    fig.tight_layout()
    return _save(fig, out)


FIGURES = {
    "orbit": orbit_figure,
    "profile": profile_figure,
    "radial": radial_figure,
    "blast": blast_figure,
    "torus": torus_figure,
    "star": star_figure,
    "disc": disc_figure,
    "tde": tde_figure,
}


def exact_note(dump_path: str | Path) -> str | None:
    """Why --exact draws nothing for this dump's scene (None if it draws an exact solution:
    the scenes with ``exact_solution``, the torus, drawn against Fishbone-Moncrief, and the disc,
    against the test particles' nodal precession)."""
    from grsph import setups

    scene = str(read_dump(dump_path).header.get("scene", ""))
    module = setups.get(scene) if scene in setups.SCENES else None
    if module is not None and (hasattr(module, "exact_solution") or scene in ("torus", "disc")):
        return None
    if scene == "orbit":
        return "--exact: the orbit figure shows the paths and the conservation errors, not an exact path"
    return f"--exact: the {scene or 'unnamed'} scene has no exact solution to draw"


def dump_figure(dump_path: str | Path, out: str | Path, exact: bool = True) -> Path:
    """The figure the dump's scene declares (``FIGURE`` in its module; test-particle paths or
    profiles along x for a dump of no known scene)."""
    from grsph import setups

    d = read_dump(dump_path)
    scene = str(d.header.get("scene", ""))
    default = "profile" if d.particles.is_fluid else "orbit"
    name = getattr(setups.get(scene), "FIGURE", default) if scene in setups.SCENES else default
    return FIGURES[name](d, dump_path, out, exact)


def gas_dump_to_draw(path: Path, named: bool) -> tuple[Path, str | None]:
    """The dump to draw for ``path``, and a note: an SPH dump with no live particle left (all
    accreted) has no profile to draw. For a run name (``named`` False) the latest dump that still
    has gas is drawn instead, with a note; a dump named by the user is refused, naming that one."""
    d = read_dump(path)
    if not d.particles.is_fluid or d.particles.alive.any():
        return path, None
    prefix, num = split_dump_name(path)
    earlier = [p for n, p in reversed(dump_numbers(prefix).items()) if n < num]
    alt = next((p for p in earlier if read_dump(p).particles.alive.any()), None)
    empty = f"{path}: no gas particle left (all accreted by t = {d.time:.6g})"
    if alt is None:
        raise DumpError(f"{empty}, and no earlier dump of {prefix.name} has any")
    if named:
        raise DumpError(f"{empty}; the last dump with gas is {alt}: grsph-plot {alt}")
    return alt, f"{empty}; drawing the last dump with gas, {alt.name}"


def accretion_figure(last_dump: str | Path, out: str | Path) -> Path:
    """From the .ev file of the run of last_dump: accreted rest mass M_acc(t), the accretion rate
    dM_acc/dt between output rows (with the exact Mdot of the Michel flow), and |dE/E| of sum m e
    with the accreted gas included (the live-particle count for runs with injection, which adds
    energy)."""
    from grsph.analytic import bondi

    header = read_dump(last_dump).header
    prefix, _ = split_dump_name(last_dump)
    ev = read_ev(prefix.with_name(prefix.name + ".ev"))
    t, macc = ev["time"], ev["macc"]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5), constrained_layout=True)
    axes[0].plot(t, macc)
    axes[0].set_ylabel("accreted rest mass")
    if len(t) > 1:
        axes[1].step(t[1:], np.diff(macc) / np.diff(t), where="pre", label="grsph")
    if header.get("bondi_solution") == "michel":
        mdot = bondi.michel_constants(float(header["bondi_rc"]), float(header["gamma"])).mdot
        axes[1].axhline(mdot, color="k", lw=0.8, label="exact (Michel)")
    axes[1].set_ylabel("accretion rate dM/dt")
    axes[1].legend(loc="best")
    if header.get("inject"):  # injected shells bring energy in: show the particle count instead
        axes[2].plot(t, ev["nalive"])
        axes[2].set_ylabel("live particles (injection and accretion)")
    else:
        axes[2].semilogy(t, np.abs(ev["etot"] / ev["etot"][0] - 1) + 1e-17)
        axes[2].set_ylabel("|dE/E|, accreted gas included")
    for ax in axes:
        ax.set_xlabel("t" + _unit(header, 3))
    fig.suptitle(f"{prefix.name}.ev: {int(ev['nalive'][-1])} particles alive at t = {t[-1]:.4g}")
    return _save(fig, out)
