!> SPH forces of relativistic hydrodynamics (LP19 Sec. 3-4): pressure,
!! artificial viscosity and artificial conductivity, and the rate of change of the energy
!! variable (entropy K or canonical energy e). Written for any metric (sqrt(-g), lapse, shift);
!! the metric source term is added separately (extern_gr).
!!
!! With A_a = (sqrt(-g)_a P_a + q_a)/(Omega_a rho*_a^2), F_ab(h) = dW/dr (<= 0), rhat = x_ab/|x_ab|:
!!   dp_a/dt = - sum_b m [A_a F_ab(h_a) + A_b F_ab(h_b)] rhat
!!   energy:  de_a/dt = - sum_b m [A_a (v_b.rhat) F_ab(h_a) + A_b (v_a.rhat) F_ab(h_b)] + L^cond_a
!!            (the v_b/v_a pairing makes sum_a m e_a exactly conserved, Rosswog 2010)
!!   entropy: dK_a/dt = (gamma - 1) rho_a^(1-gamma) U^0_a (L^visc_a + L^cond_a)
!! with q_a the viscous term of an approaching pair and L^visc_a = sum_b m q_a/rho*_a^2 ((v_a - v_b).rhat)
!! F_ab(h_a)/Omega_a >= 0 its heating (viscosity.f90: the variants and their signal speeds), and
!! the conductivity of e~ = alpha u/Gamma,
!!   L^cond_a = sum_b alpha_u v_sig^u (e~_a - e~_b) 1/2 m [F_ab(h_a)/(Omega_a rho*_a) + F_ab(h_b)/(Omega_b rho*_b)].
!! With the lapse-weighted density (density.f90: rho*_a = (1/phi_a) sum_b m phi_b W_ab(h_a)), the
!! same Lagrangian gives the pressure pairs the weights phi_b/phi_a and phi_a/phi_b and two terms
!! in the gradient of phi (derived in docs/theory.md):
!!   dp_a/dt += - grad phi_a S_a + A_a rho*_a grad phi_a/phi_a,   S_a = sum_b m (A_b/phi_b) W_ab(h_b),
!!   de_a/dt += - (v_a.grad phi_a) S_a + (A_a/phi_a) sum_b m W_ab(h_a) (v_b.grad phi_b),
!! the sums over b including b = a (W(0)); the two cancel to leading order, and sum_a m e_a stays
!! exactly conserved. Viscosity and conductivity are not weighted.
!! Self-gravity (selfgravity.f90), when switched on, adds its Newtonian acceleration g_a to
!! dp_a/dt and v_a.g_a to de_a/dt: the Newtonian force of the gas on itself in the coordinates
!! of the fixed metric, the approach of Tejeda et al. (2017, MNRAS 469, 4483), fair where the
!! gas's own field is weak (G M_*/(R_* c^2) ~ 1e-6 for a star) and the star small against the
!! scale on which the metric varies. Its grad-h terms, -sum_b m [c_a F_ab(h_a) + c_b F_ab(h_b)] rhat
!! with c = zeta/(2 Omega), are summed here with the pressure force, over the same pairs.
!! The per-particle quantities come from the metric cache and the equation of state (eos.f90), and
!! the neighbours from the neighbour loop's blocks (neighbours.f90).
!! The step is min_a of the Courant condition
!! C_cour h_a/max(v_sig, c_s) and the force condition C_force sqrt(h_a/|dp_a/dt|) (PHANTOM's, with
!! the momentum per baryon in place of the velocity: it stops a pressure jump from kicking cold
!! gas to a spurious Lorentz factor in one step; with |dp/dt|/(w Gamma) instead, MM problem 2
!! overshoots to p ~ 100 at the contact and the entropy goes negative).
module force
 use grsph_kinds,  only: dp
 use errors,       only: ierr_ok
 use kernel,       only: ndim, radkern, cnormk, get_kernel, kernel_many
 use eos,          only: sound_speed, entropy_factor
 use metric,       only: has_gravity
 use selfgravity,  only: use_selfgravity
 use metric_tools, only: unpack_metric, lapse_squared_from
 use metric_cache, only: metric_cache_t, slot
 use cons2prim,    only: ien_entropy
 use fluid_state,  only: fluid_t
 use density,      only: weighted_density, lapse_weight
 use viscosity,    only: alphau, alpha_av, reconstructing, signal_speed, projected_slopes, reconstruct_to_midpoint, &
                         conduction_speed, velocity_gradient
 use neighbours,   only: update_hmax, fetch_candidates, select_neighbours, listed_separations, leaf_count, &
                         leaf_range, leaf_hmax, tree_particle, tree_size, any_in_range, leaf_neighbours_t
 implicit none
 private
 ! What the pair sums need of each particle, packed in one column per particle so that a
 ! neighbour costs two cache lines, not one per array.
 integer, parameter :: jvn = 1        !< 1:3, normal-frame velocity V^i = (v^i + beta^i)/alpha
 integer, parameter :: jv = 4         !< 4:6, coordinate velocity v^i
 integer, parameter :: jcs = 7        !< sound speed
 integer, parameter :: jptil = 8      !< sqrt(-g) P/(Omega rho*^2)
 integer, parameter :: jwor = 9       !< w/(Omega rho*)
 integer, parameter :: jorho = 10     !< 1/(Omega rho*)
 integer, parameter :: jwrho = 11     !< w rho
 integer, parameter :: jetil = 12     !< e~ = alpha u/Gamma
 integer, parameter :: jpr = 13       !< P
 integer, parameter :: jgrad = 14     !< C_d/h^(d+1): F_ab = jgrad f'(q)
 integer, parameter :: jh1 = 15       !< 1/h
 integer, parameter :: jgh = 16       !< c = zeta/(2 Omega) of the self-gravity's grad-h terms
 integer, parameter :: nj = 16
 ! and, for the weighted density only, a second block: phi, 1/phi, grad phi
 integer, parameter :: kphi = 1, kphi1 = 2, kdphi = 3, nk = 5
 integer, parameter :: pass_gradient = 1, pass_force = 2
 ! force_on's scratch columns, one row per neighbour: r, q_a, q_b, the kernels f, f' of both sides,
 ! the projected slopes, the pressure pairs' weights
 integer, parameter :: w_r = 1, w_qa = 2, w_qb = 3, w_wa = 4, w_dwa = 5, w_wb = 6, w_dwb = 7, w_sa = 8, w_sb = 9
 integer, parameter :: w_ab = 10, w_ba = 11, nw = 11
 public :: get_force

