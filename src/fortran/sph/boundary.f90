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
 !! image of a separation c is nearest_image(c, pwrap(d), rwrap(d)) in every direction d
 real(dp), public, protected :: pwrap(3) = 0._dp, rwrap(3) = 0._dp
 public :: set_boundaries, min_image, wrap_position, nearest_image, image_shift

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
 dx = nearest_image(dx, pwrap, rwrap)
end subroutine min_image

!> The separation c at its nearest image in a direction of period p with rp = 1/p (p = rp = 0 in an
!! open direction: c unchanged): c - image_shift(c, p, rp).
elemental real(dp) function nearest_image(c, p, rp)
 real(dp), intent(in) :: c, p, rp
 nearest_image = c - image_shift(c, p, rp)
end function nearest_image

!> The multiple of the period p to subtract from c for its nearest image, p nint(c rp), with no
!! branch and no call, so that loops over particles vectorise: the nearest integer is formed by
!! adding and subtracting 1.5 2^52, which rounds in the FPU's round-to-nearest mode (valid for
!! |c rp| < 2^51; SSE2 has no vector floor or round).
elemental real(dp) function image_shift(c, p, rp)
 real(dp), intent(in) :: c, p, rp
 real(dp), parameter :: shift = 6755399441055744._dp
 image_shift = p*((c*rp + shift) - shift)
end function image_shift

!> Wrap a position into the box in the periodic directions.
pure subroutine wrap_position(x)
 real(dp), intent(inout) :: x(3)
 integer :: d
 do d = 1, 3
    if (periodic(d)) x(d) = xmin(d) + modulo(x(d) - xmin(d), boxsize(d))
 enddo
end subroutine wrap_position

end module boundary
