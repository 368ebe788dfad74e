!> The building blocks of every neighbour loop (density, force, neighbour counts), on top of the
!! k-d tree of linklist, so that no loop reads the tree's internals.
!!
!! A loop works leaf by leaf, as PHANTOM's do: fetch_candidates returns the particles that can lie
!! within reach of any particle of the leaf (tree positions, with their positions already at the
!! periodic image nearest the leaf), and select_neighbours (or neighbour_distances, for the density's
!! h iteration) then keeps, for one particle, the candidates actually within reach, with their
!! separations, in one cheap pass, so that the pair
!! sums see real neighbours only. Buffers grow as needed (allocatable arguments, one set per
!! thread).
module neighbours
 use grsph_kinds, only: dp
 use kernel,      only: ndim, radkern
 use boundary,    only: min_image, periodic
 use linklist,    only: build_tree, update_hmax, leaf_candidates, leaf_hmax, leaf_count, leaf_range, &
                        tree_particle, tree_size, tree_position, any_in_range
 implicit none
 private
 public :: build_tree, update_hmax, leaf_hmax, leaf_count, leaf_range, tree_particle, tree_size, any_in_range
 public :: fetch_candidates, select_neighbours, listed_separations, neighbour_distances, count_neighbours

 !> Neighbour lists (tree positions) of the particles of one leaf, kept from one loop for others
 !! over the same tree and h: the leaf's k-th particle's are nbr(first(k):first(k+1)-1); a leaf
 !! with no particle listed has first unallocated (force.f90, selfgravity.f90)
 type, public :: leaf_neighbours_t
    integer, allocatable :: first(:), nbr(:)
 end type leaf_neighbours_t

contains

!> The candidates of leaf ileaf within rsearch of its box (symmetric: also those whose own kernel
!! reaches it), as in linklist:leaf_candidates; the per-neighbour buffers nbr, dxnb, r2nb and
!! rad2cand are grown to the candidate buffer's size.
subroutine fetch_candidates(ileaf, rsearch, symmetric, cand, xcand, ncand, exact, nbr, dxnb, r2nb, rad2cand)
 integer,  intent(in)                 :: ileaf
 real(dp), intent(in)                 :: rsearch
 logical,  intent(in)                 :: symmetric
 integer,  allocatable, intent(inout) :: cand(:), nbr(:)
 real(dp), allocatable, intent(inout) :: xcand(:,:), dxnb(:,:), r2nb(:), rad2cand(:)
 integer,  intent(out)                :: ncand
 logical,  intent(out)                :: exact
 call leaf_candidates(ileaf, rsearch, symmetric, cand, xcand, ncand, exact)
 if (size(nbr) < size(cand)) then
    deallocate(nbr, dxnb, r2nb, rad2cand)
    allocate(nbr(size(cand)), dxnb(3,size(cand)), r2nb(size(cand)), rad2cand(size(cand)))
 endif
end subroutine fetch_candidates

!> The candidates (tree positions cand, positions xcand) with 0 < |x_i - x_j|^2 < max(rad2i, rad2cand_j):
!! nbr(1:nnb) their tree positions and dxnb = x_i - x_j, the pairs of the force sums. Candidates at
!! zero distance (i itself among them) are left out: the pair force of two particles at one place
!! is zero. In three loops, none with a branch: the test of every candidate into keep (1 or 0;
!! vectorised when no pair needs a minimum image), the kept candidates' numbers packed to the
!! front of nbr, and the separations of those kept.
pure subroutine select_neighbours(xi, rad2i, cand, xcand, rad2cand, ncand, exact, nbr, dxnb, nnb, keep)
 integer,  intent(in)  :: ncand, cand(ncand)
 real(dp), intent(in)  :: xi(3), rad2i, xcand(3,ncand), rad2cand(ncand)
 logical,  intent(in)  :: exact
 integer,  intent(out) :: nbr(ncand), nnb
 real(dp), intent(out) :: dxnb(3,ncand), keep(ncand)
 real(dp) :: x0(3), dx(3)
 integer  :: kk, m
 x0 = 0._dp
 x0(1:ndim) = xi(1:ndim)
 if (exact) then
    call reach_mask(ncand, x0, rad2i, xcand, rad2cand, keep)
 else
    do kk = 1, ncand
       dx = x0 - xcand(:,kk)
       call min_image(dx)
       keep(kk) = in_reach(dx(1)*dx(1) + dx(2)*dx(2) + dx(3)*dx(3), rad2i, rad2cand(kk))
    enddo
 endif
 nnb = 0
 do kk = 1, ncand
    nbr(nnb + 1) = kk       ! written in any case, kept by advancing nnb: no branch to mispredict
    nnb = nnb + int(keep(kk))
 enddo
 do m = 1, nnb
    kk = nbr(m)
    dx = x0 - xcand(:,kk)
    if (.not. exact) call min_image(dx)
    dxnb(:,m) = dx
    nbr(m) = cand(kk)
 enddo
