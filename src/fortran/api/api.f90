!> The only file f2py reads: a thin layer between Python and the core (docs/building.md, the thin-API rule).
!! Subroutines only, explicit-shape float64 arrays (Fortran order; Python passes (n,3) C-ordered
!! arrays as their (3,n) transposes, so nothing is copied), `ierr` out, never `stop`.
!! `ibad` is the 1-based index of the first failing particle (0 if none). Every routine here
!! has one Python wrapper in grsph/core.py, which raises on ierr /= 0.
module api
 use grsph_kinds, only: dp, i8, i1
 implicit none
 public   ! every routine here is for f2py to wrap

contains

!> Number of OpenMP threads a parallel region will use (1 without OpenMP).
subroutine api_omp_max_threads(nthreads)
 use omp_info, only: max_threads
 integer, intent(out) :: nthreads
 nthreads = max_threads()
end subroutine api_omp_max_threads

!> Use nthreads OpenMP threads from now on.
subroutine api_set_num_threads(nthreads)
 use omp_info, only: set_threads
 integer, intent(in) :: nthreads
 call set_threads(nthreads)
end subroutine api_set_num_threads

!> 1 for a debug build (-fcheck=all, FP traps expected), 0 otherwise.
subroutine api_debug_build(idebug)
 use build_config, only: debug_build
 integer, intent(out) :: idebug
 idebug = merge(1, 0, debug_build)
end subroutine api_debug_build

!> Switch the FP traps on (ion = 1) or off (ion = 0) on every thread.
subroutine api_set_fpe_traps(ion)
 use fpe_traps, only: set_fpe_traps
 integer, intent(in) :: ion
 call set_fpe_traps(ion /= 0)
end subroutine api_set_fpe_traps

!> The selectors of variant family ifamily (1 metrics, 2 kernels, 3 viscosities, 4 energy
!! variables, 5 equations of state) in ids(1:nids); grsph.variants names them and a test checks
!! that the two lists agree.
subroutine api_variant_ids(ifamily, ids, nids, ierr)
 use metric,    only: metric_ids
 use kernel,    only: kernel_ids
 use viscosity, only: viscosity_ids
 use cons2prim, only: energy_ids
 use eos,       only: eos_ids
 use errors,    only: ierr_ok, ierr_bad_param
 integer, intent(in)  :: ifamily
 integer, intent(out) :: ids(32), nids, ierr
 ids = 0
 nids = 0
 ierr = ierr_ok
 select case(ifamily)
 case(1)
    nids = size(metric_ids)
    ids(1:nids) = metric_ids
 case(2)
    nids = size(kernel_ids)
    ids(1:nids) = kernel_ids
 case(3)
    nids = size(viscosity_ids)
    ids(1:nids) = viscosity_ids
 case(4)
    nids = size(energy_ids)
    ids(1:nids) = energy_ids
 case(5)
    nids = size(eos_ids)
    ids(1:nids) = eos_ids
 case default
    ierr = ierr_bad_param
 end select
end subroutine api_variant_ids

!> Properties of metric imet (1 = yes): takes a spin, horizon is a coordinate singularity, curved.
subroutine api_metric_properties(imet, irotating, isingular, icurved, ierr)
 use metric, only: metric_properties
 integer, intent(in)  :: imet
 integer, intent(out) :: irotating, isingular, icurved, ierr
 logical :: rotating, singular, curved
 call metric_properties(imet, rotating, singular, curved, ierr)
 irotating = merge(1, 0, rotating)
 isingular = merge(1, 0, singular)
 icurved = merge(1, 0, curved)
end subroutine api_metric_properties

!> Support radius (units of h) and default hfact of kernel ikern.
subroutine api_kernel_properties(ikern, radkern_out, hfact_out, ierr)
 use kernel, only: kernel_properties
 integer,  intent(in)  :: ikern
 real(dp), intent(out) :: radkern_out, hfact_out
 integer,  intent(out) :: ierr
 call kernel_properties(ikern, radkern_out, hfact_out, ierr)
end subroutine api_kernel_properties

!> Choose the spacetime: selector, mass M (> 0) and spin a/M (|a/M| <= 1).
subroutine api_set_metric(imet, mass, spin, ierr)
 use metric, only: set_metric
 integer,  intent(in)  :: imet
 real(dp), intent(in)  :: mass, spin
 integer,  intent(out) :: ierr
 call set_metric(imet, mass, spin, ierr)
