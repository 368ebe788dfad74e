!> Conversions between primitive and conserved (canonical) variables on a fixed metric.
!!
!! Canonical specific momentum (Liptai & Price 2019, Sec. 2; docs/theory.md):
!!   p_i = w U^0 (g_{i0} + g_{ij} v^j),
!! and its inverse for a known specific enthalpy w, via the 3+1 split (LP19 Sec. 7;
!! docs/theory.md, cons2prim):  Gamma = sqrt(1 + gamma^{ij} p_i p_j / w^2),  v^i = alpha gamma^{ij} p_j/(w Gamma) - beta^i.
!! For test particles (pressureless dust) w = 1 and the inversion is exact and explicit.
!!
!! For a fluid (ideal gas, eos.f90) the evolved variables are rho* = sqrt(-g) rho U^0, p_i and
!! either the entropy K = P/rho^gamma (ien_entropy, LP19's choice) or the canonical energy
!! e = p_i v^i + (1 + u)/U^0 (ien_energy). The enthalpy w is recovered by Newton-Raphson on
!!   f(w) = 1 + gamma/(gamma-1) P/rho - w,   Gamma = sqrt(1 + p^2/w^2),  rho = rho* alpha/(sqrt(-g) Gamma),
!!   entropy:  P = K rho^gamma,                       f' = -1 + gamma P p^2/(rho Gamma^2 w^3)
!!   energy:   P = (rho*/sqrt(-g)) (w Gamma alpha - e - p_i beta^i),
!!             f' = -1 + gamma/(gamma-1) [1 - p^2 P/(rho Gamma^2 w^3)]
!! (LP19 Sec. 7, derived for grsph in docs/theory.md), to |dw|/w < tol_c2p or until f is within its
!! own rounding noise (the energy form at high Lorentz factor, see residual), safeguarded by bisection inside a bracket
!! (entropy: [1, 1 + gamma/(gamma-1) (P/rho) Gamma^m] from f at the guess, m = ceiling(gamma - 1),
!! which bounds 1 + gamma/(gamma-1) K rho_max^(gamma-1), where f changes sign; energy: the
!! sign change of f found by a geometric scan), so that it converges for every physical state.
module cons2prim
 use grsph_kinds,  only: dp
 use errors,       only: ierr_ok, ierr_c2p_noconv, ierr_bad_param
 use metric,       only: get_metric
 use metric_tools, only: unpack_metric, get_u0
 use eos,          only: gamma, gfac, ieos, ieos_dust, equation_of_state, enthalpy, pressure_from_entropy, &
                         entropy_from_pressure, power_near
 use metric_cache, only: metric_cache_t, slot
 implicit none
 private
 integer,  parameter, public :: ien_entropy = 1, ien_energy = 2
 integer,  parameter, public :: energy_ids(2) = [ien_entropy, ien_energy]
 real(dp), parameter, public :: tol_c2p = 1.e-12_dp   !< relative tolerance on w (PHANTOM's)
 integer,  parameter :: itsmax_c2p = 100
 public :: velocity_from_momentum, momentum_from_velocity
 public :: prim2cons_dust, cons2prim_dust
 public :: primitive_to_conservative, conservative_to_primitive, prim2cons_fluid, cons2prim_fluid

contains

!> Coordinate velocity v^i, normal-frame Lorentz factor Gamma and U^0 = Gamma/alpha from p_i
!! and w at a point with inverse metric gcon.
pure subroutine velocity_from_momentum(gcon, w, pmom, v, lorentz, u0)
 real(dp), intent(in)  :: gcon(0:3,0:3), w, pmom(3)
 real(dp), intent(out) :: v(3), lorentz, u0
 real(dp) :: alpha, betaup(3), gammaup(3,3)
 call unpack_metric(gcon, alpha, betaup, gammaup)
 call velocity_from_split(alpha, betaup, matmul(gammaup, pmom), w, pmom, v, lorentz, u0)
end subroutine velocity_from_momentum

!> The same from the lapse, the shift and p^i = gamma^{ij} p_j (for a caller that has them).
pure subroutine velocity_from_split(alpha, betaup, pup, w, pmom, v, lorentz, u0)
 real(dp), intent(in)  :: alpha, betaup(3), pup(3), w, pmom(3)
 real(dp), intent(out) :: v(3), lorentz, u0
 real(dp) :: winv
 winv = 1._dp/w
 lorentz = sqrt(1._dp + dot_product(pmom, pup)*winv*winv)
 v = (alpha*winv/lorentz)*pup - betaup
 u0 = lorentz/alpha
end subroutine velocity_from_split

!> p_i = w U^0 g_{i mu} v^mu from the coordinate velocity; ierr_superluminal if v is not timelike.
pure subroutine momentum_from_velocity(gcov, w, v, pmom, u0, ierr)
 real(dp), intent(in)  :: gcov(0:3,0:3), w, v(3)
 real(dp), intent(out) :: pmom(3), u0
 integer,  intent(out) :: ierr
 call get_u0(gcov, v, u0, ierr)
 if (ierr /= ierr_ok) then
    pmom = 0._dp
    return
 endif
 pmom = w*u0*(gcov(1:3,0) + matmul(gcov(1:3,1:3), v))
end subroutine momentum_from_velocity

!> Array driver, pressureless particles (w = 1): p_i from v^i at every particle.
!! ierrs(i) /= 0 marks a failure at particle i (singular metric or superluminal v).
subroutine prim2cons_dust(n, xyz, vxyz, pxyz, ierrs)
 integer,  intent(in)  :: n
 real(dp), intent(in)  :: xyz(3,n), vxyz(3,n)
 real(dp), intent(out) :: pxyz(3,n)
 integer,  intent(out) :: ierrs(n)
 real(dp) :: gcov(0:3,0:3), gcon(0:3,0:3), sqrtg, u0
 integer  :: i
 !$omp parallel do default(none) shared(n, xyz, vxyz, pxyz, ierrs) private(i, gcov, gcon, sqrtg, u0)
 do i = 1, n
    call get_metric(xyz(:,i), gcov, gcon, sqrtg, ierrs(i))
    if (ierrs(i) == ierr_ok) call momentum_from_velocity(gcov, 1._dp, vxyz(:,i), pxyz(:,i), u0, ierrs(i))
 enddo
 !$omp end parallel do
end subroutine prim2cons_dust

!> Array driver, pressureless particles (w = 1): v^i, the canonical energy
!! e = p_i v^i + 1/U^0 (= -p_0, conserved on geodesics of a stationary metric) and the
!! normal-frame Lorentz factor Gamma = alpha U^0 at every particle.
subroutine cons2prim_dust(n, xyz, pxyz, vxyz, energy, lorentz, ierrs)
 integer,  intent(in)  :: n
 real(dp), intent(in)  :: xyz(3,n), pxyz(3,n)
 real(dp), intent(out) :: vxyz(3,n), energy(n), lorentz(n)
 integer,  intent(out) :: ierrs(n)
 real(dp) :: gcov(0:3,0:3), gcon(0:3,0:3), sqrtg, u0
 integer  :: i
 !$omp parallel do default(none) shared(n, xyz, pxyz, vxyz, energy, lorentz, ierrs) &
 !$omp private(i, gcov, gcon, sqrtg, u0)
 do i = 1, n
    call get_metric(xyz(:,i), gcov, gcon, sqrtg, ierrs(i))
    if (ierrs(i) /= ierr_ok) then
       vxyz(:,i) = 0._dp
       energy(i) = 0._dp
       lorentz(i) = 0._dp
       cycle
    endif
    call velocity_from_momentum(gcon, 1._dp, pxyz(:,i), vxyz(:,i), lorentz(i), u0)
    energy(i) = dot_product(pxyz(:,i), vxyz(:,i)) + 1._dp/u0
 enddo
 !$omp end parallel do
end subroutine cons2prim_dust

!> Conserved variables (rho*, p_i, K or e) from v^i, rho and u at a point of the metric.
pure subroutine primitive_to_conservative(gcov, sqrtg, v, dens, u, ien_type, rhostar, pmom, en, ierr)
 real(dp), intent(in)  :: gcov(0:3,0:3), sqrtg, v(3), dens, u
 integer,  intent(in)  :: ien_type
 real(dp), intent(out) :: rhostar, pmom(3), en
 integer,  intent(out) :: ierr
 real(dp) :: pr, w, cs, u0
 call equation_of_state(dens, u, pr, w, cs)
 call momentum_from_velocity(gcov, w, v, pmom, u0, ierr)
 rhostar = sqrtg*dens*u0
 if (ien_type == ien_entropy) then
    en = entropy_from_pressure(pr, dens)
 else
    en = dot_product(pmom, v) + (1._dp + u)/u0
 endif
end subroutine primitive_to_conservative

!> Primitive variables from (rho*, p_i, K or e); w is the starting guess on entry and the
!! solution on exit, with the Lorentz factor and U^0 that v came with if asked for.
!! ierr_c2p_noconv if no physical state matches the conserved variables. With dens_ref and
!! densg_ref = dens_ref^gamma (a nearby density and its power), the entropy form's rho^gamma is
!! taken from them (eos:power_near).
pure subroutine conservative_to_primitive(gcon, sqrtg, rhostar, pmom, en, ien_type, w, v, dens, u, pr, ierr, &
                                          lorentz, u0, dens_ref, densg_ref)
 real(dp), intent(in)    :: gcon(0:3,0:3), sqrtg, rhostar, pmom(3), en
 integer,  intent(in)    :: ien_type
 real(dp), intent(inout) :: w
 real(dp), intent(out)   :: v(3), dens, u, pr
 integer,  intent(out)   :: ierr
 real(dp), intent(out), optional :: lorentz, u0
 real(dp), intent(in),  optional :: dens_ref, densg_ref
 real(dp) :: alpha, betaup(3), gammaup(3,3), pup(3), p2, pbeta, lo, hi, fhi, df, fnoise, gam, u0w
 real(dp) :: rho_g, rho_g1, rho0inv, gm
 integer  :: k
 logical  :: converged

 ierr = ierr_ok
 call unpack_metric(gcon, alpha, betaup, gammaup)
 pup = matmul(gammaup, pmom)
 p2 = dot_product(pmom, pup)
 pbeta = dot_product(pmom, betaup)
 ! rho = rho_g/Gamma and 1/rho = rho_g1 Gamma, and 1/dens_ref: the reciprocals the residual needs,
 ! taken once, so that its chain of dependent operations (which each solve waits on) holds two
 ! divisions and a square root instead of five divisions and a square root
 rho_g = rhostar*alpha/sqrtg
 rho_g1 = 1._dp/rho_g
 rho0inv = 0._dp
 if (present(dens_ref)) rho0inv = 1._dp/dens_ref
 if (ieos == ieos_dust) then
    w = 1._dp
 elseif (ien_type == ien_entropy) then
    lo = 1._dp
    if (en > 0._dp) then
       ! f(w) <= 1 + gfac K rho_max^(gamma-1) - w, so f < 0 just beyond that (rounding margin).
       ! K rho_max^(gamma-1) = (P/rho) Gamma^(gamma-1) at any w, <= (P/rho) Gamma^m for the
       ! integer m = ceiling(gamma - 1): so f at the guess, gfac P/rho = f + w - 1, gives the
       ! bracket without a pow of its own (each is a third of the cost of a solve from a good
       ! guess), and is the solver's first iterate. f(1) = gfac K rho^(gamma-1) >= 0 and f(hi) < 0
       ! by construction: neither is evaluated.
       w = max(w, lo)
       call residual(w, fhi, df, fnoise, gam)
       gm = gam                        ! Gamma^m, m = ceiling(gamma - 1) (1 or 2)
       if (gamma > 2._dp) gm = gam*gam
       hi = (1._dp + max(fhi + w - 1._dp, 0._dp)*gm)*(1._dp + 1.e-10_dp)
       call safe_newton(lo, hi, w, converged, known_signs=.true., fw0=fhi, dfw0=df, fnoise0=fnoise)
    else   ! cold gas, K = 0 to rounding (as the dissipation can leave it, a little either side of
       ! 0): w = 1 if f(1) = gamma u is within f's rounding noise (u below ~1e-16 of the rest mass)
       call residual(lo, fhi, df, fnoise, gam)
       converged = (abs(fhi) <= 2._dp*fnoise)
       w = lo
    endif
    if (.not. converged) ierr = ierr_c2p_noconv
 elseif (ien_type == ien_energy) then
    call plain_newton(w, converged)
    if (.not. converged) then
       ! scan up from w = 1 to where f turns positive: the physical root has f' > 0
       ! (f' = 1/(gamma - 1) in the Newtonian limit)
       lo = 1._dp
       hi = 1._dp
       do k = 1, 1000
          hi = 1.05_dp*hi
          call residual(hi, fhi, df, fnoise, gam)
          if (fhi >= 0._dp) exit
          lo = hi
       enddo
       call safe_newton(lo, hi, w, converged, known_signs=.false.)
    endif
    if (.not. converged) ierr = ierr_c2p_noconv
 else
    ierr = ierr_bad_param
 endif
 if (ierr /= ierr_ok) return
 call velocity_from_split(alpha, betaup, pup, w, pmom, v, gam, u0w)
 if (present(lorentz)) lorentz = gam
 if (present(u0)) u0 = u0w
 dens = rho_g/gam           ! rho*/(sqrt(-g) U^0)
 if (ieos == ieos_dust) then
    pr = 0._dp
    u = 0._dp
 else
    u = (w - 1._dp)/gamma          ! w = 1 + gamma u for the ideal gas
    pr = (gamma - 1._dp)*dens*u
 endif
 if (.not.(pr >= 0._dp) .or. .not.(dens > 0._dp)) ierr = ierr_c2p_noconv

contains

 !> Newton-Raphson from the guess w, kept at w >= 1; converged when |dw| < tol_c2p w or when
 !! the step is within the rounding noise of the residual (|f| <= 2 fnoise: the state's
 !! condition number, not the tolerance, limits the accuracy there).
pure subroutine plain_newton(w, ok)
 real(dp), intent(inout) :: w
 logical,  intent(out)   :: ok
 real(dp) :: wnew, fw, dfw, fnoise, gam
 integer  :: its
 ok = .false.
 w = max(w, 1._dp)
 do its = 1, itsmax_c2p
    call residual(w, fw, dfw, fnoise, gam)
    if (.not.(dfw > 0._dp)) return       ! off the physical branch: the bracketed solver decides
    wnew = max(w - fw/dfw, 0.5_dp*(1._dp + w))
    if (abs(wnew - w) < tol_c2p*wnew .or. abs(fw) <= 2._dp*fnoise) then
       w = wnew
       ok = .true.
       return
    endif
    w = wnew
 enddo
end subroutine plain_newton

 !> Newton-Raphson kept inside [a, b], where f changes sign, falling back to bisection;
 !! known_signs: f(a) > 0 > f(b) is known, and f is not evaluated there; fw0, dfw0, fnoise0:
 !! the residual at the guess w, evaluated by the caller (used if w is inside the bracket).
pure subroutine safe_newton(a, b, w, ok, known_signs, fw0, dfw0, fnoise0)
 real(dp), intent(in)    :: a, b
 real(dp), intent(inout) :: w
 logical,  intent(out)   :: ok
 logical,  intent(in)    :: known_signs
 real(dp), intent(in), optional :: fw0, dfw0, fnoise0
 real(dp) :: wl, wh, fl, fh, fw, dfw, wnew, fnoise, gam
 integer  :: its
 logical  :: have_first, newton
 ok = .false.
 wl = a
 wh = b
 if (known_signs) then
    fl = 1._dp
 else
    call residual(wl, fl, dfw, fnoise, gam)
    call residual(wh, fh, dfw, fnoise, gam)
    if (fl == 0._dp .or. fh == 0._dp) then
       w = merge(wl, wh, fl == 0._dp)
       ok = .true.
       return
    elseif (fl*fh > 0._dp) then
       return
    endif
 endif
 have_first = present(fw0) .and. (w > wl .and. w < wh)
 if (.not.(w > wl .and. w < wh)) w = 0.5_dp*(wl + wh)
 do its = 1, 4*itsmax_c2p
    if (have_first) then
       fw = fw0
       dfw = dfw0
       fnoise = fnoise0
       have_first = .false.
    else
       call residual(w, fw, dfw, fnoise, gam)
    endif
    if (fw == 0._dp) then
       ok = .true.
       return
    endif
    if ((fw > 0._dp) .eqv. (fl > 0._dp)) then
       wl = w
       fl = fw
    else
       wh = w
    endif
    wnew = w - fw/dfw
    newton = (wnew > wl .and. wnew < wh)
    if (.not. newton) wnew = 0.5_dp*(wl + wh)   ! Newton left the bracket
    if (abs(wnew - w) < tol_c2p*wnew .or. (wh - wl) < tol_c2p*wl .or. abs(fw) <= 2._dp*fnoise &
        .or. (newton .and. quadratic_converged(w, wnew, dfw))) then
       w = wnew
       ok = .true.
       return
    endif
    w = wnew
 enddo
end subroutine safe_newton

 !> Whether the error of the Newton iterate wnew from w, where f'(w) = dfw, relative to wnew - 1
 !! (that of u and P), is below tol_c2p/10, for the entropy form (never for the energy form): the
 !! error is F w ((wnew - w)/w)^2/(wnew - 1), F = |f''| w/(2|f'|) <= 1.5 (1 + f')/(-f'). (With
 !! g = gfac K rho^(gamma-1), f = 1 + g - w: f'' = g' [(gamma + 1) v^2 - 3]/w and g' = 1 + f' >= 0,
 !! and |(gamma + 1) v^2 - 3| <= 3 for gamma <= 5; docs/theory.md.) Such an iterate ends the solve
 !! without the residual that would confirm it: in the metric sub-steps, where each guess is the
 !! last solve's w, one pow instead of two a solve. (The test multiplied out: no division.)
pure logical function quadratic_converged(w, wnew, dfw) result(ok)
 real(dp), intent(in) :: w, wnew, dfw
 ok = .false.
 if (ien_type == ien_entropy .and. dfw < 0._dp .and. wnew > 1._dp) then
    ok = 1.5_dp*(1._dp + dfw)*(wnew - w)**2 < 0.1_dp*tol_c2p*(-dfw)*w*(wnew - 1._dp)
 endif
end function quadratic_converged

 !> f(w) and f'(w) of the module header for the current conserved state, and fnoise, the
 !! rounding error of f: eps w for the entropy form; for the energy form the pressure is the
 !! small difference of w Gamma alpha, e and p_i beta^i, so f carries eps gamma/(gamma-1)
 !! (w Gamma alpha + |e| + |p_i beta^i|) Gamma/alpha, which at high Gamma (or a large shift, as
 !! near a Kerr-Schild horizon) exceeds tol_c2p w and would keep Newton-Raphson stepping in noise.
 !! gam: Gamma at wtry. (Written with the reciprocals of the enclosing routine: see there.)
pure subroutine residual(wtry, fw, dfw, fnoise, gam)
 real(dp), intent(in)  :: wtry
 real(dp), intent(out) :: fw, dfw, fnoise, gam
 real(dp) :: rho, p, winv, ginv, ponrho, pw2
 winv = 1._dp/wtry
 pw2 = p2*winv*winv
 gam = sqrt(1._dp + pw2)
 ginv = 1._dp/gam
 rho = rho_g*ginv
 if (ien_type == ien_entropy) then
    if (present(dens_ref)) then
       p = en*power_near(rho, rho0inv, densg_ref)
    else
       p = pressure_from_entropy(en, rho)
    endif
    ponrho = p*gam*rho_g1
    dfw = -1._dp + gamma*ponrho*pw2*winv*ginv*ginv
    fnoise = epsilon(1._dp)*wtry
 else
    p = rhostar/sqrtg*(wtry*gam*alpha - en - pbeta)
    ponrho = p*gam*rho_g1
    dfw = -1._dp + gfac*(1._dp - ponrho*pw2*winv*ginv*ginv)
    fnoise = epsilon(1._dp)*(wtry + gfac*(wtry*gam*alpha + abs(en) + abs(pbeta))*gam/alpha)
 endif
 fw = enthalpy(ponrho) - wtry
end subroutine residual

end subroutine conservative_to_primitive


!> Array driver: conserved variables of n fluid particles (metric evaluated at each).
subroutine prim2cons_fluid(n, xyz, vxyz, dens, u, ien_type, rhostar, pxyz, en, ierrs)
 integer,  intent(in)  :: n, ien_type
 real(dp), intent(in)  :: xyz(3,n), vxyz(3,n), dens(n), u(n)
 real(dp), intent(out) :: rhostar(n), pxyz(3,n), en(n)
 integer,  intent(out) :: ierrs(n)
 real(dp) :: gcov(0:3,0:3), gcon(0:3,0:3), sqrtg
 integer  :: i
 !$omp parallel do default(none) shared(n, xyz, vxyz, dens, u, ien_type, rhostar, pxyz, en, ierrs) &
 !$omp private(i, gcov, gcon, sqrtg)
 do i = 1, n
    call get_metric(xyz(:,i), gcov, gcon, sqrtg, ierrs(i))
    if (ierrs(i) == ierr_ok) call primitive_to_conservative(gcov, sqrtg, vxyz(:,i), dens(i), u(i), ien_type, &
                                                            rhostar(i), pxyz(:,i), en(i), ierrs(i))
 enddo
 !$omp end parallel do
end subroutine prim2cons_fluid

!> Primitives of an energy-form state (rho*, p_i, e), with the entropy K as the fall-back where
!! e has no physical solution (ierr_c2p_noconv from e alone): the primitives then come from
!! (rho*, p_i, K) and e is reset to the canonical energy of that state, e = p_i v^i + (1 + u)/U^0.
!! The energy form fails this way where a step changes the momentum faster
!! than its work term follows (the pressure force's work is evaluated with the velocities at the
!! start of the step): a 1e5 pressure jump kicks the cold gas beside it to p ~ 1 in a half step
!! that gives its energy nothing, e^2 < 1 + p^2. The entropy, which a kick does not change, is
!! there the reliable variable (a dual energy scheme, as Bryan et al. 1995, ApJS 100, 179, use
!! for cold hypersonic flows, here switched by the failure alone: a stricter switch, u below 1 %
!! of Gamma - 1, reset the cold streams of a Gamma = 7 collision at every step and cost 0.2 % of
!! the energy for no gain in accuracy). Where e is kept, the sum of m e is exactly conserved as
!! before, and the resets are the only energy the scheme adds or removes.
pure subroutine dual_energy_primitive(gcon, sqrtg, rhostar, pmom, en, ent, w, v, dens, u, pr, ierr)
 real(dp), intent(in)    :: gcon(0:3,0:3), sqrtg, rhostar, pmom(3), ent
 real(dp), intent(inout) :: en, w
 real(dp), intent(out)   :: v(3), dens, u, pr
 integer,  intent(out)   :: ierr
 real(dp) :: wguess
 wguess = w
 call conservative_to_primitive(gcon, sqrtg, rhostar, pmom, en, ien_energy, w, v, dens, u, pr, ierr)
 if (ierr /= ierr_c2p_noconv) return
 w = wguess
 call conservative_to_primitive(gcon, sqrtg, rhostar, pmom, ent, ien_entropy, w, v, dens, u, pr, ierr)
 if (ierr /= ierr_ok) return
 en = dot_product(pmom, v) + (1._dp + u)*sqrtg*dens/rhostar   ! 1/U^0 = sqrt(-g) rho/rho*
end subroutine dual_energy_primitive

!> Array driver: primitive variables of the live fluid particles (h > 0) from the metric held in
!! the cache mc, or of those with active set (individual timesteps); w holds the guesses on
!! entry. Dead (accreted) particles are skipped, so their frozen state stays as it was. With ent
!! (the entropies K to fall back on) an energy-form state is solved by dual_energy_primitive,
!! which may reset en.
subroutine cons2prim_fluid(n, mc, h, rhostar, pxyz, en, ien_type, w, vxyz, dens, u, pr, ierrs, active, ent)
 integer,  intent(in)    :: n, ien_type
 type(metric_cache_t), intent(in) :: mc
 real(dp), intent(in)    :: h(n), rhostar(n), pxyz(3,n)
 real(dp), intent(inout) :: en(n), w(n), vxyz(3,n), dens(n), u(n), pr(n)
 integer,  intent(out)   :: ierrs(n)
 logical,  intent(in), optional :: active(n)
 real(dp), intent(in), optional :: ent(n)
 integer  :: i, k
 logical  :: dual
 logical, allocatable :: solve(:)
 allocate(solve(n))
 solve = (h > 0._dp)
 if (present(active)) solve = solve .and. active
 dual = present(ent) .and. ien_type == ien_energy
 !$omp parallel do default(none) shared(n, mc, rhostar, pxyz, en, ien_type, w, vxyz, dens, u, pr, ierrs, solve, dual, ent) &
 !$omp private(i, k)
 do i = 1, n
    ierrs(i) = ierr_ok
    if (.not. solve(i)) cycle
    k = slot(mc, i)
    if (dual) then
       call dual_energy_primitive(mc%gcon(:,:,k), mc%sqrtg(k), rhostar(i), pxyz(:,i), en(i), ent(i), w(i), vxyz(:,i), &
                                  dens(i), u(i), pr(i), ierrs(i))
    else
       call conservative_to_primitive(mc%gcon(:,:,k), mc%sqrtg(k), rhostar(i), pxyz(:,i), en(i), ien_type, &
                                      w(i), vxyz(:,i), dens(i), u(i), pr(i), ierrs(i))
    endif
 enddo
 !$omp end parallel do
end subroutine cons2prim_fluid

end module cons2prim
