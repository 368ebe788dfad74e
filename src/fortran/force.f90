!> SPH forces of relativistic hydrodynamics (LP19 Sec. 3-4; REFERENCES.md Sec. 1.3-1.4): pressure,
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
!! beta = 1 is LP19's signal speed. The step is min_a of the Courant condition
!! C_cour h_a/max(v_sig, c_s) and the force condition C_force sqrt(h_a/|dp_a/dt|) (PHANTOM's, with
!! the momentum per baryon in place of the velocity: it stops a pressure jump from kicking cold
!! gas to a spurious Lorentz factor in one step; with |dp/dt|/(w Gamma) instead, MM problem 2
!! overshoots to p ~ 100 at the contact and the entropy goes negative).
module force
 use grsph_kinds, only: dp, i1
 use errors,      only: ierr_ok, ierr_bad_param, first_error
 use kernel,      only: ndim, radkern, radkern2, cnormk, get_kernel
 use boundary,    only: separation
 use eos,         only: gamma
 use metric,      only: get_metric, has_gravity
 use metric_tools, only: unpack_metric
 use cons2prim,   only: ien_entropy
 use timestep,    only: c_force
 use linklist,    only: update_hmax, get_candidates, nleaves, leaf_node, node_istart, node_iend, iorder, leaf_hmax
 implicit none
 private
 real(dp), public, protected :: alpha_av = 1._dp   !< viscosity parameter (PHANTOM's alpha)
 real(dp), public, protected :: alphau = 0.1_dp    !< conductivity parameter
 real(dp), public, protected :: beta_av = 1._dp    !< factor on v_ab in the signal speed
 real(dp), public, protected :: c_cour = 0.3_dp    !< Courant factor
 public :: set_force_params, get_force

contains

!> Dissipation parameters (alpha, alphau, beta >= 0) and the Courant factor (0 < C_cour <= 1).
subroutine set_force_params(alpha_in, alphau_in, beta_in, c_cour_in, ierr)
 real(dp), intent(in)  :: alpha_in, alphau_in, beta_in, c_cour_in
 integer,  intent(out) :: ierr
 ierr = ierr_ok
 if (.not.(alpha_in >= 0._dp .and. alphau_in >= 0._dp .and. beta_in >= 0._dp) .or. &
     .not.(c_cour_in > 0._dp .and. c_cour_in <= 1._dp)) then
    ierr = ierr_bad_param
    return
 endif
 alpha_av = alpha_in
 alphau = alphau_in
 beta_av = beta_in
 c_cour = c_cour_in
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
 real(dp), allocatable :: vnorm(:,:), cs(:), etil(:), ptil(:), u0(:), sqrtg(:)
 integer, allocatable  :: cand(:), ierrs(:)
 real(dp) :: gcov(0:3,0:3), gcon(0:3,0:3), alpha, betaup(3), gammaup(3,3), lorentz, dtmin
 integer  :: i, ileaf, ncand, k
 logical  :: curved

 ierr = ierr_ok
 ibad = 0
 fxyz = 0._dp
 den = 0._dp
 curved = has_gravity()
 allocate(vnorm(3,n), cs(n), etil(n), ptil(n), u0(n), sqrtg(n), ierrs(n))
 ierrs = ierr_ok
 ! per-particle quantities, once
 !$omp parallel do default(none) shared(n, xyz, vxyz, h, rhostar, omega, dens, pr, w, u, vnorm, cs, etil, ptil, u0, &
 !$omp sqrtg, gamma, ierrs) private(i, gcov, gcon, alpha, betaup, gammaup, lorentz)
 do i = 1, n
    if (h(i) <= 0._dp) cycle
    call get_metric(xyz(:,i), gcov, gcon, sqrtg(i), ierrs(i))
    if (ierrs(i) /= ierr_ok) cycle
    call unpack_metric(gcon, alpha, betaup, gammaup)
    vnorm(:,i) = (vxyz(:,i) + betaup)/alpha
    lorentz = 1._dp/sqrt(1._dp - dot_product(vnorm(:,i), matmul(gcov(1:3,1:3), vnorm(:,i))))
    u0(i) = lorentz/alpha
    cs(i) = sqrt(gamma*pr(i)/(dens(i)*w(i)))
    etil(i) = alpha*u(i)/lorentz
    ptil(i) = sqrtg(i)*pr(i)/(omega(i)*rhostar(i)**2)
 enddo
 !$omp end parallel do
 call first_error(ierrs, ierr, ibad)
 if (ierr /= ierr_ok) return
 call update_hmax(n, h)
 dtmin = huge(1._dp)
 !$omp parallel default(none) shared(n, xyz, vxyz, h, pmass, rhostar, omega, dens, pr, w, ifixed, ien_type, fxyz, &
 !$omp den, vnorm, cs, etil, ptil, u0, nleaves, leaf_node, node_istart, node_iend, iorder, radkern, curved) &
 !$omp private(cand, ileaf, ncand, k, i) reduction(min:dtmin)
 allocate(cand(4096))
 !$omp do schedule(dynamic, 2)
 do ileaf = 1, nleaves
    call get_candidates(ileaf, radkern*leaf_hmax(ileaf), .true., cand, ncand)
    if (ncand > size(cand)) then
       deallocate(cand)
       allocate(cand(2*ncand))
       call get_candidates(ileaf, radkern*leaf_hmax(ileaf), .true., cand, ncand)
    endif
    do k = node_istart(leaf_node(ileaf)), node_iend(leaf_node(ileaf))
       i = iorder(k)
       if (ifixed(i) /= 0) then
          fxyz(:,i) = 0._dp
          den(i) = 0._dp
          cycle
       endif
       call force_on(i, n, xyz, vxyz, h, pmass, rhostar, omega, dens, pr, w, vnorm, cs, etil, ptil, u0, &
                     cand(1:ncand), ien_type, curved, fxyz(:,i), den(i), dtmin)
    enddo
 enddo
 !$omp end do
 deallocate(cand)
 !$omp end parallel
 where (h <= 0._dp) den = 0._dp
 dtcourant = dtmin
end subroutine get_force

!> The pair sums for particle i over its candidate neighbours (module header equations).
pure subroutine force_on(i, n, xyz, vxyz, h, pmass, rhostar, omega, dens, pr, w, vnorm, cs, etil, ptil, u0, &
                         cand, ien_type, curved, fi, deni, dtmin)
 integer,  intent(in)    :: i, n, cand(:), ien_type
 real(dp), intent(in)    :: xyz(3,n), vxyz(3,n), h(n), pmass, rhostar(n), omega(n), dens(n), pr(n), w(n)
 real(dp), intent(in)    :: vnorm(3,n), cs(n), etil(n), ptil(n), u0(n)
 logical,  intent(in)    :: curved
 real(dp), intent(out)   :: fi(3), deni
 real(dp), intent(inout) :: dtmin
 real(dp) :: dx(3), rhat(3), r2, r, hi1, hj1, qi, qj, f, df, fa, fb, vstara, vstarb, gsa, gsb, vab
 real(dp) :: vsiga, vsigb, vsigmax, dmom, qa, qb, aterm, bterm, dvr, lvisc, lcond, vsigu, de, fnorm
 integer  :: kk, j

 fi = 0._dp
 lvisc = 0._dp
 lcond = 0._dp
 de = 0._dp
 vsigmax = cs(i)
 hi1 = 1._dp/h(i)
 do kk = 1, size(cand)
    j = cand(kk)
    if (j == i) cycle
    call separation(xyz(:,i), xyz(:,j), ndim, dx)
    r2 = dot_product(dx, dx)
    hj1 = 1._dp/h(j)
    qi = r2*hi1*hi1
    qj = r2*hj1*hj1
    if (qi >= radkern2 .and. qj >= radkern2) cycle
    r = sqrt(r2)
    rhat = dx/r
    fa = 0._dp
    fb = 0._dp
    if (qi < radkern2) then
       call get_kernel(sqrt(qi), f, df)
       fa = cnormk*df*hi1**(ndim + 1)
    endif
    if (qj < radkern2) then
       call get_kernel(sqrt(qj), f, df)
       fb = cnormk*df*hj1**(ndim + 1)
    endif
    ! relativistic relative speed of the projected normal-frame velocities, and signal speeds
    vstara = dot_product(vnorm(:,i), rhat)
    vstarb = dot_product(vnorm(:,j), rhat)
    vab = abs(vstara - vstarb)/(1._dp - vstara*vstarb)
    vsiga = (beta_av*vab + cs(i))/(1._dp + beta_av*vab*cs(i))
    vsigb = (beta_av*vab + cs(j))/(1._dp + beta_av*vab*cs(j))
    vsigmax = max(vsigmax, vsiga)
    dvr = dot_product(vxyz(:,i) - vxyz(:,j), rhat)
    qa = 0._dp
    qb = 0._dp
    if (dvr < 0._dp) then
       gsa = 1._dp/sqrt(1._dp - vstara*vstara)
       gsb = 1._dp/sqrt(1._dp - vstarb*vstarb)
       dmom = gsa*vstara - gsb*vstarb
       qa = -0.5_dp*rhostar(i)*alpha_av*vsiga*w(i)*dmom
       qb = -0.5_dp*rhostar(j)*alpha_av*vsigb*w(j)*dmom
       lvisc = lvisc + pmass*qa/rhostar(i)**2*dvr*fa/omega(i)
    endif
    aterm = ptil(i) + qa/(omega(i)*rhostar(i)**2)
    bterm = ptil(j) + qb/(omega(j)*rhostar(j)**2)
    fi = fi - pmass*(aterm*fa + bterm*fb)*rhat
    if (ien_type /= ien_entropy) then
       de = de - pmass*(aterm*dot_product(vxyz(:,j), rhat)*fa + bterm*dot_product(vxyz(:,i), rhat)*fb)
    endif
    if (curved) then
       vsigu = vab
    else
       vsigu = min(1._dp, sqrt(2._dp*abs(pr(i) - pr(j))/(w(i)*dens(i) + w(j)*dens(j))))
    endif
    lcond = lcond + alphau*vsigu*(etil(i) - etil(j))*0.5_dp*pmass*(fa/(omega(i)*rhostar(i)) + fb/(omega(j)*rhostar(j)))
 enddo
 if (ien_type == ien_entropy) then
    deni = (gamma - 1._dp)*dens(i)**(1._dp - gamma)*u0(i)*(lvisc + lcond)
 else
    deni = de + lcond
 endif
 if (vsigmax > 0._dp) dtmin = min(dtmin, c_cour*h(i)/vsigmax)   ! cold gas at rest: no signal
 fnorm = norm2(fi)
 if (fnorm > 1.e-300_dp*h(i)) dtmin = min(dtmin, c_force*sqrt(h(i)/fnorm))   ! h/|f| stays finite
end subroutine force_on

end module force