end subroutine api_set_metric

!> Timestep control (timestep.f90): C_cour, C_force, dtfixed and the SPH predictor tolerance tolv.
subroutine api_set_timestep(c_cour, c_force, dtfixed, tolv, ilimiter, ierr)
 use timestep, only: set_timestep_params
 real(dp), intent(in)  :: c_cour, c_force, dtfixed, tolv
 integer,  intent(in)  :: ilimiter
 integer,  intent(out) :: ierr
 call set_timestep_params(c_cour, c_force, dtfixed, tolv, ilimiter, ierr)
end subroutine api_set_timestep

!> The implicit leapfrog (step_leapfrog.f90): tolerances, iteration cap and order.
subroutine api_set_leapfrog(ptol, xtol, itsmax, iorder, ierr)
 use step_leapfrog, only: set_leapfrog_params
 real(dp), intent(in)  :: ptol, xtol
 integer,  intent(in)  :: itsmax, iorder
 integer,  intent(out) :: ierr
 call set_leapfrog_params(ptol, xtol, itsmax, iorder, ierr)
end subroutine api_set_leapfrog

!> The accretion radius (evolve.f90; 0 = none).
subroutine api_set_accretion(accradius1, ierr)
 use evolve, only: set_accretion_params
 real(dp), intent(in)  :: accradius1
 integer,  intent(out) :: ierr
 call set_accretion_params(accradius1, ierr)
end subroutine api_set_accretion

!> g_{mu nu}, g^{mu nu} and sqrt(-g) at n points.
subroutine api_metric(n, xyz, gcov, gcon, sqrtg, ierr, ibad)
 use metric, only: get_metric
 use errors, only: first_error
 integer,  intent(in)  :: n
 real(dp), intent(in)  :: xyz(3,n)
 real(dp), intent(out) :: gcov(0:3,0:3,n), gcon(0:3,0:3,n), sqrtg(n)
 integer,  intent(out) :: ierr, ibad
 integer :: i, ierrs(n)
 do i = 1, n
    call get_metric(xyz(:,i), gcov(:,:,i), gcon(:,:,i), sqrtg(i), ierrs(i))
 enddo
 call first_error(ierrs, ierr, ibad)
end subroutine api_metric

!> dgcov(mu,nu,k,i) = d g_{mu nu}/d x^k at n points.
subroutine api_metric_derivs(n, xyz, dgcov, ierr, ibad)
 use metric, only: get_metric_derivs
 use errors, only: first_error
 integer,  intent(in)  :: n
 real(dp), intent(in)  :: xyz(3,n)
 real(dp), intent(out) :: dgcov(0:3,0:3,3,n)
 integer,  intent(out) :: ierr, ibad
 integer :: i, ierrs(n)
 do i = 1, n
    call get_metric_derivs(xyz(:,i), dgcov(:,:,:,i), ierrs(i))
 enddo
 call first_error(ierrs, ierr, ibad)
end subroutine api_metric_derivs

!> The metric's radial coordinate at n points, and the outer horizon radius.
subroutine api_metric_radius(n, xyz, r, rhorizon)
 use metric, only: metric_radius, horizon_radius
 integer,  intent(in)  :: n
 real(dp), intent(in)  :: xyz(3,n)
 real(dp), intent(out) :: r(n), rhorizon
 integer :: i
 do i = 1, n
    r(i) = metric_radius(xyz(:,i))
 enddo
 rhorizon = horizon_radius()
end subroutine api_metric_radius

!> Canonical momenta p_i of pressureless particles from their coordinate velocities (in place).
subroutine api_prim2cons_dust(n, xyz, vxyz, pxyz, ierr, ibad)
 use cons2prim, only: prim2cons_dust
 use errors,    only: first_error
 integer,  intent(in)    :: n
 real(dp), intent(in)    :: xyz(3,n), vxyz(3,n)
 real(dp), intent(inout) :: pxyz(3,n)
 integer,  intent(out)   :: ierr, ibad
 integer :: ierrs(n)
 call prim2cons_dust(n, xyz, vxyz, pxyz, ierrs)
 call first_error(ierrs, ierr, ibad)
end subroutine api_prim2cons_dust

