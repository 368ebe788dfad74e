!> Newtonian self-gravity of the gas on the k-d tree (linklist.f90), in code units (G = 1).
!!
!! Near field: pairs whose kernels can overlap are summed directly with kernel-softened gravity
!! (softening.f90), the softening of each pair symmetrised in h, and with the grad-h terms of
!! Price & Monaghan (2007, MNRAS 374, 1347, eqs. 22-25) that make the force the exact gradient of
!! the potential energy when h follows the density (h = hfact (m/rho*)^(1/3)):
!!   g_a = -sum_b m [M(q_a)/(q_a h_a)^2 + M(q_b)/(q_b h_b)^2]/2 rhat_ab
!!         - sum_b m/2 [zeta_a/Omega_a dW/dr(h_a) + zeta_b/Omega_b dW/dr(h_b)] rhat_ab,
!!   zeta_a = (dh_a/drho_a) sum_b m dphi_ab/dh_a = -(h_a/(3 rho_a)) sum_b m I(q_a)/h_a^2 (b = a too).
!! Far field: a node B is accepted for all the particles of a leaf A when it is outside every
!! kernel of both, d - s_A - s_B > R max(hmax_A, hmax_B), and seen under a small angle,
!! s_A + s_B < tree_accuracy d (PHANTOM's criterion with both node sizes); d is the distance
!! between their centres of mass, s a node's largest distance of a particle from its own. A leaf
!! B beyond every kernel that fails this gives its multipole to all the particles of A computed
!! when each of them passes 2 s_B < tree_accuracy |x_a - com_B| (the leaf-leaf test with A as large
!! as B), and its particles (Newtonian pairs) otherwise. (With s_B alone, the usual per-particle
!! test, the RMS force error at 0.5 on 2e4 particles rises from 5.6e-4 to 1.25e-3, uniform, and
!! 2.2e-4 to 1.0e-3, polytrope, for a fifth less time: the same trade as a larger tree_accuracy.
!! Taking the test particle by particle where it splits a leaf's particles, in short loops for a
!! single leaf, took 6 % more of a 2e4 disruption's time than these whole-leaf sums, whose pairs
!! in place of a multipole make the force a little more accurate.) Its
!! field is the monopole and the traceless quadrupole Q = sum m (3 x x - |x|^2 1) about its
!! centre of mass,
!!   phi = -M/r - (r.Q.r)/(2 r^5),   g = -M r/r^3 + Q.r/r^5 - (5/2) (r.Q.r) r/r^7,
!! which the far nodes of a leaf A give once, at A's centre of mass c, with its gradient
!! T_ij = d g_i/dx_j (monopole and quadrupole) and the monopole's second gradient D_ijk; each
!! particle of A then takes the Taylor series about c (as PHANTOM does; Dehnen 2000, ApJ 536, L39),
!!   g_i = g_i(c) + T_ij dx_j + D_ijk dx_j dx_k/2,  phi = phi(c) - g.dx - dx.T.dx/2 - D_ijk dx_i dx_j dx_k/6,
!! dx = x_a - c, whose truncation (~ (s_A/d)^3 of the monopole) is of the order of the quadrupole's.
!! A far node is expanded when s_A < s_expand d, evaluated at each particle otherwise: expanding
!! every far node tripled the 99th-percentile force error of 2000 uniform particles at
!! tree_accuracy 0.5 (6.0e-4 to 1.9e-3); with s_expand = 0.2 it is 7.4e-4 (median 9.5e-5 to
!! 1.0e-4), and the self-gravitating step of a 1e5-particle star costs a fifth less.
!! Precision: the Taylor series of the expanded far field and the softened pairs are double
!! precision; what is evaluated at each particle beyond every kernel (the nodes not expanded,
!! the multipoles and Newtonian pairs of the mid leaves, the Newtonian pairs of the near ones)
!! is single precision, from offsets about c (so that no large coordinate loses digits), in
!! sums of at most nblock terms added into double precision. Each term is then good to about
!! 6e-8 of itself, far below the truncation of the multipoles (1e-4 of g at tree_accuracy 0.5),
!! and the loops run four pairs to an SSE register instead of one: the gravity of a 1e5-particle
!! n = 1.5 polytrope took 18-20 instead of 27-30 us a particle (one thread, the same force errors).
!! tree_accuracy = 0 opens every node, and gives the direct sum (get_gravity_direct) to that
!! single-precision round-off (3e-7 of g at most for 1500 particles). The potential phi_a
!! includes the particle's own softened self-potential, as the energy whose gradient the force
!! is: E_pot = (1/2) sum_a m phi_a.
module selfgravity
 use grsph_kinds, only: dp, sp
 use errors,      only: ierr_ok, ierr_bad_param
 use kernel,      only: radkern, get_kernel, cnormk
 use softening,   only: build_softening, softened, softened_many
 use neighbours,  only: leaf_neighbours_t
 use linklist,    only: nleafmax, build_tree, update_hmax, leaf_count, leaf_node_of, node_count, node_range, &
                        node_children, node_hmax_of, tree_particle, tree_position, tree_size
 implicit none
 private
 logical,  public, protected :: use_selfgravity = .false.  !< the SPH step adds self-gravity
 real(dp), public, protected :: tree_accuracy = 0.5_dp     !< opening angle (PHANTOM's name)
 !> a leaf seen from one particle: its multipole when a_leaf s_B < tree_accuracy d (module header)
 real(dp), parameter :: a_leaf = 2._dp
 !> a far node's field is expanded about a leaf A's centre when s_A < s_expand d (module header)
 real(dp), parameter :: s_expand = 0.2_dp
 !> the single-precision pair sums are added into double precision every nblock pairs
 integer, parameter :: nblock = 64
 public :: set_gravity_params, get_gravity, gravity_on_tree, get_gravity_direct

 !> what the walk needs of every node (filled by node_moments)
 type node_moments_t
    real(dp), allocatable :: mass(:), com(:,:), quad(:,:), size(:), hmax(:)
 end type node_moments_t

 !> sources of one leaf's pair sums (leaf_field): single-precision offsets from the leaf's centre,
 !! (R h)^2 and tree positions k
 type sources_t
    real(sp), allocatable :: x(:), y(:), z(:), hr2(:)
    integer,  allocatable :: k(:)
    integer :: n = 0
 end type sources_t

 !> one thread's scratch of leaf_field, allocated once for every leaf it takes (a leaf then
 !! allocates nothing): the walk's node lists (grown by push), the near_sum flags, the softened
 !! pairs' tree positions, the node rows of the far field and the sources
 type leaf_scratch_t
    integer,  allocatable :: far(:), mid(:), inside(:), pairk(:,:)
    real(sp), allocatable :: fnode(:,:)
    real(dp), allocatable :: enode(:,:)
    type(sources_t) :: direct, close
 end type leaf_scratch_t

 !> the live particles in tree order (k), as structure of arrays, so that the pair sums over a
 !! leaf's particles vectorise: positions, smoothing lengths and (R h)^2
 type tree_soa_t
    real(dp), allocatable :: x(:), y(:), z(:), h(:), h1(:), hr2(:)
 end type tree_soa_t

 !> the leaves within kernel reach of one leaf: found by the field pass, reused by the grad-h pass
 type leaf_list_t
    integer, allocatable :: nodes(:)
    integer :: n = 0
 end type leaf_list_t

contains

!> Switch self-gravity in the SPH step on (iself = 1) or off (0), and set the opening angle
!! (0 <= tree_accuracy <= 1; 0 = direct summation).
subroutine set_gravity_params(iself, tree_accuracy_in, ierr)
 integer,  intent(in)  :: iself
 real(dp), intent(in)  :: tree_accuracy_in
 integer,  intent(out) :: ierr
 ierr = ierr_ok
 if (.not. (tree_accuracy_in >= 0._dp .and. tree_accuracy_in <= 1._dp) .or. iself < 0 .or. iself > 1) then
    ierr = ierr_bad_param
    return
 endif
 use_selfgravity = (iself == 1)
 tree_accuracy = tree_accuracy_in
end subroutine set_gravity_params

!> Potential phi and acceleration gxyz of every live particle (h > 0) of mass pmass, from a
!! tree built here (module header); rhostar and omega are those the density gave with these h.
!! Dead particles get zero.
subroutine get_gravity(n, xyz, h, pmass, rhostar, omega, phi, gxyz, ierr)
 integer,  intent(in)  :: n
 real(dp), intent(in)  :: xyz(3,n), h(n), pmass, rhostar(n), omega(n)
 real(dp), intent(out) :: phi(n), gxyz(3,n)
 integer,  intent(out) :: ierr
 phi = 0._dp
 gxyz = 0._dp
 call build_tree(n, xyz, h, ierr)
 if (ierr /= ierr_ok) return
 call gravity_on_tree(n, h, pmass, rhostar, omega, phi, gxyz, ierr)
end subroutine get_gravity

!> The same on the current tree (that of the last density call: the particles have not moved
!! since), whose node h are refreshed here. ierr: the kernel is not three-dimensional (the
!! softening is the 3D kernel's own potential). With gradh_coeff present, the grad-h terms are
!! left out of gxyz and gradh_coeff returns zeta_a/(2 Omega_a) instead: the caller's SPH force
!! pass, which visits the same pairs with the same kernel gradients, adds them as
!! -sum_b m [c_a dW/dr(h_a) + c_b dW/dr(h_b)] rhat_ab (force.f90), saving a neighbour pass.
!! With active present (individual timesteps), only the active particles' phi, gxyz and
!! gradh_coeff are computed (from the whole tree); the others keep theirs. With pairs present, it
!! gets each leaf's softened pairs as neighbour lists (leaf_neighbours_t, one per leaf): the pairs
!! within either kernel, of which the force pass would otherwise search the tree again (its
!! neighbours are the same pairs: force.f90). The test that sorts them is single precision (its
!! offsets from the leaf's centre): a pair it misjudges lies within 1e-7 of the kernels' edge,
!! where the cubic spline's gradient is ~ (2 - q)^2, 1e-14 of its largest.
subroutine gravity_on_tree(n, h, pmass, rhostar, omega, phi, gxyz, ierr, gradh_coeff, active, pairs)
 integer,  intent(in)    :: n
 real(dp), intent(in)    :: h(n), pmass, rhostar(n), omega(n)
 real(dp), intent(inout) :: phi(n), gxyz(3,n)
 integer,  intent(out)   :: ierr
 real(dp), intent(inout), optional :: gradh_coeff(n)
 logical,  intent(in),    optional :: active(n)
 type(leaf_neighbours_t), allocatable, intent(out), optional :: pairs(:)
 type(node_moments_t) :: nm
 type(leaf_list_t), allocatable :: near(:)
 type(leaf_neighbours_t), allocatable :: lists(:)
 type(tree_soa_t) :: ts
 real(dp), allocatable :: zeta(:)
 logical, allocatable :: solve(:)
 integer :: ileaf
 allocate(solve(n))
 solve = (h > 0._dp)
 if (present(active)) solve = solve .and. active
 where (h <= 0._dp) phi = 0._dp        ! dead particles: no field
 gxyz = merge(gxyz, 0._dp, spread(h > 0._dp, 1, 3))
 call build_softening(ierr)
 if (ierr /= ierr_ok) return
 call update_hmax(n, h)
 call node_moments(pmass, nm)
 call tree_soa(n, h, ts)
 allocate(zeta(n), near(leaf_count()), lists(merge(leaf_count(), 0, present(pairs))))
 zeta = 0._dp
 !$omp parallel default(none) shared(n, h, pmass, rhostar, nm, ts, phi, gxyz, zeta, near, solve, lists)
 call field_of_leaves(n, h, pmass, rhostar, nm, ts, solve, phi, gxyz, zeta, near, lists)
 !$omp end parallel
 if (present(pairs)) call move_alloc(lists, pairs)
 if (present(gradh_coeff)) then
    where (h <= 0._dp) gradh_coeff = 0._dp
    where (solve) gradh_coeff = 0.5_dp*zeta/omega
    return
 endif
 !$omp parallel do default(none) schedule(dynamic, 4) shared(n, h, pmass, omega, nm, gxyz, zeta, near, solve) &
 !$omp private(ileaf)
 do ileaf = 1, leaf_count()
    call leaf_gradh(ileaf, n, h, pmass, omega, nm, solve, gxyz, zeta, near(ileaf))
 enddo
 !$omp end parallel do
end subroutine gravity_on_tree

!> Mass, centre of mass, quadrupole (xx, xy, xz, yy, yz, zz), size and hmax of every node,
!! leaves from their particles (in parallel: the particle sums are the cost), parents from their
!! children (shifted to the parent's centre; in order, children being created after their parents).
subroutine node_moments(pmass, nm)
 real(dp),             intent(in)  :: pmass
 type(node_moments_t), intent(out) :: nm
 integer  :: node, nnode, left, right, k1, k2, k, c, children(2), ileaf
 real(dp) :: d(3)
 nnode = node_count()
 allocate(nm%mass(nnode), nm%com(3,nnode), nm%quad(6,nnode), nm%size(nnode), nm%hmax(nnode))
 !$omp parallel do default(none) shared(nm, pmass) private(ileaf, node, k1, k2, k, d)
 do ileaf = 1, leaf_count()
    node = leaf_node_of(ileaf)
    nm%hmax(node) = node_hmax_of(node)
    nm%quad(:,node) = 0._dp
    nm%size(node) = 0._dp
    call node_range(node, k1, k2)
    nm%mass(node) = pmass*(k2 - k1 + 1)
    nm%com(:,node) = 0._dp
    do k = k1, k2
       nm%com(:,node) = nm%com(:,node) + tree_position(k)
    enddo
    nm%com(:,node) = nm%com(:,node)/(k2 - k1 + 1)
    do k = k1, k2
       d = tree_position(k) - nm%com(:,node)
       call add_quadrupole(nm%quad(:,node), pmass, d)
       nm%size(node) = max(nm%size(node), norm2(d))
    enddo
 enddo
 !$omp end parallel do
 do node = nnode, 1, -1
    children = node_children(node)
    left = children(1)
    right = children(2)
    if (left == 0) cycle
    nm%hmax(node) = node_hmax_of(node)
    nm%quad(:,node) = 0._dp
    nm%size(node) = 0._dp
    nm%mass(node) = nm%mass(left) + nm%mass(right)
    nm%com(:,node) = (nm%mass(left)*nm%com(:,left) + nm%mass(right)*nm%com(:,right))/nm%mass(node)
    do c = 1, 2
       k = merge(left, right, c == 1)
       d = nm%com(:,k) - nm%com(:,node)
       nm%quad(:,node) = nm%quad(:,node) + nm%quad(:,k)
       call add_quadrupole(nm%quad(:,node), nm%mass(k), d)
       nm%size(node) = max(nm%size(node), norm2(d) + nm%size(k))
    enddo
 enddo
end subroutine node_moments

!> q += m (3 d d - |d|^2 1), stored as xx, xy, xz, yy, yz, zz.
pure subroutine add_quadrupole(q, m, d)
 real(dp), intent(inout) :: q(6)
 real(dp), intent(in)    :: m, d(3)
 real(dp) :: d2
 d2 = dot_product(d, d)
 q = q + m*[3._dp*d(1)*d(1) - d2, 3._dp*d(1)*d(2), 3._dp*d(1)*d(3), &
            3._dp*d(2)*d(2) - d2, 3._dp*d(2)*d(3), 3._dp*d(3)*d(3) - d2]
end subroutine add_quadrupole

!> For leaf ileaf, by the criterion of the module header: the nodes accepted for all its
!! particles (far), the leaves beyond every kernel that were not (mid), and the leaves within
!! kernel reach of the leaf (near; leaf_field sorts those beyond the reach of every particle computed
!! with the mid ones). The near leaves hold every pair of the grad-h terms too.
subroutine walk(ileaf, nm, far, nfar, mid, nmid, near)
 integer,              intent(in)    :: ileaf
 type(node_moments_t), intent(in)    :: nm
 integer, allocatable, intent(inout) :: far(:), mid(:)
 integer,              intent(out)   :: nfar, nmid
 type(leaf_list_t),    intent(inout) :: near
 integer  :: stack(128), nstack, na, nb, left, right, children(2)
 real(dp) :: d2, reach, dx(3)
 na = leaf_node_of(ileaf)
 nfar = 0
 nmid = 0
 near%n = 0
 nstack = 1
 stack(1) = 1
 do while (nstack > 0)
    nb = stack(nstack)
    nstack = nstack - 1
    dx = nm%com(:,na) - nm%com(:,nb)
    d2 = dx(1)*dx(1) + dx(2)*dx(2) + dx(3)*dx(3)     ! the tests below squared: no sqrt
    reach = radkern*max(nm%hmax(na), nm%hmax(nb))
    children = node_children(nb)
    left = children(1)
    right = children(2)
    if (nb /= na .and. d2 > (nm%size(na) + nm%size(nb) + reach)**2) then
       if ((nm%size(na) + nm%size(nb))**2 < tree_accuracy**2*d2) then
          call push(far, nfar, nb)
          cycle
       elseif (left == 0) then
          call push(mid, nmid, nb)
          cycle
       endif
    endif
    if (left == 0) then
       call push(near%nodes, near%n, nb)
    else
       stack(nstack + 1) = right
       stack(nstack + 2) = left
       nstack = nstack + 2
    endif
 enddo
end subroutine walk

!> Append v to list(1:nlist), growing the list as needed.
pure subroutine push(list, nlist, v)
 integer, allocatable, intent(inout) :: list(:)
 integer,              intent(inout) :: nlist
 integer,              intent(in)    :: v
 integer, allocatable :: tmp(:)
 if (.not. allocated(list)) allocate(list(256))
 if (nlist == size(list)) then
    allocate(tmp(2*size(list)))
    tmp(1:nlist) = list(1:nlist)
    call move_alloc(tmp, list)
 endif
 nlist = nlist + 1
 list(nlist) = v
end subroutine push

!> The live particles' positions, h, 1/h and (R h)^2 in tree order (tree_soa_t).
subroutine tree_soa(n, h, ts)
 integer,          intent(in)  :: n
 real(dp),         intent(in)  :: h(n)
 type(tree_soa_t), intent(out) :: ts
 integer  :: k
 real(dp) :: x(3)
 allocate(ts%x(tree_size()), ts%y(tree_size()), ts%z(tree_size()), ts%h(tree_size()), ts%h1(tree_size()), &
          ts%hr2(tree_size()))
 !$omp parallel do default(none) shared(h, ts, radkern) private(k, x)
 do k = 1, tree_size()
    x = tree_position(k)
    ts%x(k) = x(1)
    ts%y(k) = x(2)
    ts%z(k) = x(3)
    ts%h(k) = h(tree_particle(k))
    ts%h1(k) = 1._dp/ts%h(k)
    ts%hr2(k) = (radkern*ts%h(k))**2
 enddo
 !$omp end parallel do
end subroutine tree_soa

!> leaf_field for every leaf, the leaves shared among the threads of the enclosing parallel
!! region, each thread with its own scratch: at the bounds of any leaf (a node list, the leaves,
!! the tree's particles), of which only the part a leaf uses is ever touched. lists, if of one
!! per leaf (else of size 0), gets the leaves' softened pairs (gravity_on_tree).
subroutine field_of_leaves(n, h, pmass, rhostar, nm, ts, solve, phi, gxyz, zeta, near, lists)
 integer,              intent(in)    :: n
 real(dp),             intent(in)    :: h(n), pmass, rhostar(n)
 type(node_moments_t), intent(in)    :: nm
 type(tree_soa_t),     intent(in)    :: ts
 logical,              intent(in)    :: solve(n)
 real(dp),             intent(inout) :: phi(n), gxyz(3,n), zeta(n)
 type(leaf_list_t),    intent(inout) :: near(:)
 type(leaf_neighbours_t), intent(inout) :: lists(:)
 type(leaf_scratch_t) :: ws
 integer :: ileaf, nt
 nt = tree_size()
 allocate(ws%inside(nt), ws%pairk(nt, nleafmax), ws%fnode(node_count(), 10), ws%enode(node_count(), 10))
 call reserve_sources(ws%direct, nt)
 call reserve_sources(ws%close, nt)
 !$omp do schedule(dynamic, 4)
 do ileaf = 1, leaf_count()
    if (size(lists) > 0) then
       call leaf_field(ileaf, n, h, pmass, rhostar, nm, ts, solve, phi, gxyz, zeta, near(ileaf), ws, lists(ileaf))
    else
       call leaf_field(ileaf, n, h, pmass, rhostar, nm, ts, solve, phi, gxyz, zeta, near(ileaf), ws)
    endif
 enddo
 !$omp end do
end subroutine field_of_leaves

!> Room for nsrc sources in src.
pure subroutine reserve_sources(src, nsrc)
 type(sources_t), intent(inout) :: src
 integer,         intent(in)    :: nsrc
 allocate(src%x(nsrc), src%y(nsrc), src%z(nsrc), src%hr2(nsrc), src%k(nsrc))
end subroutine reserve_sources

!> Far field, softened near field and the sum that gives zeta, for the particles of leaf ileaf.
!! Each mid and near leaf B is first sorted by what the computed particles of the leaf do with
!! it, from bounds on a particle's distance to B's centre (d - s_A .. d + s_A) or, where those do
!! not decide, from the particles' own distances: its multipole (with the far nodes, far_sum), its
!! particles' pulls (one source list, newtonian_sum), or, within kernel reach of any of them, its
!! particles in the masked sum that also flags the softened pairs (another list, near_sum); each
!! list serves every particle of the leaf (module header). The sources are single-precision
!! offsets from the leaf's centre c in structure-of-arrays order, so each sum is one vectorised
!! loop. pairs, if present, gets the softened pairs as the leaf's neighbour lists (keep_pairs).
subroutine leaf_field(ileaf, n, h, pmass, rhostar, nm, ts, solve, phi, gxyz, zeta, near, ws, pairs)
 integer,              intent(in)    :: ileaf, n
 real(dp),             intent(in)    :: h(n), pmass, rhostar(n)
 type(node_moments_t), intent(in)    :: nm
 type(tree_soa_t),     intent(in)    :: ts
 logical,              intent(in)    :: solve(n)
 real(dp),             intent(inout) :: phi(n), gxyz(3,n), zeta(n)
 type(leaf_list_t),    intent(inout) :: near
 type(leaf_scratch_t), intent(inout) :: ws
 type(leaf_neighbours_t), intent(inout), optional :: pairs
 integer  :: nexp, nfar, nmid, k1, k2, ka, a, i, jf, na, nb, nclose, nmidpart, j, nnear, non, nwalk
 real(dp) :: xa(3), fa, pa, ia, c(3), g0(3), p0, tt(6), dd(10), d, sa, dx(3), b(3), g(3), p, zsum
 real(dp) :: ox(nleafmax), oy(nleafmax), oz(nleafmax)
 real(sp) :: xs(3)
 integer  :: npair(nleafmax)
 logical  :: on(nleafmax), within, multipole
 na = leaf_node_of(ileaf)
 call node_range(na, k1, k2)
 near%n = 0
 do ka = k1, k2      ! loops, not array constructors, here and below: those allocate at each call
    on(ka - k1 + 1) = solve(tree_particle(ka))
 enddo
 if (.not. any(on(1:k2-k1+1))) return
 call walk(ileaf, nm, ws%far, nfar, ws%mid, nmid, near)
 ! the far field's Taylor series about the leaf's centre of mass (module header)
 c = nm%com(:,na)
 sa = nm%size(na)
 nexp = 0
 nclose = 0
 do jf = 1, nfar
    nb = ws%far(jf)
    dx = c - nm%com(:,nb)
    if (sa**2 < s_expand**2*(dx(1)*dx(1) + dx(2)*dx(2) + dx(3)*dx(3))) then
       nexp = nexp + 1
       ws%enode(nexp, 1:3) = dx
       ws%enode(nexp, 4) = nm%mass(nb)
       ws%enode(nexp, 5:10) = nm%quad(:,nb)
    else
       nclose = nclose + 1
       ws%far(nclose) = nb
    endif
 enddo
 call expansion_sum(nexp, size(ws%enode, 1), ws%enode, g0, p0, tt, dd)
 ! the mid and near leaves sorted (routine header): far(1:nclose) the nodes evaluated at each
 ! particle, mid(1:nmidpart) and near%nodes(1:nnear) the leaves whose particles all take
 ! the offsets from c of the particles computed: they sort the mid leaves the bounds from d +- s_A do not
 non = 0
 do ka = k1, k2
    if (.not. on(ka - k1 + 1)) cycle
    non = non + 1
    ox(non) = ts%x(ka) - c(1)
    oy(non) = ts%y(ka) - c(2)
    oz(non) = ts%z(ka) - c(3)
 enddo
 ! near leaves: within kernel reach of some computed particle (close: the masked sum for all),
 ! or of none (then sorted as a mid leaf, appended to mid)
 nnear = 0
 nwalk = nmid
 do jf = 1, near%n
    nb = near%nodes(jf)
    b = nm%com(:,nb) - c
    within = (norm2(b) + sa <= nm%size(nb) + radkern*nm%hmax(nb))    ! of all of them
    do ka = k1, k2
       if (within) exit
       if (on(ka - k1 + 1)) within = .not. beyond_kernels(nm, nb, tree_position(ka), ts%h(ka))
    enddo
    if (within) then
       nnear = nnear + 1
       near%nodes(nnear) = nb
    else
       call push(ws%mid, nmid, nb)
    endif
 enddo
 ! the leaves kept whole for the grad-h pass: every near one again
 near%n = nnear
 do jf = nwalk + 1, nmid
    call push(near%nodes, near%n, ws%mid(jf))
 enddo
 ! mid leaves: the multipole for all if every computed particle may take it, else the pairs
 nmidpart = 0
 do jf = 1, nmid
    nb = ws%mid(jf)
    b = nm%com(:,nb) - c
    d = norm2(b)
    if (a_leaf*nm%size(nb) < tree_accuracy*(d - sa)) then
       multipole = .true.
    elseif (a_leaf*nm%size(nb) >= tree_accuracy*(d + sa)) then
       multipole = .false.
    else
       multipole = (a_leaf*nm%size(nb))**2 < tree_accuracy**2*least_distance2(non, ox, oy, oz, b)
    endif
    if (multipole) then
       call push(ws%far, nclose, nb)
    else
       nmidpart = nmidpart + 1
       ws%mid(nmidpart) = nb
    endif
 enddo
 call gather_sources(ts, c, ws%mid, nmidpart, ws%direct)
 call gather_sources(ts, c, near%nodes, nnear, ws%close)
 ! the nodes evaluated at each particle, as single-precision offsets from c, for far_sum
 do jf = 1, nclose
    nb = ws%far(jf)
    ws%fnode(jf, 1:3) = real(nm%com(:,nb) - c, sp)
    ws%fnode(jf, 4) = real(nm%mass(nb), sp)
    ws%fnode(jf, 5:10) = real(nm%quad(:,nb), sp)
 enddo
 call softened(0._dp, fa, pa, ia)     ! a particle's own kernel: potential and dphi/dh
 associate(direct => ws%direct, close => ws%close, pairk => ws%pairk, inside => ws%inside)
    do ka = k1, k2
       i = ka - k1 + 1
       if (.not. on(i)) cycle
       xa = tree_position(ka)
       xs = real(xa - c, sp)
       call taylor_field(g0, p0, tt, dd, xa - c, g, p)
       call far_sum(nclose, size(ws%fnode, 1), ws%fnode, xs, g, p)
       p = p + pmass*pa/ts%h(ka)
       zsum = pmass*ia/ts%h(ka)**2
       call newtonian_sum(direct%n, direct%x, direct%y, direct%z, xs, pmass, g, p)
       call near_sum(close%n, close%x, close%y, close%z, close%hr2, real(ts%hr2(ka), sp), xs, pmass, g, p, inside)
       ! the softened pairs: packed without a branch (every candidate written, the count
       ! advanced for those inside, other than the particle itself)
       npair(i) = 0
       do j = 1, close%n
          pairk(npair(i) + 1, i) = close%k(j)
          npair(i) = npair(i) + merge(inside(j), 0, close%k(j) /= ka)
       enddo
       call softened_sum(npair(i), pairk(:,i), ka, ts, pmass, g, p, zsum)
       a = tree_particle(ka)
       phi(a) = p
       gxyz(:,a) = g
       zeta(a) = -h(a)/(3._dp*rhostar(a))*zsum
    enddo
 end associate
 if (present(pairs)) call keep_pairs(k2 - k1 + 1, on, npair, ws%pairk, pairs)
end subroutine leaf_field

!> The softened pairs of a leaf's m particles, npair(i) tree positions in pairk(:,i) for those
!! computed (on), as its neighbour lists (leaf_neighbours_t; the others' lists are empty).
pure subroutine keep_pairs(m, on, npair, pairk, pairs)
 integer,                 intent(in)    :: m, npair(nleafmax), pairk(:,:)
 logical,                 intent(in)    :: on(nleafmax)
 type(leaf_neighbours_t), intent(inout) :: pairs
 integer :: i
 allocate(pairs%first(m + 1))
 pairs%first(1) = 1
 do i = 1, m
    pairs%first(i + 1) = pairs%first(i)
    if (on(i)) pairs%first(i + 1) = pairs%first(i) + npair(i)
 enddo
 allocate(pairs%nbr(pairs%first(m + 1) - 1))
 do i = 1, m
    if (on(i)) pairs%nbr(pairs%first(i):pairs%first(i+1)-1) = pairk(1:npair(i), i)
 enddo
end subroutine keep_pairs

!> The particles of the leaves nodes(1:nnodes) as single-precision offsets from c, with their
!! (R h)^2 and tree positions, into src (sources_t; its arrays hold every particle of the tree).
subroutine gather_sources(ts, c, nodes, nnodes, src)
 type(tree_soa_t),     intent(in)  :: ts
 real(dp),             intent(in)  :: c(3)
 integer, allocatable, intent(in)  :: nodes(:)
 integer,              intent(in)  :: nnodes
 type(sources_t),      intent(inout) :: src
 integer :: js, kb, kb1, kb2, j
 j = 0
 do js = 1, nnodes
    call node_range(nodes(js), kb1, kb2)
    do kb = kb1, kb2
       j = j + 1
       src%x(j) = real(ts%x(kb) - c(1), sp)
       src%y(j) = real(ts%y(kb) - c(2), sp)
       src%z(j) = real(ts%z(kb) - c(3), sp)
       src%hr2(j) = real(ts%hr2(kb), sp)
       src%k(j) = kb
    enddo
 enddo
 src%n = j
end subroutine gather_sources

!> Add the monopole and quadrupole field (module header) at xa of nf nodes, node(j, :) =
!! (centre of mass, mass, quadrupole xx, xy, xz, yy, yz, zz) for j <= nf (ld >= nf rows held),
!! positions as single-precision offsets from one centre (module header).
subroutine far_sum(nf, ld, node, xa, g, p)
 integer,  intent(in)    :: nf, ld
 real(sp), intent(in)    :: node(ld, 10), xa(3)
 real(dp), intent(inout) :: g(3), p
 real(sp) :: gx, gy, gz, pp, dx, dy, dz, rinv, rinv2, rinv5, qx, qy, qz, dqd, mr3
 integer  :: j
 gx = 0._sp
 gy = 0._sp
 gz = 0._sp
 pp = 0._sp
 !$omp simd reduction(+:gx, gy, gz, pp) private(dx, dy, dz, rinv, rinv2, rinv5, qx, qy, qz, dqd, mr3)
 do j = 1, nf
    dx = xa(1) - node(j, 1)
    dy = xa(2) - node(j, 2)
    dz = xa(3) - node(j, 3)
    rinv = 1._sp/sqrt(dx*dx + dy*dy + dz*dz)
    rinv2 = rinv*rinv
    rinv5 = rinv2*rinv2*rinv
    qx = node(j, 5)*dx + node(j, 6)*dy + node(j, 7)*dz
    qy = node(j, 6)*dx + node(j, 8)*dy + node(j, 9)*dz
    qz = node(j, 7)*dx + node(j, 9)*dy + node(j, 10)*dz
    dqd = dx*qx + dy*qy + dz*qz
    pp = pp - node(j, 4)*rinv - 0.5_sp*dqd*rinv5
    mr3 = node(j, 4)*rinv*rinv2 + 2.5_sp*dqd*rinv2*rinv5
    gx = gx - mr3*dx + qx*rinv5
    gy = gy - mr3*dy + qy*rinv5
    gz = gz - mr3*dz + qz*rinv5
 enddo
 g = g + real([gx, gy, gz], dp)
 p = p + real(pp, dp)
end subroutine far_sum

!> Add the Newtonian pull and potential at xa of m particles at x, y, z (each of mass pmass),
!! positions as single-precision offsets from one centre (module header).
subroutine newtonian_sum(m, x, y, z, xa, pmass, g, p)
 integer,  intent(in)    :: m
 real(sp), intent(in)    :: x(m), y(m), z(m), xa(3)
 real(dp), intent(in)    :: pmass
 real(dp), intent(inout) :: g(3), p
 real(sp) :: gx, gy, gz, pp, dx, dy, dz, rinv, rinv3
 integer  :: j, j0
 do j0 = 1, m, nblock          ! single-precision sums over blocks, added in double
    gx = 0._sp
    gy = 0._sp
    gz = 0._sp
    pp = 0._sp
    !$omp simd reduction(+:gx, gy, gz, pp) private(dx, dy, dz, rinv, rinv3)
    do j = j0, min(j0 + nblock - 1, m)
       dx = xa(1) - x(j)
       dy = xa(2) - y(j)
       dz = xa(3) - z(j)
       rinv = 1._sp/sqrt(dx*dx + dy*dy + dz*dz)
       rinv3 = rinv*rinv*rinv
       pp = pp + rinv
       gx = gx + rinv3*dx
       gy = gy + rinv3*dy
       gz = gz + rinv3*dz
    enddo
    g = g - pmass*real([gx, gy, gz], dp)
    p = p - pmass*real(pp, dp)
 enddo
end subroutine newtonian_sum

!> The same for the m particles of a leaf near the particle at xa ((R h)^2 = ha2r; the
!! particles' own hr2): the pulls of those outside both kernels only, the others (the particle
!! itself among them) masked and flagged in inside (1; 0 if outside) for the softened sum.
!! (newtonian_sum is this loop without the mask, kept apart because it is the gravity's largest
!! loop: the two as one masked loop made the 1e5 star's step 26.1-27.6 against 22.4-25.1 us a
!! particle-step, one thread, alternated.)
subroutine near_sum(m, x, y, z, hr2, ha2r, xa, pmass, g, p, inside)
 integer,  intent(in)    :: m
 real(sp), intent(in)    :: x(m), y(m), z(m), hr2(m), ha2r, xa(3)
 real(dp), intent(in)    :: pmass
 real(dp), intent(inout) :: g(3), p
 integer,  intent(out)   :: inside(m)
 real(sp) :: gx, gy, gz, pp, dx, dy, dz, r2, rinv, rinv3, outside
 integer  :: j, j0
 do j0 = 1, m, nblock
    gx = 0._sp
    gy = 0._sp
    gz = 0._sp
    pp = 0._sp
    !$omp simd reduction(+:gx, gy, gz, pp) private(dx, dy, dz, r2, rinv, rinv3, outside)
    do j = j0, min(j0 + nblock - 1, m)
       dx = xa(1) - x(j)
       dy = xa(2) - y(j)
       dz = xa(3) - z(j)
       r2 = dx*dx + dy*dy + dz*dz
       outside = 0.5_sp + sign(0.5_sp, r2 - max(ha2r, hr2(j)))   ! 1 outside both kernels, else 0
       inside(j) = 1 - int(outside)
       rinv = outside/sqrt(r2 + (1._sp - outside))                ! no branch: it vectorises
       rinv3 = rinv*rinv*rinv
       pp = pp + rinv
       gx = gx + rinv3*dx
       gy = gy + rinv3*dy
       gz = gz + rinv3*dz
    enddo
    g = g - pmass*real([gx, gy, gz], dp)
    p = p - pmass*real(pp, dp)
 enddo
end subroutine near_sum

!> Add the softened pairs (module header) of the particle at tree position ka with the particles
!! at tree positions pk(1:m), in double precision: the kernel-softened pull and potential to g
!! and p, dphi/dh to zsum; the softening functions of up to nchunk pairs at once (softened_many),
!! in fixed-size local arrays (arrays sized by m would be allocated on the heap at every call).
!! The 1/h of the tree (ts%h1) and one 1/r a pair leave a single division a pair here: with a
!! division for each quotient, these pairs cost what twenty Newtonian pulls did.
subroutine softened_sum(m, pk, ka, ts, pmass, g, p, zsum)
 integer,          intent(in)    :: m, pk(:), ka
 type(tree_soa_t), intent(in)    :: ts
 real(dp),         intent(in)    :: pmass
 real(dp),         intent(inout) :: g(3), p, zsum
 integer, parameter :: nchunk = 64
 real(dp) :: dx(nchunk), dy(nchunk), dz(nchunk), rinv(nchunk), qa(nchunk), qb(nchunk), hb1(nchunk)
 real(dp) :: fa(nchunk), pa(nchunk), ia(nchunk), fb(nchunk), pb(nchunk), ib(nchunk)
 real(dp) :: ha1, r, f, gx, gy, gz, pp, zz
 integer  :: j, j0, mc, kb
 ha1 = ts%h1(ka)
 gx = 0._dp
 gy = 0._dp
 gz = 0._dp
 pp = 0._dp
 zz = 0._dp
 do j0 = 0, m - 1, nchunk
    mc = min(nchunk, m - j0)
    do j = 1, mc
       kb = pk(j0 + j)
       dx(j) = ts%x(ka) - ts%x(kb)
       dy(j) = ts%y(ka) - ts%y(kb)
       dz(j) = ts%z(ka) - ts%z(kb)
       hb1(j) = ts%h1(kb)
    enddo
    !$omp simd private(r)
    do j = 1, mc
       rinv(j) = 1._dp/sqrt(dx(j)*dx(j) + dy(j)*dy(j) + dz(j)*dz(j))
       r = (dx(j)*dx(j) + dy(j)*dy(j) + dz(j)*dz(j))*rinv(j)
       qa(j) = r*ha1
       qb(j) = r*hb1(j)
    enddo
    call softened_many(mc, qa, fa, pa, ia)
    call softened_many(mc, qb, fb, pb, ib)
    !$omp simd private(f) reduction(+:gx, gy, gz, pp, zz)
    do j = 1, mc
       f = (fa(j)*ha1*ha1 + fb(j)*hb1(j)*hb1(j))*rinv(j)
       gx = gx + f*dx(j)
       gy = gy + f*dy(j)
       gz = gz + f*dz(j)
       pp = pp + pa(j)*ha1 + pb(j)*hb1(j)
       zz = zz + ia(j)
    enddo
 enddo
 g = g - 0.5_dp*pmass*[gx, gy, gz]
 p = p + 0.5_dp*pmass*pp
 zsum = zsum + pmass*ha1*ha1*zz
end subroutine softened_sum

!> The least squared distance of the m points (ox, oy, oz) from b.
pure real(dp) function least_distance2(m, ox, oy, oz, b) result(d2min)
 integer,  intent(in) :: m
 real(dp), intent(in) :: ox(m), oy(m), oz(m), b(3)
 integer :: i
 d2min = huge(1._dp)
 do i = 1, m
    d2min = min(d2min, (ox(i) - b(1))**2 + (oy(i) - b(2))**2 + (oz(i) - b(3))**2)
 enddo
end function least_distance2

!> True if no particle of node nb is within kernel reach of a particle at xa with smoothing
!! length ha (R max(ha, hmax of the node)).
pure logical function beyond_kernels(nm, nb, xa, ha)
 type(node_moments_t), intent(in) :: nm
 integer,              intent(in) :: nb
 real(dp),             intent(in) :: xa(3), ha
 real(dp) :: dx(3)
 dx = xa - nm%com(:,nb)
 beyond_kernels = dx(1)*dx(1) + dx(2)*dx(2) + dx(3)*dx(3) > (nm%size(nb) + radkern*max(ha, nm%hmax(nb)))**2
end function beyond_kernels

!> Add a softened pair at separation dx (|dx| = r) to g, p and the zeta sum (module header).
pure subroutine add_softened_pair(dx, r, ha, hb, pmass, g, p, zsum)
 real(dp), intent(in)    :: dx(3), r, ha, hb, pmass
 real(dp), intent(inout) :: g(3), p, zsum
 real(dp) :: fa, pa, ia, fb, pb, ib
 call softened(r/ha, fa, pa, ia)
 call softened(r/hb, fb, pb, ib)
 g = g - 0.5_dp*pmass*(fa/ha**2 + fb/hb**2)*dx/r
 p = p + 0.5_dp*pmass*(pa/ha + pb/hb)
 zsum = zsum + pmass*ia/ha**2
end subroutine add_softened_pair

!> The particle b at tree position kb, its separation dx = xa - x_b and |dx|^2.
pure subroutine pair_at(kb, xa, b, dx, r2)
 integer,  intent(in)  :: kb
 real(dp), intent(in)  :: xa(3)
 integer,  intent(out) :: b
 real(dp), intent(out) :: dx(3), r2
 b = tree_particle(kb)
 dx = xa - tree_position(kb)
 r2 = dot_product(dx, dx)
end subroutine pair_at

!> The field at c of nf nodes (far_sum's), node(j, :) = (c - centre of mass, mass,
!! quadrupole xx, xy, xz, yy, yz, zz) for j <= nf (ld >= nf rows held): g0, p0, its gradient t_ij = d g_i/dx_j (monopole and
!! quadrupole; xx, xy, xz, yy, yz, zz) and the monopole's second gradient d_ijk = d^2 g_i/dx_j dx_k
!! (xxx, xxy, xxz, xyy, xyz, xzz, yyy, yyz, yzz, zzz), x the offset and r = |x|:
!!   t_ij = (3 m/r^5 + 35/2 xQx/r^9) x_i x_j - (m/r^3 + 5/2 xQx/r^7) delta_ij + Q_ij/r^5
!!          - 5 ((Qx)_i x_j + (Qx)_j x_i)/r^7,
!!   d_ijk = 3 m (delta_ij x_k + delta_ik x_j + delta_jk x_i)/r^5 - 15 m x_i x_j x_k/r^7.
!! One vectorised loop over the nodes (the sums reordered: round-off).
subroutine expansion_sum(nf, ld, node, g0, p0, t, d)
 integer,  intent(in)  :: nf, ld
 real(dp), intent(in)  :: node(ld, 10)
 real(dp), intent(out) :: g0(3), p0, t(6), d(10)
 real(dp) :: x, y, z, m, qx, qy, qz, xqx, rinv, rinv2, rinv3, rinv5, rinv7, aa, bb, a3, b15
 real(dp) :: gx, gy, gz, pp, t1, t2, t3, t4, t5, t6, d1, d2, d3, d4, d5, d6, d7, d8, d9, d10
 integer  :: j
 gx = 0._dp; gy = 0._dp; gz = 0._dp; pp = 0._dp
 t1 = 0._dp; t2 = 0._dp; t3 = 0._dp; t4 = 0._dp; t5 = 0._dp; t6 = 0._dp
 d1 = 0._dp; d2 = 0._dp; d3 = 0._dp; d4 = 0._dp; d5 = 0._dp
 d6 = 0._dp; d7 = 0._dp; d8 = 0._dp; d9 = 0._dp; d10 = 0._dp
 !$omp simd reduction(+:gx, gy, gz, pp, t1, t2, t3, t4, t5, t6, d1, d2, d3, d4, d5, d6, d7, d8, d9, d10) &
 !$omp private(x, y, z, m, qx, qy, qz, xqx, rinv, rinv2, rinv3, rinv5, rinv7, aa, bb, a3, b15)
 do j = 1, nf
    x = node(j, 1)
    y = node(j, 2)
    z = node(j, 3)
    m = node(j, 4)
    qx = node(j, 5)*x + node(j, 6)*y + node(j, 7)*z
    qy = node(j, 6)*x + node(j, 8)*y + node(j, 9)*z
    qz = node(j, 7)*x + node(j, 9)*y + node(j, 10)*z
    xqx = x*qx + y*qy + z*qz
    rinv = 1._dp/sqrt(x*x + y*y + z*z)
    rinv2 = rinv*rinv
    rinv3 = rinv2*rinv
    rinv5 = rinv3*rinv2
    rinv7 = rinv5*rinv2
    pp = pp - m*rinv - 0.5_dp*xqx*rinv5
    gx = gx - m*rinv3*x + (qx - 2.5_dp*xqx*rinv2*x)*rinv5
    gy = gy - m*rinv3*y + (qy - 2.5_dp*xqx*rinv2*y)*rinv5
    gz = gz - m*rinv3*z + (qz - 2.5_dp*xqx*rinv2*z)*rinv5
    aa = 3._dp*m*rinv5 + 17.5_dp*xqx*rinv7*rinv2
    bb = -m*rinv3 - 2.5_dp*xqx*rinv7
    t1 = t1 + aa*x*x + bb + node(j, 5)*rinv5 - 10._dp*qx*x*rinv7
    t2 = t2 + aa*x*y + node(j, 6)*rinv5 - 5._dp*(qx*y + qy*x)*rinv7
    t3 = t3 + aa*x*z + node(j, 7)*rinv5 - 5._dp*(qx*z + qz*x)*rinv7
    t4 = t4 + aa*y*y + bb + node(j, 8)*rinv5 - 10._dp*qy*y*rinv7
    t5 = t5 + aa*y*z + node(j, 9)*rinv5 - 5._dp*(qy*z + qz*y)*rinv7
    t6 = t6 + aa*z*z + bb + node(j, 10)*rinv5 - 10._dp*qz*z*rinv7
    a3 = 3._dp*m*rinv5
    b15 = -15._dp*m*rinv7
    d1 = d1 + 3._dp*a3*x + b15*x*x*x
    d2 = d2 + a3*y + b15*x*x*y
    d3 = d3 + a3*z + b15*x*x*z
    d4 = d4 + a3*x + b15*x*y*y
    d5 = d5 + b15*x*y*z
    d6 = d6 + a3*x + b15*x*z*z
    d7 = d7 + 3._dp*a3*y + b15*y*y*y
    d8 = d8 + a3*z + b15*y*y*z
    d9 = d9 + a3*y + b15*y*z*z
    d10 = d10 + 3._dp*a3*z + b15*z*z*z
 enddo
 g0 = [gx, gy, gz]
 p0 = pp
 t = [t1, t2, t3, t4, t5, t6]
 d = [d1, d2, d3, d4, d5, d6, d7, d8, d9, d10]
end subroutine expansion_sum

!> The far field at c + dx from its Taylor coefficients about c (expansion_sum; module header).
pure subroutine taylor_field(g0, p0, t, d, dx, g, p)
 real(dp), intent(in)  :: g0(3), p0, t(6), d(10), dx(3)
 real(dp), intent(out) :: g(3), p
 real(dp) :: tdx(3), ddx(3), xx, yy, zz, xy, xz, yz
 xx = dx(1)*dx(1)
 yy = dx(2)*dx(2)
 zz = dx(3)*dx(3)
 xy = 2._dp*dx(1)*dx(2)
 xz = 2._dp*dx(1)*dx(3)
 yz = 2._dp*dx(2)*dx(3)
 tdx = [t(1)*dx(1) + t(2)*dx(2) + t(3)*dx(3), t(2)*dx(1) + t(4)*dx(2) + t(5)*dx(3), &
        t(3)*dx(1) + t(5)*dx(2) + t(6)*dx(3)]
 ddx = [d(1)*xx + d(4)*yy + d(6)*zz + d(2)*xy + d(3)*xz + d(5)*yz, &
        d(2)*xx + d(7)*yy + d(9)*zz + d(4)*xy + d(5)*xz + d(8)*yz, &
        d(3)*xx + d(8)*yy + d(10)*zz + d(5)*xy + d(6)*xz + d(9)*yz]
 g = g0 + tdx + 0.5_dp*ddx
 p = p0 - dot_product(g0, dx) - 0.5_dp*dot_product(dx, tdx) - dot_product(dx, ddx)/6._dp
end subroutine taylor_field

!> The grad-h terms for the particles of leaf ileaf (zeta of every particle known), over the
!! near leaves the field pass found for it.
subroutine leaf_gradh(ileaf, n, h, pmass, omega, nm, solve, gxyz, zeta, near)
 integer,              intent(in)    :: ileaf, n
 real(dp),             intent(in)    :: h(n), pmass, omega(n), zeta(n)
 type(node_moments_t), intent(in)    :: nm
 logical,              intent(in)    :: solve(n)
 real(dp),             intent(inout) :: gxyz(3,n)
 type(leaf_list_t),    intent(in)    :: near
 integer  :: k1, k2, ka, kb, a, b, jf, nb, kb1, kb2
 real(dp) :: xa(3), dx(3), r, r2, g(3)
 call node_range(leaf_node_of(ileaf), k1, k2)
 do ka = k1, k2
    a = tree_particle(ka)
    if (.not. solve(a)) cycle
    xa = tree_position(ka)
    g = 0._dp
    do jf = 1, near%n
       nb = near%nodes(jf)
       if (beyond_kernels(nm, nb, xa, h(a))) cycle
       call node_range(nb, kb1, kb2)
       do kb = kb1, kb2
          if (kb == ka) cycle
          call pair_at(kb, xa, b, dx, r2)
          if (r2 >= radkern*radkern*max(h(a), h(b))**2) cycle
          r = sqrt(r2)
          g = g - gradh_pair(r, h(a), h(b), zeta(a)/omega(a), zeta(b)/omega(b))*pmass*dx/r
       enddo
    enddo
    gxyz(:,a) = gxyz(:,a) + g
 enddo
end subroutine leaf_gradh

!> (1/2) [za dW/dr(r, ha) + zb dW/dr(r, hb)] of a pair (za = zeta_a/Omega_a; 3D kernel).
pure real(dp) function gradh_pair(r, ha, hb, za, zb)
 real(dp), intent(in) :: r, ha, hb, za, zb
 real(dp) :: f, dfa, dfb
 call get_kernel(r/ha, f, dfa)
 call get_kernel(r/hb, f, dfb)
 gradh_pair = 0.5_dp*cnormk*(za*dfa/ha**4 + zb*dfb/hb**4)
end function gradh_pair

!> The same field by direct summation over every pair (O(N^2); the reference of the tests).
subroutine get_gravity_direct(n, xyz, h, pmass, rhostar, omega, phi, gxyz, ierr)
 integer,  intent(in)  :: n
 real(dp), intent(in)  :: xyz(3,n), h(n), pmass, rhostar(n), omega(n)
 real(dp), intent(out) :: phi(n), gxyz(3,n)
 integer,  intent(out) :: ierr
 real(dp), allocatable :: zeta(:)
 real(dp) :: dx(3), r, fa, pa, ia, zsum
 integer  :: a, b
 phi = 0._dp
 gxyz = 0._dp
 call build_softening(ierr)
 if (ierr /= ierr_ok) return
 allocate(zeta(n))
 zeta = 0._dp
 !$omp parallel do default(none) schedule(dynamic, 16) shared(n, xyz, h, pmass, rhostar, phi, gxyz, zeta) &
 !$omp private(a, b, dx, fa, pa, ia, zsum)
 do a = 1, n
    if (h(a) <= 0._dp) cycle
    call softened(0._dp, fa, pa, ia)
    phi(a) = pmass*pa/h(a)
    zsum = pmass*ia/h(a)**2
    do b = 1, n
       if (b == a .or. h(b) <= 0._dp) cycle
       dx = xyz(:,a) - xyz(:,b)
       call add_softened_pair(dx, norm2(dx), h(a), h(b), pmass, gxyz(:,a), phi(a), zsum)
    enddo
    zeta(a) = -h(a)/(3._dp*rhostar(a))*zsum
 enddo
 !$omp end parallel do
 !$omp parallel do default(none) schedule(dynamic, 16) shared(n, xyz, h, pmass, omega, gxyz, zeta) &
 !$omp private(a, b, dx, r)
 do a = 1, n
    if (h(a) <= 0._dp) cycle
    do b = 1, n
       if (b == a .or. h(b) <= 0._dp) cycle
       dx = xyz(:,a) - xyz(:,b)
       r = norm2(dx)
       gxyz(:,a) = gxyz(:,a) - gradh_pair(r, h(a), h(b), zeta(a)/omega(a), zeta(b)/omega(b))*pmass*dx/r
    enddo
 enddo
 !$omp end parallel do
end subroutine get_gravity_direct

end module selfgravity
