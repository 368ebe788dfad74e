!> What the OpenMP runtime provides (kept out of api.f90: f2py must not see `!$` sentinels).
module omp_info
!$ use omp_lib, only: omp_get_max_threads, omp_set_num_threads
 implicit none
 private
 public :: max_threads, set_threads

contains

!> Threads a parallel region will use (1 in a build without OpenMP).
integer function max_threads()
 max_threads = 1
!$ max_threads = omp_get_max_threads()
end function max_threads

!> Use n threads in later parallel regions (benchmarks of the OpenMP speed-up).
subroutine set_threads(n)
 integer, intent(in) :: n
!$ call omp_set_num_threads(max(n, 1))
end subroutine set_threads

end module omp_info
