!> Floating-point traps for the debug build (docs/building.md, debug build).
!! -ffpe-trap does nothing in a shared library loaded by Python, and traps are per thread, so
!! glibc's feenableexcept is called inside an OpenMP parallel region (every thread of the pool).
!! Python switches the traps on around each core call and off before numpy runs again
!! (grsph.core.fortran_call), because numpy relies on quiet FP flags.
module fpe_traps
 use, intrinsic :: iso_c_binding, only: c_int
 implicit none
 private
 integer(c_int), parameter :: fe_invalid_divbyzero_overflow = 1 + 4 + 8  !< x86-64 glibc values
 integer(c_int), parameter :: fe_all_except = 61
 interface
  integer(c_int) function feenableexcept(excepts) bind(C, name='feenableexcept')
   import :: c_int
   implicit none
   integer(c_int), value :: excepts
  end function feenableexcept
  integer(c_int) function fedisableexcept(excepts) bind(C, name='fedisableexcept')
   import :: c_int
   implicit none
   integer(c_int), value :: excepts
  end function fedisableexcept
  integer(c_int) function feclearexcept(excepts) bind(C, name='feclearexcept')
   import :: c_int
   implicit none
   integer(c_int), value :: excepts
  end function feclearexcept
 end interface
 public :: set_fpe_traps

contains

!> Enable (on = .true.) or disable the invalid/zero/overflow traps on every OpenMP thread.
subroutine set_fpe_traps(on)
 logical, intent(in) :: on
 integer(c_int) :: old
 !$omp parallel default(none) shared(on) private(old)
 old = feclearexcept(fe_all_except)   ! a pending flag would trap at the next FP instruction
 if (on) then
    old = feenableexcept(fe_invalid_divbyzero_overflow)
 else
    old = fedisableexcept(fe_invalid_divbyzero_overflow)
 endif
 !$omp end parallel
end subroutine set_fpe_traps

end module fpe_traps
