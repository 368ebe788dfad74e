!> Kerr spacetime in Cartesian Boyer-Lindquist coordinates, as used by Liptai & Price (2019)
!! and Tejeda et al. (2017): x = sqrt(r^2+a^2) sin(th) cos(ph), y = sqrt(r^2+a^2) sin(th) sin(ph),
!! z = r cos(th), with (t, r, th, ph) the Boyer-Lindquist coordinates (Boyer & Lindquist 1967; LP19 Sec. 2).
!!
!! With s = r^2 + a^2, rho^2 = r^2 + a^2 z^2/r^2, Delta = r^2 - 2Mr + a^2, and the two
!! spatial vectors q = (r x/sqrt(s), r y/sqrt(s), sqrt(s) z/r) and m = (y, -x, 0), the metric
!! in these coordinates is (derived from the BL line element; equal to the component form
!! of docs/theory.md (Metrics), checked against it in tests/test_metrics.py):
!!
!!   g_tt = -1 + 2Mr/rho^2,     g_ti = (2Mar / (rho^2 s)) m_i,
!!   g_ij = delta_ij + (2Mr / (Delta rho^2)) q_i q_j + (2Mr a^2 / (rho^2 s^2)) m_i m_j,
!!
!! and, from g^{mu nu}_Cart = J g^{alpha beta}_BL J^T with the regular form of the (x,y) block,
!!
!!   g^tt = -A/(rho^2 Delta), A = s^2 - Delta a^2 sin^2(th),  g^ti = (2Mar/(rho^2 Delta)) m_i,
!!   g^ab = [ (Delta r^2/s^2) p_a p_b + s delta_ab - p_a p_b - (a^2/Delta) m_a m_b ] / rho^2
!!          (a,b in {x,y}, p = (x,y)),
!!   g^az = -2Mr x_a z / (rho^2 s),   g^zz = [Delta z^2/r^2 + r^2 - z^2] / rho^2,
!!   sqrt(-g) = 1 exactly.
!!
!! Derivatives are analytic: every coefficient is a function of (r, z), differentiated with the
!! chain rule through dr/dx^i (kerr_radius). The spin a > 0 rotates in the +phi sense.
!! Valid outside the outer horizon (Delta > 0); ierr_metric_singular elsewhere.
module metric_kerr
 use grsph_kinds, only: dp
 use errors,      only: ierr_ok, ierr_metric_singular
 use kerr_radius, only: get_kerr_r, get_kerr_drdx
 implicit none
 private
 public :: get_metric_kerr, get_metric_derivs_kerr, radius_kerr

contains

!> Covariant and contravariant metric and sqrt(-g) at x (mass M, spin parameter a, |a| <= M).
!! The reciprocals of r, s, rho^2 and Delta are taken once (each component a product of them):
!! this runs a few times per particle and metric sub-step, and a division costs several products.
pure subroutine get_metric_kerr(mass, spin, x, gcov, gcon, sqrtg, ierr)
 real(dp), intent(in)  :: mass, spin, x(3)
 real(dp), intent(out) :: gcov(0:3,0:3), gcon(0:3,0:3), sqrtg
 integer,  intent(out) :: ierr
 real(dp) :: r, a, s, rho2, delta, q(3), m(3), sin2th, bigA, c_qq, c_mm, c_tm, c_xx
 real(dp) :: r1, s1, sqs, rho21, delta1, zr, twomr
 integer  :: i, j
 gcov = 0._dp
 gcon = 0._dp
 sqrtg = 1._dp
 call bl_scalars(mass, spin, x, a, r, delta, s, rho2, ierr)
 if (ierr /= ierr_ok) return
 r1 = 1._dp/r
 s1 = 1._dp/s
 rho21 = 1._dp/rho2
 delta1 = 1._dp/delta
 sqs = sqrt(s)
 zr = x(3)*r1
 twomr = 2._dp*mass*r
 q = [r*x(1)/sqs, r*x(2)/sqs, sqs*zr]
 m = [x(2), -x(1), 0._dp]

 c_tm = twomr*a*rho21*s1
 c_qq = twomr*delta1*rho21
 c_mm = twomr*a*a*rho21*s1*s1
 gcov(0,0) = -1._dp + twomr*rho21
 do j = 1, 3
    gcov(0,j) = c_tm*m(j)
    gcov(j,0) = gcov(0,j)
    do i = 1, 3
       gcov(i,j) = c_qq*q(i)*q(j) + c_mm*m(i)*m(j)
    enddo
    gcov(j,j) = gcov(j,j) + 1._dp
 enddo

 sin2th = 1._dp - zr*zr
 bigA = s*s - delta*a*a*sin2th
 gcon(0,0) = -bigA*rho21*delta1
 do j = 1, 3
    gcon(0,j) = twomr*a*m(j)*rho21*delta1
    gcon(j,0) = gcon(0,j)
 enddo
 ! the spatial block, with its common factor 1/rho^2 taken at the end
 c_xx = delta*r*r*s1*s1 - 1._dp
 do j = 1, 2
    do i = 1, 2
       gcon(i,j) = c_xx*x(i)*x(j) - a*a*delta1*m(i)*m(j)
    enddo
    gcon(j,j) = gcon(j,j) + s
    gcon(j,3) = -twomr*x(j)*x(3)*s1
    gcon(3,j) = gcon(j,3)
 enddo
 gcon(3,3) = delta*zr*zr + r*r - x(3)**2
 gcon(1:3,1:3) = gcon(1:3,1:3)*rho21
