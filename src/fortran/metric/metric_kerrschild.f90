!> Kerr spacetime in Cartesian Kerr-Schild coordinates (ingoing; regular through the horizon).
!!
!!   g_{mu nu} = eta_{mu nu} + f l_mu l_nu,     g^{mu nu} = eta^{mu nu} - f l^mu l^nu,
!!   f = 2 M r^3 / (r^4 + a^2 z^2) = 2 M r / rho^2,
!!   l_mu = (1, (r x + a y)/(r^2 + a^2), (r y - a x)/(r^2 + a^2), z/r),   l^mu = (-1, l_x, l_y, l_z),
!!   sqrt(-g) = 1,
!! with r(x,y,z) the Kerr radius (kerr_radius; docs/theory.md, Metrics, avoiding the r^2 slip of
!! Sec. 1.9). The hole spins in the +phi sense, as in metric_kerr. Derivatives (analytic):
!!   d_k g_{mu nu} = (d_k f) l_mu l_nu + f (d_k l_mu l_nu + l_mu d_k l_nu).
!! Valid everywhere except the ring singularity (r = 0); particles are normally accreted well
!! before it (accradius1 between the horizons by default).
module metric_kerrschild
 use grsph_kinds, only: dp
 use errors,      only: ierr_ok, ierr_metric_singular
 use kerr_radius, only: get_kerr_r, get_kerr_drdx
 implicit none
 private
 public :: get_metric_kerrschild, get_metric_derivs_kerrschild, radius_kerrschild

contains

!> The null vector l_mu and the scalar f at x; ierr_metric_singular at r = 0.
pure subroutine get_null_vector(a, mass, x, r, f, l, ierr)
 real(dp), intent(in)  :: a, mass, x(3)
 real(dp), intent(out) :: r, f, l(0:3)
 integer,  intent(out) :: ierr
 real(dp) :: s, rho2
 l = 0._dp
 f = 0._dp
 r = get_kerr_r(a, x)
 if (r <= 0._dp) then
    ierr = ierr_metric_singular
    return
 endif
 ierr = ierr_ok
 s = r*r + a*a
 rho2 = r*r + (a*x(3)/r)**2
 f = 2._dp*mass*r/rho2
 l = [1._dp, (r*x(1) + a*x(2))/s, (r*x(2) - a*x(1))/s, x(3)/r]
end subroutine get_null_vector

!> Covariant and contravariant metric and sqrt(-g) at x (mass M, spin a/M).
pure subroutine get_metric_kerrschild(mass, spin, x, gcov, gcon, sqrtg, ierr)
 real(dp), intent(in)  :: mass, spin, x(3)
 real(dp), intent(out) :: gcov(0:3,0:3), gcon(0:3,0:3), sqrtg
 integer,  intent(out) :: ierr
 real(dp) :: r, f, l(0:3), lup(0:3)
 integer  :: mu, nu
 sqrtg = 1._dp
 call get_null_vector(spin*mass, mass, x, r, f, l, ierr)
 lup = [-l(0), l(1), l(2), l(3)]
 do nu = 0, 3
    do mu = 0, 3
       gcov(mu,nu) = f*l(mu)*l(nu)
       gcon(mu,nu) = -f*lup(mu)*lup(nu)
    enddo
 enddo
 gcov(0,0) = gcov(0,0) - 1._dp
 gcon(0,0) = gcon(0,0) - 1._dp
 do mu = 1, 3
    gcov(mu,mu) = gcov(mu,mu) + 1._dp
    gcon(mu,mu) = gcon(mu,mu) + 1._dp
 enddo
end subroutine get_metric_kerrschild

!> dgcov(mu,nu,k) = d g_{mu nu} / d x^k at x (analytic).
pure subroutine get_metric_derivs_kerrschild(mass, spin, x, dgcov, ierr)
 real(dp), intent(in)  :: mass, spin, x(3)
 real(dp), intent(out) :: dgcov(0:3,0:3,3)
 integer,  intent(out) :: ierr
 real(dp) :: a, r, f, l(0:3), s, rho2, drdx(3), df(3), dl(0:3,3), lnf_r, lnf_z
 integer  :: mu, nu, k
 dgcov = 0._dp
 a = spin*mass
 call get_null_vector(a, mass, x, r, f, l, ierr)
 if (ierr /= ierr_ok) return
 s = r*r + a*a
 rho2 = r*r + (a*x(3)/r)**2
 call get_kerr_drdx(a, x, r, drdx)
 ! f = 2Mr/rho^2: d ln f/dr = 1/r - (d rho^2/dr)/rho^2, d ln f/dz = -(d rho^2/dz)/rho^2
 lnf_r = 1._dp/r - (2._dp*r - 2._dp*(a*x(3))**2/r**3)/rho2
 lnf_z = -(2._dp*a*a*x(3)/(r*r))/rho2
 do k = 1, 3
    df(k) = f*lnf_r*drdx(k)
 enddo
 df(3) = df(3) + f*lnf_z
 dl = 0._dp                        ! dl(mu,k) = d l_mu / d x^k
 do k = 1, 3
    dl(1,k) = (drdx(k)*x(1) - 2._dp*r*drdx(k)*l(1))/s
    dl(2,k) = (drdx(k)*x(2) - 2._dp*r*drdx(k)*l(2))/s
    dl(3,k) = -x(3)*drdx(k)/(r*r)
 enddo
 dl(1,1) = dl(1,1) + r/s
 dl(1,2) = dl(1,2) + a/s
 dl(2,2) = dl(2,2) + r/s
 dl(2,1) = dl(2,1) - a/s
 dl(3,3) = dl(3,3) + 1._dp/r
 do k = 1, 3
    do nu = 0, 3
       do mu = 0, 3
          dgcov(mu,nu,k) = df(k)*l(mu)*l(nu) + f*(dl(mu,k)*l(nu) + l(mu)*dl(nu,k))
       enddo
    enddo
 enddo
end subroutine get_metric_derivs_kerrschild

!> Kerr-Schild radius r(x) (the same r as Boyer-Lindquist).
pure real(dp) function radius_kerrschild(mass, spin, x) result(r)
 real(dp), intent(in) :: mass, spin, x(3)
 r = get_kerr_r(spin*mass, x)
end function radius_kerrschild

end module metric_kerrschild
