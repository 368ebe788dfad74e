!> One global timestep of SPH hydrodynamics (PHANTOM's kick-drift-kick leapfrog with a
!! predictor-corrector for the velocity-dependent forces; LP19 Sec. 6, REFERENCES.md Sec. 1.6):
!!
!!   p^{n+1/2} = p^n + dt/2 f^n,  en^{n+1/2} = en^n + dt/2 den^n           (half kick)
!!   x^{n+1}   = x^n + dt v(p^{n+1/2}, en^{n+1/2}; rho*^n)                   (drift)
!!   rho*^{n+1}, h, Omega at x^{n+1}                                          (density)
!!   p* = p^{n+1/2} + dt/2 f^n, en* likewise -> primitives -> f^{n+1}, den^{n+1}   (predictor, force)
!!   p^{n+1} = p^{n+1/2} + dt/2 f^{n+1}, en^{n+1} likewise                    (corrector)
!! The force is evaluated again from the corrected state while max_a |p_a - p*_a|^2 > tolv <p^2>
!! (PHANTOM's test, max |dv|^2/v_rms < tolv, with the rms momentum in place of its unit velocity
!! scale, so that it means the same in any units). The miss itself, dt/2 (f^{n+1} - f^n), is
!! the change of the force over the step, not an error: what is left in p^{n+1} is the
!! velocity dependence of the viscosity times the miss, about C_cour/2 |p - p*|.
!! Fixed particles (ifixed /= 0: walls of a shock tube) are neither kicked nor drifted. So far only Minkowski: the metric source term and its
!! sub-steps come with the curved-spacetime hydro.
module step_sph
 use grsph_kinds, only: dp, i1
 use errors,      only: ierr_ok, ierr_bad_param, first_error
 use boundary,    only: wrap_position
 use metric,      only: has_gravity
 use cons2prim,   only: cons2prim_fluid
 use density,     only: get_density
 use force,       only: get_force
 implicit none
 private
 real(dp), public, protected :: tolv = 1.e-2_dp   !< predictor tolerance (PHANTOM's tolv)
 integer,  parameter :: itsmax_corr = 10
 public :: set_step_params, derivs_hydro, step_hydro

contains

!> Predictor-corrector tolerance (0 < tolv < 1).
subroutine set_step_params(tolv_in, ierr)
 real(dp), intent(in)  :: tolv_in
 integer,  intent(out) :: ierr
 ierr = ierr_ok
 if (.not.(tolv_in > 0._dp .and. tolv_in < 1._dp)) then
    ierr = ierr_bad_param
    return
 endif
 tolv = tolv_in
end subroutine set_step_params

!> Density, primitives and forces for the current state: what a step needs to start.
subroutine derivs_hydro(n, pmass, ien_type, xyz, pxyz, en, h, rhostar, omega, vxyz, dens, u, pr, w, ifixed, &
                        fxyz, den, dtcourant, ierr, ibad)
 integer,     intent(in)    :: n, ien_type
 real(dp),    intent(in)    :: pmass, xyz(3,n), pxyz(3,n), en(n)
 real(dp),    intent(inout) :: h(n), rhostar(n), omega(n), vxyz(3,n), dens(n), u(n), pr(n), w(n)
 integer(i1), intent(in)    :: ifixed(n)
 real(dp),    intent(out)   :: fxyz(3,n), den(n), dtcourant
 integer,     intent(out)   :: ierr, ibad
 integer, allocatable :: ierrs(:)
 call get_density(n, xyz, pmass, h, rhostar, omega, ierr, ibad)
 if (ierr /= ierr_ok) return
 allocate(ierrs(n))
 call cons2prim_fluid(n, xyz, rhostar, pxyz, en, ien_type, w, vxyz, dens, u, pr, ierrs)
 where (h <= 0._dp) ierrs = ierr_ok
 call first_error(ierrs, ierr, ibad)
 if (ierr /= ierr_ok) return
 call get_force(n, xyz, vxyz, h, pmass, rhostar, omega, dens, u, pr, w, ifixed, ien_type, fxyz, den, dtcourant, &
                ierr, ibad)
end subroutine derivs_hydro

!> Advance every live particle by dt (module header). On entry fxyz, den are the forces of the
!! current state; on exit those of the new one, and dtcourant the next Courant step.
subroutine step_hydro(n, dt, pmass, ien_type, xyz, pxyz, en, h, rhostar, omega, vxyz, dens, u, pr, w, ifixed, &
                      fxyz, den, dtcourant, ierr, ibad)
 integer,     intent(in)    :: n, ien_type
 real(dp),    intent(in)    :: dt, pmass
 real(dp),    intent(inout) :: xyz(3,n), pxyz(3,n), en(n), h(n), rhostar(n), omega(n), vxyz(3,n), dens(n), u(n)
 real(dp),    intent(inout) :: pr(n), w(n), fxyz(3,n), den(n)
 integer(i1), intent(in)    :: ifixed(n)
 real(dp),    intent(out)   :: dtcourant
 integer,     intent(out)   :: ierr, ibad
 real(dp), allocatable :: phalf(:,:), enhalf(:), ppred(:,:), enpred(:)
 integer, allocatable  :: ierrs(:)
 real(dp) :: errmax, p2sum
 integer  :: i, its
 logical, allocatable :: moving(:)

 ibad = 0
 if (has_gravity()) then      ! the metric source term of the hydro is not in this step yet
    ierr = ierr_bad_param
    return
 endif
 allocate(phalf(3,n), enhalf(n), ppred(3,n), enpred(n), ierrs(n), moving(n))
 moving = (h > 0._dp .and. ifixed == 0)
 ! half kick
 do i = 1, n
    phalf(:,i) = pxyz(:,i)
    enhalf(i) = en(i)
    if (moving(i)) then
       phalf(:,i) = pxyz(:,i) + 0.5_dp*dt*fxyz(:,i)
       enhalf(i) = en(i) + 0.5_dp*dt*den(i)
    endif
 enddo
 ! drift with the velocity of the half-step state (old rho*)
 call cons2prim_fluid(n, xyz, rhostar, phalf, enhalf, ien_type, w, vxyz, dens, u, pr, ierrs)
 where (.not. moving) ierrs = ierr_ok
 call first_error(ierrs, ierr, ibad)
 if (ierr /= ierr_ok) return
 do i = 1, n
    if (moving(i)) then
       xyz(:,i) = xyz(:,i) + dt*vxyz(:,i)
       call wrap_position(xyz(:,i))
    endif
 enddo
 call get_density(n, xyz, pmass, h, rhostar, omega, ierr, ibad)
 if (ierr /= ierr_ok) return
 ! predictor, force, corrector
 do i = 1, n
    ppred(:,i) = phalf(:,i)
    enpred(i) = enhalf(i)
    if (moving(i)) then
       ppred(:,i) = phalf(:,i) + 0.5_dp*dt*fxyz(:,i)
       enpred(i) = enhalf(i) + 0.5_dp*dt*den(i)
    endif
 enddo
 do its = 1, itsmax_corr
    call cons2prim_fluid(n, xyz, rhostar, ppred, enpred, ien_type, w, vxyz, dens, u, pr, ierrs)
    where (h <= 0._dp) ierrs = ierr_ok
    call first_error(ierrs, ierr, ibad)
    if (ierr /= ierr_ok) return
    call get_force(n, xyz, vxyz, h, pmass, rhostar, omega, dens, u, pr, w, ifixed, ien_type, fxyz, den, &
                   dtcourant, ierr, ibad)
    if (ierr /= ierr_ok) return
    errmax = 0._dp
    p2sum = 0._dp
    do i = 1, n
       if (.not. moving(i)) cycle
       pxyz(:,i) = phalf(:,i) + 0.5_dp*dt*fxyz(:,i)
       en(i) = enhalf(i) + 0.5_dp*dt*den(i)
       errmax = max(errmax, sum((pxyz(:,i) - ppred(:,i))**2))
       p2sum = p2sum + sum(pxyz(:,i)**2)
    enddo
    if (errmax <= tolv*p2sum/max(count(moving), 1)) exit
    ppred = pxyz
    enpred = en
 enddo
 ! primitives of the final state
 call cons2prim_fluid(n, xyz, rhostar, pxyz, en, ien_type, w, vxyz, dens, u, pr, ierrs)
 where (h <= 0._dp) ierrs = ierr_ok
 call first_error(ierrs, ierr, ibad)
end subroutine step_hydro

end module step_sph
