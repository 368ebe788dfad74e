!> Pictures of SPH particles on a grid of square pixels (Price 2007, PASA 24, 159, Sec. 3):
!!
!!   column:  I(x,y)  = sum_b w_b A_b  C_3 F(q_b)/h_b^2,  F(q) = int f(sqrt(q^2 + s^2)) ds,
!!   section: I(x,y)  = sum_b w_b A_b  C_3 f(q_b)/h_b^3  on the plane z = zslice,
!!
!! with q_b = |x - x_b|/h_b (in the plane for the column, in 3D for the section), w_b the particle's
!! volume (m/rho*) and A_b the field. F is the 3D kernel integrated exactly along the line of sight,
!! tabulated in q^2 (the integral by Simpson's rule in s, its error far below the table's).
!! The same sums with A_b = 1 give the images used to normalise (Shepard) interpolations.
!! Column sums conserve the integral exactly: a particle whose support spans at most nsmall pixels
!! is spread with weights F(q) at its pixel centres divided by their sum (over the whole support,
!! also outside the picture), so that its pixels receive exactly w_b A_b; one that covers no pixel
!! centre goes into the pixel it lies in. Larger particles use C_3/h^2 (the sum of their F differs
!! from 1 by far less than the table error). The kernel is the one set in 3D (kernel.f90).
module render
 use grsph_kinds, only: dp
 use errors,      only: ierr_ok, ierr_bad_param
 use kernel,      only: get_kernel, radkern, radkern2, cnormk
 implicit none
 private
 integer, parameter :: ntab = 4096     !< table points in q^2 on [0, radkern^2]
 integer, parameter :: nsimpson = 600  !< Simpson intervals per piece of the line-of-sight integral
 integer, parameter :: nsmall = 64     !< widest footprint (pixels) spread exactly
 public :: column_kernel, render_particles

contains

!> The line-of-sight integral F(q) = 2 int_0^sqrt(R^2-q^2) f(sqrt(q^2 + s^2)) ds of the kernel
!! f (dimensionless; C_3 F(q)/h^2 is the column of W), at q^2 = q2(k). Simpson's rule on each
!! piece between the kernel's break points (r = 1, 2, 3), where f is a polynomial in r.
pure subroutine column_kernel(n, q2, fcol)
 integer,  intent(in)  :: n
 real(dp), intent(in)  :: q2(n)
 real(dp), intent(out) :: fcol(n)
 real(dp) :: sa, sb, ds, total, f, df
 integer :: k, j, ib
 do k = 1, n
    fcol(k) = 0._dp
    if (q2(k) >= radkern2) cycle
    total = 0._dp
    sa = 0._dp
    do ib = 1, ceiling(radkern)
       if (real(ib, dp)**2 <= q2(k)) cycle
       sb = sqrt(min(real(ib, dp)**2, radkern2) - q2(k))
       ds = (sb - sa)/nsimpson
       call get_kernel(sqrt(q2(k) + sa*sa), f, df)
       total = total + f
       call get_kernel(sqrt(q2(k) + sb*sb), f, df)
       total = total + f
       do j = 1, nsimpson - 1
          call get_kernel(sqrt(q2(k) + (sa + j*ds)**2), f, df)
          total = total + merge(4._dp, 2._dp, mod(j, 2) == 1)*f
       enddo
       fcol(k) = fcol(k) + total*ds/3._dp
       total = 0._dp
       sa = sb
    enddo
    fcol(k) = 2._dp*fcol(k)
 enddo
end subroutine column_kernel

