!> Neighbour finding with a k-d tree (one per rebuild), for uniform and strongly clustered
!! particle sets alike, with periodic directions (boundary.f90).
!!
!! The tree splits the particles at the median along the longest side of their bounding box
!! until a node holds at most nleafmax particles, so depth and leaf occupancy do not depend on
!! how clustered the particles are (a fixed grid would). Nodes carry their tight bounding box
!! and the largest smoothing length inside. Neighbour loops work leaf by leaf, as PHANTOM's
!! do: leaf_candidates returns every particle that can lie within the search radius of any
!! particle of the leaf (radius_fac * radkern * max h of the leaf, or of the other node too for
!! symmetric searches); each particle of the leaf then tests the candidates exactly. The
!! candidate list is shared by the leaf's particles, so no per-particle lists are stored.
!! Candidates are tree positions k (the particle is iorder(k)), and the tree keeps a copy of the
!! positions in that order (xsort): a leaf's candidates are then a few contiguous runs of memory
!! however the particles are numbered, so the cost per particle does not grow with N as the
!! arrays outgrow the cache (force.f90 packs its per-particle data in tree order too).
module linklist
 use grsph_kinds, only: dp
 use errors,      only: ierr_ok
 use kernel,      only: ndim, radkern
 use boundary,    only: periodic, boxsize, pwrap, rwrap, nearest_image, image_shift
 implicit none
 private
 integer, parameter, public :: nleafmax = 32
 ! the tree (scratch of the last build_tree): read through the accessors below only
 integer :: nnodes = 0, nleaves = 0, npart_tree = 0
 integer,  allocatable :: iorder(:)                  !< particles in tree (spatial) order
 integer,  allocatable :: leaf_node(:)               !< node index of each leaf
 integer,  allocatable :: node_istart(:), node_iend(:)  !< range in iorder
 integer,  allocatable :: node_left(:), node_right(:)
 real(dp), allocatable :: node_lo(:,:), node_hi(:,:), node_hmax(:), xsort(:,:), hsort(:)
 public :: build_tree, update_hmax, leaf_candidates, leaf_hmax
 public :: leaf_count, leaf_range, tree_particle, tree_size, any_in_range
 public :: node_count, node_range, node_children, node_hmax_of, leaf_node_of, tree_position

contains

!> Build the tree over n particles at xyz(3,n) with smoothing lengths h (h <= 0: dead, skipped).
!! The subtrees are built as OpenMP tasks: a node of m particles always splits into ceiling(m/2)
!! and floor(m/2), so the number of nodes and leaves below it depends on m alone, and each task
!! knows the numbers its nodes and leaves get (those of one depth-first pass: children after
!! their parents, leaves in spatial order) whatever the order the tasks run in: the tree is the
!! same with any number of threads.
subroutine build_tree(n, xyz, h, ierr)
 integer,  intent(in)  :: n
 real(dp), intent(in)  :: xyz(3,n), h(n)
 integer,  intent(out) :: ierr
 integer :: maxnodes, i0, k, nlive

 ierr = ierr_ok
 nlive = count(h > 0._dp)
 maxnodes = max(1, 2*leaves_below(nlive) - 1)     ! every node but a leaf has two children
 if (allocated(iorder)) deallocate(iorder, leaf_node, node_istart, node_iend, node_left, node_right, &
                                   node_lo, node_hi, node_hmax, xsort, hsort)
 allocate(iorder(max(nlive, 1)), leaf_node(maxnodes), node_istart(maxnodes), node_iend(maxnodes), &
          node_left(maxnodes), node_right(maxnodes), node_lo(3,maxnodes), node_hi(3,maxnodes), &
          node_hmax(maxnodes), xsort(3,max(nlive, 1)), hsort(max(nlive, 1)))
 k = 0
 do i0 = 1, n
    if (h(i0) > 0._dp) then
       k = k + 1
       iorder(k) = i0
    endif
 enddo
 npart_tree = nlive
 nnodes = 0
 nleaves = 0
 if (nlive == 0) return
 nnodes = maxnodes
 nleaves = (maxnodes + 1)/2
 !$omp parallel default(none) shared(n, xyz, h, nlive)
 !$omp single
 call build_node(n, xyz, h, 1, 1, nlive, 2, 1)
 !$omp end single
 !$omp end parallel
 !$omp parallel do default(none) shared(nlive, xyz, h, xsort, hsort, iorder) private(k)
 do k = 1, nlive
    xsort(:,k) = xyz(:,iorder(k))
    hsort(k) = h(iorder(k))
 enddo
 !$omp end parallel do
