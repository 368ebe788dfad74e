!> Equations of state, chosen at run time (PHANTOM's ieos numbers where they exist).
!!
!!   ieos = 2  : adiabatic ideal gas, P = (gamma - 1) rho u, w = 1 + u + P/rho,
!!               relativistic sound speed c_s^2 = gamma P/(rho w)   (Anile 1989; LP19 Sec. 2)
!!   ieos = 11 : zero pressure (test particles, dust)
!! rho is the rest-mass density in the fluid frame, u the specific internal energy, w the
!! specific enthalpy (c = 1).
module eos
 use grsph_kinds, only: dp
 use errors,      only: ierr_ok, ierr_bad_param
 implicit none
 private
 integer, parameter, public :: ieos_adiabatic = 2, ieos_dust = 11
 integer, parameter, public :: eos_ids(2) = [ieos_adiabatic, ieos_dust]
 integer,  public, protected :: ieos = ieos_adiabatic
 real(dp), public, protected :: gamma = 5._dp/3._dp   !< adiabatic index
 real(dp), public, protected :: gfac = 2.5_dp          !< gamma/(gamma - 1), set with gamma
 !> power_near: the binomial coefficients C(gamma, k), k = 0..nbin, of (1 + d)^gamma (set with
 !! gamma by set_eos; zero until then, when power_near takes the pow), used for |d| <= dnear,
 !! where the first term left out, C(gamma, 9) d^9, is below 1e-18 relative for gamma <= 3
 integer,  parameter :: nbin = 8      ! (power_near's scheme is written out for this degree)
 real(dp), parameter :: dnear = 0.02_dp
 real(dp) :: binom(0:nbin) = 0._dp
 public :: set_eos, equation_of_state, sound_speed, enthalpy, pressure_from_entropy, entropy_from_pressure
 public :: entropy_factor, power_near

contains

!> Choose the equation of state; gamma must lie in (1, 3].
subroutine set_eos(ieos_in, gamma_in, ierr)
 integer,  intent(in)  :: ieos_in
 real(dp), intent(in)  :: gamma_in
 integer,  intent(out) :: ierr
 integer :: k
 ierr = ierr_ok
 if (.not. any(eos_ids == ieos_in) .or. .not.(gamma_in > 1._dp .and. gamma_in <= 3._dp)) then
    ierr = ierr_bad_param
    return
 endif
 ieos = ieos_in
 gamma = gamma_in
 gfac = gamma/(gamma - 1._dp)
 binom(0) = 1._dp
 do k = 1, nbin
    binom(k) = binom(k-1)*(gamma - (k - 1))/k
 enddo
end subroutine set_eos

!> Pressure, specific enthalpy and sound speed from rho and u.
pure subroutine equation_of_state(rho, u, pr, w, cs)
 real(dp), intent(in)  :: rho, u
 real(dp), intent(out) :: pr, w, cs
 select case(ieos)
 case(ieos_dust)
    pr = 0._dp
    w = 1._dp
    cs = 0._dp
 case default
    pr = (gamma - 1._dp)*rho*u
    w = 1._dp + u + pr/rho
    cs = sqrt(gamma*pr/(rho*w))
 end select
end subroutine equation_of_state

!> Relativistic sound speed c_s = sqrt(gamma P/(rho w)) from P, rho and w.
pure real(dp) function sound_speed(pr, rho, w)
 real(dp), intent(in) :: pr, rho, w
 sound_speed = sqrt(gamma*pr/(rho*w))
end function sound_speed

!> Specific enthalpy w = 1 + gamma/(gamma - 1) P/rho of the ideal gas, from ponrho = P/rho.
pure real(dp) function enthalpy(ponrho)
 real(dp), intent(in) :: ponrho
 enthalpy = 1._dp + gfac*ponrho
end function enthalpy

!> P = K rho^gamma: the pressure of entropy variable K at density rho.
pure real(dp) function pressure_from_entropy(k, rho)
 real(dp), intent(in) :: k, rho
 pressure_from_entropy = k*rho**gamma
end function pressure_from_entropy

!> rho^gamma from a nearby density rho0 whose power rho0g = rho0^gamma is known (and its
!! reciprocal rho0inv = 1/rho0): rho0g times the binomial series of (1 + d)^gamma,
!! d = rho/rho0 - 1, where |d| <= dnear (to a few units of rounding, as the pow itself), else the
!! pow. For the cons2prim solves of a particle's metric sub-steps, whose density stays within a
!! per cent of the step's first: a pow costs as much as the rest of such a solve.
pure real(dp) function power_near(rho, rho0inv, rho0g) result(pw)
 real(dp), intent(in) :: rho, rho0inv, rho0g
 real(dp) :: d, d2, d4
 d = rho*rho0inv - 1._dp
 if (abs(d) <= dnear .and. binom(0) > 0._dp) then
    ! the degree-8 series by Estrin's scheme: pairs, then pairs of pairs, so that the chain of
    ! dependent operations is four deep instead of Horner's eight (the solve waits on it)
    d2 = d*d
    d4 = d2*d2
    pw = rho0g*(((binom(0) + binom(1)*d) + d2*(binom(2) + binom(3)*d)) &
                + d4*((binom(4) + binom(5)*d) + d2*(binom(6) + binom(7)*d)) + d4*d4*binom(8))
 else
    pw = rho**gamma
 endif
end function power_near

!> K = P/rho^gamma: the entropy variable of pressure P at density rho.
pure real(dp) function entropy_from_pressure(pr, rho)
 real(dp), intent(in) :: pr, rho
 entropy_from_pressure = pr/rho**gamma
end function entropy_from_pressure

!> dK/du at fixed rho, (gamma - 1) rho^(1 - gamma): turns the heating rate du/dtau into dK/dtau;
!! = (gamma - 1) K rho/P for the pressure P = K rho^gamma > 0 of entropy variable K (the force
!! pass has both: no pow, which was 1 % of a disruption), else by the pow.
pure real(dp) function entropy_factor(rho, pr, k)
 real(dp), intent(in) :: rho, pr, k
 if (pr > 0._dp .and. k > 0._dp) then
    entropy_factor = (gamma - 1._dp)*k*rho/pr
 else
    entropy_factor = (gamma - 1._dp)*rho**(1._dp - gamma)
 endif
end function entropy_factor

end module eos
