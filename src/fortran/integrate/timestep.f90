!> Timestep control: the factors of the SPH step's Courant and force conditions (C_cour, C_force;
!! the conditions themselves are evaluated with the forces, force.f90), the tolerance of its
!! predictor-corrector (tolv, step_sph.f90), and the steps of particles moving under the metric force.
!!
!! dt = dtfixed if dtfixed > 0 (a fixed step, for symplectic long-term integration and for
!! convergence studies); otherwise dt = dt_grforce(C C_force, M, r) (extern_gr: at least
!! 100/C_force steps per local Keplerian orbit; C the metric's step_factor, 1 in Boyer-Lindquist
!! coordinates and below 1 in Kerr-Schild's, where orbits need more steps for the same accuracy)
!! in a curved metric, and no limit in Minkowski
!! (geodesics are straight lines, integrated exactly in one step). The last step of an output
!! interval is shortened (or stretched by at most a fraction dt_snap) to land exactly on it.
module timestep
 use grsph_kinds, only: dp
 use errors,      only: ierr_ok, ierr_bad_param
 use metric,      only: mass1, has_gravity, step_factor
 use extern_gr,   only: dt_grforce
 use step_leapfrog, only: iorder
 implicit none
 private
 real(dp), public, protected :: c_cour = 0.3_dp    !< Courant factor (PHANTOM's C_cour)
 real(dp), public, protected :: c_force = 0.25_dp  !< force timestep factor (PHANTOM's C_force)
 real(dp), public, protected :: dtfixed = 0._dp    !< fixed timestep (code units); 0 = use C_force
 real(dp), public, protected :: tolv = 1.e-2_dp    !< predictor-corrector tolerance of the SPH step (PHANTOM's tolv)
 logical,  public, protected :: use_limiter = .true. !< Saitoh & Makino's limiter of individual timesteps (block_steps.f90)
 real(dp), parameter :: dt_snap = 1.e-6_dp         !< relative slack for landing on an output time
 public :: set_timestep_params, get_dt_geodesic, dt_metric_substep, land_on_output, time_after

contains

!> Set the Courant factor of the SPH step (0 < C_cour <= 1), C_force (0 < C_force <= 10),
!! dtfixed (>= 0), the predictor-corrector tolerance of the SPH step (0 < tolv < 1) and whether
!! individual timesteps are limited (ilimiter = 1) or not (0: only to show what it prevents).
subroutine set_timestep_params(c_cour_in, c_force_in, dtfixed_in, tolv_in, ilimiter, ierr)
 real(dp), intent(in)  :: c_cour_in, c_force_in, dtfixed_in, tolv_in
 integer,  intent(in)  :: ilimiter
 integer,  intent(out) :: ierr
 ierr = ierr_ok
 if (.not.(c_cour_in > 0._dp .and. c_cour_in <= 1._dp) .or. .not.(c_force_in > 0._dp .and. c_force_in <= 10._dp) &
     .or. .not.(dtfixed_in >= 0._dp) .or. .not.(tolv_in > 0._dp .and. tolv_in < 1._dp) &
     .or. ilimiter < 0 .or. ilimiter > 1) then
    ierr = ierr_bad_param
    return
 endif
 c_cour = c_cour_in
 c_force = c_force_in
 dtfixed = dtfixed_in
 tolv = tolv_in
 use_limiter = (ilimiter == 1)
end subroutine set_timestep_params

!> Next step for a particle at metric radius r and time t, given the output time tout.
pure real(dp) function get_dt_geodesic(r, t, tout) result(dt)
 real(dp), intent(in) :: r, t, tout
 if (dtfixed > 0._dp) then
    dt = dtfixed
 elseif (has_gravity()) then
    dt = dt_grforce(c_force*step_factor(iorder), mass1, r)
 else
    dt = tout - t
 endif
 dt = land_on_output(dt, t, tout)
end function get_dt_geodesic

!> The step dt from t, shortened (or stretched by at most dt_snap) to end exactly on tout.
pure real(dp) function land_on_output(dt, t, tout) result(dtout)
 real(dp), intent(in) :: dt, t, tout
 dtout = dt
 if ((tout - t)/(1._dp + dt_snap) <= dt) dtout = tout - t   ! divided, not dt multiplied: dt may be huge
end function land_on_output

!> The time after a step dt from t towards tout: exactly tout for the step that lands on it.
pure real(dp) function time_after(t, dt, tout) result(tnew)
 real(dp), intent(in) :: t, dt, tout
 if (dt >= tout - t) then
    tnew = tout
 else
    tnew = t + dt
 endif
end function time_after

!> Metric-force sub-step of an SPH particle at metric radius r, smoothing length h, under a
!! metric force of magnitude fmag = |f_i| (PHANTOM's dt_ext; docs/theory.md):
!! C C_force min(sqrt(h/|f|), 2 pi r^(3/2)/(100 sqrt M)), C the metric's step_factor for the
!! leapfrog the sub-steps take.
pure real(dp) function dt_metric_substep(r, h, fmag) result(dt)
 real(dp), intent(in) :: r, h, fmag
 real(dp) :: cf
 cf = c_force*step_factor(2)
 dt = dt_grforce(cf, mass1, r)
 if (fmag > 1.e-300_dp*h) dt = min(dt, cf*sqrt(h/fmag))
end function dt_metric_substep

end module timestep
