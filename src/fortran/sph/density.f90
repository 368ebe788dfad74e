!> SPH density summation with variable smoothing length (LP19 Sec. 3; Price & Monaghan 2007):
!!
!!   rho*_a = (1/phi_a) sum_b m phi_b W(|x_a - x_b|, h_a),   h_a = hfact (m/rho*_a)^(1/d),
!!   Omega_a = 1 - (dh_a/drho*_a) drho*_a/dh_a = 1 + h_a/(d rho*_a) (1/phi_a) sum_b m phi_b dW_ab(h_a)/dh_a,
!!
!! solved for h_a by Newton-Raphson on f(h) = rho*_sum(h) - m (hfact/h)^d, f'(h) = (d rho*_h/h) Omega,
!! to |dh|/h < max(tolh, sqrt(tolh)/10): a step that small leaves an error of about 2 (dh/h)^2 of h
!! (Newton-Raphson's quadratic term for f ~ rho* - m (hfact/h)^3 at nearly constant rho*), below
!! tolh/50, and from the last step's h this saves the sum that would confirm it. When Newton fails
!! (a non-positive f', or no convergence in itsmax_h steps) the root is bracketed by doubling/halving
!! h and bisected, which always converges. The particles of a tree leaf share one candidate list,
!! fetched with a margin so that h may grow during the iteration; a particle whose h outgrows it is
!! solved again with a wider list.
!!
!! The weight phi is 1 (the standard sum) or the squared lapse alpha^2 = -1/g^00 of the metric
!! (density_weight). Where the horizon is a coordinate singularity (Boyer-Lindquist), u^t of
!! infalling gas grows as 1/alpha^2 and so does rho* = sqrt(-g) rho u^t: the kernel sum of so
!! steep a profile is biased high by ~ h^2 rho*''/rho* (20 % at 3.25M in a Michel flow with
!! h = 1.1M), and the bias grows toward the horizon at any resolution. alpha^2 rho* stays smooth
!! there, and summing it and dividing by alpha^2_a removes that bias (docs/theory.md). The forces
!! that go with it come from the same Lagrangian (force.f90). The weight is floored at
!! phi_floor = 0.1 (r < 2.22M in Schwarzschild): the force's two grad phi terms cancel only over a
!! full set of neighbours, and the sparse gas plunging from a torus's inner edge into an a = -0.99
!! hole took kicks from them that carried a particle through the horizon within one of its steps.
module density
 use grsph_kinds, only: dp
 use errors,      only: ierr_ok, ierr_bad_param, ierr_h_noconv, first_error
 use kernel,      only: ndim, radkern, cnormk, kernel_many
 use neighbours,  only: build_tree, fetch_candidates, neighbour_distances, leaf_count, leaf_range, tree_particle
 use metric,      only: imetric, metric_properties, get_metric
 use errors,      only: ierr_metric_singular
 implicit none
 private
 !> density weights: none (phi = 1), lapse (phi = alpha^2), auto (lapse where the horizon is a
 !! coordinate singularity, none elsewhere)
 integer, parameter, public :: iweight_none = 0, iweight_lapse = 1, iweight_auto = 2
 real(dp), public, protected :: hfact = 1.2_dp    !< h = hfact (m/rho*)^(1/d)
 real(dp), public, protected :: tolh = 1.e-4_dp   !< relative tolerance on h (PHANTOM's default)
 integer,  public, protected :: iweight = iweight_auto
 real(dp), parameter, public :: phi_floor = 0.1_dp   !< the least weight (module header)
 integer,  parameter :: itsmax_h = 50
 !> candidate radius, in units of the leaf's max h: the h iteration sums over the particles within
 !! hmargin radkern h, hmargin^3 times its neighbours (1.2 took the Michel flow's density distances and
 !! sums 15 % more time than 1.1); an h that grows beyond widens the list and is solved again
 real(dp), parameter :: hmargin = 1.1_dp
 public :: set_density_params, get_density, weighted_density, density_weights, lapse_weight, weight_of

contains

!> Set hfact (> 0), tolh (0 < tolh < 0.1) and the weight (iweight_*).
subroutine set_density_params(hfact_in, tolh_in, iweight_in, ierr)
 real(dp), intent(in)  :: hfact_in, tolh_in
 integer,  intent(in)  :: iweight_in
 integer,  intent(out) :: ierr
 ierr = ierr_ok
 if (.not.(hfact_in > 0._dp) .or. .not.(tolh_in > 0._dp .and. tolh_in < 0.1_dp) .or. &
     .not. any(iweight_in == [iweight_none, iweight_lapse, iweight_auto])) then
    ierr = ierr_bad_param
    return
 endif
 hfact = hfact_in
 tolh = tolh_in
 iweight = iweight_in
end subroutine set_density_params

!> True when the sums carry the lapse weight in the run's metric (always 1 in Minkowski).
logical function weighted_density()
 logical :: rotating, singular_horizon, curved
 integer :: ierr
 call metric_properties(imetric, rotating, singular_horizon, curved, ierr)
 weighted_density = curved .and. (iweight == iweight_lapse .or. (iweight == iweight_auto .and. singular_horizon))
end function weighted_density

!> The weight phi = max(alpha^2, phi_floor) and its gradient dphi from alpha^2 = a2 and its
!! gradient da2 (zero where floored).
pure subroutine lapse_weight(a2, da2, phi, dphi)
 real(dp), intent(in)  :: a2, da2(3)
 real(dp), intent(out) :: phi, dphi(3)
 phi = max(a2, phi_floor)
 dphi = merge(da2, 0._dp, a2 > phi_floor)
end subroutine lapse_weight

!> The weight phi = max(alpha^2, phi_floor) of a particle where g^00 = gcon00 (alpha^2 = -1/g^00).
pure real(dp) function weight_of(gcon00)
 real(dp), intent(in) :: gcon00
 weight_of = max(-1._dp/gcon00, phi_floor)
end function weight_of

!> The weights phi = max(alpha^2, phi_floor), alpha^2 = -1/g^00, of the live particles (h > 0) when the sums are
!! weighted, 1 otherwise (and for dead particles): for callers without a metric cache.
!! ierrs(i) /= 0 where the metric is singular at particle i.
subroutine density_weights(n, xyz, h, phi, ierrs)
 integer,  intent(in)  :: n
 real(dp), intent(in)  :: xyz(3,n), h(n)
 real(dp), intent(out) :: phi(n)
 integer,  intent(out) :: ierrs(n)
 real(dp) :: gcov(0:3,0:3), gcon(0:3,0:3), sqrtg
 integer :: i
 phi = 1._dp
 ierrs = ierr_ok
 if (.not. weighted_density()) return
 !$omp parallel do default(none) shared(n, xyz, h, phi, ierrs) private(i, gcov, gcon, sqrtg)
 do i = 1, n
    if (.not. (h(i) > 0._dp)) cycle
    call get_metric(xyz(:,i), gcov, gcon, sqrtg, ierrs(i))
    if (ierrs(i) == ierr_ok .and. .not. (gcon(0,0) < 0._dp)) ierrs(i) = ierr_metric_singular
    if (ierrs(i) == ierr_ok) phi(i) = weight_of(gcon(0,0))
 enddo
 !$omp end parallel do
end subroutine density_weights

!> rho*, Omega and h of every live particle (h > 0) of mass pmass, or of those with active
!! set (individual timesteps: the others keep theirs); h holds the guesses on entry. Dead
!! particles (h <= 0, accreted) keep their values. Builds the neighbour tree of all particles.
!! The weights (module header) are weight when given (from the caller's metric cache), else
!! evaluated here. ierr names the first failing particle in ibad.
subroutine get_density(n, xyz, pmass, h, rhostar, omega, ierr, ibad, active, weight)
 integer,  intent(in)    :: n
 real(dp), intent(in)    :: xyz(3,n), pmass
 real(dp), intent(inout) :: h(n)
 real(dp), intent(inout) :: rhostar(n), omega(n)
 integer,  intent(out)   :: ierr, ibad
 logical,  intent(in), optional :: active(n)
 real(dp), intent(in), optional :: weight(n)
 integer,  allocatable :: cand(:), nbr(:), ierrs(:)
 real(dp), allocatable :: xcand(:,:), dxnb(:,:), r2nb(:), rad2cand(:), wcand(:), wnb(:), phi(:), sk(:,:)
 integer  :: ileaf, ncand, k, k1, k2, i, ntry, nloc
 real(dp) :: rsearch, rcand
 logical  :: fits, exact
 logical, allocatable :: solve(:)

 ibad = 0
 allocate(ierrs(n), solve(n), phi(n))
 ierrs = ierr_ok
 if (present(weight)) then
    phi = weight
 else
    call density_weights(n, xyz, h, phi, ierrs)
    call first_error(ierrs, ierr, ibad)
    if (ierr /= ierr_ok) return
 endif
 call build_tree(n, xyz, h, ierr)
 if (ierr /= ierr_ok) return
 solve = .true.
 if (present(active)) solve = active
 !$omp parallel default(none) shared(n, xyz, pmass, h, rhostar, omega, ierrs, radkern, solve, phi) &
 !$omp private(cand, xcand, nbr, dxnb, r2nb, rad2cand, ileaf, ncand, k, k1, k2, i, rsearch, rcand, fits, exact, &
 !$omp ntry, nloc, wcand, wnb, sk)
 allocate(cand(2048), xcand(3,2048), nbr(2048), dxnb(3,2048), r2nb(2048), rad2cand(2048), wcand(2048), wnb(2048), &
          sk(2048,3))
 !$omp do schedule(dynamic, 2)
 do ileaf = 1, leaf_count()
    call leaf_range(ileaf, k1, k2)
    rsearch = 0._dp
    do k = k1, k2
       if (solve(tree_particle(k))) rsearch = max(rsearch, hmargin*radkern*h(tree_particle(k)))
    enddo
    if (.not. (rsearch > 0._dp)) cycle      ! no particle of the leaf to solve
    call fetch_candidates(ileaf, rsearch, .false., cand, xcand, ncand, exact, nbr, dxnb, r2nb, rad2cand)
    call gather_weights(phi, cand, ncand, wcand, wnb, sk)
    do k = k1, k2
       i = tree_particle(k)
       if (.not. solve(i)) cycle
       rcand = min(rsearch, hmargin*radkern*h(i))
       do ntry = 1, 30
          ! the distances that can matter, once: the h iteration then touches no other memory
          call neighbour_distances(xyz(:,i), rcand*rcand, xcand, ncand, exact, r2nb, nloc, wcand, wnb)
          call solve_h(nloc, r2nb, wnb, phi(i), pmass, rcand, sk, h(i), rhostar(i), omega(i), fits, ierrs(i))
          if (fits .or. ierrs(i) /= ierr_ok) exit
          rcand = 1.5_dp*rcand                ! h outgrew the list: widen it and redo
          if (rcand > rsearch) then
             rsearch = rcand
             call fetch_candidates(ileaf, rsearch, .false., cand, xcand, ncand, exact, nbr, dxnb, r2nb, rad2cand)
             call gather_weights(phi, cand, ncand, wcand, wnb, sk)
          endif
       enddo
    enddo
 enddo
 !$omp end do
 deallocate(cand, xcand, nbr, dxnb, r2nb, rad2cand, wcand, wnb, sk)
 !$omp end parallel
 call first_error(ierrs, ierr, ibad)
end subroutine get_density

!> wcand(1:ncand) = the weights of the candidates cand (tree positions), the buffers (and the
!! scratch space sk of the h iteration) grown to the candidate list's size.
subroutine gather_weights(phi, cand, ncand, wcand, wnb, sk)
 real(dp), intent(in) :: phi(:)
 integer,  intent(in) :: cand(:), ncand
 real(dp), allocatable, intent(inout) :: wcand(:), wnb(:), sk(:,:)
 integer :: k
 if (size(wcand) < size(cand)) then
    deallocate(wcand, wnb, sk)
    allocate(wcand(size(cand)), wnb(size(cand)), sk(size(cand),3))
 endif
 do k = 1, ncand
    wcand(k) = phi(tree_particle(cand(k)))
 enddo
end subroutine gather_weights

!> h, rho* and Omega of one particle of weight phii from the squared distances r2 (self
!! included) to the nnb particles closer than rcand and their weights w (sk: scratch space). fits = .false. when the
!! solution needs neighbours beyond rcand.
pure subroutine solve_h(nnb, r2, w, phii, pmass, rcand, sk, h, rhostar, omega, fits, ierr)
 integer,  intent(in)    :: nnb
 real(dp), intent(in)    :: r2(nnb), w(nnb), phii, pmass, rcand
 real(dp), intent(inout) :: sk(:,:)     ! scratch, nnb x 3 at least
 real(dp), intent(inout) :: h
 real(dp), intent(out)   :: rhostar, omega
 logical,  intent(out)   :: fits
 integer,  intent(out)   :: ierr
 real(dp) :: hi, hnew, rho, drhodh, rhoh, f, df, hlo, hhi, flo, fhi, fmid
 integer  :: its, kb
 logical  :: converged

 ierr = ierr_ok
 rhostar = 0._dp
 omega = 1._dp
 hi = h
 converged = .false.
 do its = 1, itsmax_h
    if (radkern*hi > rcand) exit
    call density_sums(nnb, r2, w, phii, pmass, hi, sk(:,1), sk(:,2), sk(:,3), rho, drhodh)
    rhoh = pmass*(hfact/hi)**ndim
    f = rho - rhoh
    df = drhodh + ndim*rhoh/hi
    if (.not.(df > 0._dp)) exit
    hnew = min(max(hi - f/df, 0.5_dp*hi), 2._dp*hi)
    if (abs(hnew - hi) < max(tolh, 0.1_dp*sqrt(tolh))*hi) then
       hi = hnew
       converged = .true.
       exit
    endif
    hi = hnew
 enddo
 if (.not. converged .and. radkern*hi <= rcand) then
    ! bracket by doubling or halving from the guess, then bisect in log h
    hlo = h
    call residual(hlo, sk, flo)
    hhi = hlo
    fhi = flo
    do kb = 1, 60
       if (flo < 0._dp) then
          hhi = 2._dp*hlo
          if (radkern*hhi > rcand) exit
          call residual(hhi, sk, fhi)
          if (fhi >= 0._dp) exit
          hlo = hhi
          flo = fhi
       else
          hhi = hlo
          fhi = flo
          hlo = 0.5_dp*hhi
          call residual(hlo, sk, flo)
          if (flo < 0._dp) exit
       endif
    enddo
    if (radkern*hhi > rcand) then
       hi = hhi                           ! needs a wider candidate list first
    elseif (flo < 0._dp .and. fhi >= 0._dp) then
       do kb = 1, 200
          hi = sqrt(hlo*hhi)
          if (hhi - hlo < tolh*hlo) exit
          call residual(hi, sk, fmid)
          if (fmid < 0._dp) then
             hlo = hi
          else
             hhi = hi
          endif
       enddo
       converged = .true.
    else
       ierr = ierr_h_noconv
    endif
 endif
 h = hi
 fits = (radkern*hi <= rcand)
 if (.not. fits .or. ierr /= ierr_ok) return
 call density_sums(nnb, r2, w, phii, pmass, hi, sk(:,1), sk(:,2), sk(:,3), rho, drhodh)
 rhostar = rho
 omega = 1._dp + hi/(ndim*rho)*drhodh

contains

!> res = rho*_sum(hh) - m (hfact/hh)^d
pure subroutine residual(hh, sk, res)
 real(dp), intent(in)    :: hh
 real(dp), intent(inout) :: sk(:,:)
 real(dp), intent(out)   :: res
 real(dp) :: rr, dr
 call density_sums(nnb, r2, w, phii, pmass, hh, sk(:,1), sk(:,2), sk(:,3), rr, dr)
 res = rr - pmass*(hfact/hh)**ndim
end subroutine residual

end subroutine solve_h

!> (1/phii) sum_b m w_b W(r_b, hh) and (1/phii) sum_b m w_b dW(r_b, hh)/dh from the squared
!! distances r2 and the weights w of the nnb candidates, in vectorised loops (the kernel is zero
!! beyond its support: no branch); q, f, df are scratch space.
pure subroutine density_sums(nnb, r2, w, phii, pmass, hh, q, f, df, rho, drhodh)
 integer,  intent(in)  :: nnb
 real(dp), intent(in)  :: r2(nnb), w(nnb), phii, pmass, hh
 real(dp), intent(out) :: q(nnb), f(nnb), df(nnb), rho, drhodh
 real(dp) :: h1
 integer  :: kk
 h1 = 1._dp/hh
 !$omp simd
 do kk = 1, nnb
    q(kk) = sqrt(r2(kk))*h1
 enddo
 call kernel_many(nnb, q, f, df)
 rho = 0._dp
 drhodh = 0._dp
 !$omp simd reduction(+:rho, drhodh)
 do kk = 1, nnb
    rho = rho + w(kk)*f(kk)
    drhodh = drhodh - w(kk)*(ndim*f(kk) + q(kk)*df(kk))
 enddo
 rho = pmass*cnormk*h1**ndim*rho/phii
 drhodh = pmass*cnormk*h1**(ndim + 1)*drhodh/phii
end subroutine density_sums

end module density