end subroutine build_tree

!> Node number node over the particles iorder(i0:i1): its box and hmax, and, unless it is a
!! leaf (at most nleafmax particles; then leaf number ileaf), the median split along the longest
!! side of its box into children numbered next and next + 1, whose subtrees follow (build_tree).
recursive subroutine build_node(n, xyz, h, node, i0, i1, next, ileaf)
 integer,  intent(in) :: n, node, i0, i1, next, ileaf
 real(dp), intent(in) :: xyz(3,n), h(n)
 integer, parameter :: ntask = 4096     ! smaller subtrees are built by the task that reaches them
 real(dp) :: lo(3), hi(3), hmax
 integer  :: k, d, m, nleft
 lo = huge(1._dp)
 hi = -huge(1._dp)
 hmax = 0._dp
 do k = i0, i1
    lo = min(lo, xyz(:,iorder(k)))
    hi = max(hi, xyz(:,iorder(k)))
    hmax = max(hmax, h(iorder(k)))
 enddo
 node_istart(node) = i0
 node_iend(node) = i1
 node_lo(:,node) = lo
 node_hi(:,node) = hi
 node_hmax(node) = hmax
 node_left(node) = 0
 node_right(node) = 0
 if (i1 - i0 + 1 <= nleafmax) then
    leaf_node(ileaf) = node
    return
 endif
 d = maxloc(hi(1:ndim) - lo(1:ndim), dim=1)
 m = (i0 + i1)/2
 call select_kth(iorder(i0:i1), xyz(d,:), m - i0 + 1)
 node_left(node) = next
 node_right(node) = next + 1
 nleft = m - i0 + 1
 ! the left subtree's nodes below its root are next + 2 onwards, 2 leaves_below(nleft) - 2 of them
 if (i1 - i0 + 1 > ntask) then
    !$omp task default(none) shared(xyz, h) firstprivate(n, next, i0, m, ileaf)
    call build_node(n, xyz, h, next, i0, m, next + 2, ileaf)
    !$omp end task
 else
    call build_node(n, xyz, h, next, i0, m, next + 2, ileaf)
 endif
 call build_node(n, xyz, h, next + 1, m + 1, i1, next + 2*leaves_below(nleft), ileaf + leaves_below(nleft))
end subroutine build_node

!> Number of leaves of the subtree over m particles. Its nodes of one depth hold s or s + 1
!! particles (ns and ns1 of them), and their children floor(s/2) or floor(s/2) + 1.
pure integer function leaves_below(m) result(nl)
 integer, intent(in) :: m
 integer :: s, ns, ns1, nk, nk1
 s = m
 ns = 1
 ns1 = 0
 nl = 0
 do
    if (s + 1 <= nleafmax .or. (ns1 == 0 .and. s <= nleafmax)) then
       nl = nl + ns + ns1
       exit
    endif
    if (s <= nleafmax) then     ! s = nleafmax: those of s particles are leaves
       nl = nl + ns
       ns = 0
    endif
    if (mod(s, 2) == 0) then
       nk = 2*ns + ns1
       nk1 = ns1
    else
       nk = ns
       nk1 = ns + 2*ns1
    endif
    s = s/2
    ns = nk
    ns1 = nk1
 enddo
end function leaves_below

!> Refresh the largest smoothing length of every node after h has changed.
subroutine update_hmax(n, h)
 integer,  intent(in) :: n
 real(dp), intent(in) :: h(n)
 integer :: node, k
 do node = nnodes, 1, -1           ! children are created after their parents
    if (node_left(node) == 0) then
       node_hmax(node) = 0._dp
       do k = node_istart(node), node_iend(node)
          hsort(k) = h(iorder(k))
          node_hmax(node) = max(node_hmax(node), hsort(k))
       enddo
    else
       node_hmax(node) = max(node_hmax(node_left(node)), node_hmax(node_right(node)))
    endif
 enddo
