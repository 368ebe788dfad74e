!> Named error codes returned through every `ierr` argument of the core.
!! Library code never prints and never stops (a Fortran `stop` would end the Python process
!! with exit code 0: docs/building.md); the Python layer (grsph.core) turns each code into
!! an exception that names the particle and its state. Keep this list in step with
!! grsph/core.py:ERROR_MESSAGES (checked by tests/test_build.py).
module errors
 implicit none
 private
 integer, parameter, public :: ierr_ok              = 0  !< success
 integer, parameter, public :: ierr_bad_metric      = 1  !< unknown metric selector
 integer, parameter, public :: ierr_bad_mass        = 2  !< black-hole mass <= 0
 integer, parameter, public :: ierr_bad_spin        = 3  !< |a| > M
 integer, parameter, public :: ierr_bad_param       = 4  !< an integrator parameter out of range
 integer, parameter, public :: ierr_superluminal    = 5  !< v^mu not timelike: U^0 undefined
 integer, parameter, public :: ierr_c2p_noconv      = 6  !< cons2prim did not converge
 integer, parameter, public :: ierr_implicit_noconv = 7  !< implicit leapfrog iteration did not converge
 integer, parameter, public :: ierr_nonfinite       = 8  !< NaN or Inf produced in the state
 integer, parameter, public :: ierr_metric_singular = 9  !< point where the metric is singular (horizon in BL, r=0)
 integer, parameter, public :: ierr_bad_size        = 10 !< inconsistent array sizes
 integer, parameter, public :: ierr_h_noconv        = 11 !< smoothing-length iteration did not converge
 integer, parameter, public :: ierr_interrupted     = 12 !< the caller asked the evolution to stop (interrupt flag)
 integer, parameter, public :: ierr_dt_too_small    = 13 !< a particle's step is below the finest timestep bin
 integer, parameter, public :: nerr = 13
 public :: first_error

contains

!> The first non-zero code in a per-particle error array and its (1-based) index; 0, 0 if none.
!! Used after OpenMP loops so that the reported particle does not depend on the thread count.
pure subroutine first_error(ierrs, ierr, ibad)
 integer, intent(in)  :: ierrs(:)
 integer, intent(out) :: ierr, ibad
 integer :: i
 ierr = 0
 ibad = 0
 do i = 1, size(ierrs)
    if (ierrs(i) /= 0) then
       ierr = ierrs(i)
       ibad = i
       return
    endif
 enddo
end subroutine first_error
end module errors
