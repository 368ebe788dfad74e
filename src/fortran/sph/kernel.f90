!> SPH smoothing kernels W(r, h) = C_d f(q) / h^d, q = r/h, in d = 1, 2 or 3 dimensions,
!! chosen at run time (set_kernel). Support radius R = radkern (W = 0 for q >= R).
!!
!!   cubic M4 (R = 2, hfact 1.2):   f = 1 - 3/2 q^2 + 3/4 q^3 (q < 1),  (2 - q)^3/4 (q < 2)
!!   quintic M6 (R = 3, hfact 1.0): f = (3-q)^5 - 6 (2-q)^5 + 15 (1-q)^5, terms dropping out
!!                                  beyond q = 1 and q = 2 (Schoenberg 1946; Price 2012)
!!   Wendland C4 (R = 2, hfact 1.5): d = 2, 3: f = (1 - q/2)^6 (1 + 3q + 35 q^2/12),
!!                                   d = 1:    f = (1 - q/2)^5 (1 + 5q/2 + 2 q^2)
!!                                   (Wendland 1995; Dehnen & Aly 2012, Table 1)
!! Normalisations C_d (exact; checked by quadrature in tests/test_kernel.py):
!!   cubic 2/3, 10/(7 pi), 1/pi;  quintic 1/120, 7/(478 pi), 1/(120 pi);
!!   Wendland C4 3/4, 9/(4 pi), 495/(256 pi).
!! get_kernel returns f and df/dq; dW/dr = C_d f'(q)/h^(d+1) and
!! dW/dh = -C_d (d f + q f')/h^(d+1) (the grad-h term).
module kernel
 use grsph_kinds, only: dp
 use physcon,     only: pi
 use errors,      only: ierr_ok, ierr_bad_param
 implicit none
 private
 integer, parameter, public :: ikern_cubic = 1, ikern_quintic = 2, ikern_wendlandc4 = 3
 integer, parameter, public :: kernel_ids(3) = [ikern_cubic, ikern_quintic, ikern_wendlandc4]
 integer,  public, protected :: ikernel = ikern_cubic
 integer,  public, protected :: ndim = 3
 real(dp), public, protected :: radkern = 2._dp       !< support radius in units of h
 real(dp), public, protected :: radkern2 = 4._dp
 real(dp), public, protected :: cnormk = 1._dp/pi     !< C_d
 real(dp), public, protected :: hfact_default = 1.2_dp
 public :: set_kernel, get_kernel, kernel_properties

contains

!> Support radius (in units of h) and default hfact of kernel ikern; ierr_bad_param if unknown.
pure subroutine kernel_properties(ikern, radkern_out, hfact_out, ierr)
 integer,  intent(in)  :: ikern
 real(dp), intent(out) :: radkern_out, hfact_out
 integer,  intent(out) :: ierr
 ierr = ierr_ok
 select case(ikern)
 case(ikern_cubic)
    radkern_out = 2._dp
    hfact_out = 1.2_dp
 case(ikern_quintic)
    radkern_out = 3._dp
    hfact_out = 1.0_dp
 case(ikern_wendlandc4)
    radkern_out = 2._dp
    hfact_out = 1.5_dp
 case default
    radkern_out = 0._dp
    hfact_out = 0._dp
    ierr = ierr_bad_param
 end select
end subroutine kernel_properties

!> Choose the kernel (ikern_*) and the number of dimensions (1, 2, 3).
subroutine set_kernel(ikern, nd, ierr)
 integer, intent(in)  :: ikern, nd
 integer, intent(out) :: ierr
 real(dp) :: c(3), rk, hf
 call kernel_properties(ikern, rk, hf, ierr)
 if (ierr /= ierr_ok .or. nd < 1 .or. nd > 3) then
    ierr = ierr_bad_param
    return
 endif
 select case(ikern)
 case(ikern_quintic)
    c = [1._dp/120._dp, 7._dp/(478._dp*pi), 1._dp/(120._dp*pi)]
 case(ikern_wendlandc4)
    c = [0.75_dp, 9._dp/(4._dp*pi), 495._dp/(256._dp*pi)]
 case default
    c = [2._dp/3._dp, 10._dp/(7._dp*pi), 1._dp/pi]
 end select
 ikernel = ikern
 ndim = nd
 radkern = rk
 hfact_default = hf
 radkern2 = radkern*radkern
 cnormk = c(nd)
end subroutine set_kernel

!> Dimensionless kernel f(q) and its derivative df/dq (zero outside the support), written with
!! max(., 0) in place of branches on q: each piece of a spline kernel is a power of max(k - q, 0),
!! which vanishes beyond its own break point, so the sum is the kernel everywhere with no branch
!! a pair loop could mispredict (the same values; the cubic's inner piece, 1 - 3/2 q^2 + 3/4 q^3 =
!! (2 - q)^3/4 - (1 - q)^3, to round-off).
pure subroutine get_kernel(q, f, df)
 real(dp), intent(in)  :: q
 real(dp), intent(out) :: f, df
 real(dp) :: t, t1, t2, t3
 select case(ikernel)
 case(ikern_quintic)
    t3 = max(3._dp - q, 0._dp)
    t2 = max(2._dp - q, 0._dp)
    t1 = max(1._dp - q, 0._dp)
    f = t3**5 - 6._dp*t2**5 + 15._dp*t1**5
    df = -5._dp*t3**4 + 30._dp*t2**4 - 75._dp*t1**4
 case(ikern_wendlandc4)
    t = max(1._dp - 0.5_dp*q, 0._dp)
    if (ndim == 1) then
       f = t**5*(1._dp + 2.5_dp*q + 2._dp*q*q)
       df = -3.5_dp*q*(1._dp + 2._dp*q)*t**4
    else
       f = t**6*(1._dp + 3._dp*q + 35._dp/12._dp*q*q)
       df = -14._dp/3._dp*q*(1._dp + 2.5_dp*q)*t**5
    endif
 case default
    t2 = max(2._dp - q, 0._dp)
    t1 = max(1._dp - q, 0._dp)
    f = 0.25_dp*t2**3 - t1**3
    df = -0.75_dp*t2*t2 + 3._dp*t1*t1
 end select
end subroutine get_kernel

end module kernel
