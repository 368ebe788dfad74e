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
!! get_kernel (kernel_many for many q at once) returns f and df/dq; dW/dr = C_d f'(q)/h^(d+1) and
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
 public :: set_kernel, get_kernel, kernel_many, kernel_properties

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

!> Dimensionless kernel f(q) and its derivative df/dq (zero outside the support) at one q:
!! kernel_many for a single value.
pure subroutine get_kernel(q, f, df)
 real(dp), intent(in)  :: q
 real(dp), intent(out) :: f, df
 real(dp) :: fv(1), dfv(1)
 call kernel_many(1, [q], fv, dfv)
 f = fv(1)
 df = dfv(1)
end subroutine get_kernel

!> f(q) and df/dq at m values of q, one vectorised loop per kernel, written with max(., 0) in
!! place of branches on q: each piece of a spline kernel is a power of max(k - q, 0), which
!! vanishes beyond its own break point, so the sum is the kernel everywhere (the same values; the
!! cubic's inner piece, 1 - 3/2 q^2 + 3/4 q^3 = (2 - q)^3/4 - (1 - q)^3, to round-off).
pure subroutine kernel_many(m, q, f, df)
 integer,  intent(in)  :: m
 real(dp), intent(in)  :: q(m)
 real(dp), intent(out) :: f(m), df(m)
 real(dp) :: t, t1, t2, t3
 integer  :: k
 select case(ikernel)
 case(ikern_quintic)
    !$omp simd private(t1, t2, t3)
    do k = 1, m
       t3 = max(3._dp - q(k), 0._dp)
       t2 = max(2._dp - q(k), 0._dp)
       t1 = max(1._dp - q(k), 0._dp)
       f(k) = t3**5 - 6._dp*t2**5 + 15._dp*t1**5
       df(k) = -5._dp*t3**4 + 30._dp*t2**4 - 75._dp*t1**4
    enddo
 case(ikern_wendlandc4)
    if (ndim == 1) then
       !$omp simd private(t)
       do k = 1, m
          t = max(1._dp - 0.5_dp*q(k), 0._dp)
          f(k) = t**5*(1._dp + 2.5_dp*q(k) + 2._dp*q(k)*q(k))
          df(k) = -3.5_dp*q(k)*(1._dp + 2._dp*q(k))*t**4
       enddo
    else
       !$omp simd private(t)
       do k = 1, m
          t = max(1._dp - 0.5_dp*q(k), 0._dp)
          f(k) = t**6*(1._dp + 3._dp*q(k) + 35._dp/12._dp*q(k)*q(k))
          df(k) = -14._dp/3._dp*q(k)*(1._dp + 2.5_dp*q(k))*t**5
       enddo
    endif
 case default
    !$omp simd private(t1, t2)
    do k = 1, m
       t2 = max(2._dp - q(k), 0._dp)
       t1 = max(1._dp - q(k), 0._dp)
       f(k) = 0.25_dp*t2**3 - t1**3
       df(k) = -0.75_dp*t2*t2 + 3._dp*t1*t1
    enddo
 end select
end subroutine kernel_many

end module kernel
