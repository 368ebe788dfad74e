!> The Kerr radial coordinate r(x,y,z) shared by both Cartesian forms of the Kerr metric.
!!
!! r is the root of (x^2 + y^2)/(r^2 + a^2) + z^2/r^2 = 1 (oblate spheroids):
!!   r^2 = b + sqrt(b^2 + a^2 z^2),  b = (R^2 - a^2)/2,  R^2 = x^2 + y^2 + z^2
!! (docs/theory.md, Metrics; PHANTOM's Kerr-Schild r^2 has a misplaced bracket, see there).
!! For b < 0 the equivalent form r^2 = a^2 z^2 / (sqrt(b^2 + a^2 z^2) - b) avoids cancellation.
!! Gradient from implicit differentiation, with rho^2 = r^2 + a^2 z^2 / r^2:
!!   dr/dx = x r / rho^2,  dr/dy = y r / rho^2,  dr/dz = z (r^2 + a^2) / (r rho^2).
module kerr_radius
 use grsph_kinds, only: dp
 implicit none
 private
 public :: get_kerr_r, get_kerr_drdx

contains

!> Kerr radius r(x) for spin parameter a (lengths in units of M).
pure real(dp) function get_kerr_r(a, x) result(r)
 real(dp), intent(in) :: a, x(3)
 real(dp) :: b, d, a2z2
 b = 0.5_dp*(dot_product(x, x) - a*a)
 a2z2 = (a*x(3))**2
 d = sqrt(b*b + a2z2)
 if (b >= 0._dp) then
    r = sqrt(b + d)
 elseif (d - b > 0._dp) then
    r = sqrt(a2z2/(d - b))
 else
    r = 0._dp
 endif
end function get_kerr_r

!> Gradient dr/dx^i at x, given r = get_kerr_r(a, x) > 0.
pure subroutine get_kerr_drdx(a, x, r, drdx)
 real(dp), intent(in)  :: a, x(3), r
 real(dp), intent(out) :: drdx(3)
 real(dp) :: rho2
 rho2 = r*r + (a*x(3)/r)**2
 drdx(1) = x(1)*r/rho2
 drdx(2) = x(2)*r/rho2
 drdx(3) = x(3)*(r*r + a*a)/(r*rho2)
end subroutine get_kerr_drdx

end module kerr_radius
