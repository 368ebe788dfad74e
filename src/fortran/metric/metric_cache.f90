!> The metric at each particle, evaluated once per position and read by everything that needs it
!! at that position: cons2prim (every corrector pass), the force's per-particle quantities and the
!! start of the metric sub-steps (as PHANTOM's `metrics` and `metricderivs` arrays). The SPH step
!! refills it after the drift: from the sub-steps' own last evaluation in a curved metric (no new
!! evaluation at all), by evaluating it in flat spacetime. 80 numbers per particle in a curved
!! metric (g, g^-1, d g: PHANTOM's size), 33 in Minkowski (no derivatives).
module metric_cache
 use grsph_kinds, only: dp
 use errors,      only: ierr_ok
 use metric,      only: get_metric, get_metric_derivs, has_gravity
 implicit none
 private

 !> gcov(:,:,i), gcon(:,:,i), sqrtg(i) and (curved metrics) dgcov(:,:,:,i) at particle i
 type, public :: metric_cache_t
    real(dp), allocatable :: gcov(:,:,:), gcon(:,:,:), sqrtg(:), dgcov(:,:,:,:)
 end type metric_cache_t

 public :: allocate_metric_cache, fill_metric_cache

contains

!> Space for n particles (derivatives only in a curved metric).
subroutine allocate_metric_cache(mc, n)
 type(metric_cache_t), intent(out) :: mc
 integer, intent(in) :: n
 allocate(mc%gcov(0:3,0:3,n), mc%gcon(0:3,0:3,n), mc%sqrtg(n))
 if (has_gravity()) then
    allocate(mc%dgcov(0:3,0:3,3,n))
 else
    allocate(mc%dgcov(0:3,0:3,3,0))
 endif
end subroutine allocate_metric_cache

!> Evaluate the metric (and its derivatives in a curved metric) at the particles with h > 0;
!! ierrs(i) /= 0 where it is singular. Entries of the others are left as they were.
subroutine fill_metric_cache(mc, n, xyz, h, ierrs)
 type(metric_cache_t), intent(inout) :: mc
 integer,  intent(in)  :: n
 real(dp), intent(in)  :: xyz(3,n), h(n)
 integer,  intent(out) :: ierrs(n)
 integer :: i
 logical :: curved
 curved = has_gravity()
 !$omp parallel do default(none) shared(mc, n, xyz, h, ierrs, curved) private(i)
 do i = 1, n
    ierrs(i) = ierr_ok
    if (h(i) <= 0._dp) cycle
    call get_metric(xyz(:,i), mc%gcov(:,:,i), mc%gcon(:,:,i), mc%sqrtg(i), ierrs(i))
    if (curved .and. ierrs(i) == ierr_ok) call get_metric_derivs(xyz(:,i), mc%dgcov(:,:,:,i), ierrs(i))
 enddo
 !$omp end parallel do
end subroutine fill_metric_cache

end module metric_cache
