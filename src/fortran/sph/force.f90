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
!! Viscosity, for approaching pairs only, on the projected normal-frame velocities
!! V* = V.rhat, V^i = (v^i + beta^i)/alpha, Gamma* = (1 - V*^2)^(-1/2):
!!   v_ab = |V*_a - V*_b|/(1 - V*_a V*_b),  v_sig,a = (beta v_ab + c_s,a)/(1 + beta v_ab c_s,a),
!!   q_a = -1/2 rho*_a alpha_AV v_sig,a w_a (Gamma*_a V*_a - Gamma*_b V*_b),
!!   L^visc_a = sum_b m q_a/rho*_a^2 ((v_a - v_b).rhat) F_ab(h_a)/Omega_a  (>= 0).
!! Conductivity of e~ = alpha u/Gamma:
!!   L^cond_a = sum_b alpha_u v_sig^u (e~_a - e~_b) 1/2 m [F_ab(h_a)/(Omega_a rho*_a) + F_ab(h_b)/(Omega_b rho*_b)],
!!   v_sig^u = min(1, sqrt(2|P_a - P_b|/(w_a rho_a + w_b rho_b))) in Minkowski (LP19 eq. 60),
!!   v_sig^u = v_ab in curved spacetime (eq. 61).
!! Reconstructed viscosity (viscosity = 'reconstructed'; Frontiere et al. 2017, Rosswog 2020): V*_a
!! and V*_b above are first carried to the pair midpoint with each particle's linear-exact velocity
!! gradient D (D = S M^-1, S_ik = sum_b (V_b - V_a)^i x_ab^k F_ab(h_a)/r, M_jk = -sum_b x_ab^j x_ab^k
!! F_ab(h_a)/r), limited by van Leer's limiter of the projected slopes s = rhat.D.rhat:
!!   V*_a -> V*_a - 1/2 phi |x_ab| s_a,  V*_b -> V*_b + 1/2 phi |x_ab| s_b,
!!   phi = min(1, 4 s_a s_b/(s_a + s_b)^2) if s_a s_b > 0, else 0,
!! and v_ab in the viscosity's signal speeds is their relative speed too (the Courant step keeps the
!! pair's), so that a linear velocity field (a smooth shear) meets no viscosity and particle noise and
!! shocks do; the pair must approach in the actual velocities as well, which keeps the heating >= 0.
!! beta = 1 is LP19's signal speed. The step is min_a of the Courant condition
!! C_cour h_a/max(v_sig, c_s) and the force condition C_force sqrt(h_a/|dp_a/dt|) (PHANTOM's, with
!! the momentum per baryon in place of the velocity: it stops a pressure jump from kicking cold
!! gas to a spurious Lorentz factor in one step; with |dp/dt|/(w Gamma) instead, MM problem 2
!! overshoots to p ~ 100 at the contact and the entropy goes negative).
module force
 use grsph_kinds, only: dp, i1
 use errors,      only: ierr_ok, ierr_bad_param, first_error
 use kernel,      only: ndim, radkern, radkern2, cnormk, get_kernel
 use boundary,    only: min_image
 use eos,         only: gamma
 use metric,      only: get_metric, has_gravity
 use metric_tools, only: unpack_metric
 use cons2prim,   only: ien_entropy
 use timestep,    only: c_force
 use linklist,    only: update_hmax, leaf_candidates, nleaves, leaf_node, node_istart, node_iend, iorder, leaf_hmax, &
                        npart_tree
 implicit none
 private
 real(dp), public, protected :: alpha_av = 1._dp   !< viscosity parameter (PHANTOM's alpha)
 real(dp), public, protected :: alphau = 0.1_dp    !< conductivity parameter
 real(dp), public, protected :: beta_av = 1._dp    !< factor on v_ab in the signal speed
 real(dp), public, protected :: c_cour = 0.3_dp    !< Courant factor
 integer,  public, parameter :: ivisc_standard = 0, ivisc_reconstructed = 1
 integer,  public, parameter :: viscosity_ids(2) = [ivisc_standard, ivisc_reconstructed]
 integer,  public, protected :: ivisc = ivisc_standard   !< which velocity jump the viscosity sees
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
 integer, parameter :: nj = 15
 integer, parameter :: pass_gradient = 1, pass_force = 2
 public :: set_force_params, get_force

contains

!> Dissipation parameters (alpha, alphau, beta >= 0), the Courant factor (0 < C_cour <= 1) and the
!! viscosity's velocity jump (ivisc_standard or ivisc_reconstructed).
subroutine set_force_params(alpha_in, alphau_in, beta_in, c_cour_in, ivisc_in, ierr)
 real(dp), intent(in)  :: alpha_in, alphau_in, beta_in, c_cour_in
 integer,  intent(in)  :: ivisc_in
 integer,  intent(out) :: ierr
 ierr = ierr_ok
 if (.not.(alpha_in >= 0._dp .and. alphau_in >= 0._dp .and. beta_in >= 0._dp) .or. &
     .not.(c_cour_in > 0._dp .and. c_cour_in <= 1._dp) .or. &
     .not. any(viscosity_ids == ivisc_in)) then
    ierr = ierr_bad_param
    return
 endif
 alpha_av = alpha_in
 alphau = alphau_in
 beta_av = beta_in
 c_cour = c_cour_in
 ivisc = ivisc_in
end subroutine set_force_params

!> Forces fxyz = dp/dt and den = d(en)/dt of every live, unfixed particle, from the primitive
!! variables (dens = rho, u, pr, w) and the density results (rhostar, omega, h). The tree of
!! the last density call is reused (its h are refreshed). dtcourant is the Courant step.
subroutine get_force(n, xyz, vxyz, h, pmass, rhostar, omega, dens, u, pr, w, ifixed, ien_type, &
                     fxyz, den, dtcourant, ierr, ibad)
 integer,     intent(in)  :: n, ien_type
 real(dp),    intent(in)  :: xyz(3,n), vxyz(3,n), h(n), pmass, rhostar(n), omega(n), dens(n), u(n), pr(n), w(n)
 integer(i1), intent(in)  :: ifixed(n)
 real(dp),    intent(out) :: fxyz(3,n), den(n), dtcourant
 integer,     intent(out) :: ierr, ibad
 real(dp), allocatable :: pj(:,:), entfac(:), dvn(:,:,:)
 integer,  allocatable :: ierrs(:)
 real(dp) :: gcov(0:3,0:3), gcon(0:3,0:3), alpha, betaup(3), gammaup(3,3), lorentz, dtmin, sqrtg
 integer  :: i, k
 logical  :: curved

 ierr = ierr_ok
 ibad = 0
 fxyz = 0._dp
 den = 0._dp
 curved = has_gravity()
 ! per-particle quantities, once, in tree order (column k is particle iorder(k))
 allocate(pj(nj,max(npart_tree, 1)), entfac(n), ierrs(n))
 ierrs = ierr_ok
 entfac = 0._dp
 !$omp parallel do default(none) shared(npart_tree, iorder, xyz, vxyz, h, rhostar, omega, dens, pr, w, u, pj, entfac, &
 !$omp gamma, ierrs, ndim, cnormk) private(k, i, gcov, gcon, alpha, betaup, gammaup, lorentz, sqrtg)
 do k = 1, npart_tree
    i = iorder(k)
    pj(:,k) = 0._dp
    call get_metric(xyz(:,i), gcov, gcon, sqrtg, ierrs(i))
    if (ierrs(i) /= ierr_ok) cycle
    call unpack_metric(gcon, alpha, betaup, gammaup)
    pj(jvn:jvn+2,k) = (vxyz(:,i) + betaup)/alpha
    pj(jv:jv+2,k) = vxyz(:,i)
    lorentz = 1._dp/sqrt(1._dp - dot_product(pj(jvn:jvn+2,k), matmul(gcov(1:3,1:3), pj(jvn:jvn+2,k))))
    pj(jcs,k) = sqrt(gamma*pr(i)/(dens(i)*w(i)))
    pj(jptil,k) = sqrtg*pr(i)/(omega(i)*rhostar(i)**2)
    pj(jwor,k) = w(i)/(omega(i)*rhostar(i))
    pj(jorho,k) = 1._dp/(omega(i)*rhostar(i))
    pj(jwrho,k) = w(i)*dens(i)
    pj(jetil,k) = alpha*u(i)/lorentz
    pj(jpr,k) = pr(i)
    pj(jgrad,k) = cnormk/h(i)**(ndim + 1)
    pj(jh1,k) = 1._dp/h(i)
    ! dK/dt = (gamma - 1) rho^(1-gamma) U^0 (L^visc + L^cond), U^0 = Gamma/alpha
    entfac(i) = (gamma - 1._dp)*dens(i)**(1._dp - gamma)*lorentz/alpha
 enddo
 !$omp end parallel do
 call first_error(ierrs, ierr, ibad)
 if (ierr /= ierr_ok) return
 call update_hmax(n, h)
 dtmin = huge(1._dp)
 if (ivisc == ivisc_reconstructed) then
    allocate(dvn(3,3,max(npart_tree, 1)))
    call pair_pass(pass_gradient, n, xyz, h, pmass, ifixed, ien_type, curved, pj, entfac, dvn, fxyz, den, dtmin)
 else
    allocate(dvn(3,3,1))   ! not read by the standard viscosity
 endif
 call pair_pass(pass_force, n, xyz, h, pmass, ifixed, ien_type, curved, pj, entfac, dvn, fxyz, den, dtmin)
 where (h <= 0._dp) den = 0._dp
 dtcourant = dtmin
end subroutine get_force

!> One pass over the particles, leaf by leaf (OpenMP): pass_gradient fills dvn with the velocity
!! gradients (neighbours inside h_i), pass_force the forces, den and dtmin (neighbours inside
!! either kernel). Columns of pj and dvn are tree positions.
subroutine pair_pass(pass, n, xyz, h, pmass, ifixed, ien_type, curved, pj, entfac, dvn, fxyz, den, dtmin)
 integer,     intent(in)    :: pass, n, ien_type
 real(dp),    intent(in)    :: xyz(3,n), h(n), pmass, pj(:,:), entfac(n)
 integer(i1), intent(in)    :: ifixed(n)
 logical,     intent(in)    :: curved
 real(dp),    intent(inout) :: dvn(:,:,:), fxyz(3,n), den(n), dtmin
 real(dp), allocatable :: xcand(:,:), rad2cand(:), dxnb(:,:)
 integer,  allocatable :: cand(:), jnb(:)
 integer  :: i, ileaf, ncand, k, nnb
 logical  :: exact
 !$omp parallel default(none) shared(pass, n, xyz, h, pmass, ifixed, ien_type, fxyz, den, pj, entfac, dvn, &
 !$omp nleaves, leaf_node, node_istart, node_iend, iorder, radkern, curved, npart_tree) &
 !$omp private(cand, xcand, rad2cand, jnb, dxnb, ileaf, ncand, nnb, k, i, exact) reduction(min:dtmin)
 allocate(cand(4096), xcand(3,4096), rad2cand(4096), jnb(4096), dxnb(3,4096))
 !$omp do schedule(dynamic, 2)
 do ileaf = 1, nleaves
    ! the gradient needs only the own kernels of the leaf: no symmetric search
    call leaf_candidates(ileaf, radkern*leaf_hmax(ileaf), pass == pass_force, cand, xcand, ncand, exact)
    if (size(rad2cand) < size(cand)) then
       deallocate(rad2cand, jnb, dxnb)
       allocate(rad2cand(size(cand)), jnb(size(cand)), dxnb(3,size(cand)))
    endif
    if (pass == pass_force) then
       rad2cand(1:ncand) = (radkern/pj(jh1,cand(1:ncand)))**2
    else
       rad2cand(1:ncand) = 0._dp     ! the gradient of i sums over its own kernel only
    endif
    do k = node_istart(leaf_node(ileaf)), node_iend(leaf_node(ileaf))
       i = iorder(k)
       if (pass == pass_force .and. ifixed(i) /= 0) then
          fxyz(:,i) = 0._dp
          den(i) = 0._dp
          cycle
       endif
       call pair_neighbours(xyz(:,i), h(i), cand, xcand, rad2cand, ncand, exact, jnb, dxnb, nnb)
       if (pass == pass_force) then
          call force_on(k, npart_tree, pmass, h(i), entfac(i), pj, size(dvn, 3), dvn, jnb(1:nnb), dxnb(:,1:nnb), &
                        ien_type, curved, fxyz(:,i), den(i), dtmin)
       else
          call velocity_gradient(k, npart_tree, pj, jnb(1:nnb), dxnb(:,1:nnb), dvn(:,:,k))
       endif
    enddo
 enddo
 !$omp end do
 deallocate(cand, xcand, rad2cand, jnb, dxnb)
 !$omp end parallel
end subroutine pair_pass

!> The candidates j /= i inside either kernel, |x_ij|^2 < max(radkern^2 h_i^2, rad2cand_j), with
!! their separations dx = x_i - x_j (a cheap loop over all candidates, so that the pair sums see
!! only real neighbours). Coincident particles, i itself among them, are left out: the pair
!! force of two particles at one place is zero.
pure subroutine pair_neighbours(xi, hi, cand, xcand, rad2cand, ncand, exact, jnb, dxnb, nnb)
 integer,  intent(in)  :: cand(:), ncand
 real(dp), intent(in)  :: xi(3), hi, xcand(:,:), rad2cand(:)
 logical,  intent(in)  :: exact
 integer,  intent(out) :: jnb(:), nnb
 real(dp), intent(out) :: dxnb(:,:)
 real(dp) :: x0(3), dx(3), r2, rad2i
 integer  :: kk
 x0 = 0._dp
 x0(1:ndim) = xi(1:ndim)
 rad2i = radkern2*hi*hi
 nnb = 0
 do kk = 1, ncand
    dx = x0 - xcand(:,kk)
    if (.not. exact) call min_image(dx)
    r2 = dx(1)*dx(1) + dx(2)*dx(2) + dx(3)*dx(3)
    if (r2 < max(rad2i, rad2cand(kk)) .and. r2 > 0._dp) then
       nnb = nnb + 1
       jnb(nnb) = cand(kk)
       dxnb(:,nnb) = dx
    endif
 enddo
end subroutine pair_neighbours

!> The pair sums for the particle in tree position i over its neighbours jnb (tree positions)
!! at separations dxnb (module header equations), and its Courant and force steps folded into dtmin;
!! dvn holds the velocity gradients of the reconstructed viscosity (nd = 1, unread, with the standard one).
pure subroutine force_on(i, n, pmass, hi, entfaci, pj, nd, dvn, jnb, dxnb, ien_type, curved, fi, deni, dtmin)
 integer,  intent(in)    :: i, n, nd, jnb(:), ien_type
 real(dp), intent(in)    :: pmass, hi, entfaci, pj(nj,n), dvn(3,3,nd), dxnb(:,:)
 logical,  intent(in)    :: curved
 real(dp), intent(out)   :: fi(3), deni
 real(dp), intent(inout) :: dtmin
 real(dp) :: rhat(3), vni(3), vi(3), r, hi1, qi, qj, f, df, fa, fb, vstara, vstarb, gsa, gsb, vab
 real(dp) :: vsiga, vsigb, vsigmax, dmom, qa, qb, aterm, bterm, dvr, lvisc, lcond, vsigu, de, fnorm, csi
 real(dp) :: avfaca, vra, vrb, sa, sb, phi, vvis
 integer  :: kk, j

 fi = 0._dp
 lvisc = 0._dp
 lcond = 0._dp
 de = 0._dp
 csi = pj(jcs,i)
 vni = pj(jvn:jvn+2,i)
 vi = pj(jv:jv+2,i)
 vsigmax = csi
 hi1 = pj(jh1,i)
 avfaca = -0.5_dp*alpha_av*pj(jwor,i)     ! q_a/(Omega_a rho*_a^2) = avfaca vsig_a dmom
 do kk = 1, size(jnb)
    j = jnb(kk)
    r = sqrt(dxnb(1,kk)**2 + dxnb(2,kk)**2 + dxnb(3,kk)**2)
    rhat = dxnb(:,kk)/r
    qi = r*hi1
    qj = r*pj(jh1,j)
    fa = 0._dp
    fb = 0._dp
    if (qi < radkern) then
       call get_kernel(qi, f, df)
       fa = pj(jgrad,i)*df
    endif
    if (qj < radkern) then
       call get_kernel(qj, f, df)
       fb = pj(jgrad,j)*df
    endif
    ! relativistic relative speed of the projected normal-frame velocities, and signal speeds
    vstara = dot_product(vni, rhat)
    vstarb = dot_product(pj(jvn:jvn+2,j), rhat)
    vab = abs(vstara - vstarb)/(1._dp - vstara*vstarb)
    vsiga = (beta_av*vab + csi)/(1._dp + beta_av*vab*csi)
    vsigmax = max(vsigmax, vsiga)
    vra = vstara     ! what the viscosity sees of V*_a, V*_b, and their relative speed
    vrb = vstarb
    vvis = vab
    if (ivisc == ivisc_reconstructed) then
       sa = dot_product(rhat, matmul(dvn(:,:,i), rhat))
       sb = dot_product(rhat, matmul(dvn(:,:,j), rhat))
       phi = 0._dp
       if (sa*sb > 0._dp) phi = min(1._dp, 4._dp*sa*sb/(sa + sb)**2)
       vra = vstara - 0.5_dp*phi*r*sa
       vrb = vstarb + 0.5_dp*phi*r*sb
       ! the viscosity's signal speed from the reconstructed jump too (the step keeps the pair's):
       ! a smooth shear must not raise it where the gas is cold, at a torus's inner edge
       vvis = abs(vra - vrb)/(1._dp - vra*vrb)
    endif
    dvr = dot_product(vi - pj(jv:jv+2,j), rhat)
    aterm = pj(jptil,i)
    bterm = pj(jptil,j)
    if (dvr < 0._dp) then
       gsa = 1._dp/sqrt(1._dp - vra*vra)
       gsb = 1._dp/sqrt(1._dp - vrb*vrb)
       dmom = gsa*vra - gsb*vrb
       ! approaching in the normal frame too: with a varying shift the two frames can disagree,
       ! and viscosity there would cool (lvisc < 0: a negative entropy in cold gas). The test is
       ! the same seen from b, so the pair force stays antisymmetric; in Minkowski it is dvr < 0.
       if (dmom < 0._dp) then
          if (ivisc == ivisc_reconstructed) vsiga = (beta_av*vvis + csi)/(1._dp + beta_av*vvis*csi)
          vsigb = (beta_av*vvis + pj(jcs,j))/(1._dp + beta_av*vvis*pj(jcs,j))
          qa = avfaca*vsiga*dmom
          qb = -0.5_dp*alpha_av*pj(jwor,j)*vsigb*dmom
          lvisc = lvisc + pmass*qa*dvr*fa
          aterm = aterm + qa
          bterm = bterm + qb
       endif
    endif
    fi = fi - pmass*(aterm*fa + bterm*fb)*rhat
    if (ien_type /= ien_entropy) then
       de = de - pmass*(aterm*dot_product(pj(jv:jv+2,j), rhat)*fa + bterm*dot_product(vi, rhat)*fb)
    endif
    if (curved) then
       vsigu = vab
    else
       vsigu = min(1._dp, sqrt(2._dp*abs(pj(jpr,i) - pj(jpr,j))/(pj(jwrho,i) + pj(jwrho,j))))
    endif
    lcond = lcond + alphau*vsigu*(pj(jetil,i) - pj(jetil,j))*0.5_dp*pmass*(fa*pj(jorho,i) + fb*pj(jorho,j))
 enddo
 if (ien_type == ien_entropy) then
    deni = entfaci*(lvisc + lcond)
 else
    deni = de + lcond
 endif
 if (vsigmax > 0._dp) dtmin = min(dtmin, c_cour*hi/vsigmax)   ! cold gas at rest: no signal
 fnorm = norm2(fi)
 if (fnorm > 1.e-300_dp*hi) dtmin = min(dtmin, c_force*sqrt(hi/fnorm))   ! h/|f| stays finite
