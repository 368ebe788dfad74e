!> Evolution of test particles from t to the next output time tout.
!!
!! Test particles do not interact, so each advances independently (its own steps from
!! timestep:get_dt_geodesic) in one OpenMP loop over particles; the result does not depend on
!! the number of threads. A particle whose metric radius falls below accradius1 is accreted:
!! its smoothing length is made negative (PHANTOM's convention for dead particles) and its
!! state is frozen at that moment, so that the energy and angular momentum it carried into the
!! hole stay in the totals computed from the arrays.
!!
!! Both evolutions poll an interrupt flag the caller may set while they run (grsph.run sets it
!! from a signal-watching thread on a second Ctrl-C): the fluid stops at the next step
!! boundary, a consistent state; test particles stop within one step and report
!! ierr_interrupted, their arrays then partly advanced (the caller restores the last output).
module evolve
 use grsph_kinds,   only: dp, i8, i1
 use errors,        only: ierr_ok, ierr_bad_param, ierr_interrupted, ierr_dt_too_small, first_error
 use metric,        only: metric_radius
 use timestep,      only: get_dt_geodesic, land_on_output, time_after, dtfixed
 use step_leapfrog, only: geo_state, init_geo_state, step_geodesic
 use step_sph,      only: step_hydro, derivs_hydro
 use block_steps,   only: evolve_blocks
 use fluid_state,   only: fluid_t
 use metric_cache,  only: metric_cache_t, allocate_metric_cache, fill_metric_cache
 implicit none
 private
 real(dp), public, protected :: accradius1 = 0._dp  !< accretion radius (metric r, code units)
 public :: set_accretion_params, evolve_testparticles, evolve_hydro, evolve_hydro_blocks, derivs_fluid

contains

!> Set the accretion radius (>= 0; 0 = no accretion).
subroutine set_accretion_params(accradius1_in, ierr)
 real(dp), intent(in)  :: accradius1_in
 integer,  intent(out) :: ierr
 ierr = ierr_ok
 if (.not. (accradius1_in >= 0._dp)) then
    ierr = ierr_bad_param
    return
 endif
 accradius1 = accradius1_in
end subroutine set_accretion_params

!> Advance every live test particle (h > 0) from t to tout. On return nsteps is the number of
!! particle-steps taken; ierr /= 0 names the first failing particle in ibad (1-based), whose
!! arrays are left at the start of the failing step. interrupt(1) /= 0 (set by the caller at
!! any moment; volatile so that every step reads it anew) ends the evolution with ierr_interrupted.
subroutine evolve_testparticles(n, t, tout, xyz, pxyz, vxyz, h, interrupt, nsteps, ierr, ibad)
 integer,     intent(in)    :: n
 integer,     intent(inout), volatile :: interrupt(1)
 real(dp),    intent(in)    :: t, tout
 real(dp),    intent(inout) :: xyz(3,n), pxyz(3,n), vxyz(3,n), h(n)
 integer(i8), intent(out)   :: nsteps
 integer,     intent(out)   :: ierr, ibad
 integer     :: i
 integer(i8) :: nstepi
 integer, allocatable :: ierrs(:)

 nsteps = 0
 ierr = ierr_ok
 ibad = 0
 if (.not. (tout >= t)) then
    ierr = ierr_bad_param
    return
 endif
 allocate(ierrs(n))
 !$omp parallel do default(none) schedule(dynamic, 16) &
 !$omp shared(n, t, tout, xyz, pxyz, vxyz, h, ierrs, interrupt) private(i, nstepi) reduction(+:nsteps)
 do i = 1, n
    ierrs(i) = ierr_ok
    if (h(i) <= 0._dp) cycle
    call evolve_one(t, tout, xyz(:,i), pxyz(:,i), vxyz(:,i), h(i), interrupt, nstepi, ierrs(i))
    nsteps = nsteps + nstepi
 enddo
 !$omp end parallel do
 call first_error(ierrs, ierr, ibad)
end subroutine evolve_testparticles

!> Advance one particle from t to tout (or until it is accreted). x, p, v are written back
!! once, at the end (or at the start of a failing step), so that threads working on
!! neighbouring particles do not share cache lines step after step.
subroutine evolve_one(t, tout, x, p, v, h, interrupt, nstep, ierr)
 real(dp),    intent(in)    :: t, tout
 integer,     intent(inout), volatile :: interrupt(1)
 real(dp),    intent(inout) :: x(3), p(3), v(3), h
 integer(i8), intent(out)   :: nstep
 integer,     intent(out)   :: ierr
 type(geo_state) :: s
 real(dp) :: ti, dt, xl(3), pl(3), vl(3)
 nstep = 0
 call init_geo_state(x, p, s, ierr)
 if (ierr /= ierr_ok) return
 xl = x
 pl = p
 vl = s%v
 ti = t
 do while (ti < tout)
    if (interrupt(1) /= 0) then
       ierr = ierr_interrupted
       exit
    endif
    dt = get_dt_geodesic(metric_radius(s%x), ti, tout)
    call step_geodesic(dt, s, ierr)
    if (ierr /= ierr_ok) exit
    ti = time_after(ti, dt, tout)
    nstep = nstep + 1
    xl = s%x
    pl = s%p
    vl = s%v
    if (metric_radius(s%x) < accradius1) then
       h = -abs(h)
       exit
    endif
 enddo
 x = xl
 p = pl
 v = vl
end subroutine evolve_one

!> Advance the SPH fluid fl from clock(1) = t to tout with global steps; clock(2) holds the
!! Courant step of the last force evaluation (in: for the first step, out: for the next call);
!! the step is that, or dtfixed if set.
!! nsteps counts the steps taken, nupdates the particle-updates, nsubsteps the particle-sub-steps
!! of the metric force (step_sph). Particles inside accradius1 are accreted (step_sph). The metric
!! cache is filled here, once per call (Python may have moved particles between calls: the
!! boundary shells of an inflow), and kept up to date by the steps. interrupt(1) /= 0 ends the
!! evolution before the next step with ierr_interrupted and clock(1) the time reached.
subroutine evolve_hydro(fl, clock, tout, interrupt, nsteps, nupdates, nsubsteps, ierr, ibad)
 type(fluid_t), intent(inout) :: fl
 real(dp),      intent(inout) :: clock(2)
 integer,       intent(inout), volatile :: interrupt(1)
 real(dp),      intent(in)    :: tout
 integer(i8),   intent(out)   :: nsteps, nupdates, nsubsteps
 integer,       intent(out)   :: ierr, ibad
 type(metric_cache_t) :: mc
 real(dp) :: t, dt, dtnext
 integer  :: nsub
 nsteps = 0
 nupdates = 0
 nsubsteps = 0
 ierr = ierr_ok
 ibad = 0
 t = clock(1)
 dtnext = clock(2)
 if (.not.(tout >= t) .or. .not.(dtnext > 0._dp)) then
    ierr = ierr_bad_param
    return
 endif
 call cached_metric(fl, mc, ierr, ibad)
 if (ierr /= ierr_ok) return
 do while (t < tout)
    if (interrupt(1) /= 0) then
       ierr = ierr_interrupted
       exit
    endif
    if (.not. any(fl%h > 0._dp)) then  ! all accreted: the frozen state holds until tout
       t = tout
       exit
    endif
    dt = dtnext
    if (dtfixed > 0._dp) dt = dtfixed     ! a fixed step (convergence studies), as for test particles
    dt = land_on_output(dt, t, tout)
    call step_hydro(fl, mc, dt, accradius1, dtnext, nsub, ierr, ibad)
    nsubsteps = nsubsteps + nsub
    if (ierr /= ierr_ok) exit
    t = time_after(t, dt, tout)
    nsteps = nsteps + 1
    nupdates = nupdates + count(fl%h > 0._dp)
 enddo
 clock = [t, dtnext]
end subroutine evolve_hydro

!> Advance the SPH fluid fl with individual timesteps (block_steps.f90) over the grid interval
!! [t0, tout] from tick itick (0 at t0) to its end, or to the synchronisation point where
!! interrupt(1) /= 0 stopped it (ierr_interrupted, itick the tick reached); fl%ibin holds the bins.
!! Counters and accretion as evolve_hydro (nsteps: substeps); the metric cache is filled here.
subroutine evolve_hydro_blocks(fl, t0, tout, itick, interrupt, nsteps, nupdates, nsubsteps, ierr, ibad)
 type(fluid_t), intent(inout) :: fl
 real(dp),      intent(in)    :: t0, tout
 integer(i8),   intent(inout) :: itick
 integer,       intent(inout), volatile :: interrupt(1)
 integer(i8),   intent(out)   :: nsteps, nupdates, nsubsteps
 integer,       intent(out)   :: ierr, ibad
 type(metric_cache_t) :: mc
 nsteps = 0
 nupdates = 0
 nsubsteps = 0
 call cached_metric(fl, mc, ierr, ibad)
 if (ierr /= ierr_ok) return
 call evolve_blocks(fl, mc, t0, tout, itick, accradius1, interrupt, nsteps, nupdates, nsubsteps, ierr, ibad)
end subroutine evolve_hydro_blocks

!> Density, primitives and forces of the current state of fl (before the first step); dtcourant
!! is the Courant step they allow. With dtmax > 0 (individual timesteps), fl%ibin is set too: each
!! moving particle's bin of its own allowed step (or of dtfixed) in intervals of length dtmax
!! (ierr_dt_too_small names a particle whose step is below the finest bin).
subroutine derivs_fluid(fl, dtmax, dtcourant, ierr, ibad)
 use block_steps, only: own_bin, maxbin
 type(fluid_t), intent(inout) :: fl
 real(dp),      intent(in)    :: dtmax
 real(dp),      intent(out)   :: dtcourant
 integer,       intent(out)   :: ierr, ibad
 type(metric_cache_t) :: mc
 real(dp), allocatable :: dtpart(:)
 integer :: i
 dtcourant = 0._dp
 allocate(dtpart(fl%n))
 call cached_metric(fl, mc, ierr, ibad)
 if (ierr == ierr_ok) call derivs_hydro(fl, mc, dtcourant, ierr, ibad, dtpart)
 if (ierr /= ierr_ok .or. .not. (dtmax > 0._dp)) return
 do i = 1, fl%n
    if (fl%h(i) <= 0._dp .or. fl%ifixed(i) /= 0) cycle
    if (own_bin(dtpart(i), dtmax) > maxbin) then
       ierr = ierr_dt_too_small
       ibad = i
       return
    endif
    fl%ibin(i) = int(own_bin(dtpart(i), dtmax), i1)
 enddo
end subroutine derivs_fluid

!> The metric cache of the live particles of fl; ierr, ibad name a particle where it is singular.
subroutine cached_metric(fl, mc, ierr, ibad)
 type(fluid_t),        intent(in)  :: fl
 type(metric_cache_t), intent(out) :: mc
 integer,              intent(out) :: ierr, ibad
 integer, allocatable :: ierrs(:)
 allocate(ierrs(fl%n))
 call allocate_metric_cache(mc, fl%n)
 call fill_metric_cache(mc, fl%n, fl%xyz, fl%h, ierrs)
 call first_error(ierrs, ierr, ibad)
end subroutine cached_metric

end module evolve