end subroutine update_hmax

!> Largest smoothing length in leaf ileaf (as of the last build_tree or update_hmax).
pure real(dp) function leaf_hmax(ileaf)
 integer, intent(in) :: ileaf
 leaf_hmax = node_hmax(leaf_node(ileaf))
end function leaf_hmax

!> Number of leaves of the tree.
pure integer function leaf_count()
 leaf_count = nleaves
end function leaf_count

!> Number of live particles in the tree (tree positions run from 1 to tree_size()).
pure integer function tree_size()
 tree_size = npart_tree
end function tree_size

!> Tree positions k1..k2 of the particles of leaf ileaf.
pure subroutine leaf_range(ileaf, k1, k2)
 integer, intent(in)  :: ileaf
 integer, intent(out) :: k1, k2
 call node_range(leaf_node(ileaf), k1, k2)
end subroutine leaf_range

!> The particle at tree position k.
pure integer function tree_particle(k)
 integer, intent(in) :: k
 tree_particle = iorder(k)
end function tree_particle

!> Whether mask is set, and unless (if given) is not, for any particle at tree positions k1..k2
!! (a loop: the one-line array constructor over a run-time range allocates a temporary on the
!! heap at every call, and this is asked once per leaf of every pass).
pure logical function any_in_range(mask, k1, k2, unless)
 logical, intent(in) :: mask(:)
 integer, intent(in) :: k1, k2
 logical, intent(in), optional :: unless(:)
 integer :: k, i
 any_in_range = .false.
 do k = k1, k2
    i = iorder(k)
    if (.not. mask(i)) cycle
    if (present(unless)) then
       if (unless(i)) cycle
    endif
    any_in_range = .true.
    return
 enddo
end function any_in_range

!> Its position (as of the last build_tree).
pure function tree_position(k) result(x)
 integer, intent(in) :: k
 real(dp) :: x(3)
 x = xsort(:,k)
end function tree_position

!> Number of nodes of the tree; node 1 is the root, and children come after their parents.
pure integer function node_count()
 node_count = nnodes
end function node_count

!> Tree positions k1..k2 of the particles of node.
pure subroutine node_range(node, k1, k2)
 integer, intent(in)  :: node
 integer, intent(out) :: k1, k2
 k1 = node_istart(node)
 k2 = node_iend(node)
end subroutine node_range

!> The two children of node, [left, right] ([0, 0] for a leaf).
pure function node_children(node) result(children)
 integer, intent(in) :: node
 integer :: children(2)
 children = [node_left(node), node_right(node)]
end function node_children

!> Largest smoothing length in node.
pure real(dp) function node_hmax_of(node)
 integer, intent(in) :: node
 node_hmax_of = node_hmax(node)
end function node_hmax_of

!> The node of leaf ileaf.
pure integer function leaf_node_of(ileaf)
 integer, intent(in) :: ileaf
 leaf_node_of = leaf_node(ileaf)
end function leaf_node_of