contains

!> Forces fl%fxyz = dp/dt and fl%den = d(en)/dt of every live, unfixed particle (or of those with
!! active set: individual timesteps; the others keep theirs), from the primitive variables
!! (dens = rho, u, pr, w) and the density results (rhostar, omega, h), with the metric of the
!! cache mc, plus the self-gravity acceleration gself and its grad-h terms of coefficients gradh
!! (both empty without it). The tree of the last density call is reused (its h are
!! refreshed). dtcourant is min_a of c_cour h_a/v_sig,a and c_force sqrt(h_a/|f_a|), f_a with
!! gravity (module header), over the particles computed; dtpart, if present, each one's own.
!! With the timestep bins ibin (individual timesteps) present, the Saitoh & Makino (2009)
!! limiter's data are gathered in the same pass: ibin_neigh(a) = the largest bin among a's
!! neighbours, and ibin_wake(b) >= ibin(a) - 1 for every neighbour b of a computed particle a.
!! pairs, if present, are the computed particles' neighbours within either kernel, found on this
!! tree with these h (selfgravity.f90 keeps its softened pairs so): no pass searches the tree then.
subroutine get_force(fl, mc, gself, gradh, c_cour, c_force, dtcourant, ierr, ibad, active, dtpart, ibin, &
                     ibin_neigh, ibin_wake, pairs)
 type(fluid_t),        intent(inout) :: fl
 type(metric_cache_t), intent(in)    :: mc
 real(dp),             intent(in)    :: gself(:,:), gradh(:), c_cour, c_force
 real(dp),             intent(out)   :: dtcourant
 integer,              intent(out)   :: ierr, ibad
 logical,  intent(in),    optional   :: active(:)
 real(dp), intent(out),   optional   :: dtpart(:)
 integer,  intent(in),    optional   :: ibin(:)
 integer,  intent(out),   optional   :: ibin_neigh(:)
 integer,  intent(inout), optional   :: ibin_wake(:)
 type(leaf_neighbours_t), intent(in), optional :: pairs(:)
 real(dp), allocatable :: pj(:,:), pw(:,:), entfac(:), dvn(:,:,:), dtp(:)
 integer,  allocatable :: binj(:), bin_neigh(:), bin_wake(:)
 logical,  allocatable :: solve(:)
 type(leaf_neighbours_t), allocatable :: lnb(:)
 real(dp) :: alpha, betaup(3), gammaup(3,3), lorentz, a2, da2(3)
 integer  :: i, k, m, n, ntree
 logical  :: gravitating, limiting, weighted

 ierr = ierr_ok
 ibad = 0
 n = fl%n
 allocate(solve(n), dtp(n))
 solve = (fl%h > 0._dp)
 if (present(active)) solve = solve .and. active
 dtp = huge(1._dp)
 do k = 1, 3
    where (solve) fl%fxyz(k,:) = 0._dp
 enddo
 where (solve) fl%den = 0._dp
 ! in a gravitational field (the hole's or the gas's own) pressure gradients are hydrostatic:
 ! the conductivity must then see motion, not pressure jumps (viscosity.f90:conduction_speed)
 gravitating = has_gravity() .or. use_selfgravity
 ntree = tree_size()
 limiting = present(ibin)
 ! the limiter's bins in tree order and per particle (individual timesteps; else not read)
 if (limiting) then
    allocate(binj(max(ntree, 1)), bin_neigh(n), bin_wake(max(ntree, 1)))
 else
    allocate(binj(1), bin_neigh(1), bin_wake(1))
 endif
 binj = 0
 bin_neigh = 0
 bin_wake = 0
 if (limiting) then
    do k = 1, ntree               ! in tree order
       bin_wake(k) = ibin_wake(tree_particle(k))
    enddo
 endif
 ! the density's weights (density.f90) from the metric cache: alpha^2 of every particle at its
 ! position; its gradient is current for the particles computed (their steps end here, where
 ! the sub-steps left the derivatives), while a neighbour between its steps (individual
 ! timesteps) lends the gradient of its last step's end, read only by de/dt
 weighted = weighted_density()
 if (weighted) then
    allocate(pw(nk,max(ntree, 1)))
    !$omp parallel do default(none) shared(ntree, mc, pw) private(k, m, a2, da2)
    do k = 1, ntree
       m = slot(mc, tree_particle(k))
       call lapse_squared_from(mc%gcon(:,:,m), mc%dgcov(:,:,:,m), a2, da2)
       call lapse_weight(a2, da2, pw(kphi,k), pw(kdphi:kdphi+2,k))
       pw(kphi1,k) = 1._dp/pw(kphi,k)
    enddo
    !$omp end parallel do
 else
    allocate(pw(nk,1))
 endif
 ! per-particle quantities, once, in tree order (column k is particle tree_particle(k))
 allocate(pj(nj,max(ntree, 1)), entfac(n))
 entfac = 0._dp
 !$omp parallel do default(none) &
 !$omp shared(ntree, fl, mc, gradh, pj, entfac, ndim, cnormk, limiting, ibin, binj, use_selfgravity) &
 !$omp private(k, i, m, alpha, betaup, gammaup, lorentz)
 do k = 1, ntree
    i = tree_particle(k)
    m = slot(mc, i)
    call unpack_metric(mc%gcon(:,:,m), alpha, betaup, gammaup)
    pj(jvn:jvn+2,k) = (fl%vxyz(:,i) + betaup)/alpha
    pj(jv:jv+2,k) = fl%vxyz(:,i)
    lorentz = 1._dp/sqrt(1._dp - dot_product(pj(jvn:jvn+2,k), matmul(mc%gcov(1:3,1:3,m), pj(jvn:jvn+2,k))))
    pj(jcs,k) = sound_speed(fl%pr(i), fl%dens(i), fl%w(i))
    pj(jptil,k) = mc%sqrtg(m)*fl%pr(i)/(fl%omega(i)*fl%rhostar(i)**2)
    pj(jwor,k) = fl%w(i)/(fl%omega(i)*fl%rhostar(i))
    pj(jorho,k) = 1._dp/(fl%omega(i)*fl%rhostar(i))
    pj(jwrho,k) = fl%w(i)*fl%dens(i)
    pj(jetil,k) = alpha*fl%u(i)/lorentz
    pj(jpr,k) = fl%pr(i)
    pj(jgrad,k) = cnormk/fl%h(i)**(ndim + 1)
    pj(jh1,k) = 1._dp/fl%h(i)
    pj(jgh,k) = 0._dp
    if (use_selfgravity) pj(jgh,k) = gradh(i)   ! without self-gravity gradh is empty
    ! dK/dt = (gamma - 1) rho^(1-gamma) U^0 (L^visc + L^cond), U^0 = Gamma/alpha (entropy form only)
    if (fl%ien_type == ien_entropy) entfac(i) = entropy_factor(fl%dens(i), fl%pr(i), fl%en(i))*lorentz/alpha
    ! walls (fixed particles) take no steps: no bin for the limiter (PHANTOM skips boundary particles)
    if (limiting .and. fl%ifixed(i) == 0) binj(k) = ibin(i)
 enddo
 !$omp end parallel do
 call update_hmax(n, fl%h)
 if (present(pairs)) then
    call both_passes(pairs)
 elseif (reconstructing()) then
    ! the force neighbours found once for both passes
    allocate(lnb(leaf_count()))
    call force_neighbours(fl, pj, solve, lnb)
    call both_passes(lnb)
 else
    allocate(lnb(0))      ! each particle's neighbours found in the pass
    call both_passes(lnb)
 endif
 call add_gravity_and_force_step(fl, solve, gself, c_force, dtp)
 where (fl%h <= 0._dp) fl%den = 0._dp
 dtcourant = minval(dtp, mask=solve)
 if (present(dtpart)) dtpart = dtp
 if (limiting) then
    ibin_neigh = bin_neigh
    do k = 1, ntree
       ibin_wake(tree_particle(k)) = bin_wake(k)
    enddo
 endif

