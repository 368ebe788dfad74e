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
 public :: set_eos, equation_of_state

contains

!> Choose the equation of state; gamma must lie in (1, 3].
subroutine set_eos(ieos_in, gamma_in, ierr)
 integer,  intent(in)  :: ieos_in
 real(dp), intent(in)  :: gamma_in
 integer,  intent(out) :: ierr
 ierr = ierr_ok
 if (.not. any(eos_ids == ieos_in) .or. .not.(gamma_in > 1._dp .and. gamma_in <= 3._dp)) then
    ierr = ierr_bad_param
    return
 endif
 ieos = ieos_in
 gamma = gamma_in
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

end module eos