!> Velocities, canonical energies e = -p_0 and Lorentz factors of pressureless particles (in place).
subroutine api_cons2prim_dust(n, xyz, pxyz, vxyz, energy, lorentz, ierr, ibad)
 use cons2prim, only: cons2prim_dust
 use errors,    only: first_error
 integer,  intent(in)    :: n
 real(dp), intent(in)    :: xyz(3,n), pxyz(3,n)
 real(dp), intent(inout) :: vxyz(3,n), energy(n), lorentz(n)
 integer,  intent(out)   :: ierr, ibad
 integer :: ierrs(n)
 call cons2prim_dust(n, xyz, pxyz, vxyz, energy, lorentz, ierrs)
 call first_error(ierrs, ierr, ibad)
end subroutine api_cons2prim_dust

!> Evolve test particles from t to tout in place; nsteps = particle-steps taken. interrupt(1)
!! may be set non-zero by another thread while this runs (the GIL is released): evolve.f90.
subroutine api_evolve_dust(n, t, tout, xyz, pxyz, vxyz, h, interrupt, nsteps, ierr, ibad)
 use evolve, only: evolve_testparticles
 !f2py threadsafe
 integer,     intent(in)    :: n
 integer,     intent(inout) :: interrupt(1)
 real(dp),    intent(in)    :: t, tout
 real(dp),    intent(inout) :: xyz(3,n), pxyz(3,n), vxyz(3,n), h(n)
 integer(i8), intent(out)   :: nsteps
 integer,     intent(out)   :: ierr, ibad
 call evolve_testparticles(n, t, tout, xyz, pxyz, vxyz, h, interrupt, nsteps, ierr, ibad)
end subroutine api_evolve_dust

!> Choose the SPH kernel (1 cubic, 2 quintic, 3 Wendland C4) and the number of dimensions.
subroutine api_set_kernel(ikern, ndim, ierr)
 use kernel, only: set_kernel
 integer, intent(in)  :: ikern, ndim
 integer, intent(out) :: ierr
 call set_kernel(ikern, ndim, ierr)
end subroutine api_set_kernel

!> The chosen kernel: f(q), df/dq at n values of q, support radius, C_d and default hfact.
subroutine api_kernel(n, q, f, df, radkern_out, cnormk_out, hfact_out)
 use kernel, only: get_kernel, radkern, cnormk, hfact_default
 integer,  intent(in)  :: n
 real(dp), intent(in)  :: q(n)
 real(dp), intent(out) :: f(n), df(n), radkern_out, cnormk_out, hfact_out
 integer :: i
 do i = 1, n
    call get_kernel(q(i), f(i), df(i))
 enddo
 radkern_out = radkern
 cnormk_out = cnormk
 hfact_out = hfact_default
end subroutine api_kernel

!> Choose the equation of state (2 adiabatic ideal gas, 11 zero pressure) and gamma.
subroutine api_set_eos(ieos, gamma, ierr)
 use eos, only: set_eos
 integer,  intent(in)  :: ieos
 real(dp), intent(in)  :: gamma
 integer,  intent(out) :: ierr
 call set_eos(ieos, gamma, ierr)
end subroutine api_set_eos

!> rho^gamma by eos:power_near from the reference densities rho0 (whose power is taken here).
subroutine api_power_near(n, rho, rho0, pw)
 use eos, only: gamma, power_near
 integer,  intent(in)  :: n
 real(dp), intent(in)  :: rho(n), rho0(n)
 real(dp), intent(out) :: pw(n)
 integer :: i
 do i = 1, n
    pw(i) = power_near(rho(i), 1._dp/rho0(i), rho0(i)**gamma)
 enddo
end subroutine api_power_near

!> Conserved variables (rho*, p_i, entropy or energy) of fluid particles, in place.
subroutine api_prim2cons(n, xyz, vxyz, dens, u, ien_type, rhostar, pxyz, en, ierr, ibad)
 use cons2prim, only: prim2cons_fluid
 use errors,    only: first_error
 integer,  intent(in)    :: n, ien_type
 real(dp), intent(in)    :: xyz(3,n), vxyz(3,n), dens(n), u(n)
 real(dp), intent(inout) :: rhostar(n), pxyz(3,n), en(n)
 integer,  intent(out)   :: ierr, ibad
 integer :: ierrs(n)
 call prim2cons_fluid(n, xyz, vxyz, dens, u, ien_type, rhostar, pxyz, en, ierrs)
 call first_error(ierrs, ierr, ibad)
