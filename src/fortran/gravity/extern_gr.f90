!> The metric ("gravitational") source term of the momentum equation and its timestep.
!!
!! Force per unit rho* (Liptai & Price 2019, Sec. 2-3):
!!   f_i = (1/2) [ w U^0 v^mu v^nu + (P/rho) g^{mu nu} / U^0 ] d_i g_{mu nu},   v^0 = 1.
!! For a test particle (P = 0, w = 1) this is the geodesic equation dp_i/dt = (1/2) U^0 d_i g_{mu nu} v^mu v^nu,
!! i.e. dp_i/dt = -dH/dx^i for H = -p_0(x, p_i) (the Hamiltonian of coordinate-time geodesics).
!!
!! Timestep (PHANTOM's dt_ext; docs/theory.md): dt_ext = C_force * 2 pi r^(3/2) / (100 sqrt(M)), so that a
!! local Keplerian orbit takes at least 100/C_force steps (400 for the default C_force = 0.25).
module extern_gr
 use grsph_kinds, only: dp
 use physcon,     only: twopi
 implicit none
 private
 public :: get_grforce, dt_grforce

contains

!> f_i from the velocity v, U^0, enthalpy w and P/rho, with gcon and dgcov at the particle:
!! the ten independent terms of the symmetric contraction (off-diagonal ones twice).
pure subroutine get_grforce(gcon, dgcov, v, u0, w, pondens, fgr)
 real(dp), intent(in)  :: gcon(0:3,0:3), dgcov(0:3,0:3,3), v(3), u0, w, pondens
 real(dp), intent(out) :: fgr(3)
 real(dp) :: v4(0:3), tmunu(0:3,0:3), wu0, pu0
 integer  :: mu, nu, i
 v4 = [1._dp, v]
 wu0 = w*u0
 pu0 = pondens/u0
 do nu = 0, 3
    do mu = 0, nu
       tmunu(mu,nu) = wu0*v4(mu)*v4(nu) + pu0*gcon(mu,nu)
    enddo
 enddo
 do i = 1, 3
    fgr(i) = 0.5_dp*(tmunu(0,0)*dgcov(0,0,i) + tmunu(1,1)*dgcov(1,1,i) + tmunu(2,2)*dgcov(2,2,i) &
                     + tmunu(3,3)*dgcov(3,3,i)) &
             + tmunu(0,1)*dgcov(0,1,i) + tmunu(0,2)*dgcov(0,2,i) + tmunu(0,3)*dgcov(0,3,i) &
             + tmunu(1,2)*dgcov(1,2,i) + tmunu(1,3)*dgcov(1,3,i) + tmunu(2,3)*dgcov(2,3,i)
 enddo
end subroutine get_grforce

!> Orbital timestep limit at metric radius r for black-hole mass M.
pure real(dp) function dt_grforce(c_force, mass, r) result(dt)
 real(dp), intent(in) :: c_force, mass, r
 dt = c_force*twopi*r*sqrt(r/mass)/100._dp
end function dt_grforce

end module extern_gr
