"""The reconstructed artificial viscosity (force.f90 header; viscosity = 'reconstructed').

It sees the velocity jump left after each particle's velocity is carried linearly to the pair
midpoint, so on any linear velocity field (a smooth shear, a uniform compression) it is zero to
round-off, on any particle arrangement, while the standard viscosity acts there; at a shock the
jump is not linear and it still captures it.
"""

from __future__ import annotations

import numpy as np
import pytest
from grsph.setups import shocktube

from grsph import core
from grsph.dump import latest_dump, read_dump
from grsph.particles import Particles
from grsph.run import run
from grsph.scene import setup

GRAD_V = np.array([[0.002, 0.010, 0.0], [0.0, -0.001, 0.003], [0.004, 0.0, 0.0015]])


def _linear_flow_forces(alpha: float, viscosity: str) -> tuple[np.ndarray, np.ndarray]:
    """(dp/dt, dK/dt) of a jittered 10^3 lattice, uniform rho and P, v = GRAD_V x, open box."""
    nx, dx = 10, 0.1
    g = (np.arange(nx) + 0.5) * dx - 0.5
    x = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T
    x += np.random.default_rng(3).uniform(-0.15 * dx, 0.15 * dx, x.shape)
    p = Particles.zeros(len(x), mass=dx**3)
    p.add_fluid()
    p.xyz[:] = x
    p.vxyz[:] = x @ GRAD_V.T
    f = p.fluid
    f["dens"][:] = 1.0
    f["pr"][:] = 0.1
    f["u"][:] = f["pr"] / (5.0 / 3.0 - 1.0)
    f["w"][:] = 1.0 + f["u"] + f["pr"]
    p.h[:] = 1.2 * dx
    core.set_eos(2, 5.0 / 3.0)
    core.set_kernel("cubic", 3)
    core.set_boundaries(np.zeros(3, dtype=bool), np.full(3, -1.0), np.full(3, 1.0))
    core.set_hydro_params(1.2, 1e-6, alpha, 0.0, 1.0, 0.3, 0.01, viscosity)
    core.prim2cons(p.xyz, p.vxyz, f["dens"], f["u"], "entropy", f["rhostar"], p.pxyz, f["en"])
    core.derivs_hydro(p, dx**3, "entropy")
    # the momenta again from the SPH density, so that the recovered velocity is exactly G x
    p.vxyz[:] = x @ GRAD_V.T
    core.prim2cons(p.xyz, p.vxyz, f["dens"], f["u"], "entropy", f["rhostar"], p.pxyz, f["en"])
    core.derivs_hydro(p, dx**3, "entropy")
    return f["fxyz"].copy(), f["den"].copy()


def test_reconstructed_viscosity_vanishes_on_a_linear_flow():
    """On v = G x (shear and compression, jittered particles, open edges) the reconstructed viscosity adds no
    force and no heat: below 1e-5 of what the standard viscosity adds there (measured 4e-7 and 1e-7, the
    velocities cons2prim recovers being linear only to its tolerance; the gradient is exact for a linear field)."""
    f0, _ = _linear_flow_forces(0.0, "standard")
    fstd, kstd = _linear_flow_forces(1.0, "standard")
    frec, krec = _linear_flow_forces(1.0, "reconstructed")
    visc_std = np.abs(fstd - f0).max()
    assert (
        visc_std > 1e-4 * np.abs(f0).max()
    )  # the standard viscosity acts (5e-4 of the edge pressure force)
    assert np.abs(frec - f0).max() < 1e-5 * visc_std
    assert kstd.max() > 0 and np.abs(krec).max() < 1e-5 * kstd.max()


def test_reconstructed_viscosity_is_checked():
    """An unknown viscosity name is refused with the known ones named."""
    with pytest.raises(ValueError, match="standard"):
        core.set_hydro_params(1.2, 1e-4, 1.0, 0.1, 1.0, 0.3, 0.01, "limited")


def _mm1_errors(tmp_path, viscosity: str) -> dict[str, float]:
    files = setup("shocktube", ["preset=mm1", "nx=200", "ndumps=1"], tmp_path)
    text = files.infile.read_text()
    assert "viscosity = 'standard'" in text
    files.infile.write_text(text.replace("viscosity = 'standard'", f"viscosity = '{viscosity}'"))
    run(files.infile, progress=False)
    return shocktube.l1_errors(read_dump(latest_dump(tmp_path / "shocktube")))


def test_reconstructed_viscosity_captures_the_mm1_shock(tmp_path):
    """Marti & Mueller problem 1 at nx = 200 with the reconstructed viscosity: L1 errors of rho, v, P below the
    standard run's bounds and L1(rho) below 0.9 of the standard run's (measured 0.121 against 0.153: the smooth
    rarefaction meets less viscosity)."""
    std = _mm1_errors(tmp_path / "std", "standard")
    rec = _mm1_errors(tmp_path / "rec", "reconstructed")
    print(f"MM1 nx = 200: standard {std}, reconstructed {rec}")
    for key, bound in {"rho": 0.184, "v": 0.028, "p": 0.100}.items():
        assert rec[key] < bound, key
    assert rec["rho"] < 0.9 * std["rho"]