end subroutine api_prim2cons

!> Primitive variables of fluid particles, in place; w holds the enthalpy guesses and results.
subroutine api_cons2prim(n, xyz, rhostar, pxyz, en, ien_type, w, vxyz, dens, u, pr, ierr, ibad)
 use cons2prim,    only: cons2prim_fluid
 use metric_cache, only: metric_cache_t, allocate_metric_cache, fill_metric_cache
 use errors,       only: first_error, ierr_ok
 integer,  intent(in)    :: n, ien_type
 real(dp), intent(in)    :: xyz(3,n), rhostar(n), pxyz(3,n), en(n)
 real(dp), intent(inout) :: w(n), vxyz(3,n), dens(n), u(n), pr(n)
 integer,  intent(out)   :: ierr, ibad
 integer  :: ierrs(n)
 real(dp) :: hall(n), enw(n)
 type(metric_cache_t) :: mc
 hall = 1._dp
 enw = en
 call allocate_metric_cache(mc, n)
 call fill_metric_cache(mc, n, xyz, hall, ierrs)
 call first_error(ierrs, ierr, ibad)
 if (ierr /= ierr_ok) return
 call cons2prim_fluid(n, mc, hall, rhostar, pxyz, enw, ien_type, w, vxyz, dens, u, pr, ierrs)
 call first_error(ierrs, ierr, ibad)
end subroutine api_cons2prim

!> Periodic directions and box of the SPH scene (iperiodic(d) /= 0: periodic in d).
subroutine api_set_boundaries(iperiodic, xmin, xmax, ierr)
 use boundary, only: set_boundaries
 integer,  intent(in)  :: iperiodic(3)
 real(dp), intent(in)  :: xmin(3), xmax(3)
 integer,  intent(out) :: ierr
 call set_boundaries(iperiodic, xmin, xmax, ierr)
end subroutine api_set_boundaries

!> Build the neighbour tree and count each particle's neighbours (isym = 1: symmetric search).
subroutine api_neighbour_count(n, xyz, h, isym, nneigh, ierr)
 use neighbours, only: build_tree, count_neighbours
 !f2py threadsafe
 integer,  intent(in)  :: n, isym
 real(dp), intent(in)  :: xyz(3,n), h(n)
 integer,  intent(out) :: nneigh(n), ierr
 call build_tree(n, xyz, h, ierr)
 if (ierr == 0) call count_neighbours(n, xyz, h, isym /= 0, nneigh)
end subroutine api_neighbour_count

!> hfact, the h tolerance of the density iteration and the weight (density.f90:iweight_*).
subroutine api_set_density_params(hfact, tolh, iweight, ierr)
 use density, only: set_density_params
 real(dp), intent(in)  :: hfact, tolh
 integer,  intent(in)  :: iweight
 integer,  intent(out) :: ierr
 call set_density_params(hfact, tolh, iweight, ierr)
end subroutine api_set_density_params

!> Density summation with self-consistent h (h: guesses in, solutions out), Omega.
subroutine api_density(n, xyz, pmass, h, rhostar, omega, ierr, ibad)
 use density, only: get_density
 !f2py threadsafe
 integer,  intent(in)    :: n
 real(dp), intent(in)    :: xyz(3,n), pmass
 real(dp), intent(inout) :: h(n), rhostar(n), omega(n)
 integer,  intent(out)   :: ierr, ibad
 call get_density(n, xyz, pmass, h, rhostar, omega, ierr, ibad)
end subroutine api_density

!> Artificial dissipation (viscosity.f90): alpha, alphau, beta and the viscosity variant.
subroutine api_set_viscosity(alpha, alphau, beta, ivisc, ierr)
 use viscosity, only: set_viscosity_params
 real(dp), intent(in)  :: alpha, alphau, beta
 integer,  intent(in)  :: ivisc
 integer,  intent(out) :: ierr
 call set_viscosity_params(alpha, alphau, beta, ivisc, ierr)
end subroutine api_set_viscosity

!> Self-gravity in the SPH step on (iself = 1) or off (0), and the opening angle of its tree
!! (0 <= tree_accuracy <= 1; 0: direct summation).
subroutine api_set_gravity(iself, tree_accuracy, ierr)
 use selfgravity, only: set_gravity_params
 integer,  intent(in)  :: iself
 real(dp), intent(in)  :: tree_accuracy
 integer,  intent(out) :: ierr
 call set_gravity_params(iself, tree_accuracy, ierr)