contains

 !> The force pass, and before it, with the reconstructed viscosity, the gradient pass for the
 !! computed particles and their neighbours (which need their gradients: reach); the computed
 !! particles' neighbours from lists if it has them (size 0: each particle's found in the pass).
subroutine both_passes(lists)
 type(leaf_neighbours_t), intent(in) :: lists(:)
 logical, allocatable :: reach(:)
 if (reconstructing()) then
    allocate(dvn(3,3,max(ntree, 1)))
    dvn = 0._dp
    call within_reach(lists, solve, reach)
    call pair_pass(pass_gradient, fl, reach, gravitating, weighted, pj, pw, entfac, dvn, c_cour, &
                    dtp, limiting, binj, bin_neigh, bin_wake, lists, solve)
 else
    allocate(dvn(3,3,1))   ! not read by the standard viscosity
 endif
 call pair_pass(pass_force, fl, solve, gravitating, weighted, pj, pw, entfac, dvn, c_cour, dtp, limiting, binj, &
                 bin_neigh, bin_wake, lists, solve)
end subroutine both_passes

end subroutine get_force

!> reach: the particles with solve set and every neighbour in their lists (one per leaf).
subroutine within_reach(lists, solve, reach)
 type(leaf_neighbours_t), intent(in) :: lists(:)
 logical,                 intent(in) :: solve(:)
 logical, allocatable,    intent(out) :: reach(:)
 logical, allocatable :: near(:)
 integer :: ileaf, k
 allocate(near(tree_size()))     ! in tree order
 near = .false.
 !$omp parallel do default(none) shared(lists, near) private(ileaf, k)
 do ileaf = 1, size(lists)
    if (.not. allocated(lists(ileaf)%first)) cycle
    do k = 1, size(lists(ileaf)%nbr)
       !$omp atomic write
       near(lists(ileaf)%nbr(k)) = .true.
    enddo
 enddo
 !$omp end parallel do
 reach = solve
 do k = 1, tree_size()
    if (near(k)) reach(tree_particle(k)) = .true.
 enddo
