!> The metric dispatcher: holds the run's spacetime (selector, mass, spin) and forwards every
!! call to the chosen metric_* module with one `select case`, so that one build serves every
!! metric and every test. The parameters are written only by set_metric, outside parallel
!! regions, and are read-only (protected) everywhere else.
!!
!! Interface shared by all metrics (x = (x,y,z) in code units, M = mass1, a = spin*M):
!!   get_metric(x, gcov, gcon, sqrtg, ierr)    g_{mu nu}, g^{mu nu}, sqrt(-g)
!!   get_metric_derivs(x, dgcov, ierr)         dgcov(mu,nu,i) = d g_{mu nu}/d x^i
!!   metric_radius(x)                          the metric's radial coordinate r
module metric
 use grsph_kinds,          only: dp
 use errors,               only: ierr_ok, ierr_bad_metric, ierr_bad_mass, ierr_bad_spin
 use metric_minkowski,     only: get_metric_minkowski, get_metric_derivs_minkowski, radius_minkowski
 use metric_schwarzschild, only: get_metric_schwarzschild, get_metric_derivs_schwarzschild, &
                                 radius_schwarzschild
 use metric_kerr,          only: get_metric_kerr, get_metric_derivs_kerr, radius_kerr
 use metric_kerrschild,    only: get_metric_kerrschild, get_metric_derivs_kerrschild, &
                                 radius_kerrschild
 implicit none
 private

 integer, parameter, public :: imet_minkowski = 1, imet_schwarzschild = 2, imet_kerr = 3, &
                               imet_kerrschild = 4
 integer, parameter, public :: metric_ids(4) = [imet_minkowski, imet_schwarzschild, imet_kerr, imet_kerrschild]
 integer,  public, protected :: imetric = imet_minkowski
 real(dp), public, protected :: mass1 = 1._dp   !< black-hole mass M (code units)
 real(dp), public, protected :: spin = 0._dp    !< dimensionless spin a/M, |a/M| <= 1

 public :: set_metric, metric_properties, get_metric, get_metric_derivs, metric_radius, horizon_radius, has_gravity
 public :: step_factor

contains

!> What the rest of the code must know of metric imet: whether it takes a spin, whether its
!! horizon is a coordinate singularity (particles must be accreted outside it), and whether it
!! is curved at all. ierr_bad_metric for an unknown selector.
pure subroutine metric_properties(imet, rotating, singular_horizon, curved, ierr)
 integer, intent(in)  :: imet
 logical, intent(out) :: rotating, singular_horizon, curved
 integer, intent(out) :: ierr
 ierr = ierr_ok
 rotating = (imet == imet_kerr .or. imet == imet_kerrschild)
 singular_horizon = (imet == imet_schwarzschild .or. imet == imet_kerr)
 curved = (imet /= imet_minkowski)
 if (.not. any(metric_ids == imet)) ierr = ierr_bad_metric
end subroutine metric_properties

!> Choose the spacetime. Errors: unknown selector, M <= 0, |a/M| > 1, or spin /= 0 in a
!! non-rotating metric.
subroutine set_metric(imet, mass, a, ierr)
 integer,  intent(in)  :: imet
 real(dp), intent(in)  :: mass, a
 integer,  intent(out) :: ierr
 logical :: rotating, singular_horizon, curved
 call metric_properties(imet, rotating, singular_horizon, curved, ierr)
 if (ierr /= ierr_ok) then
    return
 elseif (.not. (mass > 0._dp)) then
    ierr = ierr_bad_mass
 elseif (.not. (abs(a) <= 1._dp)) then
    ierr = ierr_bad_spin
 elseif (a /= 0._dp .and. .not. rotating) then
    ierr = ierr_bad_spin
 endif
 if (ierr /= ierr_ok) return
 imetric = imet
 mass1 = mass
 spin = a
end subroutine set_metric