end subroutine api_set_gravity

!> Kernel-softened gravity of the chosen (3D) kernel at n values of q (softening.f90): fsoft =
!! M(q)/q^2, psoft = -(M/q + I), dpdh = I.
subroutine api_softening(n, q, fsoft, psoft, dpdh, ierr)
 use softening, only: build_softening, softened
 integer,  intent(in)  :: n
 real(dp), intent(in)  :: q(n)
 real(dp), intent(out) :: fsoft(n), psoft(n), dpdh(n)
 integer,  intent(out) :: ierr
 integer :: i
 fsoft = 0._dp
 psoft = 0._dp
 dpdh = 0._dp
 call build_softening(ierr)
 if (ierr /= 0) return
 do i = 1, n
    call softened(q(i), fsoft(i), psoft(i), dpdh(i))
 enddo
end subroutine api_softening

!> Self-gravity potential phi and acceleration gxyz of particles of mass pmass with the h,
!! rho* and Omega of their density (selfgravity.f90): idirect = 0 on the tree, 1 by direct
!! summation over all pairs.
subroutine api_gravity(idirect, n, xyz, h, pmass, rhostar, omega, phi, gxyz, ierr)
 use selfgravity, only: get_gravity, get_gravity_direct
 !f2py threadsafe
 integer,  intent(in)  :: idirect, n
 real(dp), intent(in)  :: xyz(3,n), h(n), pmass, rhostar(n), omega(n)
 real(dp), intent(out) :: phi(n), gxyz(3,n)
 integer,  intent(out) :: ierr
 if (idirect /= 0) then
    call get_gravity_direct(n, xyz, h, pmass, rhostar, omega, phi, gxyz, ierr)
 else
    call get_gravity(n, xyz, h, pmass, rhostar, omega, phi, gxyz, ierr)
 endif
end subroutine api_gravity

!> The bins of individual timesteps (block_steps.f90): ibin(k) = the bin of a step dt(k) in an
!! interval dtmax, and inext(k) = the bin of the next step at tick itick(k) of a particle whose step
!! of bin bold(k) just ended and that asks for bin bwant(k).
subroutine api_timestep_bins(n, dt, dtmax, ibin, bold, bwant, itick, inext)
 use block_steps, only: bin_of_step, next_bin
 integer,     intent(in)  :: n
 real(dp),    intent(in)  :: dt(n), dtmax
 integer,     intent(in)  :: bold(n), bwant(n)
 integer(i8), intent(in)  :: itick(n)
 integer,     intent(out) :: ibin(n), inext(n)
 integer :: k
 do k = 1, n
    ibin(k) = bin_of_step(dt(k), dtmax)
    inext(k) = next_bin(bold(k), bwant(k), itick(k))
 enddo
end subroutine api_timestep_bins

!> The fluid arrays api_hydro takes after xyz, pxyz, vxyz, h and ifixed, in order, separated by
!! spaces (":3" marks a vector): grsph.particles builds its fluid record from this list.
subroutine api_fluid_fields(names)
 use fluid_state, only: fluid_fields
 character(len=256), intent(out) :: names
 names = fluid_fields
end subroutine api_fluid_fields