end subroutine within_reach

!> The force neighbours (within either kernel) of every particle with solve set, kept per leaf in
!! lnb for the two passes of the reconstructed viscosity.
subroutine force_neighbours(fl, pj, solve, lnb)
 type(fluid_t),           intent(in)    :: fl
 real(dp),                intent(in)    :: pj(:,:)
 logical,                 intent(in)    :: solve(:)
 type(leaf_neighbours_t), intent(inout) :: lnb(:)
 real(dp), allocatable :: xcand(:,:), rad2cand(:), dxnb(:,:), r2nb(:)
 integer,  allocatable :: cand(:), jnb(:), kept(:)
 integer :: ileaf, k, k1, k2, ncand, nnb, nkept, i
 logical :: exact
 !$omp parallel default(none) shared(fl, pj, solve, lnb, radkern) &
 !$omp private(cand, xcand, rad2cand, jnb, dxnb, r2nb, kept, ileaf, ncand, nnb, nkept, k, k1, k2, i, exact)
 allocate(cand(4096), xcand(3,4096), rad2cand(4096), jnb(4096), dxnb(3,4096), r2nb(4096), kept(4096))
 !$omp do schedule(dynamic, 2)
 do ileaf = 1, leaf_count()
    call leaf_range(ileaf, k1, k2)
    if (.not. any_in_range(solve, k1, k2)) cycle
    call fetch_candidates(ileaf, radkern*leaf_hmax(ileaf), .true., cand, xcand, ncand, exact, jnb, dxnb, r2nb, rad2cand)
    rad2cand(1:ncand) = (radkern/pj(jh1,cand(1:ncand)))**2
    allocate(lnb(ileaf)%first(k2 - k1 + 2))
    nkept = 0
    lnb(ileaf)%first(1) = 1
    do k = k1, k2
       i = tree_particle(k)
       if (solve(i)) then
          call select_neighbours(fl%xyz(:,i), (radkern*fl%h(i))**2, cand, xcand, rad2cand, ncand, exact, jnb, dxnb, &
                                 nnb, r2nb)
          call append(kept, nkept, jnb(1:nnb))
       endif
       lnb(ileaf)%first(k - k1 + 2) = nkept + 1
    enddo
    lnb(ileaf)%nbr = kept(1:nkept)
 enddo
 !$omp end do
 deallocate(cand, xcand, rad2cand, jnb, dxnb, r2nb, kept)
 !$omp end parallel
end subroutine force_neighbours

!> Add the self-gravity acceleration g to dp_i/dt of every computed (solve), unfixed particle, and
!! v.g to de/dt when the energy is evolved (e = -p_0 changes by v^i dp_i under a force on p_i:
!! the total sum m e + E_pot is then conserved; the entropy does not change), then fold the force
!! condition c_force sqrt(h/|dp/dt|) of the total into each particle's step dtp.
subroutine add_gravity_and_force_step(fl, solve, gself, c_force, dtp)
 type(fluid_t), intent(inout) :: fl
 logical,       intent(in)    :: solve(:)
 real(dp),      intent(in)    :: gself(:,:), c_force
 real(dp),      intent(inout) :: dtp(:)
 real(dp) :: fnorm
 integer  :: i
 !$omp parallel do default(none) shared(fl, solve, gself, c_force, dtp, use_selfgravity) private(i, fnorm)
 do i = 1, fl%n
    if (.not. solve(i) .or. fl%ifixed(i) /= 0) cycle
    if (use_selfgravity) then     ! (without it gself is empty)
       fl%fxyz(:,i) = fl%fxyz(:,i) + gself(:,i)
       if (fl%ien_type /= ien_entropy) fl%den(i) = fl%den(i) + dot_product(fl%vxyz(:,i), gself(:,i))
    endif
    fnorm = norm2(fl%fxyz(:,i))
    if (fnorm > 1.e-300_dp*fl%h(i)) dtp(i) = min(dtp(i), c_force*sqrt(fl%h(i)/fnorm))   ! h/|f| stays finite
 enddo
 !$omp end parallel do
