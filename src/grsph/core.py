"""Thin wrappers around the Fortran core ``grsph._core.api``: one function per API routine.

Every wrapper passes Python-owned float64 arrays to Fortran without copying ((n, 3) C-ordered
arrays go in as their Fortran-ordered (3, n) transposes) and raises ``GrsphError`` when the
core returns an error code, naming the particle (0-based index) and its state. In a debug
build (``make debug``) floating-point traps are switched on around each call and off again
before numpy runs (docs/building.md, debug build).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator

import numpy as np

from grsph import _core
from grsph.particles import FLUID, FLUID_DTYPE
from grsph.variants import ENERGY_VARIABLES, VISCOSITIES, kernel, metric

api = _core.api


def _keep_freed_memory() -> None:
    """Have glibc's malloc keep freed memory in the heap for reuse instead of returning it to the
    kernel. Each step allocates and frees some thirty per-particle work arrays in the core (and
    numpy its temporaries); above malloc's default thresholds every one was a fresh mapping the
    kernel had to fault in and zero page by page on first touch, mostly in the serial parts of
    the step: a 7e4-particle slab spent 3 % of its time there, and the change took 3-4 % off its
    steps. The peak memory is that of the arrays themselves either way. Other C libraries are
    left as they are."""
    import ctypes

    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return
    m_trim_threshold, m_mmap_threshold = -1, -3  # glibc's malloc.h
    mallopt(m_mmap_threshold, 32 * 2**20)  # the largest glibc allows on 64-bit systems
    mallopt(m_trim_threshold, 2**30)


_keep_freed_memory()

#: Messages for the codes of src/fortran/base/errors.f90 (a test checks they stay in step).
ERROR_MESSAGES: dict[int, str] = {
    1: "unknown metric selector",
    2: "black-hole mass must be > 0",
    3: "spin must satisfy |a/M| <= 1 (and be 0 in Minkowski and Schwarzschild)",
    4: "integrator parameter out of range",
    5: "velocity is not timelike (U^0 undefined)",
    6: "conservative-to-primitive recovery did not converge",
    7: "implicit leapfrog iteration did not converge (reduce C_force or dtfixed)",
    8: "non-finite value (NaN or Inf) produced",
    9: "metric is singular here (inside the horizon in Boyer-Lindquist coordinates, or r = 0)",
    10: "inconsistent array sizes",
    11: "smoothing-length iteration did not converge",
    12: "interrupted on request",
    13: "the particle's step is below the finest timestep bin (dtmax/2^30): shorten dtmax",
}
IERR_INTERRUPTED = 12
IERR_NONFINITE = 8

DEBUG_BUILD: bool = bool(api.api_debug_build())


class GrsphError(RuntimeError):
    """An error reported by the Fortran core; ``code`` is the ierr value, ``particle`` the index."""

    def __init__(self, message: str, code: int, particle: int | None = None):
        super().__init__(message)
        self.code = code
        self.particle = particle


class Interrupted(Exception):  # noqa: N818 (a request, not an error)
    """An evolution stopped because its interrupt flag was set; ``time`` is the time reached
    (the fluid: a step boundary, with the next Courant step ``dtnext`` and the particle-updates
    done; with individual timesteps a synchronisation point, ``tick`` on the interval's grid) or
    None (test particles: the arrays are partly advanced)."""

    def __init__(
        self,
        time: float | None,
        dtnext: float = 0.0,
        nupdates: int = 0,
        tick: int = 0,
        removal_work: float = 0.0,
    ):
        super().__init__("interrupted on request")
        self.time, self.dtnext, self.nupdates, self.tick = time, dtnext, nupdates, tick
        self.removal_work = removal_work  #: the fluid's accretion work reached (evolve_hydro)


def no_interrupt() -> np.ndarray:
    """An interrupt flag for api_evolve_dust and api_hydro: set element 0 non-zero (from another
    thread, while the core runs) to stop the evolution (integrate/evolve.f90)."""
    return np.zeros(1, dtype=np.int32)


@contextlib.contextmanager
def fortran_call() -> Iterator[None]:
    """Enable FP traps for the duration of a core call in a debug build (no-op otherwise)."""
    if not DEBUG_BUILD:
        yield
        return
    api.api_set_fpe_traps(1)
    try:
        yield
    finally:
        api.api_set_fpe_traps(0)


def check(ierr: int, ibad: int, what: str, describe: Callable[[int], str] | None = None) -> None:
    """Raise GrsphError for a non-zero ierr; ``describe(i)`` tells the state of particle i."""
    if ierr == 0:
        return
    msg = f"{what}: {ERROR_MESSAGES.get(ierr, f'error code {ierr}')}"
    particle = None
    if ibad > 0:
        particle = ibad - 1
        msg += f" at particle {particle}"
        if describe is not None:
            msg += f" ({describe(particle)})"
    raise GrsphError(msg, ierr, particle)


def _state_describer(**arrays: np.ndarray) -> Callable[[int], str]:
    def describe(i: int) -> str:
        return ", ".join(f"{k}={np.array2string(v[i], precision=10)}" for k, v in arrays.items())

    return describe


def _f(arr: np.ndarray) -> np.ndarray:
    """Fortran view of a C-ordered (n, k) float64 array, refusing anything that would be copied."""
    if arr.dtype != np.float64 or not arr.flags.c_contiguous:
        raise TypeError("particle arrays must be C-contiguous float64 (n, k) arrays")
    return arr.T


def _require_finite(what: str, **values: float) -> None:
    # NaN never reaches the core: an ordered comparison with NaN would trap in a debug build
    bad = {k: v for k, v in values.items() if not np.isfinite(v)}
    if bad:
        raise GrsphError(f"{what}: non-finite {', '.join(f'{k}={v}' for k, v in bad.items())}", 8)


def omp_max_threads() -> int:
    """Threads an OpenMP parallel region of the core will use."""
    return int(api.api_omp_max_threads())


def set_num_threads(n: int) -> None:
    """Use n OpenMP threads in later core calls."""
    api.api_set_num_threads(int(n))


# --- the core's settings ------------------------------------------------------------------
# Each set_* below sends the parameters of one core module and records them here, so that
# saved_settings() can put them back: the core's settings are global to the process.

_settings: dict[str, dict] = {}


def _record(setter: str, **values) -> None:
    _settings[setter] = values


def set_metric(name: str, mass: float = 1.0, spin: float = 0.0) -> None:
    """Choose the spacetime for every following call (metric/metric.f90)."""
    ident = metric(name).id
    _require_finite("set_metric", mass=mass, spin=spin)
    with fortran_call():
        ierr = api.api_set_metric(ident, float(mass), float(spin))
    check(ierr, 0, f"set_metric({name!r}, mass={mass}, spin={spin})")
    _record("metric", name=name, mass=mass, spin=spin)


def set_timestep(
    c_cour: float = 0.3,
    c_force: float = 0.25,
    dtfixed: float = 0.0,
    tolv: float = 1e-2,
    limiter: bool = True,
) -> None:
    """Courant and force factors, fixed step (0 = off), the SPH predictor tolerance and the
    limiter of individual timesteps (integrate/timestep.f90)."""
    _require_finite("set_timestep", c_cour=c_cour, c_force=c_force, dtfixed=dtfixed, tolv=tolv)
    with fortran_call():
        ierr = api.api_set_timestep(c_cour, c_force, dtfixed, tolv, int(limiter))
    check(
        ierr, 0, f"set_timestep(C_cour={c_cour}, C_force={c_force}, dtfixed={dtfixed}, tolv={tolv})"
    )
    _record("timestep", c_cour=c_cour, c_force=c_force, dtfixed=dtfixed, tolv=tolv, limiter=limiter)


def set_leapfrog(
    ptol: float = 1e-13, xtol: float = 1e-13, itsmax: int = 50, iorder: int = 2
) -> None:
    """Tolerances, iteration cap and order (2 or 4) of the implicit leapfrog
    (integrate/step_leapfrog.f90)."""
    _require_finite("set_leapfrog", ptol=ptol, xtol=xtol)
    with fortran_call():
        ierr = api.api_set_leapfrog(ptol, xtol, int(itsmax), int(iorder))
    check(ierr, 0, f"set_leapfrog(ptol={ptol}, xtol={xtol}, itsmax={itsmax}, iorder={iorder})")
    _record("leapfrog", ptol=ptol, xtol=xtol, itsmax=itsmax, iorder=iorder)


def set_accretion(accradius1: float = 0.0) -> None:
    """Accretion radius in the metric's r (0 = none; integrate/evolve.f90)."""
    _require_finite("set_accretion", accradius1=accradius1)
    with fortran_call():
        ierr = api.api_set_accretion(accradius1)
    check(ierr, 0, f"set_accretion(accradius1={accradius1})")
    _record("accretion", accradius1=accradius1)


def set_integrator(
    c_force: float = 0.25,
    dtfixed: float = 0.0,
    ptol: float = 1e-13,
    xtol: float = 1e-13,
    itsmax: int = 50,
    iorder: int = 2,
    accradius1: float = 0.0,
) -> None:
    """The test-particle integrator in one call (scripts, tests): C_force and dtfixed (the SPH
    factors at their defaults), the leapfrog and the accretion radius."""
    set_timestep(c_force=c_force, dtfixed=dtfixed)
    set_leapfrog(ptol, xtol, itsmax, iorder)
    set_accretion(accradius1)


def metric_at(xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(gcov, gcon, sqrtg) at points xyz (n, 3): shapes (n, 4, 4), (n, 4, 4), (n,)."""
    xyz = np.ascontiguousarray(xyz, dtype=np.float64).reshape(-1, 3)
    with fortran_call():
        gcov, gcon, sqrtg, ierr, ibad = api.api_metric(xyz.T)
    check(ierr, ibad, "metric", _state_describer(xyz=xyz))
    return np.moveaxis(gcov, -1, 0), np.moveaxis(gcon, -1, 0), sqrtg


def metric_derivs_at(xyz: np.ndarray) -> np.ndarray:
    """dg_{mu nu}/dx^k at points xyz (n, 3), shape (n, 4, 4, 3) indexed [i, mu, nu, k]."""
    xyz = np.ascontiguousarray(xyz, dtype=np.float64).reshape(-1, 3)
    with fortran_call():
        dgcov, ierr, ibad = api.api_metric_derivs(xyz.T)
    check(ierr, ibad, "metric derivatives", _state_describer(xyz=xyz))
    return np.moveaxis(dgcov, -1, 0)


def metric_radius(xyz: np.ndarray) -> tuple[np.ndarray, float]:
    """The metric's radial coordinate at xyz (n, 3), and the outer-horizon radius."""
    xyz = np.ascontiguousarray(xyz, dtype=np.float64).reshape(-1, 3)
    with fortran_call():
        r, rh = api.api_metric_radius(xyz.T)
    return r, float(rh)


def prim2cons_dust(xyz: np.ndarray, vxyz: np.ndarray, pxyz: np.ndarray) -> None:
    """Fill pxyz in place with p_i = U^0 g_{i mu} v^mu (pressureless particles)."""
    with fortran_call():
        ierr, ibad = api.api_prim2cons_dust(_f(xyz), _f(vxyz), _f(pxyz))
    check(ierr, ibad, "prim2cons", _state_describer(xyz=xyz, vxyz=vxyz))


def cons2prim_dust(
    xyz: np.ndarray, pxyz: np.ndarray, vxyz: np.ndarray, energy: np.ndarray, lorentz: np.ndarray
) -> None:
    """Fill vxyz, the canonical energy e = -p_0 and the Lorentz factor in place from pxyz."""
    with fortran_call():
        ierr, ibad = api.api_cons2prim_dust(_f(xyz), _f(pxyz), _f(vxyz), energy, lorentz)
    check(ierr, ibad, "cons2prim", _state_describer(xyz=xyz, pxyz=pxyz))


def evolve_dust(
    t: float,
    tout: float,
    xyz: np.ndarray,
    pxyz: np.ndarray,
    vxyz: np.ndarray,
    h: np.ndarray,
    interrupt: np.ndarray | None = None,
) -> int:
    """Advance test particles from t to tout in place; returns the particle-steps taken. Raises
    Interrupted (arrays partly advanced) if ``interrupt`` (no_interrupt()) is set meanwhile."""
    interrupt = no_interrupt() if interrupt is None else interrupt
    for name, arr in (("h", h),):
        if arr.dtype != np.float64 or not arr.flags.c_contiguous:
            raise TypeError(f"{name} must be a contiguous float64 array")
    with fortran_call():
        nsteps, ierr, ibad = api.api_evolve_dust(t, tout, _f(xyz), _f(pxyz), _f(vxyz), h, interrupt)
    if ierr == IERR_INTERRUPTED:
        raise Interrupted(None)
    check(
        ierr, ibad, f"evolve from t={t} to {tout}", _state_describer(xyz=xyz, pxyz=pxyz, vxyz=vxyz)
    )
    return int(nsteps)


def set_kernel(name: str, ndim: int) -> None:
    """Choose the SPH kernel and the number of dimensions (sph/kernel.f90)."""
    check(api.api_set_kernel(kernel(name).id, int(ndim)), 0, f"set_kernel({name!r}, ndim={ndim})")
    _record("kernel", name=name, ndim=ndim)


def kernel_values(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float, float]:
    """(f(q), df/dq, support radius, normalisation C_d, default hfact) of the chosen kernel."""
    q = np.ascontiguousarray(q, dtype=np.float64)
    f, df, radkern, cnorm, hfact = api.api_kernel(q)
    return f, df, float(radkern), float(cnorm), float(hfact)


def set_eos(ieos: int, gamma: float) -> None:
    """Choose the equation of state (2: ideal gas, 11: zero pressure) and the adiabatic index."""
    _require_finite("set_eos", gamma=gamma)
    check(api.api_set_eos(int(ieos), float(gamma)), 0, f"set_eos(ieos={ieos}, gamma={gamma})")
    _record("eos", ieos=ieos, gamma=gamma)


def power_near(rho: np.ndarray, rho0: np.ndarray) -> np.ndarray:
    """rho^gamma as the metric sub-steps' cons2prim takes it, from a nearby density rho0 (eos.f90)."""
    rho, rho0 = np.broadcast_arrays(
        np.asarray(rho, dtype=np.float64), np.asarray(rho0, dtype=np.float64)
    )
    return api.api_power_near(np.ascontiguousarray(rho), np.ascontiguousarray(rho0))


def prim2cons(xyz, vxyz, dens, u, ien_type, rhostar, pxyz, en) -> None:
    """Fill rho*, p_i and the entropy or energy variable in place from v, rho and u."""
    with fortran_call():
        ierr, ibad = api.api_prim2cons(
            _f(xyz), _f(vxyz), dens, u, ENERGY_VARIABLES[ien_type].id, rhostar, _f(pxyz), en
        )
    check(ierr, ibad, "prim2cons", _state_describer(xyz=xyz, vxyz=vxyz, dens=dens, u=u))


def cons2prim(xyz, rhostar, pxyz, en, ien_type, w, vxyz, dens, u, pr) -> None:
    """Recover v, rho, u, P (and the enthalpy w, used as the next guess) in place."""
    with fortran_call():
        ierr, ibad = api.api_cons2prim(
            _f(xyz), rhostar, _f(pxyz), en, ENERGY_VARIABLES[ien_type].id, w, _f(vxyz), dens, u, pr
        )
    check(
        ierr,
        ibad,
        f"cons2prim ({ien_type})",
        _state_describer(xyz=xyz, rhostar=rhostar, pxyz=pxyz, **{ien_type: en}),
    )


def set_boundaries(
    periodic=(False, False, False), xmin=(0.0, 0.0, 0.0), xmax=(1.0, 1.0, 1.0)
) -> None:
    """Periodic directions and the box they wrap."""
    ierr = api.api_set_boundaries(
        np.array([int(bool(p)) for p in periodic], dtype=np.int32),
        np.asarray(xmin, dtype=float),
        np.asarray(xmax, dtype=float),
    )
    check(ierr, 0, f"set_boundaries(periodic={periodic}, xmin={xmin}, xmax={xmax})")
    _record("boundaries", periodic=periodic, xmin=xmin, xmax=xmax)


def neighbour_count(xyz: np.ndarray, h: np.ndarray, symmetric: bool = False) -> np.ndarray:
    """Neighbours j != i within radkern h_i (or radkern max(h_i, h_j)) of each particle, via the tree."""
    with fortran_call():
        nneigh, ierr = api.api_neighbour_count(_f(xyz), h, int(symmetric))
    check(ierr, 0, "neighbour tree")
    return nneigh


#: the density sum's weights (sph/density.f90:iweight_*): none, the squared lapse, or the lapse
#: where the horizon is a coordinate singularity (Boyer-Lindquist forms) and none elsewhere
DENSITY_WEIGHTS: dict[str, int] = {"none": 0, "lapse": 1, "auto": 2}


def set_density_params(hfact: float, tolh: float = 1e-4, weight: str = "auto") -> None:
    """h = hfact (m/rho*)^(1/d), iterated to |dh|/h < tolh; rho* summed with the weight
    ``weight`` (DENSITY_WEIGHTS; docs/theory.md)."""
    _require_finite("set_density_params", hfact=hfact, tolh=tolh)
    if weight not in DENSITY_WEIGHTS:
        raise ValueError(
            f"set_density_params: weight {weight!r} is not one of {tuple(DENSITY_WEIGHTS)}"
        )
    check(
        api.api_set_density_params(float(hfact), float(tolh), DENSITY_WEIGHTS[weight]),
        0,
        f"set_density_params({hfact}, {tolh}, {weight!r})",
    )
    _record("density", hfact=hfact, tolh=tolh, weight=weight)


def density(
    xyz: np.ndarray, pmass: float, h: np.ndarray, rhostar: np.ndarray, omega: np.ndarray
) -> None:
    """SPH summation for rho* with h iterated to self-consistency (h, rho*, Omega in place)."""
    with fortran_call():
        ierr, ibad = api.api_density(_f(xyz), float(pmass), h, rhostar, omega)
    check(ierr, ibad, "density", _state_describer(xyz=xyz, h=h))


def set_viscosity(
    alpha: float = 1.0, alphau: float = 0.1, beta: float = 1.0, viscosity: str = "standard"
) -> None:
    """Artificial viscosity and conductivity (sph/viscosity.f90); ``viscosity`` is the velocity
    jump the viscosity sees (grsph.variants.VISCOSITIES)."""
    if viscosity not in VISCOSITIES:
        raise ValueError(
            f"set_viscosity: viscosity {viscosity!r} is not one of {tuple(VISCOSITIES)}"
        )
    _require_finite("set_viscosity", alpha=alpha, alphau=alphau, beta=beta)
    ierr = api.api_set_viscosity(alpha, alphau, beta, VISCOSITIES[viscosity].id)
    check(ierr, 0, f"set_viscosity(alpha={alpha}, alphau={alphau}, beta={beta}, {viscosity!r})")
    _record("viscosity", alpha=alpha, alphau=alphau, beta=beta, viscosity=viscosity)


def set_gravity(selfgravity: bool = False, tree_accuracy: float = 0.5) -> None:
    """Self-gravity of the gas in the SPH step on or off, and the opening angle of its tree
    (gravity/selfgravity.f90); tree_accuracy = 0 is direct summation."""
    where = f"set_gravity(selfgravity={selfgravity}, tree_accuracy={tree_accuracy})"
    _require_finite("set_gravity", tree_accuracy=tree_accuracy)
    check(api.api_set_gravity(int(bool(selfgravity)), float(tree_accuracy)), 0, where)
    _record("gravity", selfgravity=bool(selfgravity), tree_accuracy=tree_accuracy)


def softening(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Kernel-softened gravity of the chosen 3D kernel at q = r/h (gravity/softening.f90):
    M(q)/q^2 (acceleration G m that/h^2), the potential G m that/h, and I(q) (dphi/dh G m that/h^2)."""
    q = np.ascontiguousarray(q, dtype=np.float64)
    fsoft, psoft, dpdh, ierr = api.api_softening(q)
    check(ierr, 0, "softening (the kernel must be set for 3 dimensions)")
    return fsoft, psoft, dpdh


def gravity(
    xyz: np.ndarray,
    h: np.ndarray,
    pmass: float,
    rhostar: np.ndarray,
    omega: np.ndarray,
    direct: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Self-gravity (G = 1) of particles of mass pmass whose h, rho* and Omega come from
    ``density``: the potential phi (n,) and the acceleration (n, 3), on the tree or (``direct``)
    by summation over every pair."""
    with fortran_call():
        phi, gxyz, ierr = api.api_gravity(int(direct), _f(xyz), h, float(pmass), rhostar, omega)
    check(ierr, 0, "gravity (the kernel must be set for 3 dimensions)")
    return phi, np.ascontiguousarray(gxyz.T)


def set_hydro_params(
    hfact: float,
    tolh: float,
    alpha: float,
    alphau: float,
    beta: float,
    c_cour: float,
    tolv: float,
    viscosity: str = "standard",
) -> None:
    """The SPH solver in one call (scripts, tests): density, dissipation, and the Courant factor
    and predictor tolerance (the other timestep settings kept)."""
    set_density_params(hfact, tolh)
    set_viscosity(alpha, alphau, beta, viscosity)
    step = {**_DEFAULTS["timestep"], **_settings.get("timestep", {})}
    set_timestep(c_cour, step["c_force"], step["dtfixed"], tolv, step["limiter"])


#: the core's settings at start-up (the initial values of the Fortran modules)
_DEFAULTS: dict[str, dict] = {
    "metric": {"name": "minkowski", "mass": 1.0, "spin": 0.0},
    "timestep": {"c_cour": 0.3, "c_force": 0.25, "dtfixed": 0.0, "tolv": 1e-2, "limiter": True},
    "leapfrog": {"ptol": 1e-13, "xtol": 1e-13, "itsmax": 50, "iorder": 2},
    "accretion": {"accradius1": 0.0},
    "eos": {"ieos": 2, "gamma": 5.0 / 3.0},
    "kernel": {"name": "cubic", "ndim": 3},
    "boundaries": {"periodic": (False, False, False), "xmin": (0.0,) * 3, "xmax": (1.0,) * 3},
    "density": {"hfact": 1.2, "tolh": 1e-4, "weight": "auto"},
    "viscosity": {"alpha": 1.0, "alphau": 0.1, "beta": 1.0, "viscosity": "standard"},
    "gravity": {"selfgravity": False, "tree_accuracy": 0.5},
}
_SETTERS: dict[str, Callable[..., None]] = {
    "metric": set_metric,
    "timestep": set_timestep,
    "leapfrog": set_leapfrog,
    "accretion": set_accretion,
    "eos": set_eos,
    "kernel": set_kernel,
    "boundaries": set_boundaries,
    "density": set_density_params,
    "viscosity": set_viscosity,
    "gravity": set_gravity,
}


def current_settings() -> dict[str, dict]:
    """Every setting of the core as last sent (the start-up values where none was)."""
    return {name: dict(_settings.get(name, default)) for name, default in _DEFAULTS.items()}


def apply_settings(settings: dict[str, dict]) -> None:
    """Send the settings of ``current_settings()``'s form to the core."""
    for name, values in settings.items():
        _SETTERS[name](**values)


def reset_settings() -> None:
    """Every core module back to its start-up settings."""
    apply_settings(_DEFAULTS)


@contextlib.contextmanager
def saved_settings() -> Iterator[dict[str, dict]]:
    """Run a block that changes the core's settings (a relaxation, an injection, a test) and
    restore them after it, whatever happens inside."""
    before = current_settings()
    try:
        yield before
    finally:
        apply_settings(before)


def _fluid_args(p, ien_type: str) -> tuple:
    """The arguments of api_hydro after its scalars: xyz, pxyz, vxyz, h, ifixed, then the fluid
    arrays in the core's order (particles.FLUID, read from the core)."""
    f = p.fluid
    fluid = tuple(_f(f[name]) if ncomp == 3 else f[name] for name, ncomp in FLUID.items())
    return (_f(p.xyz), _f(p.pxyz), _f(p.vxyz), p.h, p.ifixed, *fluid)


def _fluid_describer(p, ien_type):
    return _state_describer(
        xyz=p.xyz, pxyz=p.pxyz, h=p.h, rhostar=p.fluid["rhostar"], **{ien_type: p.fluid["en"]}
    )


def _hydro(
    task: int,
    p,
    clock: np.ndarray,
    tout: float,
    pmass: float,
    ien_type: str,
    interrupt: np.ndarray | None = None,
):
    interrupt = no_interrupt() if interrupt is None else interrupt
    for name, arr in (("h", p.h), *p.fluid.items()):
        want = np.dtype(FLUID_DTYPE.get(name, np.float64))
        if arr.dtype != want or not arr.flags.c_contiguous:
            raise TypeError(f"fluid array {name} must be a contiguous {want} array")
    with fortran_call():
        return api.api_hydro(
            task,
            clock,
            tout,
            pmass,
            ENERGY_VARIABLES[ien_type].id,
            *_fluid_args(p, ien_type),
            interrupt,
        )


def derivs_hydro(p, pmass: float, ien_type: str, dtmax: float = 0.0) -> float:
    """Density, primitives and forces of the current state in place; returns the next Courant
    step. With dtmax > 0, p.fluid["ibin"] gets each particle's timestep bin in intervals dtmax."""
    clock = np.zeros(4)
    *_, ierr, ibad = _hydro(1, p, clock, dtmax, pmass, ien_type)
    check(ierr, ibad, "derivs", _fluid_describer(p, ien_type))
    return float(clock[1])


def evolve_hydro(
    p,
    t: float,
    tout: float,
    dtnext: float,
    pmass: float,
    ien_type: str,
    interrupt: np.ndarray | None = None,
    removal_work: float = 0.0,
) -> tuple[float, int, int, int, float]:
    """Advance the fluid from t to tout in place; returns (next Courant step, steps, particle-updates,
    particle-sub-steps of the metric force, removal_work): removal_work accumulates the energy
    accretion takes from the live gas besides the accreted particles' own (entropy form;
    step_sph.f90: add_removal_work). If ``interrupt`` (no_interrupt()) is set meanwhile, raises
    Interrupted at the next step boundary, with the time reached."""
    clock = np.array([t, dtnext, 0.0, removal_work])
    nsteps, nupdates, nsub, ierr, ibad = _hydro(2, p, clock, tout, pmass, ien_type, interrupt)
    if ierr == IERR_INTERRUPTED:
        raise Interrupted(float(clock[0]), float(clock[1]), int(nupdates), 0, float(clock[3]))
    check(
        ierr,
        ibad,
        f"evolve from t={t} to {tout} (stopped at t={clock[0]})",
        _fluid_describer(p, ien_type),
    )
    return float(clock[1]), int(nsteps), int(nupdates), int(nsub), float(clock[3])


#: the finest bin of individual timesteps (block_steps.f90: maxbin), and the ticks of a grid
#: interval (2^maxbin)
BIN_MAX = 30
TICKS = 2**BIN_MAX


def timestep_bins(
    dt: np.ndarray, dtmax: float, bold: np.ndarray, bwant: np.ndarray, tick: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The core's bin rules (block_steps.f90): the bin of each step dt in an interval dtmax, and the
    bin of the next step of a particle whose step of bin bold ended at tick and that asks for
    bwant (longer steps only from a grid point of their own bin)."""
    with fortran_call():
        return api.api_timestep_bins(
            np.asarray(dt, dtype=np.float64),
            float(dtmax),
            np.asarray(bold, dtype=np.int32),
            np.asarray(bwant, dtype=np.int32),
            np.asarray(tick, dtype=np.int64),
        )


def evolve_hydro_blocks(
    p,
    t0: float,
    tout: float,
    tick: int,
    pmass: float,
    ien_type: str,
    interrupt: np.ndarray | None = None,
    removal_work: float = 0.0,
) -> tuple[float, int, int, int, int, float]:
    """Advance the fluid with individual timesteps (block_steps.f90) over the grid interval
    [t0, tout] from tick ``tick`` (0 at t0; TICKS at tout) to its end, with the bins in
    p.fluid["ibin"]; returns (time reached, tick reached, substeps, particle-updates,
    particle-sub-steps of the metric force, removal_work as evolve_hydro's). If ``interrupt`` is
    set meanwhile, raises Interrupted at the next synchronisation point (every particle's step
    ended), its time and ``tick`` the tick reached."""
    clock = np.array([t0, float(tick), t0, removal_work])
    nsteps, nupdates, nsub, ierr, ibad = _hydro(3, p, clock, tout, pmass, ien_type, interrupt)
    if ierr == IERR_INTERRUPTED:
        raise Interrupted(float(clock[2]), 0.0, int(nupdates), int(clock[1]), float(clock[3]))
    check(
        ierr,
        ibad,
        f"evolve from t={t0} to {tout} with individual timesteps (stopped at t={clock[2]})",
        _fluid_describer(p, ien_type),
    )
    return float(clock[2]), int(clock[1]), int(nsteps), int(nupdates), int(nsub), float(clock[3])