end subroutine select_neighbours

!> The separations dxnb(:,m) = x_i - x_j, at the minimum image, of the neighbours nbr(1:nnb)
!! (tree positions) of a particle at xi: for a neighbour list kept from an earlier loop over the
!! same tree (force.f90), the same separations select_neighbours gives.
pure subroutine listed_separations(xi, nnb, nbr, dxnb)
 integer,  intent(in)  :: nnb, nbr(nnb)
 real(dp), intent(in)  :: xi(3)
 real(dp), intent(out) :: dxnb(3,nnb)
 real(dp) :: x0(3), dx(3)
 integer  :: m
 logical  :: wrap
 wrap = any(periodic)
 x0 = 0._dp
 x0(1:ndim) = xi(1:ndim)
 do m = 1, nnb
    dx = x0 - tree_position(nbr(m))
    dx(ndim+1:3) = 0._dp
    if (wrap) call min_image(dx)
    dxnb(:,m) = dx
 enddo
end subroutine listed_separations

!> keep(k) = in_reach of candidate k (at xcand(:,k)) from x0: one vectorised loop, no minimum
!! image (keep is real, not integer: with doubles in and 4-byte integers out, gfortran 12 does not
!! vectorise the loop).
pure subroutine reach_mask(ncand, x0, rad2i, xcand, rad2cand, keep)
 integer,  intent(in)  :: ncand
 real(dp), intent(in)  :: x0(3), rad2i, xcand(3,ncand), rad2cand(ncand)
 real(dp), intent(out) :: keep(ncand)
 real(dp) :: dx1, dx2, dx3
 integer  :: kk
 !$omp simd private(dx1, dx2, dx3)
 do kk = 1, ncand
    dx1 = x0(1) - xcand(1,kk)
    dx2 = x0(2) - xcand(2,kk)
    dx3 = x0(3) - xcand(3,kk)
    keep(kk) = in_reach(dx1*dx1 + dx2*dx2 + dx3*dx3, rad2i, rad2cand(kk))
 enddo
end subroutine reach_mask

!> 1 if a pair at squared distance r2 > 0 is within either reach (squared: rad2i, rad2j), else 0.
elemental real(dp) function in_reach(r2, rad2i, rad2j)
 real(dp), intent(in) :: r2, rad2i, rad2j
 in_reach = merge(1._dp, 0._dp, r2 < max(rad2i, rad2j))*merge(1._dp, 0._dp, r2 > 0._dp)
end function in_reach

