!> Schwarzschild spacetime in Cartesian Boyer-Lindquist ("Schwarzschild-Cartesian")
!! coordinates, x = r sin(theta) cos(phi), y = r sin(theta) sin(phi), z = r cos(theta),
!! as in Liptai & Price (2019, MNRAS 485, 819, Sec. 2):
!!
!!   g_tt = -(1 - 2M/r),  g_ti = 0,  g_ij = delta_ij + F(r) x_i x_j,  F = 2M / (r^2 (r - 2M)),
!!   g^tt = -1/(1 - 2M/r),           g^ij = delta_ij - (2M/r) x_i x_j / r^2,   sqrt(-g) = 1.
!!
!! Derivatives (analytic): d_k g_tt = -2M x_k / r^3,
!!   d_k g_ij = F'(r) (x_k/r) x_i x_j + F (delta_ik x_j + delta_jk x_i),
!!   F'(r) = -2M (3r - 4M) / (r^3 (r - 2M)^2).
!! Valid for r > 2M only (the horizon is a coordinate singularity): ierr_metric_singular there.
module metric_schwarzschild
 use grsph_kinds, only: dp
 use errors,      only: ierr_ok, ierr_metric_singular
 implicit none
 private
 public :: get_metric_schwarzschild, get_metric_derivs_schwarzschild, radius_schwarzschild

contains

!> Covariant and contravariant metric and sqrt(-g) at x; mass M > 0, spin ignored.
pure subroutine get_metric_schwarzschild(mass, spin, x, gcov, gcon, sqrtg, ierr)
 real(dp), intent(in)  :: mass, spin, x(3)
 real(dp), intent(out) :: gcov(0:3,0:3), gcon(0:3,0:3), sqrtg
 integer,  intent(out) :: ierr
 real(dp) :: r, r2, fac_cov, fac_con
 integer  :: i, j
 gcov = 0._dp
 gcon = 0._dp
 sqrtg = 1._dp
 r2 = dot_product(x, x)
 r = sqrt(r2)
 if (r <= 2._dp*mass) then
    ierr = ierr_metric_singular
    return
 endif
 ierr = ierr_ok
 fac_cov = 2._dp*mass/(r2*(r - 2._dp*mass))
 fac_con = -2._dp*mass/(r*r2)
 gcov(0,0) = -(1._dp - 2._dp*mass/r)
 gcon(0,0) = 1._dp/gcov(0,0)
 do j = 1, 3
    do i = 1, 3
       gcov(i,j) = fac_cov*x(i)*x(j)
       gcon(i,j) = fac_con*x(i)*x(j)
    enddo
    gcov(j,j) = gcov(j,j) + 1._dp
    gcon(j,j) = gcon(j,j) + 1._dp
 enddo
end subroutine get_metric_schwarzschild

!> dgcov(mu,nu,k) = d g_{mu nu} / d x^k at x (analytic).
pure subroutine get_metric_derivs_schwarzschild(mass, spin, x, dgcov, ierr)
 real(dp), intent(in)  :: mass, spin, x(3)
 real(dp), intent(out) :: dgcov(0:3,0:3,3)
 integer,  intent(out) :: ierr
 real(dp) :: r, r2, f, dfdr
 integer  :: i, j, k
 dgcov = 0._dp
 r2 = dot_product(x, x)
 r = sqrt(r2)
 if (r <= 2._dp*mass) then
    ierr = ierr_metric_singular
    return
 endif
 ierr = ierr_ok
 f = 2._dp*mass/(r2*(r - 2._dp*mass))
 dfdr = -2._dp*mass*(3._dp*r - 4._dp*mass)/(r*r2*(r - 2._dp*mass)**2)
 do k = 1, 3
    dgcov(0,0,k) = -2._dp*mass*x(k)/(r*r2)
    do j = 1, 3
       do i = 1, 3
          dgcov(i,j,k) = dfdr*(x(k)/r)*x(i)*x(j)
       enddo
    enddo
    do j = 1, 3
       dgcov(k,j,k) = dgcov(k,j,k) + f*x(j)
       dgcov(j,k,k) = dgcov(j,k,k) + f*x(j)
    enddo
 enddo
end subroutine get_metric_derivs_schwarzschild

!> Areal (Boyer-Lindquist) radius r = |x|.
pure real(dp) function radius_schwarzschild(mass, spin, x) result(r)
 real(dp), intent(in) :: mass, spin, x(3)
 r = norm2(x)
end function radius_schwarzschild

end module metric_schwarzschild
