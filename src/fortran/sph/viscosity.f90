!> Artificial dissipation of relativistic SPH: the viscosity's variants and the conductivity's
!! signal speed (LP19 Sec. 4), one pair at a time, called from the force's pair loop.
!!
!! Viscosity, for approaching pairs only, on the projected normal-frame velocities
!! V* = V.rhat, V^i = (v^i + beta^i)/alpha, Gamma* = (1 - V*^2)^(-1/2):
!!   v_ab = |V*_a - V*_b|/(1 - V*_a V*_b),  v_sig,a = (beta v_ab + c_s,a)/(1 + beta v_ab c_s,a),
!!   q_a = -1/2 rho*_a alpha_AV v_sig,a w_a (Gamma*_a V*_a - Gamma*_b V*_b).
!! Variants (ivisc), the velocity jump the viscosity sees:
!! - standard (LP19): the pair's, as above;
!! - reconstructed (Frontiere et al. 2017; Rosswog 2020): V*_a and V*_b are first carried to the
!!   pair midpoint with each particle's linear-exact velocity gradient D (velocity_gradient),
!!   limited by van Leer's limiter of the projected slopes s = rhat.D.rhat:
!!     V*_a -> V*_a - 1/2 phi |x_ab| s_a,  V*_b -> V*_b + 1/2 phi |x_ab| s_b,
!!     phi = min(1, 4 s_a s_b/(s_a + s_b)^2) if s_a s_b > 0, else 0,
!!   and v_ab in the viscosity's signal speeds is their relative speed too (the Courant step keeps
!!   the pair's), so that a linear velocity field (a smooth shear) meets no viscosity and particle
!!   noise and shocks do; the pair must approach in the actual velocities as well, which keeps the
!!   heating >= 0.
!! Conductivity of e~ = alpha u/Gamma (its pair term is in force.f90) with the signal speed
!!   v_sig^u = min(1, sqrt(2|P_a - P_b|/(w_a rho_a + w_b rho_b))) in Minkowski (LP19 eq. 60),
!!   v_sig^u = v_ab in curved spacetime (eq. 61).
!! The pair's viscous terms are summed in force.f90 (force_on), which asks this module for the
!! signal speeds and, for the reconstructed variant, the midpoint velocities; a viscosity switch
!! (a per-particle alpha) would replace alpha_av there by alpha_a, alpha_b.
module viscosity
 use grsph_kinds, only: dp
 use errors,      only: ierr_ok, ierr_bad_param
 use kernel,      only: ndim, kernel_many
 implicit none
 private
 integer,  public, parameter :: ivisc_standard = 0, ivisc_reconstructed = 1
 integer,  public, parameter :: viscosity_ids(2) = [ivisc_standard, ivisc_reconstructed]
 real(dp), public, protected :: alpha_av = 1._dp   !< viscosity parameter (PHANTOM's alpha)
 real(dp), public, protected :: alphau = 0.1_dp    !< conductivity parameter
 real(dp), public, protected :: beta_av = 1._dp    !< factor on v_ab in the signal speed
 integer,  public, protected :: ivisc = ivisc_standard   !< which velocity jump the viscosity sees
 public :: set_viscosity_params, reconstructing, signal_speed, projected_slopes, reconstruct_to_midpoint, conduction_speed
 public :: velocity_gradient

contains

!> alpha, alphau, beta >= 0 and the variant (viscosity_ids).
subroutine set_viscosity_params(alpha_in, alphau_in, beta_in, ivisc_in, ierr)
 real(dp), intent(in)  :: alpha_in, alphau_in, beta_in
 integer,  intent(in)  :: ivisc_in
 integer,  intent(out) :: ierr
 ierr = ierr_ok
 if (.not.(alpha_in >= 0._dp .and. alphau_in >= 0._dp .and. beta_in >= 0._dp) .or. &
     .not. any(viscosity_ids == ivisc_in)) then
    ierr = ierr_bad_param
    return
 endif
 alpha_av = alpha_in
 alphau = alphau_in
 beta_av = beta_in
 ivisc = ivisc_in
end subroutine set_viscosity_params

!> True when the viscosity sees a reconstructed velocity jump: the force then needs the velocity
!! gradients of a first neighbour pass, and reconstruct_to_midpoint for each approaching pair.
pure logical function reconstructing()
 reconstructing = (ivisc == ivisc_reconstructed)
end function reconstructing

!> LP19's signal speed (beta v + c_s)/(1 + beta v c_s) for a relative speed v and sound speed cs.
elemental real(dp) function signal_speed(v, cs)
 real(dp), intent(in) :: v, cs
 signal_speed = (beta_av*v + cs)/(1._dp + beta_av*v*cs)
end function signal_speed

!> The projected slopes s = rhat.D.rhat of the velocity gradients (module header) of particle a
!! (da) and of its nnb neighbours (dvn at tree positions jnb), rhat = dx/r, in one vectorised loop.
pure subroutine projected_slopes(nnb, da, nd, dvn, jnb, dx, r, sa, sb)
 integer,  intent(in)  :: nnb, nd, jnb(nnb)
 real(dp), intent(in)  :: da(3,3), dvn(3,3,nd), dx(3,nnb), r(nnb)
 real(dp), intent(out) :: sa(nnb), sb(nnb)
 real(dp) :: e(3), ta(3), tb(3)
 integer  :: kk, j, m
 !$omp simd private(j, e, ta, tb, m)
 do kk = 1, nnb
    j = jnb(kk)
    e = dx(:,kk)/r(kk)
    do m = 1, 3
       ta(m) = da(m,1)*e(1) + da(m,2)*e(2) + da(m,3)*e(3)
       tb(m) = dvn(m,1,j)*e(1) + dvn(m,2,j)*e(2) + dvn(m,3,j)*e(3)
    enddo
    sa(kk) = e(1)*ta(1) + e(2)*ta(2) + e(3)*ta(3)
    sb(kk) = e(1)*tb(1) + e(2)*tb(2) + e(3)*tb(3)
 enddo
end subroutine projected_slopes

!> The reconstructed variant's velocities at the pair midpoint (module header): vra, vrb from
!! vstara, vstarb carried half the separation r along the projected slopes sa, sb, limited, and
!! their relative speed vvis (with sa = sb = 0: vstara, vstarb and their relative speed). No
!! branch (it runs for every pair of a vectorised loop, approaching or not); the denominator is
!! guarded for the pairs whose result is masked out, which need only stay finite.
elemental subroutine reconstruct_to_midpoint(vstara, vstarb, r, sa, sb, vra, vrb, vvis)
 real(dp), intent(in)  :: vstara, vstarb, r, sa, sb
 real(dp), intent(out) :: vra, vrb, vvis
 real(dp) :: phi
 ! van Leer: 4 sa sb/(sa + sb)^2 <= 1 where sa sb > 0, and 0 where the slopes disagree
 phi = min(1._dp, max(4._dp*sa*sb, 0._dp)/max((sa + sb)**2, tiny(1._dp)))
 vra = vstara - 0.5_dp*phi*r*sa
 vrb = vstarb + 0.5_dp*phi*r*sb
 ! the viscosity's signal speed from the reconstructed jump too (the step keeps the pair's): a
 ! smooth shear must not raise it where the gas is cold, at a torus's inner edge
 vvis = abs(vra - vrb)/max(1._dp - vra*vrb, tiny(1._dp))