!> The squared distances r2nb(1:nnb) < rad2 from x_i to the candidates xcand, i itself included
!! (the self term of the density sums), and the candidates' weights wcand of those, in wnb: the
!! distances of all candidates in one loop (vectorised, when no pair needs a minimum image), then
!! those within rad2 packed to the front, in place (a kept one moves only forward), with no branch.
pure subroutine neighbour_distances(xi, rad2, xcand, ncand, exact, r2nb, nnb, wcand, wnb)
 integer,  intent(in)  :: ncand
 real(dp), intent(in)  :: xi(3), rad2, xcand(3,ncand), wcand(ncand)
 logical,  intent(in)  :: exact
 real(dp), intent(out) :: r2nb(ncand), wnb(ncand)
 integer,  intent(out) :: nnb
 real(dp) :: x0(3), dx(3), r2
 integer  :: kk
 x0 = 0._dp
 x0(1:ndim) = xi(1:ndim)
 if (exact) then
    call squared_distances(ncand, x0, xcand, r2nb)
 else
    do kk = 1, ncand
       dx = x0 - xcand(:,kk)
       call min_image(dx)
       r2nb(kk) = dx(1)*dx(1) + dx(2)*dx(2) + dx(3)*dx(3)
    enddo
 endif
 nnb = 0
 do kk = 1, ncand
    r2 = r2nb(kk)
    r2nb(nnb + 1) = r2               ! written in any case, kept by advancing nnb
    wnb(nnb + 1) = wcand(kk)
    nnb = nnb + merge(1, 0, r2 < rad2)
 enddo
end subroutine neighbour_distances

!> r2(k) = |x0 - xcand(:,k)|^2, no minimum image, in one vectorised loop.
pure subroutine squared_distances(ncand, x0, xcand, r2)
 integer,  intent(in)  :: ncand
 real(dp), intent(in)  :: x0(3), xcand(3,ncand)
 real(dp), intent(out) :: r2(ncand)
 integer  :: kk
 !$omp simd
 do kk = 1, ncand
    r2(kk) = (x0(1) - xcand(1,kk))**2 + (x0(2) - xcand(2,kk))**2 + (x0(3) - xcand(3,kk))**2
 enddo
end subroutine squared_distances

!> Number of neighbours j /= i of every live particle: 0 < |r_ij| < radkern h_i (gather) or
!! < radkern max(h_i, h_j) (symmetric), minimum image in periodic directions, from the tree of
!! the last build_tree; a diagnostic, and the reference the brute-force tests check.
subroutine count_neighbours(n, xyz, h, symmetric, nneigh)
 integer,  intent(in)  :: n
 real(dp), intent(in)  :: xyz(3,n), h(n)
 logical,  intent(in)  :: symmetric
 integer,  intent(out) :: nneigh(n)
 integer,  allocatable :: cand(:), nbr(:)
 real(dp), allocatable :: xcand(:,:), dxnb(:,:), r2nb(:), rad2cand(:)
 integer  :: ileaf, ncand, k, k1, k2, i, nnb
 logical  :: exact
 nneigh = 0
 !$omp parallel default(none) shared(n, xyz, h, symmetric, nneigh, radkern) &
 !$omp private(cand, xcand, nbr, dxnb, r2nb, rad2cand, ileaf, ncand, k, k1, k2, i, nnb, exact)
 allocate(cand(1024), xcand(3,1024), nbr(1024), dxnb(3,1024), r2nb(1024), rad2cand(1024))
 !$omp do schedule(dynamic, 4)
 do ileaf = 1, leaf_count()
    call fetch_candidates(ileaf, radkern*leaf_hmax(ileaf), symmetric, cand, xcand, ncand, exact, nbr, dxnb, &
                          r2nb, rad2cand)
    rad2cand(1:ncand) = 0._dp
    if (symmetric) then
       do k = 1, ncand
          rad2cand(k) = (radkern*h(tree_particle(cand(k))))**2
       enddo
    endif
    call leaf_range(ileaf, k1, k2)
    do k = k1, k2
       i = tree_particle(k)
       call select_neighbours(xyz(:,i), (radkern*h(i))**2, cand, xcand, rad2cand, ncand, exact, nbr, dxnb, nnb, r2nb)
       nneigh(i) = nnb
    enddo
 enddo
 !$omp end do
 deallocate(cand, xcand, nbr, dxnb, r2nb, rad2cand)
 !$omp end parallel
end subroutine count_neighbours

end module neighbours
