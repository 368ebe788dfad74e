!> Gravity softened by the SPH kernel (Price & Monaghan 2007, MNRAS 374, 1347, Sec. 2): a
!! particle of mass m is the mass distribution m W(r, h) of its own kernel, so that gravity and
!! hydrodynamics see the same smoothed mass. In three dimensions, with q = r/h and the kernel's
!! enclosed-mass fraction M(q) = 4 pi C_3 int_0^q f(q') q'^2 dq' and I(q) = 4 pi C_3 int_q^R f(q') q' dq',
!!   potential      phi(r, h)  = -(G m / h) [M(q)/q + I(q)]        (-G m / r beyond the support R)
!!   acceleration   -dphi/dr   = -(G m / h^2) M(q)/q^2             (towards the particle)
!!   h-derivative   dphi/dh    =  (G m / h^2) I(q)                 (PM07's grad-h term)
!! These hold for any kernel, so they are built once per kernel from f(q) itself (build_softening):
!! M and I at nq + 1 points by 5-point Gauss-Legendre quadrature on each interval (exact: f is a
!! polynomial between the grid points, which include the kernel's break points q = 1, 2), and
!! between the points by cubic Hermite interpolation, with the exact derivatives, of M(q)/q^3
!! (smooth and finite at q = 0, so that the force M/q^2 = q (M/q^3) keeps its relative accuracy at
!! small q) and of I(q) (I' = -4 pi C_3 f q); tests/test_gravity.py checks the cubic kernel
!! against PM07's closed forms to 1e-12 and every kernel against adaptive quadrature.
module softening
 use grsph_kinds, only: dp
 use physcon,     only: pi
 use kernel,      only: get_kernel, radkern, cnormk, ikernel, ndim
 use errors,      only: ierr_ok, ierr_bad_param
 implicit none
 private
 integer, parameter :: nq = 3072           !< intervals on [0, R]: a multiple of 2 and 3
 integer  :: table_kernel = 0              !< the kernel the tables hold (0: none yet)
 real(dp) :: dq = 0._dp
 !> M/q^3, its derivative, I and its derivative at each grid point, side by side (tab(:,j)), so
 !! that an evaluation reads one or two cache lines, not eight scattered values
 real(dp) :: tab(4,0:nq)
 integer, parameter :: jm = 1, jdm = 2, ji = 3, jdi = 4
 public :: build_softening, softened, softened_many

contains

!> Build the tables for the current kernel (three dimensions only); a no-op if they hold it.
subroutine build_softening(ierr)
 integer, intent(out) :: ierr
 real(dp), parameter :: xg(5) = [-0.9061798459386640_dp, -0.5384693101056831_dp, 0._dp, &
                                 0.5384693101056831_dp, 0.9061798459386640_dp]
 real(dp), parameter :: wg(5) = [0.2369268850561891_dp, 0.4786286704993665_dp, 0.5688888888888889_dp, &
                                 0.4786286704993665_dp, 0.2369268850561891_dp]
 real(dp) :: c4, q, f, df, sm, si
 integer  :: j, k
 ierr = ierr_ok
 if (ndim /= 3) then
    ierr = ierr_bad_param
    return
 endif
 if (table_kernel == ikernel) return
 c4 = 4._dp*pi*cnormk
 dq = radkern/nq
 tab(jm,0) = 0._dp
 do j = 1, nq
    sm = 0._dp
    do k = 1, 5
       q = (j - 0.5_dp + 0.5_dp*xg(k))*dq
       call get_kernel(q, f, df)
       sm = sm + wg(k)*f*q*q
    enddo
    tab(jm,j) = tab(jm,j-1) + 0.5_dp*dq*c4*sm
 enddo
 tab(ji,nq) = 0._dp
 do j = nq - 1, 0, -1
    si = 0._dp
    do k = 1, 5
       q = (j + 0.5_dp + 0.5_dp*xg(k))*dq
       call get_kernel(q, f, df)
       si = si + wg(k)*f*q
    enddo
    tab(ji,j) = tab(ji,j+1) + 0.5_dp*dq*c4*si
 enddo
 call get_kernel(0._dp, f, df)
 tab(jm,0) = c4*f/3._dp        ! M/q^3 at q = 0; its slope is 0 there (f'(0) = 0 for every kernel)
 tab(jdm,0) = 0._dp
 tab(jdi,0) = 0._dp
 do j = 1, nq
    q = j*dq
    call get_kernel(q, f, df)
    tab(jdm,j) = (c4*f*q*q - 3._dp*tab(jm,j)/q)/q**3   ! d(M/q^3)/dq = (M' - 3M/q)/q^3
    tab(jm,j) = tab(jm,j)/q**3
    tab(jdi,j) = -c4*f*q
 enddo
 table_kernel = ikernel
end subroutine build_softening

!> At q = r/h: fsoft = M(q)/q^2 (acceleration G m fsoft/h^2 towards the source), psoft =
!! -[M(q)/q + I(q)] (potential G m psoft/h), dpdh = I(q) (dphi/dh = G m dpdh/h^2); module header.
pure subroutine softened(q, fsoft, psoft, dpdh)
 real(dp), intent(in)  :: q
 real(dp), intent(out) :: fsoft, psoft, dpdh
 real(dp) :: f(1), p(1), d(1)
 call softened_many(1, [q], f, p, d)
 fsoft = f(1)
 psoft = p(1)
 dpdh = d(1)
end subroutine softened

!> softened at m values of q at once, in one vectorised loop (q >= R by a weight, not a branch;
!! one division, 1/q beyond R).
pure subroutine softened_many(m, q, fsoft, psoft, dpdh)
 integer,  intent(in)  :: m
 real(dp), intent(in)  :: q(m)
 real(dp), intent(out) :: fsoft(m), psoft(m), dpdh(m)
 real(dp) :: s, t, h00, h10, h01, h11, mq3, di, qin, rdq, w, qinv
 integer  :: i, j
 rdq = 1._dp/dq
 !$omp simd private(s, t, h00, h10, h01, h11, mq3, di, qin, j, w, qinv)
 do i = 1, m
    qin = min(q(i), radkern)
    s = qin*rdq
    j = min(int(s), nq - 1)
    t = s - j
    h00 = (1._dp + 2._dp*t)*(1._dp - t)**2
    h10 = t*(1._dp - t)**2
    h01 = t*t*(3._dp - 2._dp*t)
    h11 = t*t*(t - 1._dp)
    mq3 = h00*tab(jm,j) + dq*h10*tab(jdm,j) + h01*tab(jm,j+1) + dq*h11*tab(jdm,j+1)
    di = h00*tab(ji,j) + dq*h10*tab(jdi,j) + h01*tab(ji,j+1) + dq*h11*tab(jdi,j+1)
    w = 0.5_dp + sign(0.5_dp, q(i) - radkern)       ! 1 beyond the kernel, else 0: no branch
    qinv = w/(q(i) + (1._dp - w))                    ! 1/q beyond it, else 0 (no 0/0 at q = 0)
    fsoft(i) = qinv*qinv + (1._dp - w)*mq3*q(i)
    psoft(i) = -qinv - (1._dp - w)*(mq3*q(i)*q(i) + di)
    dpdh(i) = (1._dp - w)*di
 enddo
end subroutine softened_many

end module softening