!> Pictures of n particles with smoothing lengths h (dead ones, h <= 0, skipped) on npx x npy
!! pixels of width dpix whose lower-left corner is (xmin, ymin): img += sum of wa = w A, wimg +=
!! sum of w; isection = 0 the column at picture coordinates (x, y) (z unused), otherwise the
!! section through z = zslice. OpenMP over particles, each thread summing into its own picture.
subroutine render_particles(isection, n, x, y, z, h, wa, w, zslice, xmin, ymin, dpix, npx, npy, img, wimg, ierr)
 integer,  intent(in)    :: isection, n, npx, npy
 real(dp), intent(in)    :: x(n), y(n), z(n), h(n), wa(n), w(n), zslice, xmin, ymin, dpix
 real(dp), intent(inout) :: img(npx, npy), wimg(npx, npy)
 integer,  intent(out)   :: ierr
 real(dp) :: tab(0:ntab), q2tab(0:ntab)
 real(dp), allocatable :: mine(:,:), minew(:,:)
 integer :: i, k

 ierr = ierr_ok
 if (npx < 1 .or. npy < 1 .or. .not.(dpix > 0._dp)) then
    ierr = ierr_bad_param
    return
 endif
 tab = 0._dp
 if (isection == 0) then
    do k = 0, ntab
       q2tab(k) = radkern2*k/ntab
    enddo
    call column_kernel(ntab + 1, q2tab, tab)
 endif
 !$omp parallel default(none) shared(isection, n, x, y, z, h, wa, w, zslice, xmin, ymin, dpix, npx, npy) &
 !$omp shared(img, wimg, tab) private(mine, minew, i)
 allocate(mine(npx, npy), minew(npx, npy))
 mine = 0._dp
 minew = 0._dp
 !$omp do schedule(dynamic, 1024)
 do i = 1, n
    if (.not.(h(i) > 0._dp)) cycle
    if (isection == 0) then
       call spread_column(x(i), y(i), h(i), wa(i), w(i), tab, xmin, ymin, dpix, npx, npy, mine, minew)
    else
       call spread_section(x(i), y(i), z(i) - zslice, h(i), wa(i), w(i), xmin, ymin, dpix, npx, npy, mine, minew)
    endif
 enddo
 !$omp end do
 !$omp critical (render_sum)
 img = img + mine
 wimg = wimg + minew
 !$omp end critical (render_sum)
 deallocate(mine, minew)
 !$omp end parallel
end subroutine render_particles

!> One particle's column: wa C_3 F(q)/h^2 into mine (w into minew) at the pixel centres within
!! its support; a footprint of at most nsmall pixels across is normalised over all its pixel
!! centres (also those outside the picture), so that the picture gets exactly its share of wa.
pure subroutine spread_column(xi, yi, hi, wai, wi, tab, xmin, ymin, dpix, npx, npy, mine, minew)
 real(dp), intent(in)    :: xi, yi, hi, wai, wi, tab(0:ntab), xmin, ymin, dpix
 integer,  intent(in)    :: npx, npy
 real(dp), intent(inout) :: mine(npx, npy), minew(npx, npy)
 real(dp) :: foot(nsmall, nsmall), rs, rs2, hinv2, dy2, dx, fsum, scale, fk, dq2inv
 integer :: ip, jp, ip1, ip2, jp1, jp2, nfx, nfy
 logical :: exact

 dq2inv = ntab/radkern2
 rs = radkern*hi
 rs2 = rs*rs
 hinv2 = 1._dp/(hi*hi)
 ! pixel centres (xmin + (ip - 1/2) dpix) within the support, unclipped
 ip1 = ceiling((xi - rs - xmin)/dpix + 0.5_dp)
 ip2 = floor((xi + rs - xmin)/dpix + 0.5_dp)
 jp1 = ceiling((yi - rs - ymin)/dpix + 0.5_dp)
 jp2 = floor((yi + rs - ymin)/dpix + 0.5_dp)
 nfx = ip2 - ip1 + 1
 nfy = jp2 - jp1 + 1
 if (nfx >= 1 .and. nfy >= 1 .and. (ip2 < 1 .or. jp2 < 1 .or. ip1 > npx .or. jp1 > npy)) return
 exact = nfx <= nsmall .and. nfy <= nsmall
 fsum = 0._dp
 if (exact) then
    do jp = jp1, jp2
       dy2 = (ymin + (jp - 0.5_dp)*dpix - yi)**2
       do ip = ip1, ip2
          dx = xmin + (ip - 0.5_dp)*dpix - xi
          fk = column_lookup((dx*dx + dy2)*hinv2)
          foot(ip - ip1 + 1, jp - jp1 + 1) = fk
          fsum = fsum + fk
       enddo
    enddo
 endif
 if (exact .and. .not.(fsum > 0._dp)) then
    ! no pixel centre within the support: all of it into the pixel the particle is in
    ip = floor((xi - xmin)/dpix) + 1
    jp = floor((yi - ymin)/dpix) + 1
    if (ip >= 1 .and. ip <= npx .and. jp >= 1 .and. jp <= npy) then
       mine(ip, jp) = mine(ip, jp) + wai/dpix**2
       minew(ip, jp) = minew(ip, jp) + wi/dpix**2
    endif
 elseif (exact) then
    scale = 1._dp/(fsum*dpix**2)
    do jp = max(jp1, 1), min(jp2, npy)
       do ip = max(ip1, 1), min(ip2, npx)
          fk = foot(ip - ip1 + 1, jp - jp1 + 1)*scale
          mine(ip, jp) = mine(ip, jp) + wai*fk
          minew(ip, jp) = minew(ip, jp) + wi*fk
       enddo
    enddo
 else
    scale = cnormk*hinv2
    do jp = max(jp1, 1), min(jp2, npy)
       dy2 = (ymin + (jp - 0.5_dp)*dpix - yi)**2
       if (dy2 >= rs2) cycle
       do ip = max(ip1, 1), min(ip2, npx)
          dx = xmin + (ip - 0.5_dp)*dpix - xi
          fk = column_lookup((dx*dx + dy2)*hinv2)*scale
          mine(ip, jp) = mine(ip, jp) + wai*fk
          minew(ip, jp) = minew(ip, jp) + wi*fk
       enddo
    enddo
 endif

