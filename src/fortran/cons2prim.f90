!> Conversions between primitive and conserved (canonical) variables on a fixed metric.
!!
!! Canonical specific momentum (Liptai & Price 2019; REFERENCES.md Sec. 1.1):
!!   p_i = w U^0 (g_{i0} + g_{ij} v^j),
!! and its inverse for a known specific enthalpy w, via the 3+1 split (REFERENCES.md Sec. 1.5,
!! step 7):  Gamma = sqrt(1 + gamma^{ij} p_i p_j / w^2),  v^i = alpha gamma^{ij} p_j/(w Gamma) - beta^i.
!! For test particles (pressureless dust) w = 1 and the inversion is exact and explicit; the
!! hydro recovers w first by Newton-Raphson and then calls the same velocity_from_momentum.
module cons2prim
 use grsph_kinds,  only: dp
 use errors,       only: ierr_ok
 use metric,       only: get_metric
 use metric_tools, only: unpack_metric, get_u0
 implicit none
 private
 public :: velocity_from_momentum, momentum_from_velocity
 public :: prim2cons_dust, cons2prim_dust

contains

!> Coordinate velocity v^i, normal-frame Lorentz factor Gamma and U^0 = Gamma/alpha from p_i
!! and w at a point with inverse metric gcon.
pure subroutine velocity_from_momentum(gcon, w, pmom, v, lorentz, u0)
 real(dp), intent(in)  :: gcon(0:3,0:3), w, pmom(3)
 real(dp), intent(out) :: v(3), lorentz, u0
 real(dp) :: alpha, betaup(3), gammaup(3,3), pup(3)
 call unpack_metric(gcon, alpha, betaup, gammaup)
 pup = matmul(gammaup, pmom)
 lorentz = sqrt(1._dp + dot_product(pmom, pup)/(w*w))
 v = alpha*pup/(w*lorentz) - betaup
 u0 = lorentz/alpha
end subroutine velocity_from_momentum

!> p_i = w U^0 g_{i mu} v^mu from the coordinate velocity; ierr_superluminal if v is not timelike.
pure subroutine momentum_from_velocity(gcov, w, v, pmom, u0, ierr)
 real(dp), intent(in)  :: gcov(0:3,0:3), w, v(3)
 real(dp), intent(out) :: pmom(3), u0
 integer,  intent(out) :: ierr
 call get_u0(gcov, v, u0, ierr)
 if (ierr /= ierr_ok) then
    pmom = 0._dp
    return
 endif
 pmom = w*u0*(gcov(1:3,0) + matmul(gcov(1:3,1:3), v))
end subroutine momentum_from_velocity

!> Array driver, pressureless particles (w = 1): p_i from v^i at every particle.
!! ierrs(i) /= 0 marks a failure at particle i (singular metric or superluminal v).
subroutine prim2cons_dust(n, xyz, vxyz, pxyz, ierrs)
 integer,  intent(in)  :: n
 real(dp), intent(in)  :: xyz(3,n), vxyz(3,n)
 real(dp), intent(out) :: pxyz(3,n)
 integer,  intent(out) :: ierrs(n)
 real(dp) :: gcov(0:3,0:3), gcon(0:3,0:3), sqrtg, u0
 integer  :: i
 !$omp parallel do default(none) shared(n, xyz, vxyz, pxyz, ierrs) private(i, gcov, gcon, sqrtg, u0)
 do i = 1, n
    call get_metric(xyz(:,i), gcov, gcon, sqrtg, ierrs(i))
    if (ierrs(i) == ierr_ok) call momentum_from_velocity(gcov, 1._dp, vxyz(:,i), pxyz(:,i), u0, ierrs(i))
 enddo
 !$omp end parallel do
end subroutine prim2cons_dust

!> Array driver, pressureless particles (w = 1): v^i, the canonical energy
!! e = p_i v^i + 1/U^0 (= -p_0, conserved on geodesics of a stationary metric) and the
!! normal-frame Lorentz factor Gamma = alpha U^0 at every particle.
subroutine cons2prim_dust(n, xyz, pxyz, vxyz, energy, lorentz, ierrs)
 integer,  intent(in)  :: n
 real(dp), intent(in)  :: xyz(3,n), pxyz(3,n)
 real(dp), intent(out) :: vxyz(3,n), energy(n), lorentz(n)
 integer,  intent(out) :: ierrs(n)
 real(dp) :: gcov(0:3,0:3), gcon(0:3,0:3), sqrtg, u0
 integer  :: i
 !$omp parallel do default(none) shared(n, xyz, pxyz, vxyz, energy, lorentz, ierrs) &
 !$omp private(i, gcov, gcon, sqrtg, u0)
 do i = 1, n
    call get_metric(xyz(:,i), gcov, gcon, sqrtg, ierrs(i))
    if (ierrs(i) /= ierr_ok) then
       vxyz(:,i) = 0._dp
       energy(i) = 0._dp
       lorentz(i) = 0._dp
       cycle
    endif
    call velocity_from_momentum(gcon, 1._dp, pxyz(:,i), vxyz(:,i), lorentz(i), u0)
    energy(i) = dot_product(pxyz(:,i), vxyz(:,i)) + 1._dp/u0
 enddo
 !$omp end parallel do
end subroutine cons2prim_dust

end module cons2prim
