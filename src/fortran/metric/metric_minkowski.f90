!> Minkowski spacetime in Cartesian coordinates (t,x,y,z).
!!
!!   ds^2 = -dt^2 + dx^2 + dy^2 + dz^2,   sqrt(-g) = 1,   dg_{mu nu}/dx^i = 0.
!!
!! Same interface as every metric_* module (see metric.f90): mass and spin are accepted and
!! ignored so that the dispatcher can call every metric the same way.
module metric_minkowski
 use grsph_kinds, only: dp
 use errors,      only: ierr_ok
 implicit none
 private
 public :: get_metric_minkowski, get_metric_derivs_minkowski, radius_minkowski

contains

!> Covariant and contravariant metric and sqrt(-g) at x (code units).
pure subroutine get_metric_minkowski(mass, spin, x, gcov, gcon, sqrtg, ierr)
 real(dp), intent(in)  :: mass, spin, x(3)
 real(dp), intent(out) :: gcov(0:3,0:3), gcon(0:3,0:3), sqrtg
 integer,  intent(out) :: ierr
 integer :: mu
 gcov = 0._dp
 do mu = 1, 3
    gcov(mu,mu) = 1._dp
 enddo
 gcov(0,0) = -1._dp
 gcon = gcov
 sqrtg = 1._dp
 ierr = ierr_ok
end subroutine get_metric_minkowski

!> Spatial derivatives dgcov(mu,nu,i) = d g_{mu nu}/d x^i: all zero.
pure subroutine get_metric_derivs_minkowski(mass, spin, x, dgcov, ierr)
 real(dp), intent(in)  :: mass, spin, x(3)
 real(dp), intent(out) :: dgcov(0:3,0:3,3)
 integer,  intent(out) :: ierr
 dgcov = 0._dp
 ierr = ierr_ok
end subroutine get_metric_derivs_minkowski

!> Euclidean distance from the origin.
pure real(dp) function radius_minkowski(mass, spin, x) result(r)
 real(dp), intent(in) :: mass, spin, x(3)
 r = norm2(x)
end function radius_minkowski

end module metric_minkowski
