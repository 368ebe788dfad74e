!> The computational box: which directions are periodic, and their extent. (The number of
!! dimensions is the kernel's, kernel:ndim.)
!! A periodic direction d wraps positions into [xmin(d), xmax(d)) and uses the minimum image
!! for separations; other directions are open (fixed boundary particles, when a scene wants a
!! wall, are ordinary particles that the integrator does not move).
module boundary
 use grsph_kinds, only: dp
 use errors,      only: ierr_ok, ierr_bad_param
 implicit none
 private
 logical,  public, protected :: periodic(3) = .false.
 real(dp), public, protected :: xmin(3) = 0._dp, xmax(3) = 1._dp, boxsize(3) = 1._dp
 !> the box size in the periodic directions and its inverse, 0 in the open ones: the nearest
 !! image of a separation c is c - pwrap floor(c rwrap + 1/2) in every direction, with no branch
 real(dp), public, protected :: pwrap(3) = 0._dp, rwrap(3) = 0._dp
 public :: set_boundaries, min_image, wrap_position

contains

!> Set the periodic directions (iperiodic(d) /= 0) and the box.
subroutine set_boundaries(iperiodic, xmin_in, xmax_in, ierr)
 integer,  intent(in)  :: iperiodic(3)
 real(dp), intent(in)  :: xmin_in(3), xmax_in(3)
 integer,  intent(out) :: ierr
 integer :: d
 ierr = ierr_ok
 do d = 1, 3
    if (iperiodic(d) /= 0 .and. .not.(xmax_in(d) > xmin_in(d))) ierr = ierr_bad_param
 enddo
 if (ierr /= ierr_ok) return
 periodic = (iperiodic /= 0)
 xmin = xmin_in
 xmax = xmax_in
 boxsize = xmax - xmin
 pwrap = merge(boxsize, 0._dp, periodic)
 rwrap = merge(1._dp/boxsize, 0._dp, periodic)
end subroutine set_boundaries

!> Minimum-image separation dx = x_a - x_b in the periodic directions (unchanged otherwise).
pure subroutine min_image(dx)
 real(dp), intent(inout) :: dx(3)
 integer :: d
 do d = 1, 3
    ! floor, not anint: it compiles inline, anint calls libm's round
    if (periodic(d)) dx(d) = dx(d) - boxsize(d)*floor(dx(d)/boxsize(d) + 0.5_dp)
 enddo
end subroutine min_image

!> Wrap a position into the box in the periodic directions.
pure subroutine wrap_position(x)
 real(dp), intent(inout) :: x(3)
 integer :: d
 do d = 1, 3
    if (periodic(d)) x(d) = xmin(d) + modulo(x(d) - xmin(d), boxsize(d))
 enddo
end subroutine wrap_position

end module boundary
