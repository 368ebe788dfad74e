!> One global timestep of SPH hydrodynamics (PHANTOM's kick-drift-kick leapfrog with a
!! predictor-corrector for the velocity-dependent forces, and the metric force in sub-steps;
!! LP19 Sec. 6; docs/theory.md):
!!
!!   p^{n+1/2} = p^n + dt/2 f^n,  en^{n+1/2} = en^n + dt/2 den^n            (SPH half kick)
!!   x, p under the metric force alone over dt, in nsub_a equal sub-steps of the generalised
!!   Stoermer-Verlet step (step_leapfrog: implicit kick, implicit drift, kick), at fixed rho*^n
!!   and en; nsub_a = ceiling(dt/dt_ext,a), dt_ext,a = C_force min(sqrt(h_a/|f_a|),
!!   2 pi r_a^(3/2)/(100 sqrt M)) at the start of the step (PHANTOM's dt_ext, there the minimum
!!   over all particles), so that the hole sets the sub-steps and the gas the SPH step.
!!   (Minkowski: the drift x^{n+1} = x^n + dt v(p^{n+1/2}, en^{n+1/2}; rho*^n) is exact.)
!!   accretion: particles now inside accradius (metric radius) are removed, their state frozen
!!   rho*^{n+1}, h, Omega at x^{n+1}                                           (density)
!!   with self-gravity, its potential and acceleration g^{n+1} at x^{n+1}, once (it depends on
!!   the positions and h alone, so the corrector's force evaluations reuse it)
!!   p* = p^{n+1/2} + dt/2 f^n, en* likewise -> primitives -> f^{n+1}, den^{n+1}   (predictor, force)
!!   p^{n+1} = p^{n+1/2} + dt/2 f^{n+1}, en^{n+1} likewise                     (corrector)
!! The force is evaluated again from the corrected state while max_a |p_a - p*_a|^2 > tolv <p^2>
!! (PHANTOM's test, max |dv|^2/v_rms < tolv, with the rms momentum in place of its unit velocity
!! scale, so that it means the same in any units). The miss itself, dt/2 (f^{n+1} - f^n), is
!! the change of the force over the step, not an error: what is left in p^{n+1} is the
!! velocity dependence of the viscosity times the miss, about C_cour/2 |p - p*|.
!! Fixed particles (ifixed /= 0: walls of a shock tube) are neither kicked nor drifted.
!!
!! The metric at every particle is read from the metric cache (metric_cache.f90), valid at the
!! positions of the start of the step; the sub-steps leave the metric at the new positions in it
!! (their last evaluation), and in flat spacetime it does not change, so a step evaluates no metric
!! at a position where it is already known.
module step_sph
 use grsph_kinds,  only: dp
 use errors,       only: ierr_ok, first_error
 use boundary,     only: wrap_position
 use metric,       only: has_gravity, metric_radius
 use metric_cache, only: metric_cache_t, slot
 use cons2prim,    only: cons2prim_fluid, conservative_to_primitive
 use density,      only: get_density
 use force,        only: get_force
 use fluid_state,  only: fluid_t
 use step_leapfrog, only: geo_state, init_fluid_state, leapfrog_substep
 use timestep,     only: dt_metric_substep, c_cour, c_force, tolv
 use extern_gr,    only: get_grforce
 use selfgravity,  only: use_selfgravity, gravity_on_tree
 implicit none
 private
 integer, parameter :: itsmax_corr = 10
 public :: derivs_hydro, step_hydro

contains

!> Density, primitives and forces for the current state of fl: what a step needs to start (the
!! metric cache mc holds the metric at the particles).
subroutine derivs_hydro(fl, mc, dtcourant, ierr, ibad)
 type(fluid_t),        intent(inout) :: fl
 type(metric_cache_t), intent(in)    :: mc
 real(dp),             intent(out)   :: dtcourant
 integer,              intent(out)   :: ierr, ibad
 integer, allocatable :: ierrs(:)
 real(dp), allocatable :: gself(:,:), gradh(:)
 allocate(gself(3,fl%n), gradh(fl%n))
 call density_and_gravity(fl, gself, gradh, ierr, ibad)
 if (ierr /= ierr_ok) return
 allocate(ierrs(fl%n))
 call cons2prim_fluid(fl%n, mc, fl%h, fl%rhostar, fl%pxyz, fl%en, fl%ien_type, fl%w, fl%vxyz, fl%dens, fl%u, &
                      fl%pr, ierrs)
 call first_error(ierrs, ierr, ibad)
 if (ierr /= ierr_ok) return
 call get_force(fl, mc, gself, gradh, c_cour, c_force, dtcourant, ierr, ibad)
end subroutine derivs_hydro

!> Density at the current positions (which builds the tree the pair loops use) and, with
!! self-gravity on, the potential fl%phi, the acceleration gself on that tree and the
!! coefficients gradh of its grad-h terms, which the force pass adds (zero without gravity).
subroutine density_and_gravity(fl, gself, gradh, ierr, ibad)
 type(fluid_t), intent(inout) :: fl
 real(dp),      intent(out)   :: gself(:,:), gradh(:)
 integer,       intent(out)   :: ierr, ibad
 gself = 0._dp
 gradh = 0._dp
 call get_density(fl%n, fl%xyz, fl%pmass, fl%h, fl%rhostar, fl%omega, ierr, ibad)
 if (ierr /= ierr_ok .or. .not. use_selfgravity) return
 call gravity_on_tree(fl%n, fl%h, fl%pmass, fl%rhostar, fl%omega, fl%phi, gself, ierr, gradh)
end subroutine density_and_gravity

!> Advance every live particle by dt (module header). On entry fl%fxyz, fl%den are the forces of
!! the current state and mc the metric at the current positions; on exit those of the new one,
!! and dtcourant the next Courant step (on a cons2prim failure, ierr and ibad name the particle,
!! whose p and en hold the state that failed, the others the state at the start of the step).
!! nsub is the number of particle-sub-steps of the metric force taken (0 in Minkowski); particles
!! inside accradius after the drift are accreted (h < 0), with x, p, en and the primitives frozen
!! at that moment.
subroutine step_hydro(fl, mc, dt, accradius, dtcourant, nsub, ierr, ibad)
 type(fluid_t),        intent(inout) :: fl
 type(metric_cache_t), intent(inout) :: mc
 real(dp),             intent(in)    :: dt, accradius
 real(dp),             intent(out)   :: dtcourant
 integer,              intent(out)   :: nsub, ierr, ibad
 real(dp), allocatable :: phalf(:,:), enhalf(:), ppred(:,:), enpred(:), gself(:,:), gradh(:)
 integer, allocatable  :: ierrs(:)
 real(dp) :: errmax, p2sum
 integer  :: i, its, n
 logical, allocatable :: moving(:)

 ibad = 0
 nsub = 0
 n = fl%n
 allocate(phalf(3,n), enhalf(n), ppred(3,n), enpred(n), ierrs(n), moving(n), gself(3,n), gradh(n))
 moving = (fl%h > 0._dp .and. fl%ifixed == 0)
 call half_kick(fl%pxyz, fl%en, phalf, enhalf)
 ! drift: under the metric force in sub-steps, or straight in flat spacetime (old rho*)
 if (has_gravity()) then
    call metric_substeps(fl, mc, dt, moving, enhalf, phalf, nsub, ierrs)
 else
    call cons2prim_fluid(n, mc, fl%h, fl%rhostar, phalf, enhalf, fl%ien_type, fl%w, fl%vxyz, fl%dens, fl%u, &
                         fl%pr, ierrs)
 endif
 where (.not. moving) ierrs = ierr_ok
 call first_error(ierrs, ierr, ibad)
 if (ierr /= ierr_ok) then
    call show_failure(phalf(:,ibad), enhalf(ibad))
    return
 endif
 if (.not. has_gravity()) then
    !$omp parallel do default(none) shared(n, dt, moving, fl) private(i)
    do i = 1, n
       if (moving(i)) then
          fl%xyz(:,i) = fl%xyz(:,i) + dt*fl%vxyz(:,i)
          call wrap_position(fl%xyz(:,i))
       endif
    enddo
    !$omp end parallel do
 elseif (accradius > 0._dp) then
    do i = 1, n
       if (moving(i) .and. metric_radius(fl%xyz(:,i)) < accradius) call accrete(i)
    enddo
 endif
 call density_and_gravity(fl, gself, gradh, ierr, ibad)
 if (ierr /= ierr_ok) return
 ! predictor (the old forces), force, corrector
 call half_kick(phalf, enhalf, ppred, enpred)
 do its = 1, itsmax_corr
    call cons2prim_fluid(n, mc, fl%h, fl%rhostar, ppred, enpred, fl%ien_type, fl%w, fl%vxyz, fl%dens, fl%u, &
                         fl%pr, ierrs)
    call first_error(ierrs, ierr, ibad)
    if (ierr /= ierr_ok) then
       call show_failure(ppred(:,ibad), enpred(ibad))
       return
    endif
    call get_force(fl, mc, gself, gradh, c_cour, c_force, dtcourant, ierr, ibad)
    if (ierr /= ierr_ok) return
    errmax = 0._dp
    p2sum = 0._dp
    !$omp parallel do default(none) shared(n, dt, moving, phalf, enhalf, fl, ppred) private(i) &
    !$omp reduction(max:errmax) reduction(+:p2sum)
    do i = 1, n
       if (.not. moving(i)) cycle
       fl%pxyz(:,i) = phalf(:,i) + 0.5_dp*dt*fl%fxyz(:,i)
       fl%en(i) = enhalf(i) + 0.5_dp*dt*fl%den(i)
       errmax = max(errmax, sum((fl%pxyz(:,i) - ppred(:,i))**2))
       p2sum = p2sum + sum(fl%pxyz(:,i)**2)
    enddo
    !$omp end parallel do
    if (errmax <= tolv*p2sum/max(count(moving), 1)) exit
    ppred = fl%pxyz
    enpred = fl%en
 enddo
 ! primitives of the final state
 call cons2prim_fluid(n, mc, fl%h, fl%rhostar, fl%pxyz, fl%en, fl%ien_type, fl%w, fl%vxyz, fl%dens, fl%u, &
                      fl%pr, ierrs)
 call first_error(ierrs, ierr, ibad)

contains

 !> pto = pfrom + dt/2 fxyz, ento = enfrom + dt/2 den for the moving particles (a copy for the
 !! others): the half kicks of the step with the forces currently in fl%fxyz, fl%den.
subroutine half_kick(pfrom, enfrom, pto, ento)
 real(dp), intent(in)  :: pfrom(3,n), enfrom(n)
 real(dp), intent(out) :: pto(3,n), ento(n)
 integer :: k
 !$omp parallel do default(none) shared(n, dt, moving, pfrom, enfrom, fl, pto, ento) private(k)
 do k = 1, n
    pto(:,k) = pfrom(:,k)
    ento(k) = enfrom(k)
    if (moving(k)) then
       pto(:,k) = pfrom(:,k) + 0.5_dp*dt*fl%fxyz(:,k)
       ento(k) = enfrom(k) + 0.5_dp*dt*fl%den(k)
    endif
 enddo
 !$omp end parallel do
end subroutine half_kick

 !> The run stops at a cons2prim failure: leave the conserved state that failed in the arrays
 !! of particle ibad, so that the error message shows it (the dumps on disk are untouched).
subroutine show_failure(pfail, enfail)
 real(dp), intent(in) :: pfail(3), enfail
 fl%pxyz(:,ibad) = pfail
 fl%en(ibad) = enfail
end subroutine show_failure

 !> Remove particle k: h < 0, and its state (x^{n+1}, p and en after the metric drift, the
 !! primitives of that state, from the metric the sub-steps left in the cache) frozen, so that
 !! what it carried in stays in the totals.
subroutine accrete(k)
 integer, intent(in) :: k
 integer :: ierrk
 fl%pxyz(:,k) = phalf(:,k)
 fl%en(k) = enhalf(k)
 call conservative_to_primitive(mc%gcon(:,:,k), mc%sqrtg(k), fl%rhostar(k), fl%pxyz(:,k), fl%en(k), fl%ien_type, &
                                 fl%w(k), fl%vxyz(:,k), fl%dens(k), fl%u(k), fl%pr(k), ierrk)
 fl%h(k) = -abs(fl%h(k))
 moving(k) = .false.
 fl%fxyz(:,k) = 0._dp
 fl%den(k) = 0._dp
end subroutine accrete

end subroutine step_hydro

!> The metric part of the step for every moving particle: equal sub-steps of the generalised
!! leapfrog over dt at fixed rho* and en (module header); x, p and the enthalpy guess w are
!! updated in place, and the metric cache holds the metric at the new positions. Each particle
!! takes its own number of sub-steps, ceiling(dt/dt_ext) from its own metric force at the start of
!! the step: the metric part couples no particles, so the gas far from the hole need not take the
!! sub-steps of the gas closest to it. nsub returns the particle-sub-steps taken.
subroutine metric_substeps(fl, mc, dt, moving, en, pxyz, nsub, ierrs)
 type(fluid_t),        intent(inout) :: fl
 type(metric_cache_t), intent(inout) :: mc
 real(dp), intent(in)    :: dt, en(:)
 logical,  intent(in)    :: moving(:)
 real(dp), intent(inout) :: pxyz(:,:)
 integer,  intent(out)   :: nsub, ierrs(:)
 type(geo_state) :: s
 real(dp) :: dtext, ds, fgr(3), xnew(3)
 integer  :: i, k, nsubi
 nsub = 0
 !$omp parallel do default(none) schedule(dynamic, 64) shared(fl, mc, dt, moving, en, pxyz, ierrs) &
 !$omp private(i, k, s, fgr, dtext, nsubi, ds, xnew) reduction(+:nsub)
 do i = 1, fl%n
    ierrs(i) = ierr_ok
    if (.not. moving(i)) cycle
    call init_fluid_state(fl%xyz(:,i), pxyz(:,i), fl%rhostar(i), en(i), fl%ien_type, fl%w(i), mc%gcov(:,:,i), &
                          mc%gcon(:,:,i), mc%sqrtg(i), mc%dgcov(:,:,:,i), s, ierrs(i))
    if (ierrs(i) /= ierr_ok) cycle
    call get_grforce(s%gcon, s%dgcov, s%v, s%u0, s%w, s%pr/s%dens, fgr)
    dtext = dt_metric_substep(metric_radius(s%x), fl%h(i), norm2(fgr))
    nsubi = 1
    if (dtext < dt) nsubi = ceiling(dt/dtext)
    ds = dt/nsubi
    do k = 1, nsubi
       call leapfrog_substep(ds, s, ierrs(i))
       if (ierrs(i) /= ierr_ok) exit
    enddo
    nsub = nsub + k - 1
    if (ierrs(i) /= ierr_ok) cycle
    xnew = s%x
    call wrap_position(xnew)
    fl%xyz(:,i) = xnew
    pxyz(:,i) = s%p
    fl%w(i) = s%w
    ! the sub-steps' last evaluation is the metric at the new position (unless wrapped into the box)
    if (all(xnew == s%x)) then
       mc%gcov(:,:,i) = s%gcov
       mc%gcon(:,:,i) = s%gcon
       mc%sqrtg(i) = s%sqrtg
       mc%dgcov(:,:,:,i) = s%dgcov
    else
       call refresh(i)
    endif
 enddo
 !$omp end parallel do

contains

 !> Evaluate the cache entry of particle j at its (wrapped) position.
subroutine refresh(j)
 use metric, only: get_metric, get_metric_derivs
 integer, intent(in) :: j
 call get_metric(fl%xyz(:,j), mc%gcov(:,:,j), mc%gcon(:,:,j), mc%sqrtg(j), ierrs(j))
 if (ierrs(j) == ierr_ok) call get_metric_derivs(fl%xyz(:,j), mc%dgcov(:,:,:,j), ierrs(j))
end subroutine refresh

end subroutine metric_substeps

end module step_sph