end subroutine force_on

!> Linear-exact gradient d(i,k) = dV^i/dx^k of the normal-frame velocity at the particle in tree
!! position i, D = S M^-1 (module header): exact for a linear field on any particle arrangement,
!! whatever the particle volumes (they cancel, so equal masses need none). The unused dimensions
!! of a 1D or 2D run get M_kk = 1, so that M stays invertible; with fewer neighbours than
!! dimensions (M singular) the gradient is zero, the standard viscosity.
pure subroutine velocity_gradient(i, n, pj, jnb, dxnb, d)
 integer,  intent(in)  :: i, n, jnb(:)
 real(dp), intent(in)  :: pj(nj,n), dxnb(:,:)
 real(dp), intent(out) :: d(3,3)
 real(dp) :: smat(3,3), mmat(3,3), cof(3,3), r, q, f, df, fr, det
 integer  :: kk, j, k
 smat = 0._dp
 mmat = 0._dp
 do kk = 1, size(jnb)
    j = jnb(kk)
    r = sqrt(dxnb(1,kk)**2 + dxnb(2,kk)**2 + dxnb(3,kk)**2)
    q = r*pj(jh1,i)
    if (q >= radkern) cycle
    call get_kernel(q, f, df)
    fr = df/r
    do k = 1, 3
       smat(:,k) = smat(:,k) + (pj(jvn:jvn+2,j) - pj(jvn:jvn+2,i))*dxnb(k,kk)*fr
       mmat(:,k) = mmat(:,k) - dxnb(:,kk)*dxnb(k,kk)*fr
    enddo
 enddo
 do k = ndim + 1, 3
    mmat(k,k) = 1._dp
 enddo
 ! M^-1 = cofactor matrix / det (M is symmetric)
 cof(1,1) = mmat(2,2)*mmat(3,3) - mmat(2,3)*mmat(3,2)
 cof(1,2) = mmat(1,3)*mmat(3,2) - mmat(1,2)*mmat(3,3)
 cof(1,3) = mmat(1,2)*mmat(2,3) - mmat(1,3)*mmat(2,2)
 cof(2,2) = mmat(1,1)*mmat(3,3) - mmat(1,3)*mmat(3,1)
 cof(2,3) = mmat(1,3)*mmat(2,1) - mmat(1,1)*mmat(2,3)
 cof(3,3) = mmat(1,1)*mmat(2,2) - mmat(1,2)*mmat(2,1)
 cof(2,1) = cof(1,2)
 cof(3,1) = cof(1,3)
 cof(3,2) = cof(2,3)
 det = mmat(1,1)*cof(1,1) + mmat(1,2)*cof(2,1) + mmat(1,3)*cof(3,1)
 if (abs(det) > 1.e-12_dp*(mmat(1,1) + mmat(2,2) + mmat(3,3))**3) then
    d = matmul(smat, cof)/det
 else
    d = 0._dp
 endif
end subroutine velocity_gradient

end module force