!> Candidate neighbours of the particles of leaf number ileaf, as tree positions cand (the
!! particles are iorder(cand)): every particle within rsearch of the leaf's box, or (symmetric)
!! within max(rsearch, radkern*hmax(node)) for the nodes holding it, at the positions of the last
!! build_tree; the buffers grow as needed. xcand holds each candidate's position at its
!! periodic image nearest the leaf's centre (dimensions beyond ndim zeroed), so the pair loops
!! need no minimum image: dx = x_i - xcand. That is the minimum image of every pair that can
!! matter when the search reach plus the leaf's half-width is at most half the box in each
!! periodic direction (exact = .true.); otherwise the loop takes min_image pair by pair.
subroutine leaf_candidates(ileaf, rsearch, symmetric, cand, xcand, ncand, exact)
 integer,  intent(in)                 :: ileaf
 real(dp), intent(in)                 :: rsearch
 logical,  intent(in)                 :: symmetric
 integer,  allocatable, intent(inout) :: cand(:)
 real(dp), allocatable, intent(inout) :: xcand(:,:)
 integer,  intent(out)                :: ncand
 logical,  intent(out)                :: exact
 real(dp) :: centre(3), rreach
 integer  :: kk, d, leaf

 call get_candidates(ileaf, rsearch, symmetric, cand, ncand, rreach)
 if (ncand > size(cand)) then
    deallocate(cand)
    allocate(cand(2*ncand))
    call get_candidates(ileaf, rsearch, symmetric, cand, ncand, rreach)
 endif
 if (size(xcand, 2) < size(cand)) then
    deallocate(xcand)
    allocate(xcand(3, size(cand)))
 endif
 leaf = leaf_node(ileaf)
 centre = 0.5_dp*(node_lo(:,leaf) + node_hi(:,leaf))
 exact = .true.
 do d = 1, 3
    if (d > ndim) then
       xcand(d,1:ncand) = 0._dp
    elseif (periodic(d)) then
       do kk = 1, ncand
          xcand(d,kk) = xsort(d,cand(kk)) - image_shift(xsort(d,cand(kk)) - centre(d), pwrap(d), rwrap(d))
       enddo
       if (rreach + 0.5_dp*(node_hi(d,leaf) - node_lo(d,leaf)) > 0.5_dp*boxsize(d)) exact = .false.
    else
       xcand(d,1:ncand) = xsort(d,cand(1:ncand))
    endif
 enddo
end subroutine leaf_candidates

