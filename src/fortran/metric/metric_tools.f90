!> 3+1 quantities from the 4-metric, and U^0 from the coordinate velocity.
!!
!! From the inverse metric (Liptai & Price 2019, Sec. 2; Alcubierre 2008, Ch. 2):
!!   alpha = (-g^tt)^(-1/2),  beta^i = -g^ti / g^tt,  gamma^ij = g^ij - g^ti g^tj / g^tt,
!! and U^0 = [-g_{mu nu} v^mu v^nu]^(-1/2) with v^0 = 1.
module metric_tools
 use grsph_kinds, only: dp
 use errors,      only: ierr_ok, ierr_superluminal
 implicit none
 private
 public :: unpack_metric, get_u0, lapse_squared_from

contains

!> Lapse alpha, shift beta^i and inverse spatial metric gamma^ij from g^{mu nu}.
!! (beta^i = alpha^2 g^ti, gamma^ij = g^ij + beta^i g^tj: one division, as cons2prim calls this
!! for every solve)
pure subroutine unpack_metric(gcon, alpha, betaup, gammaup)
 real(dp), intent(in)  :: gcon(0:3,0:3)
 real(dp), intent(out) :: alpha, betaup(3), gammaup(3,3)
 real(dp) :: alpha2
 integer :: i, j
 alpha2 = -1._dp/gcon(0,0)
 alpha = sqrt(alpha2)
 betaup = alpha2*gcon(1:3,0)
 do j = 1, 3
    do i = 1, 3
       gammaup(i,j) = gcon(i,j) + betaup(i)*gcon(j,0)
    enddo
 enddo
end subroutine unpack_metric

!> alpha^2 = -1/g^00 and its gradient da2(i) = (d g^00/dx^i)/(g^00)^2 from g^{mu nu} and
!! dgcov(mu,nu,i) = d g_{mu nu}/dx^i, with d g^00 = -g^0mu g^0nu d g_{mu nu} (the derivative of
!! the inverse). g^00 < 0 is the caller's to ensure (outside a Boyer-Lindquist horizon). The
!! contraction over the ten independent components of the symmetric d g_{mu nu} (the force pass
!! takes this for every particle each call: a 4x4 product a direction was 2 % of a disruption).
pure subroutine lapse_squared_from(gcon, dgcov, a2, da2)
 real(dp), intent(in)  :: gcon(0:3,0:3), dgcov(0:3,0:3,3)
 real(dp), intent(out) :: a2, da2(3)
 real(dp) :: u(0:3), uu(10)
 integer :: i
 a2 = -1._dp/gcon(0,0)
 u = gcon(:,0)
 uu = [u(0)*u(0), 2._dp*u(0)*u(1), 2._dp*u(0)*u(2), 2._dp*u(0)*u(3), u(1)*u(1), 2._dp*u(1)*u(2), &
       2._dp*u(1)*u(3), u(2)*u(2), 2._dp*u(2)*u(3), u(3)*u(3)]
 do i = 1, 3
    da2(i) = -a2*a2*(uu(1)*dgcov(0,0,i) + uu(2)*dgcov(0,1,i) + uu(3)*dgcov(0,2,i) + uu(4)*dgcov(0,3,i) &
                     + uu(5)*dgcov(1,1,i) + uu(6)*dgcov(1,2,i) + uu(7)*dgcov(1,3,i) + uu(8)*dgcov(2,2,i) &
                     + uu(9)*dgcov(2,3,i) + uu(10)*dgcov(3,3,i))
 enddo
end subroutine lapse_squared_from

!> U^0 for coordinate velocity v^i; ierr_superluminal if v^mu is not timelike.
pure subroutine get_u0(gcov, v, u0, ierr)
 real(dp), intent(in)  :: gcov(0:3,0:3), v(3)
 real(dp), intent(out) :: u0
 integer,  intent(out) :: ierr
 real(dp) :: v4(0:3), vv
 v4 = [1._dp, v]
 vv = dot_product(v4, matmul(gcov, v4))
 if (vv < 0._dp) then
    u0 = 1._dp/sqrt(-vv)
    ierr = ierr_ok
 else
    u0 = 0._dp
    ierr = ierr_superluminal
 endif
end subroutine get_u0

end module metric_tools