!> Factor on the metric-force steps (C_force) that gives orbits of this metric's coordinates the
!! accuracy the Boyer-Lindquist forms have at C_force, for the test-particle scheme of order
!! iorder (2 or 4). Measured, not derived: at equal steps the energy error of eccentric and
!! inclined Kerr orbits (a = 0.9, r_p = 5-8M, e = 0.5-0.7, inclinations 0-60 deg) is 30-45 times
!! larger in Kerr-Schild coordinates with the leapfrog and 24-77 times with the 4th-order step,
!! and the phase error 7-9 and 60-200 times (both schemes at their design order there: the
!! shift's terms in H = -p_0 raise the error constant); 1/5 and 1/3 bring the energy errors
!! to 0.3-4 times Boyer-Lindquist's and the phase errors below them (docs/design-notes.md).
!! 1 for the other metrics.
pure real(dp) function step_factor(iorder)
 integer, intent(in) :: iorder
 step_factor = 1._dp
 if (imetric == imet_kerrschild) step_factor = merge(1._dp/3._dp, 0.2_dp, iorder == 4)
end function step_factor

!> True when the spacetime is curved (metric forces must be computed).
pure logical function has_gravity()
 has_gravity = (imetric /= imet_minkowski)
end function has_gravity

!> g_{mu nu}, g^{mu nu} and sqrt(-g) at x.
pure subroutine get_metric(x, gcov, gcon, sqrtg, ierr)
 real(dp), intent(in)  :: x(3)
 real(dp), intent(out) :: gcov(0:3,0:3), gcon(0:3,0:3), sqrtg
 integer,  intent(out) :: ierr
 select case(imetric)
 case(imet_schwarzschild)
    call get_metric_schwarzschild(mass1, spin, x, gcov, gcon, sqrtg, ierr)
 case(imet_kerr)
    call get_metric_kerr(mass1, spin, x, gcov, gcon, sqrtg, ierr)
 case(imet_kerrschild)
    call get_metric_kerrschild(mass1, spin, x, gcov, gcon, sqrtg, ierr)
 case default
    call get_metric_minkowski(mass1, spin, x, gcov, gcon, sqrtg, ierr)
 end select
end subroutine get_metric

!> dgcov(mu,nu,i) = d g_{mu nu} / d x^i at x.
pure subroutine get_metric_derivs(x, dgcov, ierr)
 real(dp), intent(in)  :: x(3)
 real(dp), intent(out) :: dgcov(0:3,0:3,3)
 integer,  intent(out) :: ierr
 select case(imetric)
 case(imet_schwarzschild)
    call get_metric_derivs_schwarzschild(mass1, spin, x, dgcov, ierr)
 case(imet_kerr)
    call get_metric_derivs_kerr(mass1, spin, x, dgcov, ierr)
 case(imet_kerrschild)
    call get_metric_derivs_kerrschild(mass1, spin, x, dgcov, ierr)
 case default
    call get_metric_derivs_minkowski(mass1, spin, x, dgcov, ierr)
 end select
end subroutine get_metric_derivs

!> The metric's radial coordinate at x (|x| for Minkowski and Schwarzschild, Kerr r otherwise).
pure real(dp) function metric_radius(x) result(r)
 real(dp), intent(in) :: x(3)
 select case(imetric)
 case(imet_schwarzschild)
    r = radius_schwarzschild(mass1, spin, x)
 case(imet_kerr)
    r = radius_kerr(mass1, spin, x)
 case(imet_kerrschild)
    r = radius_kerrschild(mass1, spin, x)
 case default
    r = radius_minkowski(mass1, spin, x)
 end select
end function metric_radius

!> Outer horizon r_+ = M + sqrt(M^2 - a^2) (0 in Minkowski).
pure real(dp) function horizon_radius() result(rh)
 if (imetric == imet_minkowski) then
    rh = 0._dp
 else
    rh = mass1*(1._dp + sqrt(1._dp - spin*spin))
 endif
end function horizon_radius

end module metric