!> The one entry point that sees an SPH fluid's arrays, bound here into the core's record
!! (fluid_state): task 1 computes the density, primitives and forces of the current state (the
!! Courant step they allow in clock(2); with tout > 0, the bins of each particle's own step in
!! intervals of length tout in ibin); task 2 evolves the fluid from clock(1) to tout (clock(2):
!! the Courant step in and out), nsteps, nupdates and nsubsteps counting steps, particle-updates
!! and particle-sub-steps of the metric force. Task 3 evolves it with individual timesteps over the
!! grid interval [clock(1), tout] from the tick clock(2) (0: its start) to its end, clock(2) then
!! the tick reached and clock(3) its time (ibin: the particles' bins; block_steps.f90). clock(4)
!! carries the energy accretion has taken from the live gas besides the accreted particles' own
!! (fluid_state: removal_work), in and out.
!! interrupt(1) may be set non-zero by another thread during tasks 2 and 3 (the GIL is released)
!! to stop them at the next step (task 3: synchronisation point; evolve.f90).
subroutine api_hydro(task, n, clock, tout, pmass, ien_type, xyz, pxyz, vxyz, h, ifixed, &
                     en, rhostar, omega, dens, u, pr, w, fxyz, den, phi, ibin, interrupt, nsteps, nupdates, nsubsteps, &
                     ierr, ibad)
 use fluid_state, only: fluid_t
 use evolve,      only: evolve_hydro, evolve_hydro_blocks, derivs_fluid
 use block_steps, only: maxbin
 use errors,      only: ierr_bad_param
 !f2py threadsafe
 integer,     intent(in)            :: task, n, ien_type
 integer,     intent(inout)         :: interrupt(1)
 real(dp),    intent(inout)         :: clock(4)
 real(dp),    intent(in)            :: tout, pmass
 real(dp),    intent(inout), target :: xyz(3,n), pxyz(3,n), vxyz(3,n), h(n)
 integer(i1), intent(inout), target :: ifixed(n)
 real(dp),    intent(inout), target :: en(n), rhostar(n), omega(n), dens(n), u(n), pr(n), w(n), fxyz(3,n), den(n), &
                                      phi(n)
 integer(i1), intent(inout), target :: ibin(n)
 integer(i8), intent(out)           :: nsteps, nupdates, nsubsteps
 integer,     intent(out)           :: ierr, ibad
 type(fluid_t) :: fl
 integer(i8)   :: itick
 nsteps = 0
 nupdates = 0
 nsubsteps = 0
 ibad = 0
 fl%n = n
 fl%pmass = pmass
 fl%ien_type = ien_type
 fl%removal_work = clock(4)
 fl%xyz => xyz
 fl%pxyz => pxyz
 fl%vxyz => vxyz
 fl%h => h
 fl%ifixed => ifixed
 fl%en => en
 fl%rhostar => rhostar
 fl%omega => omega
 fl%dens => dens
 fl%u => u
 fl%pr => pr
 fl%w => w
 fl%fxyz => fxyz
 fl%den => den
 fl%phi => phi
 fl%ibin => ibin
 select case(task)
 case(1)
    call derivs_fluid(fl, tout, clock(2), ierr, ibad)
 case(2)
    call evolve_hydro(fl, clock(1:2), tout, interrupt, nsteps, nupdates, nsubsteps, ierr, ibad)
 case(3)
    itick = nint(clock(2), i8)
    call evolve_hydro_blocks(fl, clock(1), tout, itick, interrupt, nsteps, nupdates, nsubsteps, ierr, ibad)
    clock(2) = real(itick, dp)
    clock(3) = clock(1) + real(itick, dp)*((tout - clock(1))/real(2_i8**maxbin, dp))
    if (itick == 2_i8**maxbin) clock(3) = tout
 case default
    ierr = ierr_bad_param
 end select
 clock(4) = fl%removal_work
end subroutine api_hydro

!> The kernel's line-of-sight integral F(q) at n values of q^2 (render.f90; the kernel set in 3D).
subroutine api_column_kernel(n, q2, fcol)
 use render, only: column_kernel
 integer,  intent(in)  :: n
 real(dp), intent(in)  :: q2(n)
 real(dp), intent(out) :: fcol(n)
 call column_kernel(n, q2, fcol)
end subroutine api_column_kernel

!> Pictures of n particles (render.f90) on npx x npy pixels of width dpix from (xmin, ymin):
!! isection = 0 the column (z unused), 1 the section through z = zslice. img sums wa, wimg w.
subroutine api_render(isection, n, x, y, z, h, wa, w, zslice, xmin, ymin, dpix, npx, npy, img, wimg, ierr)
 use render, only: render_particles
 !f2py threadsafe
 integer,  intent(in)  :: isection, n, npx, npy
 real(dp), intent(in)  :: x(n), y(n), z(n), h(n), wa(n), w(n), zslice, xmin, ymin, dpix
 real(dp), intent(out) :: img(npx, npy), wimg(npx, npy)
 integer,  intent(out) :: ierr
 img = 0._dp
 wimg = 0._dp
 call render_particles(isection, n, x, y, z, h, wa, w, zslice, xmin, ymin, dpix, npx, npy, img, wimg, ierr)
end subroutine api_render

end module api
