"""The linear relativistic sound wave in a periodic box."""

from __future__ import annotations

import numpy as np
import pytest
from grsph.setups import sinewave
from helpers import observed_order

from grsph import read_dump
from grsph.evfile import energy_and_lorentz, read_ev
from grsph.scene import setup_and_run


def _wave(tmp_path, *settings):
    d, _ = setup_and_run("sinewave", ["ndumps=1", *settings], tmp_path)
    return d, read_ev(tmp_path / "sinewave.ev")


@pytest.mark.parametrize("ien", ["entropy", "energy"])
def test_sound_wave_converges_at_second_order(tmp_path, ien):
    """After one period the density error, in units of the amplitude, falls as dx^2 (observed 1.98)."""
    nxs = [32, 64, 128]
    errs = []
    for nx in nxs:
        d, _ = _wave(tmp_path / str(nx), f"nx={nx}", f"ien_type={ien}")
        exact = sinewave.exact_solution(d.header, d.xyz[:, 0], d.time)
        errs.append(
            np.mean(np.abs(d.particles.fluid["dens"] - exact["rho"])) / d.header["amplitude"]
        )
    assert observed_order(1 / np.array(nxs), errs) > 1.8
    assert errs[-1] < 2.4e-3  # measured 2.0e-3 (entropy), 2.1e-3 (energy) at nx = 128


@pytest.mark.parametrize("ien", ["entropy", "energy"])
def test_periodic_run_conserves_momentum_and_energy(tmp_path, ien):
    """A steepening wave (A = 0.2) with viscosity and conductivity on: total momentum conserved to round-off in
    both forms (pairwise antisymmetric forces), total energy sum m e to round-off in the energy form."""
    d0_settings = ["nx=128", "amplitude=0.2", "alpha=1.0", "alphau=0.1", f"ien_type={ien}"]
    d, ev = _wave(tmp_path, *d0_settings)
    d0 = read_dump(tmp_path / "sinewave_00000.h5")
    scale = np.sum(d0.mass * np.abs(d0.pxyz[:, 0]))  # sum of |momenta|: the round-off scale
    mom0, mom1 = np.sum(d0.mass * d0.pxyz[:, 0]), np.sum(d.mass * d.pxyz[:, 0])
    assert abs(mom1 - mom0) < 1e-13 * scale
    if ien == "energy":
        e0, e1 = (
            np.sum(d0.mass * d0.particles.fluid["en"]),
            np.sum(d.mass * d.particles.fluid["en"]),
        )
        assert abs(e1 / e0 - 1) < 1e-13  # ~1e-16 per step, a few hundred steps
        assert ev["etot"][-1] == pytest.approx(ev["etot"][0], rel=1e-13)
    else:  # entropy form: the dissipation heats, e is conserved only to the truncation error
        energy, _, _ = energy_and_lorentz(d.particles)
        assert abs(np.sum(d.mass * energy) / ev["etot"][0] - 1) < 1e-5  # measured 1.6e-6