end subroutine get_metric_kerr

!> dgcov(mu,nu,k) = d g_{mu nu} / d x^k at x (analytic, chain rule through r(x)).
pure subroutine get_metric_derivs_kerr(mass, spin, x, dgcov, ierr)
 real(dp), intent(in)  :: mass, spin, x(3)
 real(dp), intent(out) :: dgcov(0:3,0:3,3)
 integer,  intent(out) :: ierr
 real(dp) :: r, a, s, rho2, delta, drdx(3), drho2dr, drho2dz
 real(dp) :: q(3), m(3), dq(3,3), dm(3,3), c1, c2, dc1dr, dc2dr
 real(dp) :: c_tt, c_tm, c_qq, c_mm, dc_tt(3), dc_tm(3), dc_qq(3), dc_mm(3)
 real(dp) :: lr_tt, lr_tm, lr_qq, lr_mm, lz
 integer  :: i, j, k
 dgcov = 0._dp
 call bl_scalars(mass, spin, x, a, r, delta, s, rho2, ierr)
 if (ierr /= ierr_ok) return
 call get_kerr_drdx(a, x, r, drdx)
 drho2dr = 2._dp*r - 2._dp*(a*x(3))**2/r**3
 drho2dz = 2._dp*a*a*x(3)/(r*r)

 ! q = (c1 x, c1 y, c2 z) with c1 = r/sqrt(s), c2 = sqrt(s)/r; m = (y, -x, 0)
 c1 = r/sqrt(s)
 c2 = sqrt(s)/r
 dc1dr = a*a/s**1.5_dp
 dc2dr = -a*a/(r*r*sqrt(s))
 q = [c1*x(1), c1*x(2), c2*x(3)]
 m = [x(2), -x(1), 0._dp]
 do k = 1, 3                      ! dq(i,k) = d q_i / d x^k
    dq(1,k) = x(1)*dc1dr*drdx(k)
    dq(2,k) = x(2)*dc1dr*drdx(k)
    dq(3,k) = x(3)*dc2dr*drdx(k)
 enddo
 dq(1,1) = dq(1,1) + c1
 dq(2,2) = dq(2,2) + c1
 dq(3,3) = dq(3,3) + c2
 dm = 0._dp                       ! dm(i,k) = d m_i / d x^k
 dm(1,2) = 1._dp
 dm(2,1) = -1._dp

 ! coefficients c(r,z) and their gradients via logarithmic derivatives in r and z
 c_tt = 2._dp*mass*r/rho2
 c_tm = 2._dp*mass*a*r/(rho2*s)
 c_qq = 2._dp*mass*r/(delta*rho2)
 c_mm = 2._dp*mass*r*a*a/(rho2*s*s)
 lr_tt = 1._dp/r - drho2dr/rho2
 lr_tm = lr_tt - 2._dp*r/s
 lr_qq = lr_tt - (2._dp*r - 2._dp*mass)/delta
 lr_mm = lr_tt - 4._dp*r/s
 lz = -drho2dz/rho2
 do k = 1, 3
    dc_tt(k) = c_tt*lr_tt*drdx(k)
    dc_tm(k) = c_tm*lr_tm*drdx(k)
    dc_qq(k) = c_qq*lr_qq*drdx(k)
    dc_mm(k) = c_mm*lr_mm*drdx(k)
 enddo
 dc_tt(3) = dc_tt(3) + c_tt*lz
 dc_tm(3) = dc_tm(3) + c_tm*lz
 dc_qq(3) = dc_qq(3) + c_qq*lz
 dc_mm(3) = dc_mm(3) + c_mm*lz

 do k = 1, 3
    dgcov(0,0,k) = dc_tt(k)
    do j = 1, 3
       dgcov(0,j,k) = dc_tm(k)*m(j) + c_tm*dm(j,k)
       dgcov(j,0,k) = dgcov(0,j,k)
       do i = 1, 3
          dgcov(i,j,k) = dc_qq(k)*q(i)*q(j) + c_qq*(dq(i,k)*q(j) + q(i)*dq(j,k)) &
                       + dc_mm(k)*m(i)*m(j) + c_mm*(dm(i,k)*m(j) + m(i)*dm(j,k))
       enddo
    enddo
 enddo
end subroutine get_metric_derivs_kerr

!> a = spin M, r, Delta, s = r^2 + a^2 and rho^2 at x; ierr_metric_singular where Delta <= 0.
pure subroutine bl_scalars(mass, spin, x, a, r, delta, s, rho2, ierr)
 real(dp), intent(in)  :: mass, spin, x(3)
 real(dp), intent(out) :: a, r, delta, s, rho2
 integer,  intent(out) :: ierr
 a = spin*mass
 r = get_kerr_r(a, x)
 delta = r*r - 2._dp*mass*r + a*a
 s = r*r + a*a
 rho2 = 0._dp
 if (delta <= 0._dp .or. r <= 0._dp) then
    ierr = ierr_metric_singular
    return
 endif
 ierr = ierr_ok
 rho2 = r*r + (a*x(3)/r)**2
end subroutine bl_scalars

!> Boyer-Lindquist radius r(x).
pure real(dp) function radius_kerr(mass, spin, x) result(r)
 real(dp), intent(in) :: mass, spin, x(3)
 r = get_kerr_r(spin*mass, x)
end function radius_kerr

end module metric_kerr
