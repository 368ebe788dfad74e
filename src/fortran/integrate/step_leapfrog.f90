!> The modified (generalised) leapfrog of Liptai & Price (2019, Sec. 6; docs/theory.md)
!! for the metric force, one particle at a time, and its 4th-order composition.
!!
!! For H(x, p) = -p_0(x, p_i), dx^i/dt = v^i = dH/dp_i and dp_i/dt = f_i = -dH/dx^i, one step
!! of length dt is the generalised Stoermer-Verlet scheme (Hairer, Lubich & Wanner 2006, Sec. VI.3):
!!   1. p^{n+1/2} = p^n + (dt/2) f(x^n, p^{n+1/2})                         implicit in p
!!   2. x^{n+1}   = x^n + (dt/2) [v(x^n, p^{n+1/2}) + v(x^{n+1}, p^{n+1/2})] implicit in x
!!   3. p^{n+1}   = p^{n+1/2} + (dt/2) f(x^{n+1}, p^{n+1/2})                 explicit
!! It is symplectic, time-symmetric and second order. Steps 1 and 2 are solved by fixed-point
!! iteration to the relative tolerances ptol and xtol (at most itsmax iterations, otherwise
!! ierr_implicit_noconv), each from a guess extrapolated from the step before when there is one:
!! f(x^n, p^{n+1/2}) ~ f(x^n, p^n) + (dt/dt_prev) [f(x^n, p^n) - f(x^n, p^{n-1/2})] and
!! v(x^{n+1}) - v(x^n) ~ (dt/dt_prev) times that change over the step before (the fixed points are
!! the same; in the torus's metric sub-steps the iterations fell from 3.9 + 3.0 to 3.5 + 2.7 a step).
!! For a fluid an iteration stops when its estimated error, theta |change|, is below the
!! tolerance, theta being the contraction of the map: (dt/2) |d f/d p| for step 1, (dt/2) |d v/d x|
!! for step 2, the same norm, since d f_i/d p_j = -d^2 H/d x^i d p_j = -d v^j/d x^i. Both are
!! measured on the way, as difference quotients along the first kick and the first drift
!! (theta_of; no extra evaluation), and the larger, times a safety factor of 10 for the directions
!! not sampled, is used. In the 2e4-particle disruption theta = 2e-5 - 1e-4, so the iterate after
!! the one the plain test |change| < tol needs was already converged, and that confirming
!! evaluation (a cons2prim and a metric or a force) is saved: 3.1 + 2.4 -> 2.5 + 1.6 iterations a
!! sub-step, the energy error unchanged. A fluid's fixed point is defined to tol_fluid alone; test
!! particles, iterated to near round-off, keep the plain test: stopping earlier leaves them a bias
!! of ~1e-15 a step, which over 100 orbits becomes a drift of the energy of 1e-10, visible against
!! the bounded error of the symplectic scheme.
!! Because the step is symmetric, Yoshida's (1990, Phys. Lett. A 150, 262) triple jump
!! dt -> (w1, w0, w1) dt, w1 = 1/(2 - 2^(1/3)), w0 = 1 - 2 w1, is fourth order.
!!
!! The metric, its derivatives, U^0 and v at the particle are carried between steps in a
!! `geo_state` (one per particle, held by the caller), so each step evaluates the metric
!! derivatives once and the metric once per x-iteration plus once at x^{n+1}.
!!
!! The same step moves an SPH particle under the metric force alone (the sub-steps of the
!! hydro step, step_sph.f90): then v(x, p) is the fluid's, from cons2prim at fixed rho* and
!! entropy or energy (neither changes under the metric force of a stationary metric), and the
!! force carries the enthalpy and pressure, f_i = (1/2)[w U^0 v^mu v^nu + P g^{mu nu}/(rho U^0)] d_i g_mu nu
!! (extern_gr:get_grforce with the state's w and P/rho; called directly: a wrapper taking the
!! state cost the 2-thread test-particle loop up to a quarter of its speed).
module step_leapfrog
 use grsph_kinds, only: dp
 use errors,      only: ierr_ok, ierr_bad_param, ierr_implicit_noconv, ierr_nonfinite
 use metric,      only: get_metric, get_metric_derivs, has_gravity
 use cons2prim,   only: velocity_from_momentum, conservative_to_primitive, ien_entropy
 use eos,         only: gamma
 use extern_gr,   only: get_grforce
 implicit none
 private

 !> State of one particle: position, momentum, and what is cached at that position. For a
 !! fluid particle (fluid = .true.) also its fixed rho* and energy variable en (of kind ien)
 !! and the primitives recovered with them; dust has w = 1 and P = 0. The init routines set
 !! every component. For the entropy form, dens_ref and densg_ref = dens_ref^gamma are the density
 !! of the first solve and its power, from which the later solves take rho^gamma (eos:power_near;
 !! dens_ref = 0: none). fprev = f(x^n, p^{n-1/2}) and dvprev, the drift's velocity change, are the
 !! step before's (of length dtprev; 0 for none), for the guesses of the implicit steps. fnow is the
 !! metric force at (x, p), which the next step's kick and its caller's sub-step length read.
 type, public :: geo_state
    real(dp) :: x(3), p(3), v(3), u0, lorentz, sqrtg
    real(dp) :: gcov(0:3,0:3), gcon(0:3,0:3), dgcov(0:3,0:3,3)
    logical  :: fluid
    integer  :: ien
    real(dp) :: rhostar, en, w, dens, u, pr, dens_ref, densg_ref
    real(dp) :: fnow(3), fprev(3), dvprev(3), dtprev
 end type geo_state

 real(dp), public, protected :: ptol = 1.e-13_dp  !< relative tolerance of the implicit p iteration
 real(dp), public, protected :: xtol = 1.e-13_dp  !< relative tolerance of the implicit x iteration
 integer,  public, protected :: itsmax = 50       !< iteration cap for both implicit steps
 integer,  public, protected :: iorder = 2        !< 2: leapfrog, 4: Yoshida triple jump
 !> floor of both tolerances for a fluid: cons2prim recovers w to tol_c2p = 1e-12, so v(p),
 !! and with it the fixed point, is not defined more finely than that
 real(dp), parameter :: tol_fluid = 1.e-10_dp
 !> factor on the measured contraction of the implicit steps, for the directions it does not sample
 real(dp), parameter :: theta_safety = 10._dp

 public :: set_leapfrog_params, init_geo_state, init_fluid_state, step_geodesic, leapfrog_substep

contains

!> Set tolerances, iteration cap and order (2 or 4); ierr_bad_param if out of range.
subroutine set_leapfrog_params(ptol_in, xtol_in, itsmax_in, iorder_in, ierr)
 real(dp), intent(in)  :: ptol_in, xtol_in
 integer,  intent(in)  :: itsmax_in, iorder_in
 integer,  intent(out) :: ierr
 ierr = ierr_ok
 if (.not.(ptol_in > 0._dp .and. ptol_in < 1._dp) .or. .not.(xtol_in > 0._dp .and. xtol_in < 1._dp) &
     .or. itsmax_in < 1 .or. (iorder_in /= 2 .and. iorder_in /= 4)) then
    ierr = ierr_bad_param
    return
 endif
 ptol = ptol_in
 xtol = xtol_in
 itsmax = itsmax_in
 iorder = iorder_in
end subroutine set_leapfrog_params

!> Fill a geo_state from x and p (metric, derivatives, v, U^0).
pure subroutine init_geo_state(x, p, s, ierr)
 real(dp), intent(in)         :: x(3), p(3)
 type(geo_state), intent(out) :: s
 integer, intent(out)         :: ierr
 s%fluid = .false.
 s%ien = 0
 s%rhostar = 0._dp
 s%en = 0._dp
 s%w = 1._dp
 s%dens = 1._dp
 s%u = 0._dp
 s%pr = 0._dp
 s%dens_ref = 0._dp
 s%densg_ref = 0._dp
 s%fprev = 0._dp
 s%dvprev = 0._dp
 s%dtprev = 0._dp
 call set_position(x, p, s, ierr)
end subroutine init_geo_state

!> Fill a geo_state for an SPH particle with conserved rho*, p_i and en (of kind ien_type) and
!! the enthalpy guess w for cons2prim, with the metric, sqrt(-g) and the metric derivatives at x
!! given (from the metric cache), so that nothing is evaluated again.
pure subroutine init_fluid_state(x, p, rhostar, en, ien_type, w, gcov, gcon, sqrtg, dgcov, s, ierr)
 real(dp), intent(in)         :: x(3), p(3), rhostar, en, w, gcov(0:3,0:3), gcon(0:3,0:3), sqrtg
 real(dp), intent(in)         :: dgcov(0:3,0:3,3)
 integer,  intent(in)         :: ien_type
 type(geo_state), intent(out) :: s
 integer, intent(out)         :: ierr
 s%dens = 1._dp
 s%u = 0._dp
 s%pr = 0._dp
 s%fprev = 0._dp
 s%dvprev = 0._dp
 s%dtprev = 0._dp
 s%fluid = .true.
 s%ien = ien_type
 s%rhostar = rhostar
 s%en = en
 s%w = w
 s%x = x
 s%p = p
 s%gcov = gcov
 s%gcon = gcon
 s%sqrtg = sqrtg
 s%dgcov = dgcov
 s%dens_ref = 0._dp
 s%densg_ref = 0._dp
 call state_velocity(s, p, s%v, s%lorentz, s%u0, ierr)
 if (ierr /= ierr_ok) return
 if (ien_type == ien_entropy) then
    s%dens_ref = s%dens
    s%densg_ref = s%dens**gamma
 endif
 call set_force(s)
end subroutine init_fluid_state

!> Metric, derivatives and velocity of s at x, p.
pure subroutine set_position(x, p, s, ierr)
 real(dp), intent(in)           :: x(3), p(3)
 type(geo_state), intent(inout) :: s
 integer, intent(out)           :: ierr
 s%x = x
 s%p = p
 call get_metric(x, s%gcov, s%gcon, s%sqrtg, ierr)
 if (ierr /= ierr_ok) return
 call get_metric_derivs(x, s%dgcov, ierr)
 if (ierr /= ierr_ok) return
 call state_velocity(s, p, s%v, s%lorentz, s%u0, ierr)
 call set_force(s)
end subroutine set_position

!> s%fnow, the metric force at the state's x and p (zero in flat spacetime).
pure subroutine set_force(s)
 type(geo_state), intent(inout) :: s
 s%fnow = 0._dp
 if (has_gravity()) call get_grforce(s%gcon, s%dgcov, s%v, s%u0, s%w, s%pr/s%dens, s%fnow)
end subroutine set_force

!> v, Gamma and U^0 at momentum p with the metric held in s; for a fluid, cons2prim first
!! (which updates s%w, s%dens, s%u, s%pr).
pure subroutine state_velocity(s, p, v, lorentz, u0, ierr)
 type(geo_state), intent(inout) :: s
 real(dp), intent(in)           :: p(3)
 real(dp), intent(out)          :: v(3), lorentz, u0
 integer, intent(out)           :: ierr
 ierr = ierr_ok
 if (s%fluid .and. s%dens_ref > 0._dp) then
    call conservative_to_primitive(s%gcon, s%sqrtg, s%rhostar, p, s%en, s%ien, s%w, v, s%dens, s%u, s%pr, ierr, &
                                   lorentz, u0, s%dens_ref, s%densg_ref)
 elseif (s%fluid) then
    call conservative_to_primitive(s%gcon, s%sqrtg, s%rhostar, p, s%en, s%ien, s%w, v, s%dens, s%u, s%pr, ierr, &
                                   lorentz, u0)
 else
    call velocity_from_momentum(s%gcon, s%w, p, v, lorentz, u0)
 endif
end subroutine state_velocity

!> Advance one test particle by dt with the scheme of order iorder.
pure subroutine step_geodesic(dt, s, ierr)
 real(dp), intent(in)           :: dt
 type(geo_state), intent(inout) :: s
 integer, intent(out)           :: ierr
 real(dp), parameter :: w1 = 1._dp/(2._dp - 2._dp**(1._dp/3._dp)), w0 = 1._dp - 2._dp*w1
 if (iorder == 4) then
    call leapfrog_substep(w1*dt, s, ierr)
    if (ierr == ierr_ok) call leapfrog_substep(w0*dt, s, ierr)
    if (ierr == ierr_ok) call leapfrog_substep(w1*dt, s, ierr)
 else
    call leapfrog_substep(dt, s, ierr)
 endif
end subroutine step_geodesic

!> One generalised Stoermer-Verlet step (steps 1-3 of the module header). With last set, the
!! last sub-step of a fluid particle's metric part (step_sph.f90), whose end state is read only
!! for its path between the ends of its step: v there comes from the explicit 3+1 formula with
!! the enthalpy of the half step's solve (no cons2prim) and fnow is the closing kick's force,
!! f(x^{n+1}, p^{n+1/2}); both differ from the exact ones by the change of the closing half kick,
!! ~1e-4 of themselves, and save a cons2prim and a force evaluation a particle-step.
pure subroutine leapfrog_substep(dt, s, ierr, last)
 real(dp), intent(in)           :: dt
 type(geo_state), intent(inout) :: s
 integer, intent(out)           :: ierr
 logical, intent(in), optional  :: last
 real(dp) :: fgr(3), phalf(3), pnew(3), vhalf0(3), vhalf(3), xnew(3), xprev(3), lorentz, u0, tolp, tolx, theta
 logical  :: gravity, estimate
 integer  :: its

 ierr = ierr_ok
 gravity = has_gravity()
 tolp = ptol
 tolx = xtol
 if (s%fluid) then
    tolp = max(ptol, tol_fluid)
    tolx = max(xtol, tol_fluid)
 endif
 theta = 0._dp
 ! 1. implicit half kick at fixed x^n, from f(x^n, p^n) (s%fnow) or its extrapolation
 phalf = s%p
 vhalf0 = s%v
 u0 = s%u0
 if (gravity) then
    fgr = s%fnow
    if (s%dtprev > 0._dp) fgr = fgr + (dt/s%dtprev)*(fgr - s%fprev)
    do its = 1, itsmax
       if (its > 1) then
          call get_grforce(s%gcon, s%dgcov, vhalf0, u0, s%w, s%pr/s%dens, fgr)
          if (its == 2) theta = theta_of(dt, fgr - s%fnow, phalf - s%p)
       endif
       pnew = s%p + 0.5_dp*dt*fgr
       call state_velocity(s, pnew, vhalf0, lorentz, u0, ierr)
       if (ierr /= ierr_ok) return
       ! the first change is the kick itself, not an error: the plain test
       if (settled(pnew - phalf, pnew, tolp, s%fluid .and. its > 1, theta)) exit
       phalf = pnew
    enddo
    if (its > itsmax) then
       ierr = ierr_implicit_noconv
       return
    endif
    phalf = pnew
 endif

 ! 2. implicit drift with the metric re-evaluated at each trial x^{n+1}
 vhalf = vhalf0
 if (s%dtprev > 0._dp) vhalf = vhalf0 + (dt/s%dtprev)*s%dvprev
 xprev = s%x + 0.5_dp*dt*(vhalf0 + vhalf)
 do its = 1, itsmax
    call get_metric(xprev, s%gcov, s%gcon, s%sqrtg, ierr)
    if (ierr /= ierr_ok) return
    call state_velocity(s, phalf, vhalf, lorentz, u0, ierr)
    if (ierr /= ierr_ok) return
    if (its == 1) theta = max(theta, theta_of(dt, vhalf - vhalf0, xprev - s%x))
    xnew = s%x + 0.5_dp*dt*(vhalf0 + vhalf)
    if (settled(xnew - xprev, xnew, tolx, s%fluid, theta)) exit
    xprev = xnew
 enddo
 if (its > itsmax) then
    ierr = ierr_implicit_noconv
    return
 endif

 ! 3. explicit half kick at x^{n+1} with v(x^{n+1}, p^{n+1/2})
 s%x = xnew
 call get_metric(xnew, s%gcov, s%gcon, s%sqrtg, ierr)
 if (ierr /= ierr_ok) return
 call state_velocity(s, phalf, vhalf, lorentz, u0, ierr)
 if (ierr /= ierr_ok) return
 if (gravity) then
    call get_metric_derivs(xnew, s%dgcov, ierr)
    if (ierr /= ierr_ok) return
    call get_grforce(s%gcon, s%dgcov, vhalf, u0, s%w, s%pr/s%dens, fgr)
    s%p = phalf + 0.5_dp*dt*fgr
    s%fprev = fgr
    s%dvprev = vhalf - vhalf0
    s%dtprev = dt
 else
    s%p = phalf
    fgr = 0._dp
 endif
 estimate = .false.
 if (present(last)) estimate = last .and. s%fluid
 if (estimate) then
    call velocity_from_momentum(s%gcon, s%w, s%p, s%v, s%lorentz, s%u0)
    s%fnow = fgr
 else
    call state_velocity(s, s%p, s%v, s%lorentz, s%u0, ierr)
    if (ierr /= ierr_ok) return
    call set_force(s)
 endif
 if (.not. (all(abs(s%x) <= huge(1._dp)) .and. all(abs(s%p) <= huge(1._dp)))) ierr = ierr_nonfinite
end subroutine leapfrog_substep

!> The contraction (|dt|/2) |dF|/|dy| of an implicit step's map (dt < 0 in the triple jump), from the change dF of its right-hand
!! side (force or velocity) over the change dy of its argument (momentum or position; max norms).
pure real(dp) function theta_of(dt, dfun, darg) result(theta)
 real(dp), intent(in) :: dt, dfun(3), darg(3)
 theta = 0._dp
 if (maxval(abs(darg)) > 0._dp) theta = 0.5_dp*abs(dt)*maxval(abs(dfun))/maxval(abs(darg))
end function theta_of

!> Whether an implicit iteration is converged: the last change dy below tol relative to y, or, where
!! the contraction theta is known, its estimated error theta_safety theta |dy| (the plain change
!! where that is larger: theta above 0.1).
pure logical function settled(dy, y, tol, known, theta)
 real(dp), intent(in) :: dy(3), y(3), tol, theta
 logical,  intent(in) :: known
 real(dp) :: factor
 factor = 1._dp
 if (known) factor = min(1._dp, theta_safety*theta)
 settled = factor*maxval(abs(dy)) <= tol*maxval(abs(y))
end function settled

end module step_leapfrog
