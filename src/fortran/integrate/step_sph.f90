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
!!   p* = p^{n+1/2} + dt/2 f^n, en* likewise -> primitives -> f^{n+1}, den^{n+1}   (predictor, force)
!!   p^{n+1} = p^{n+1/2} + dt/2 f^{n+1}, en^{n+1} likewise                     (corrector)
!! The force is evaluated again from the corrected state while max_a |p_a - p*_a|^2 > tolv <p^2>
!! (PHANTOM's test, max |dv|^2/v_rms < tolv, with the rms momentum in place of its unit velocity
!! scale, so that it means the same in any units). The miss itself, dt/2 (f^{n+1} - f^n), is
!! the change of the force over the step, not an error: what is left in p^{n+1} is the
!! velocity dependence of the viscosity times the miss, about C_cour/2 |p - p*|.
!! Fixed particles (ifixed /= 0: walls of a shock tube) are neither kicked nor drifted.
module step_sph
 use grsph_kinds, only: dp, i1
 use errors,      only: ierr_ok, ierr_bad_param, first_error
 use boundary,    only: wrap_position
 use metric,      only: has_gravity, metric_radius
 use cons2prim,   only: cons2prim_fluid
 use density,     only: get_density
 use force,       only: get_force
 use step_leapfrog, only: geo_state, init_fluid_state, leapfrog_substep
 use timestep,    only: dt_metric_substep
 use extern_gr,   only: get_grforce
 implicit none
 private
 real(dp), public, protected :: tolv = 1.e-2_dp   !< predictor tolerance (PHANTOM's tolv)
 integer,  parameter :: itsmax_corr = 10
 public :: set_step_params, derivs_hydro, step_hydro

contains

!> Predictor-corrector tolerance (0 < tolv < 1).
subroutine set_step_params(tolv_in, ierr)
 real(dp), intent(in)  :: tolv_in
 integer,  intent(out) :: ierr
 ierr = ierr_ok
 if (.not.(tolv_in > 0._dp .and. tolv_in < 1._dp)) then
    ierr = ierr_bad_param
    return
 endif
 tolv = tolv_in
end subroutine set_step_params

!> Density, primitives and forces for the current state: what a step needs to start.
subroutine derivs_hydro(n, pmass, ien_type, xyz, pxyz, en, h, rhostar, omega, vxyz, dens, u, pr, w, ifixed, &
                        fxyz, den, dtcourant, ierr, ibad)
 integer,     intent(in)    :: n, ien_type
 real(dp),    intent(in)    :: pmass, xyz(3,n), pxyz(3,n), en(n)
 real(dp),    intent(inout) :: h(n), rhostar(n), omega(n), vxyz(3,n), dens(n), u(n), pr(n), w(n)
 integer(i1), intent(in)    :: ifixed(n)
 real(dp),    intent(out)   :: fxyz(3,n), den(n), dtcourant
 integer,     intent(out)   :: ierr, ibad
 integer, allocatable :: ierrs(:)
 call get_density(n, xyz, pmass, h, rhostar, omega, ierr, ibad)
 if (ierr /= ierr_ok) return
 allocate(ierrs(n))
 call cons2prim_fluid(n, xyz, h, rhostar, pxyz, en, ien_type, w, vxyz, dens, u, pr, ierrs)
 call first_error(ierrs, ierr, ibad)
 if (ierr /= ierr_ok) return
 call get_force(n, xyz, vxyz, h, pmass, rhostar, omega, dens, u, pr, w, ifixed, ien_type, fxyz, den, dtcourant, &
                ierr, ibad)
end subroutine derivs_hydro

!> Advance every live particle by dt (module header). On entry fxyz, den are the forces of the
!! current state; on exit those of the new one, and dtcourant the next Courant step (on a
!! cons2prim failure, ierr and ibad name the particle, whose p and en hold the state that failed,
!! the others the state at the start of the step). nsub is
!! the number of particle-sub-steps of the metric force taken (0 in Minkowski); particles inside accradius after the
!! drift are accreted (h < 0), with x, p, en and the primitives frozen at that moment.
subroutine step_hydro(n, dt, pmass, ien_type, accradius, xyz, pxyz, en, h, rhostar, omega, vxyz, dens, u, pr, w, &
                      ifixed, fxyz, den, dtcourant, nsub, ierr, ibad)
 integer,     intent(in)    :: n, ien_type
 real(dp),    intent(in)    :: dt, pmass, accradius
 real(dp),    intent(inout) :: xyz(3,n), pxyz(3,n), en(n), h(n), rhostar(n), omega(n), vxyz(3,n), dens(n), u(n)
 real(dp),    intent(inout) :: pr(n), w(n), fxyz(3,n), den(n)
 integer(i1), intent(in)    :: ifixed(n)
 real(dp),    intent(out)   :: dtcourant
 integer,     intent(out)   :: nsub, ierr, ibad
 real(dp), allocatable :: phalf(:,:), enhalf(:), ppred(:,:), enpred(:)
 integer, allocatable  :: ierrs(:)
 real(dp) :: errmax, p2sum
 integer  :: i, its
 logical, allocatable :: moving(:)

 ibad = 0
 nsub = 0
 allocate(phalf(3,n), enhalf(n), ppred(3,n), enpred(n), ierrs(n), moving(n))
 moving = (h > 0._dp .and. ifixed == 0)
 call half_kick(pxyz, en, phalf, enhalf)
 ! drift: under the metric force in sub-steps, or straight in flat spacetime (old rho*)
 if (has_gravity()) then
    call metric_substeps(n, dt, moving, h, rhostar, enhalf, ien_type, xyz, phalf, w, nsub, ierrs)
 else
    call cons2prim_fluid(n, xyz, h, rhostar, phalf, enhalf, ien_type, w, vxyz, dens, u, pr, ierrs)
 endif
 where (.not. moving) ierrs = ierr_ok
 call first_error(ierrs, ierr, ibad)
 if (ierr /= ierr_ok) then
    call show_failure(phalf(:,ibad), enhalf(ibad))
    return
 endif
 if (.not. has_gravity()) then
    !$omp parallel do default(none) shared(n, dt, moving, xyz, vxyz) private(i)
    do i = 1, n
       if (moving(i)) then
          xyz(:,i) = xyz(:,i) + dt*vxyz(:,i)
          call wrap_position(xyz(:,i))
       endif
    enddo
    !$omp end parallel do
 elseif (accradius > 0._dp) then
    do i = 1, n
       if (moving(i) .and. metric_radius(xyz(:,i)) < accradius) call accrete(i)
    enddo
 endif
 call get_density(n, xyz, pmass, h, rhostar, omega, ierr, ibad)
 if (ierr /= ierr_ok) return
 ! predictor (the old forces), force, corrector
 call half_kick(phalf, enhalf, ppred, enpred)
 do its = 1, itsmax_corr
    call cons2prim_fluid(n, xyz, h, rhostar, ppred, enpred, ien_type, w, vxyz, dens, u, pr, ierrs)
    call first_error(ierrs, ierr, ibad)
    if (ierr /= ierr_ok) then
       call show_failure(ppred(:,ibad), enpred(ibad))
       return
    endif
    call get_force(n, xyz, vxyz, h, pmass, rhostar, omega, dens, u, pr, w, ifixed, ien_type, fxyz, den, &
                   dtcourant, ierr, ibad)
    if (ierr /= ierr_ok) return
    errmax = 0._dp
    p2sum = 0._dp
    !$omp parallel do default(none) shared(n, dt, moving, phalf, enhalf, fxyz, den, pxyz, en, ppred) private(i) &
    !$omp reduction(max:errmax) reduction(+:p2sum)
    do i = 1, n
       if (.not. moving(i)) cycle
       pxyz(:,i) = phalf(:,i) + 0.5_dp*dt*fxyz(:,i)
       en(i) = enhalf(i) + 0.5_dp*dt*den(i)
       errmax = max(errmax, sum((pxyz(:,i) - ppred(:,i))**2))
       p2sum = p2sum + sum(pxyz(:,i)**2)
    enddo
    !$omp end parallel do
    if (errmax <= tolv*p2sum/max(count(moving), 1)) exit
    ppred = pxyz
    enpred = en
 enddo
 ! primitives of the final state
 call cons2prim_fluid(n, xyz, h, rhostar, pxyz, en, ien_type, w, vxyz, dens, u, pr, ierrs)
 call first_error(ierrs, ierr, ibad)

contains

 !> pto = pfrom + dt/2 fxyz, ento = enfrom + dt/2 den for the moving particles (a copy for the
 !! others): the half kicks of the step with the forces currently in fxyz, den.
 subroutine half_kick(pfrom, enfrom, pto, ento)
  real(dp), intent(in)  :: pfrom(3,n), enfrom(n)
  real(dp), intent(out) :: pto(3,n), ento(n)
  integer :: k
  !$omp parallel do default(none) shared(n, dt, moving, pfrom, enfrom, fxyz, den, pto, ento) private(k)
  do k = 1, n
     pto(:,k) = pfrom(:,k)
     ento(k) = enfrom(k)
     if (moving(k)) then
        pto(:,k) = pfrom(:,k) + 0.5_dp*dt*fxyz(:,k)
        ento(k) = enfrom(k) + 0.5_dp*dt*den(k)
     endif
  enddo
  !$omp end parallel do
 end subroutine half_kick

 !> The run stops at a cons2prim failure: leave the conserved state that failed in the arrays
 !! of particle ibad, so that the error message shows it (the dumps on disk are untouched).
 subroutine show_failure(pfail, enfail)
  real(dp), intent(in) :: pfail(3), enfail
  pxyz(:,ibad) = pfail
  en(ibad) = enfail
 end subroutine show_failure

 !> Remove particle k: h < 0, and its state (x^{n+1}, p and en after the metric drift, the
 !! primitives of that state) frozen, so that what it carried in stays in the totals.
 subroutine accrete(k)
  integer, intent(in) :: k
  integer :: ierrk(1)
  pxyz(:,k) = phalf(:,k)
  en(k) = enhalf(k)
  call cons2prim_fluid(1, xyz(:,k), h(k:k), rhostar(k:k), pxyz(:,k), en(k:k), ien_type, w(k:k), vxyz(:,k), &
                       dens(k:k), u(k:k), pr(k:k), ierrk)
  h(k) = -abs(h(k))
  moving(k) = .false.
  fxyz(:,k) = 0._dp
  den(k) = 0._dp
 end subroutine accrete

end subroutine step_hydro

!> The metric part of the step for every moving particle: equal sub-steps of the generalised
!! leapfrog over dt at fixed rho* and en (module header); x, p and the enthalpy guess w are
!! updated in place. Each particle takes its own number of sub-steps, ceiling(dt/dt_ext) from
!! its own metric force at the start of the step: the metric part couples no particles, so the
!! gas far from the hole need not take the sub-steps of the gas closest to it. nsub returns
!! the particle-sub-steps taken.
subroutine metric_substeps(n, dt, moving, h, rhostar, en, ien_type, xyz, pxyz, w, nsub, ierrs)
 integer,  intent(in)    :: n, ien_type
 real(dp), intent(in)    :: dt, h(n), rhostar(n), en(n)
 logical,  intent(in)    :: moving(n)
 real(dp), intent(inout) :: xyz(3,n), pxyz(3,n), w(n)
 integer,  intent(out)   :: nsub, ierrs(n)
 type(geo_state) :: s
 real(dp) :: dtext, ds, fgr(3)
 integer  :: i, k, nsubi
 nsub = 0
 !$omp parallel do default(none) schedule(dynamic, 64) shared(n, dt, moving, h, rhostar, en, ien_type, xyz, pxyz, &
 !$omp w, ierrs) private(i, k, s, fgr, dtext, nsubi, ds) reduction(+:nsub)
 do i = 1, n
    ierrs(i) = ierr_ok
    if (.not. moving(i)) cycle
    call init_fluid_state(xyz(:,i), pxyz(:,i), rhostar(i), en(i), ien_type, w(i), s, ierrs(i))
    if (ierrs(i) /= ierr_ok) cycle
    call get_grforce(s%gcon, s%dgcov, s%v, s%u0, s%w, s%pr/s%dens, fgr)
    dtext = dt_metric_substep(metric_radius(s%x), h(i), norm2(fgr))
    nsubi = 1
    if (dtext < dt) nsubi = ceiling(dt/dtext)
    ds = dt/nsubi
    do k = 1, nsubi
       call leapfrog_substep(ds, s, ierrs(i))
       if (ierrs(i) /= ierr_ok) exit
    enddo
    nsub = nsub + k - 1
    if (ierrs(i) /= ierr_ok) cycle
    xyz(:,i) = s%x
    call wrap_position(xyz(:,i))
    pxyz(:,i) = s%p
    w(i) = s%w
 enddo
 !$omp end parallel do
end subroutine metric_substeps

end module step_sph