end subroutine reconstruct_to_midpoint

!> Signal speed of the conductivity without gravity, LP19 eq. 60 (pra, prb: pressures, wrhoa,
!! wrhob: w rho). In a gravitational field (curved spacetime or self-gravity) the pair loop takes
!! eq. 61, the relative speed vab, instead (force.f90): there a pressure jump is the hydrostatic
!! gradient, and eq. 60 would conduct heat out of a star in equilibrium (its core contracts, its
!! envelope swells; Price et al. 2018, PASA 35, e031, Sec. 2.2.9, after Wadsley et al. 2008).
elemental real(dp) function conduction_speed(pra, prb, wrhoa, wrhob)
 real(dp), intent(in) :: pra, prb, wrhoa, wrhob
 conduction_speed = min(1._dp, sqrt(2._dp*abs(pra - prb)/(wrhoa + wrhob)))
end function conduction_speed

!> Linear-exact gradient d(i,k) = dV^i/dx^k of the normal-frame velocity at tree position i,
!! D = S M^-1, S_ik = sum_b (V_b - V_a)^i x_ab^k F_ab(h_a)/r, M_jk = -sum_b x_ab^j x_ab^k F_ab(h_a)/r:
!! exact for a linear field on any particle arrangement, whatever the particle volumes (they
!! cancel, so equal masses need none). vn(:,j) is V at tree position j, h1 = 1/h_i. The unused
!! dimensions of a 1D or 2D run get M_kk = 1, so that M stays invertible; with fewer neighbours
!! than dimensions (M singular) the gradient is zero, the standard viscosity. The nnb neighbours
!! jnb at separations dxnb are summed in one vectorised loop; q, f, df are scratch space.
pure subroutine velocity_gradient(i, h1, nj, ncol, pj, jvn, nnb, jnb, dxnb, q, f, df, d)
 integer,  intent(in)  :: i, nj, ncol, jvn, nnb, jnb(nnb)
 real(dp), intent(in)  :: h1, pj(nj,ncol), dxnb(3,nnb)
 real(dp), intent(out) :: q(nnb), f(nnb), df(nnb)   ! scratch
 real(dp), intent(out) :: d(3,3)
 real(dp) :: smat(3,3), mmat(3,3), cof(3,3), det, fr, dv1, dv2, dv3, x1, x2, x3
 real(dp) :: s11, s21, s31, s12, s22, s32, s13, s23, s33, m11, m21, m31, m22, m32, m33
 integer  :: kk, j, k
 !$omp simd
 do kk = 1, nnb
    q(kk) = sqrt(dxnb(1,kk)**2 + dxnb(2,kk)**2 + dxnb(3,kk)**2)*h1
 enddo
 call kernel_many(nnb, q, f, df)      ! zero beyond the kernel: those neighbours add nothing
 s11 = 0._dp; s21 = 0._dp; s31 = 0._dp; s12 = 0._dp; s22 = 0._dp; s32 = 0._dp; s13 = 0._dp; s23 = 0._dp
 s33 = 0._dp; m11 = 0._dp; m21 = 0._dp; m31 = 0._dp; m22 = 0._dp; m32 = 0._dp; m33 = 0._dp
 !$omp simd private(j, fr, dv1, dv2, dv3, x1, x2, x3) &
 !$omp reduction(+:s11, s21, s31, s12, s22, s32, s13, s23, s33, m11, m21, m31, m22, m32, m33)
 do kk = 1, nnb
    j = jnb(kk)
    fr = df(kk)*h1/q(kk)                ! f'(q)/r (q > 0: i itself is no neighbour)
    dv1 = (pj(jvn,j) - pj(jvn,i))*fr
    dv2 = (pj(jvn+1,j) - pj(jvn+1,i))*fr
    dv3 = (pj(jvn+2,j) - pj(jvn+2,i))*fr
    x1 = dxnb(1,kk)
    x2 = dxnb(2,kk)
    x3 = dxnb(3,kk)
    s11 = s11 + dv1*x1
    s21 = s21 + dv2*x1
    s31 = s31 + dv3*x1
    s12 = s12 + dv1*x2
    s22 = s22 + dv2*x2
    s32 = s32 + dv3*x2
    s13 = s13 + dv1*x3
    s23 = s23 + dv2*x3
    s33 = s33 + dv3*x3
    m11 = m11 - x1*x1*fr
    m21 = m21 - x2*x1*fr
    m31 = m31 - x3*x1*fr
    m22 = m22 - x2*x2*fr
    m32 = m32 - x3*x2*fr
    m33 = m33 - x3*x3*fr
 enddo
 smat = reshape([s11, s21, s31, s12, s22, s32, s13, s23, s33], [3, 3])
 mmat = reshape([m11, m21, m31, m21, m22, m32, m31, m32, m33], [3, 3])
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

end module viscosity