contains
 !> F at q^2 by linear interpolation in the table (0 outside the support)
pure real(dp) function column_lookup(qq)
 real(dp), intent(in) :: qq
 real(dp) :: t
 integer :: kk
 column_lookup = 0._dp
 t = qq*dq2inv
 if (t >= ntab) return
 kk = int(t)
 column_lookup = tab(kk) + (t - kk)*(tab(kk + 1) - tab(kk))
end function column_lookup
end subroutine spread_column

!> One particle's section: wa C_3 f(q)/h^3 into mine (w into minew) at the pixel centres, q the
!! 3D distance over h to the plane's point, dz the particle's distance from the plane.
pure subroutine spread_section(xi, yi, dz, hi, wai, wi, xmin, ymin, dpix, npx, npy, mine, minew)
 real(dp), intent(in)    :: xi, yi, dz, hi, wai, wi, xmin, ymin, dpix
 integer,  intent(in)    :: npx, npy
 real(dp), intent(inout) :: mine(npx, npy), minew(npx, npy)
 real(dp) :: rs2, reach, hinv2, dz2, dy2, dx, q2, f, df, scale
 integer :: ip, jp

 rs2 = radkern2*hi*hi
 dz2 = dz*dz
 if (dz2 >= rs2) return
 hinv2 = 1._dp/(hi*hi)
 scale = cnormk*hinv2/hi
 reach = sqrt(rs2 - dz2)
 do jp = max(1, ceiling((yi - reach - ymin)/dpix + 0.5_dp)), min(npy, floor((yi + reach - ymin)/dpix + 0.5_dp))
    dy2 = (ymin + (jp - 0.5_dp)*dpix - yi)**2
    do ip = max(1, ceiling((xi - reach - xmin)/dpix + 0.5_dp)), min(npx, floor((xi + reach - xmin)/dpix + 0.5_dp))
       dx = xmin + (ip - 0.5_dp)*dpix - xi
       q2 = (dx*dx + dy2 + dz2)*hinv2
       if (q2 >= radkern2) cycle
       call get_kernel(sqrt(q2), f, df)
       mine(ip, jp) = mine(ip, jp) + wai*f*scale
       minew(ip, jp) = minew(ip, jp) + wi*f*scale
    enddo
 enddo
end subroutine spread_section

end module render
