!> The metric at each particle, evaluated once per position and read by everything that needs it
!! at that position: cons2prim (every corrector pass), the force's per-particle quantities and the
!! start of the metric sub-steps (as PHANTOM's `metrics` and `metricderivs` arrays). The SPH step
!! refills it after the drift: from the sub-steps' own last evaluation in a curved metric (no new
!! evaluation at all); in flat spacetime it never changes. 80 numbers per particle in a curved
!! metric (g, g^-1, d g: PHANTOM's size); in Minkowski one entry serves every particle (slot).
module metric_cache
 use grsph_kinds, only: dp
 use errors,      only: ierr_ok
 use metric,      only: get_metric, get_metric_derivs, has_gravity
 implicit none
 private

 !> gcov(:,:,k), gcon(:,:,k), sqrtg(k) and (curved metrics) dgcov(:,:,:,k) of particle i at
 !! k = slot(mc, i): k = i in a curved metric, 1 for every particle in flat spacetime (flat)
 type, public :: metric_cache_t
    real(dp), allocatable :: gcov(:,:,:), gcon(:,:,:), sqrtg(:), dgcov(:,:,:,:)
    logical :: flat = .false.
 end type metric_cache_t

 public :: allocate_metric_cache, fill_metric_cache, slot

contains

!> Space for n particles in a curved metric; one entry, and no derivatives, in flat spacetime.
subroutine allocate_metric_cache(mc, n)
 type(metric_cache_t), intent(out) :: mc
 integer, intent(in) :: n
 mc%flat = .not. has_gravity()
 if (mc%flat) then
    allocate(mc%gcov(0:3,0:3,1), mc%gcon(0:3,0:3,1), mc%sqrtg(1), mc%dgcov(0:3,0:3,3,0))
 else
    allocate(mc%gcov(0:3,0:3,n), mc%gcon(0:3,0:3,n), mc%sqrtg(n), mc%dgcov(0:3,0:3,3,n))
 endif
end subroutine allocate_metric_cache

!> Where particle i's metric is held: i, or 1 in flat spacetime.
pure integer function slot(mc, i)
 type(metric_cache_t), intent(in) :: mc
 integer, intent(in) :: i
 slot = merge(1, i, mc%flat)
end function slot

!> Evaluate the metric (and its derivatives in a curved metric) at the particles with h > 0;
!! ierrs(i) /= 0 where it is singular. Entries of the others are left as they were. In flat
!! spacetime the one entry is eta.
subroutine fill_metric_cache(mc, n, xyz, h, ierrs)
 type(metric_cache_t), intent(inout) :: mc
 integer,  intent(in)  :: n
 real(dp), intent(in)  :: xyz(3,n), h(n)
 integer,  intent(out) :: ierrs(n)
 integer :: i
 logical :: curved
 curved = has_gravity()
 ierrs = ierr_ok
 if (mc%flat) then
    call get_metric([0._dp, 0._dp, 0._dp], mc%gcov(:,:,1), mc%gcon(:,:,1), mc%sqrtg(1), ierrs(1))
    return
 endif
 !$omp parallel do default(none) shared(mc, n, xyz, h, ierrs, curved) private(i)
 do i = 1, n
    if (h(i) <= 0._dp) cycle
    call get_metric(xyz(:,i), mc%gcov(:,:,i), mc%gcon(:,:,i), mc%sqrtg(i), ierrs(i))
    if (curved .and. ierrs(i) == ierr_ok) call get_metric_derivs(xyz(:,i), mc%dgcov(:,:,:,i), ierrs(i))
 enddo
 !$omp end parallel do
end subroutine fill_metric_cache

end module metric_cache