end subroutine add_gravity_and_force_step

!> One pass over the computed particles (solve), leaf by leaf (OpenMP): pass_gradient fills dvn
!! with the velocity gradients (neighbours inside h_i), pass_force the forces, den and each
!! particle's Courant step in dtp (neighbours inside either kernel), and, when limiting, the
!! limiter's neighbour bins (get_force). Columns of pj, pw (weighted only), dvn, binj and bin_wake are tree
!! positions.
!! The particles with listed set take their neighbours from the lists lnb (of force_neighbours or
!! the self-gravity's pairs; of size leaf_count(); of size 0, the pass finds every particle's own): the force neighbours,
!! which for the gradient are a wider list than needed, but the kernel is zero beyond its support,
!! so the sum is the same. (The neighbour search was a third of the torus's force evaluation.)
subroutine pair_pass(pass, fl, solve, gravitating, weighted, pj, pw, entfac, dvn, c_cour, dtp, limiting, binj, &
                     bin_neigh, bin_wake, lnb, listed)
 integer,       intent(in)    :: pass
 type(fluid_t), intent(inout) :: fl
 logical,       intent(in)    :: solve(:), gravitating, weighted, limiting, listed(:)
 real(dp),      intent(in)    :: pj(:,:), pw(:,:), entfac(:), c_cour
 integer,       intent(in)    :: binj(:)
 real(dp),      intent(inout) :: dvn(:,:,:), dtp(:)
 integer,       intent(inout) :: bin_neigh(:), bin_wake(:)
 type(leaf_neighbours_t), intent(in)    :: lnb(:)
 real(dp), allocatable :: xcand(:,:), rad2cand(:), dxnb(:,:), r2nb(:), wk(:,:)
 integer,  allocatable :: cand(:), jnb(:)
 integer  :: i, ileaf, ncand, k, k1, k2, nnb, ntree, kk, j, binwake, m0, bw
 logical  :: exact, fetching, reading
 ntree = tree_size()
 !$omp parallel default(none) shared(pass, fl, solve, pj, pw, entfac, dvn, radkern, gravitating, ntree, c_cour, dtp) &
 !$omp shared(limiting, binj, bin_neigh, bin_wake, weighted, lnb, listed) &
 !$omp private(cand, xcand, rad2cand, jnb, dxnb, r2nb, wk, ileaf, ncand, nnb, k, k1, k2, i, exact, kk, j, binwake) &
 !$omp private(m0, fetching, reading, bw)
 allocate(cand(4096), xcand(3,4096), rad2cand(4096), jnb(4096), dxnb(3,4096), r2nb(4096), wk(4096,nw))
 !$omp do schedule(dynamic, 2)
 do ileaf = 1, leaf_count()
    call leaf_range(ileaf, k1, k2)
    if (.not. any_in_range(solve, k1, k2)) cycle
    reading = .false.
    if (size(lnb) > 0) reading = allocated(lnb(ileaf)%first)
    ! candidates for the particles not listed, in buffers that hold the lists too
    fetching = .not. reading
    if (reading) then
       fetching = any_in_range(solve, k1, k2, unless=listed)
       m0 = maxval(lnb(ileaf)%first(2:) - lnb(ileaf)%first(:k2-k1+1))
       if (m0 > size(jnb)) then
          deallocate(jnb, dxnb, r2nb, rad2cand)
          allocate(jnb(2*m0), dxnb(3,2*m0), r2nb(2*m0), rad2cand(2*m0))
       endif
       call grow_scratch(m0, wk)
    endif
    if (fetching) then
       ! the gradient needs only the own kernels of the leaf: no symmetric search
       call fetch_candidates(ileaf, radkern*leaf_hmax(ileaf), pass == pass_force, cand, xcand, ncand, exact, &
                             jnb, dxnb, r2nb, rad2cand)
       call grow_scratch(size(cand), wk)
       if (pass == pass_force) then
          rad2cand(1:ncand) = (radkern/pj(jh1,cand(1:ncand)))**2
       else
          rad2cand(1:ncand) = 0._dp     ! the gradient of i sums over its own kernel only
       endif
    endif
    do k = k1, k2
       i = tree_particle(k)
       if (.not. solve(i)) cycle
       if (pass == pass_force .and. fl%ifixed(i) /= 0) then
          fl%fxyz(:,i) = 0._dp
          fl%den(i) = 0._dp
          cycle
       endif
       if (reading .and. listed(i)) then
          m0 = lnb(ileaf)%first(k - k1 + 1)
          nnb = lnb(ileaf)%first(k - k1 + 2) - m0
          jnb(1:nnb) = lnb(ileaf)%nbr(m0:m0+nnb-1)
          call listed_separations(fl%xyz(:,i), nnb, jnb, dxnb)
       else
          call select_neighbours(fl%xyz(:,i), (radkern*fl%h(i))**2, cand, xcand, rad2cand, ncand, exact, jnb, dxnb, &
                                 nnb, r2nb)
       endif
       if (pass == pass_force) then
          call force_on(k, ntree, fl%pmass, fl%h(i), fl%rhostar(i), entfac(i), pj, weighted, size(pw, 2), pw, &
                        size(dvn, 3), dvn, nnb, jnb, dxnb, fl%ien_type, gravitating, c_cour, size(wk, 1), wk, &
                        fl%fxyz(:,i), fl%den(i), dtp(i))
          if (limiting) then
             ! Saitoh & Makino (2009): no neighbour more than one bin (a factor 2) slower
             ! (bin_wake in tree order; read first, so that only a raise takes the atomic update:
             ! updating every pair was 9 % of the torus's force pass)
             binwake = binj(k) - 1
             do kk = 1, nnb
                j = jnb(kk)
                bin_neigh(i) = max(bin_neigh(i), binj(j))
                !$omp atomic read
                bw = bin_wake(j)
                if (binwake > bw) then
                   !$omp atomic update
                   bin_wake(j) = max(bin_wake(j), binwake)
                endif
             enddo
          endif
       else
          call velocity_gradient(k, pj(jh1,k), nj, ntree, pj, jvn, nnb, jnb, dxnb, wk(:,w_qa), wk(:,w_wa), &
                                 wk(:,w_dwa), dvn(:,:,k))
       endif
    enddo
 enddo
 !$omp end do
 deallocate(cand, xcand, rad2cand, jnb, dxnb, r2nb, wk)
 !$omp end parallel
end subroutine pair_pass

!> The scratch columns wk of force_on grown to at least m rows.
pure subroutine grow_scratch(m, wk)
 integer,  intent(in)                 :: m
 real(dp), allocatable, intent(inout) :: wk(:,:)
 if (size(wk, 1) >= m) return
 deallocate(wk)
 allocate(wk(m,nw))
end subroutine grow_scratch

!> Append v to list(1:nlist), growing the list as needed.
pure subroutine append(list, nlist, v)
 integer, allocatable, intent(inout) :: list(:)
 integer,              intent(inout) :: nlist
 integer,              intent(in)    :: v(:)
 integer, allocatable :: tmp(:)
 if (nlist + size(v) > size(list)) then
    allocate(tmp(2*(nlist + size(v))))
    tmp(1:nlist) = list(1:nlist)
    call move_alloc(tmp, list)
 endif
 list(nlist+1:nlist+size(v)) = v
 nlist = nlist + size(v)
end subroutine append

!> The pair sums for the particle in tree position i over its nnb neighbours jnb (tree positions)
!! at separations dxnb (module header equations), and its Courant step dti;
!! dvn holds the velocity gradients of the reconstructed viscosity (nd = 1, unread, with the standard one);
!! pw the weights of the weighted density (npw = 1, unread, without). The sums run in vectorised loops
!! over the neighbours, with no branch: the kernel of each side is zero beyond its support (kernel_many),
!! and the viscosity of a pair that does not approach is masked out, not skipped (guarded so that its
!! unused terms stay finite). wk is scratch space of ldw >= nnb rows.
pure subroutine force_on(i, n, pmass, hi, rhostari, entfaci, pj, weighted, npw, pw, nd, dvn, nnb, jnb, dxnb, &
                         ien_type, gravitating, c_cour, ldw, wk, fi, deni, dti)
 integer,  intent(in)    :: i, n, npw, nd, nnb, jnb(nnb), ien_type, ldw
 real(dp), intent(in)    :: pmass, hi, rhostari, entfaci, pj(nj,n), pw(nk,npw), dvn(3,3,nd), dxnb(3,nnb), c_cour
 logical,  intent(in)    :: gravitating, weighted
 real(dp), intent(inout) :: wk(ldw,nw)
 real(dp), intent(out)   :: fi(3), deni, dti
 real(dp) :: vi(3), hi1, csi, gradi, da(3,3), phii, phi1i
 real(dp) :: fx, fy, fz, ghx, ghy, ghz, de, lvisc, lcond, vsigmax, sphi, svphi, gh(3), f, df, w0
 integer  :: j, kk

 csi = pj(jcs,i)
 vi = pj(jv:jv+2,i)
 hi1 = pj(jh1,i)
 ! the pair distances and both kernels (wk columns, named w_*)
 !$omp simd private(j)
 do kk = 1, nnb
    j = jnb(kk)
    wk(kk,w_r) = sqrt(dxnb(1,kk)**2 + dxnb(2,kk)**2 + dxnb(3,kk)**2)
    wk(kk,w_qa) = wk(kk,w_r)*hi1
    wk(kk,w_qb) = wk(kk,w_r)*pj(jh1,j)
 enddo
 call kernel_many(nnb, wk(1:nnb,w_qa), wk(1:nnb,w_wa), wk(1:nnb,w_dwa))
 call kernel_many(nnb, wk(1:nnb,w_qb), wk(1:nnb,w_wb), wk(1:nnb,w_dwb))
 ! the projected slopes rhat.D.rhat of the reconstruction (zero without it: no reconstruction)
 if (reconstructing()) then
    da = dvn(:,:,i)
    call projected_slopes(nnb, da, nd, dvn, jnb, dxnb, wk(1:nnb,w_r), wk(1:nnb,w_sa), wk(1:nnb,w_sb))
 else
    wk(1:nnb,w_sa) = 0._dp
    wk(1:nnb,w_sb) = 0._dp
 endif
 ! the weighted density's pair weights phi_b/phi_a, phi_a/phi_b and the sums of its grad phi terms
 ! (module header); W_ab(h) = jgrad f/h1
 sphi = 0._dp
 svphi = 0._dp
 if (weighted) then
    phii = pw(kphi,i)
    phi1i = pw(kphi1,i)
    gradi = pj(jgrad,i)
    !$omp simd private(j) reduction(+:sphi, svphi)
    do kk = 1, nnb
       j = jnb(kk)
       wk(kk,w_ab) = pw(kphi,j)*phi1i
       wk(kk,w_ba) = phii*pw(kphi1,j)
       sphi = sphi + pmass*pj(jptil,j)*pw(kphi1,j)*pj(jgrad,j)*wk(kk,w_wb)/pj(jh1,j)
       svphi = svphi + pmass*gradi*wk(kk,w_wa)/hi1*(pj(jv,j)*pw(kdphi,j) + pj(jv+1,j)*pw(kdphi+1,j) &
                                                   + pj(jv+2,j)*pw(kdphi+2,j))
    enddo
 else
    wk(1:nnb,w_ab) = 1._dp
    wk(1:nnb,w_ba) = 1._dp
 endif
 call pair_sums(nnb, pmass, pj(:,i), n, pj, jnb, dxnb, wk(1:nnb,w_r), wk(1:nnb,w_dwa), wk(1:nnb,w_dwb), &
                wk(1:nnb,w_sa), wk(1:nnb,w_sb), wk(1:nnb,w_ab), wk(1:nnb,w_ba), gravitating, &
                fx, fy, fz, ghx, ghy, ghz, de, lvisc, lcond, vsigmax)
 fi = [fx, fy, fz]
 gh = [ghx, ghy, ghz]
 if (weighted) then            ! the grad phi terms, with their b = a parts (module header)
    call get_kernel(0._dp, f, df)
    w0 = pmass*pj(jgrad,i)*f/hi1
    sphi = sphi + w0*pj(jptil,i)*pw(kphi1,i)
    svphi = svphi + w0*dot_product(vi, pw(kdphi:kdphi+2,i))
    fi = fi - sphi*pw(kdphi:kdphi+2,i) + pj(jptil,i)*rhostari*pw(kphi1,i)*pw(kdphi:kdphi+2,i)
    if (ien_type /= ien_entropy) then
       de = de - sphi*dot_product(vi, pw(kdphi:kdphi+2,i)) + pj(jptil,i)*pw(kphi1,i)*svphi
    endif
 endif
 if (use_selfgravity) then     ! the grad-h part of g: in dp/dt, and v.g in de/dt (see get_force)
    fi = fi + gh
    if (ien_type /= ien_entropy) de = de + dot_product(vi, gh)
 endif
 if (ien_type == ien_entropy) then
    deni = entfaci*(lvisc + lcond)
 else
    deni = de + lcond
 endif
 vsigmax = max(vsigmax, csi)
 dti = huge(1._dp)
 if (vsigmax > 0._dp) dti = c_cour*hi/vsigmax   ! cold gas at rest: no signal
end subroutine force_on

!> The pair loop of force_on, vectorised: for particle a (its column pa of pj) and its nnb
!! neighbours jnb at separations dx, r, with the kernel derivatives dfa = f'(q_a), dfb = f'(q_b),
!! the projected velocity slopes sa, sb of the reconstruction (zero without) and the pressure
!! pairs' weights wab = phi_b/phi_a, wba = phi_a/phi_b (one without): the sums of dp/dt (f*),
!! of the self-gravity's grad-h terms (gh*), of de/dt without its conductivity (de), the viscous
!! heating lvisc, the conductivity lcond, and the largest signal speed vsigmax. The viscosity of a
!! pair counts where it approaches in both frames (force_on), by a mask.
pure subroutine pair_sums(nnb, pmass, pa, n, pj, jnb, dx, r, dfa, dfb, sa, sb, wab, wba, gravitating, &
                          fx, fy, fz, ghx, ghy, ghz, de, lvisc, lcond, vsigmax)
 integer,  intent(in)  :: nnb, n, jnb(nnb)
 real(dp), intent(in)  :: pmass, pa(nj), pj(nj,n), dx(3,nnb), r(nnb), dfa(nnb), dfb(nnb), sa(nnb), sb(nnb)
 real(dp), intent(in)  :: wab(nnb), wba(nnb)
 logical,  intent(in)  :: gravitating
 real(dp), intent(out) :: fx, fy, fz, ghx, ghy, ghz, de, lvisc, lcond, vsigmax
 real(dp) :: rinv, ex, ey, ez, fa, fb, vstara, vstarb, vab, vsiga, vir, vjr, dvr, vra, vrb, vvis
 real(dp) :: gsa, gsb, dmom, vis, qa, qb, aterm, bterm, vsigu, qfaca, qfacb, vsva, vsvb
 logical  :: recon
 integer  :: kk, j
 fx = 0._dp
 fy = 0._dp
 fz = 0._dp
 ghx = 0._dp
 ghy = 0._dp
 ghz = 0._dp
 de = 0._dp
 lvisc = 0._dp
 lcond = 0._dp
 vsigmax = 0._dp
 qfaca = -0.5_dp*alpha_av*pa(jwor)     ! q_a/(Omega_a rho*_a^2) = qfaca vsig_a dmom
 qfacb = -0.5_dp*alpha_av
 recon = reconstructing()
 !$omp simd private(j, rinv, ex, ey, ez, fa, fb, vstara, vstarb, vab, vsiga, vir, vjr, dvr, vra, vrb, vvis) &
 !$omp private(gsa, gsb, dmom, vis, qa, qb, aterm, bterm, vsigu, vsva, vsvb) &
 !$omp reduction(+:fx, fy, fz, ghx, ghy, ghz, de, lvisc, lcond) reduction(max:vsigmax)
 do kk = 1, nnb
    j = jnb(kk)
    rinv = 1._dp/r(kk)
    ex = dx(1,kk)*rinv
    ey = dx(2,kk)*rinv
    ez = dx(3,kk)*rinv
    fa = pa(jgrad)*dfa(kk)
    fb = pj(jgrad,j)*dfb(kk)
    ! relativistic relative speed of the projected normal-frame velocities, and signal speed
    vstara = pa(jvn)*ex + pa(jvn+1)*ey + pa(jvn+2)*ez
    vstarb = pj(jvn,j)*ex + pj(jvn+1,j)*ey + pj(jvn+2,j)*ez
    vab = abs(vstara - vstarb)/(1._dp - vstara*vstarb)
    vsiga = signal_speed(vab, pa(jcs))
    vsigmax = max(vsigmax, vsiga)
    vir = pa(jv)*ex + pa(jv+1)*ey + pa(jv+2)*ez
    vjr = pj(jv,j)*ex + pj(jv+1,j)*ey + pj(jv+2,j)*ez
    dvr = (pa(jv) - pj(jv,j))*ex + (pa(jv+1) - pj(jv+1,j))*ey + (pa(jv+2) - pj(jv+2,j))*ez
    ! the viscosity (viscosity.f90: what it sees of V*_a, V*_b, and their relative speed, for its
    ! signal speeds), of a pair that approaches in the normal frame too: with a varying shift the
    ! two frames can disagree, and viscosity there would cool (a negative entropy in cold gas). The
    ! test is the same seen from b, so the pair force stays antisymmetric; in Minkowski it is dvr < 0.
    if (recon) then
       call reconstruct_to_midpoint(vstara, vstarb, r(kk), sa(kk), sb(kk), vra, vrb, vvis)
       vsva = signal_speed(vvis, pa(jcs))
       vsvb = signal_speed(vvis, pj(jcs,j))
    else                ! the pair's own speeds (what the reconstruction gives with zero slopes)
       vra = vstara
       vrb = vstarb
       vsva = vsiga
       vsvb = signal_speed(vab, pj(jcs,j))
    endif
    gsa = 1._dp/sqrt(max(1._dp - vra*vra, tiny(1._dp)))
    gsb = 1._dp/sqrt(max(1._dp - vrb*vrb, tiny(1._dp)))
    dmom = gsa*vra - gsb*vrb
    vis = merge(1._dp, 0._dp, dvr < 0._dp)*merge(1._dp, 0._dp, dmom < 0._dp)
    qa = qfaca*vsva*dmom*vis
    qb = qfacb*pj(jwor,j)*vsvb*dmom*vis
    lvisc = lvisc + pmass*qa*dvr*fa
    aterm = pa(jptil)*wab(kk) + qa
    bterm = pj(jptil,j)*wba(kk) + qb
    fx = fx - pmass*(aterm*fa + bterm*fb)*ex
    fy = fy - pmass*(aterm*fa + bterm*fb)*ey
    fz = fz - pmass*(aterm*fa + bterm*fb)*ez
    ghx = ghx - pmass*(pa(jgh)*fa + pj(jgh,j)*fb)*ex
    ghy = ghy - pmass*(pa(jgh)*fa + pj(jgh,j)*fb)*ey
    ghz = ghz - pmass*(pa(jgh)*fa + pj(jgh,j)*fb)*ez
    de = de - pmass*(aterm*vjr*fa + bterm*vir*fb)
    if (gravitating) then
       vsigu = vab
    else
       vsigu = conduction_speed(pa(jpr), pj(jpr,j), pa(jwrho), pj(jwrho,j))
    endif
    lcond = lcond + alphau*vsigu*(pa(jetil) - pj(jetil,j))*0.5_dp*pmass*(fa*pa(jorho) + fb*pj(jorho,j))
 enddo
end subroutine pair_sums

end module force