!> The tree walk of leaf_candidates. ncand > size(cand) on return means the buffer was too
!! small (nothing else is valid; call again with ncand entries). rreach is the largest search
!! radius of the nodes accepted. The particles of an accepted leaf are tested against the box
!! (leaf_particles_in_reach, with each particle's own reach): a whole leaf near the box brought about
!! twelve candidates for each neighbour of a particle (1e5-particle star, cubic kernel), each of
!! them a distance in every neighbour loop; the candidates kept stay in tree order, so the sums
!! over neighbours are unchanged, and those dropped are beyond reach by a margin of 1e-10 of it
!! (no rounding of the two distances can keep a pair the other drops).
pure subroutine get_candidates(ileaf, rsearch, symmetric, cand, ncand, rreach)
 integer,  intent(in)  :: ileaf
 real(dp), intent(in)  :: rsearch
 logical,  intent(in)  :: symmetric
 integer,  intent(out) :: cand(:), ncand
 real(dp), intent(out) :: rreach
 integer  :: stack(64), nstack, node, leaf, k
 real(dp) :: r, centre(3), half(3), dc(3), hnode(3), used(3), sym, keep(nleafmax)
 integer  :: m
 logical  :: whole

 leaf = leaf_node(ileaf)
 sym = merge(1._dp, 0._dp, symmetric)
 used = merge(1._dp, 0._dp, [1, 2, 3] <= ndim)
 centre = 0.5_dp*(node_lo(:,leaf) + node_hi(:,leaf))
 half = 0.5_dp*(node_hi(:,leaf) - node_lo(:,leaf))
 ncand = 0
 rreach = rsearch
 nstack = 1
 stack(1) = 1
 do while (nstack > 0)
    node = stack(nstack)
    nstack = nstack - 1
    r = rsearch
    if (symmetric) r = max(r, radkern*node_hmax(node))
    dc = 0.5_dp*(node_lo(:,node) + node_hi(:,node)) - centre
    hnode = 0.5_dp*(node_hi(:,node) - node_lo(:,node))
    if (box_gap2(dc, half + hnode) >= r*r) cycle
    if (node_left(node) == 0) then
       rreach = max(rreach, r)
       ! the whole leaf within reach of the box (its farthest corner), or each particle tested
       whole = box_gap2(dc, half - hnode) < rsearch*rsearch
       m = node_iend(node) - node_istart(node) + 1
       if (whole) then
          keep(1:m) = 1._dp
       else
          call leaf_particles_in_reach(m, xsort(:,node_istart(node):node_iend(node)), &
                                       hsort(node_istart(node):node_iend(node)), centre, half, used, &
                                       rsearch, sym, keep)
       endif
       do k = node_istart(node), node_iend(node)
          ! written in any case (the last slot once the buffer is full: the caller then calls
          ! again with a larger one), kept by advancing ncand: no branch to mispredict
          cand(min(ncand + 1, size(cand))) = k
          ncand = ncand + merge(1, 0, keep(k - node_istart(node) + 1) > 0._dp)
       enddo
    else
       stack(nstack + 1) = node_left(node)
       stack(nstack + 2) = node_right(node)
       nstack = nstack + 2
    endif
 enddo
end subroutine get_candidates

!> keep(k) = 1 for the m particles x(:,k) (with smoothing lengths h) of a leaf within reach of
!! the box of half-widths half about centre, else 0: within rsearch, or (sym = 1) within their
!! own kernel's reach radkern h when that is larger, at their nearest periodic image, with a margin
!! of 1e-10 in r^2 so that no rounding drops a pair a neighbour loop keeps; used = 1 in the run's
!! dimensions. One vectorised loop (boundary:nearest_image has neither branch nor call).
pure subroutine leaf_particles_in_reach(m, x, h, centre, half, used, rsearch, sym, keep)
 integer,  intent(in)  :: m
 real(dp), intent(in)  :: x(3,m), h(m), centre(3), half(3), used(3), rsearch, sym
 real(dp), intent(out) :: keep(m)
 real(dp), parameter :: margin2 = 1._dp + 2.e-10_dp
 real(dp) :: c1, c2, c3, g1, g2, g3, r
 integer  :: k
 !$omp simd private(c1, c2, c3, g1, g2, g3, r)
 do k = 1, m
    c1 = nearest_image(x(1,k) - centre(1), pwrap(1), rwrap(1))
    c2 = nearest_image(x(2,k) - centre(2), pwrap(2), rwrap(2))
    c3 = nearest_image(x(3,k) - centre(3), pwrap(3), rwrap(3))
    g1 = max(abs(c1) - half(1), 0._dp)*used(1)
    g2 = max(abs(c2) - half(2), 0._dp)*used(2)
    g3 = max(abs(c3) - half(3), 0._dp)*used(3)
    r = max(rsearch, sym*radkern*h(k))
    keep(k) = merge(1._dp, 0._dp, g1*g1 + g2*g2 + g3*g3 < margin2*r*r)
 enddo
end subroutine leaf_particles_in_reach

!> Squared distance of the point dc from the box of half-widths half about the origin (0 inside;
!! periodic directions wrapped to the nearest image). With dc the offset between two boxes'
!! centres and half the sum of their half-widths, the squared gap between the boxes; with half
!! the difference (first box's minus second's), the squared distance of the second's farthest
!! corner from the first.
pure real(dp) function box_gap2(dc, half)
 real(dp), intent(in) :: dc(3), half(3)
 real(dp) :: g(3)
 g = max(abs(nearest_image(dc, pwrap, rwrap)) - half, 0._dp)
 box_gap2 = g(1)*g(1)
 if (ndim > 1) box_gap2 = box_gap2 + g(2)*g(2)
 if (ndim > 2) box_gap2 = box_gap2 + g(3)*g(3)
end function box_gap2

!> Reorder idx so that idx(k) holds the k-th smallest key(idx(:)) (Hoare's quickselect).
pure subroutine select_kth(idx, key, k)
 integer,  intent(inout) :: idx(:)
 real(dp), intent(in)    :: key(:)
 integer,  intent(in)    :: k
 integer  :: l, r, i, j, tmp
 real(dp) :: pivot
 l = 1
 r = size(idx)
 do while (l < r)
    pivot = key(idx((l + r)/2))
    i = l
    j = r
    do while (i <= j)
       do while (key(idx(i)) < pivot)
          i = i + 1
       enddo
       do while (key(idx(j)) > pivot)
          j = j - 1
       enddo
       if (i <= j) then
          tmp = idx(i)
          idx(i) = idx(j)
          idx(j) = tmp
          i = i + 1
          j = j - 1
       endif
    enddo
    if (k <= j) then
       r = j
    elseif (k >= i) then
       l = i
    else
       return
    endif
 enddo
end subroutine select_kth

end module linklist
