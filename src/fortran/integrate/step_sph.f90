!> One global timestep of SPH hydrodynamics (PHANTOM's kick-drift-kick leapfrog with a
!! predictor-corrector for the velocity-dependent forces, and the metric force in sub-steps;
!! LP19 Sec. 6; docs/theory.md):
!!
!!   p^{n+1/2} = p^n + dt/2 f^n,  en^{n+1/2} = en^n + dt/2 den^n            (SPH half kick)
!!   x, p under the metric force alone over dt, in nsub_a equal sub-steps of the generalised
!!   Stoermer-Verlet step (step_leapfrog: implicit kick, implicit drift, kick), at fixed rho*^n
!!   and en; nsub_a = ceiling(dt/dt_ext,a), dt_ext,a = C_force min(sqrt(h_a/|f_a|),
!!   2 pi r_a^(3/2)/(100 sqrt M)) at the start of the step (PHANTOM's dt_ext, there the minimum
!!   over all particles), so that the hole sets the sub-steps and the gas the SPH step.
!!   (Minkowski: the drift x^{n+1} = x^n + dt v(p^{n+1/2}, en^{n+1/2}; rho*^n) is exact.)
!!   accretion: particles now inside accradius (metric radius) are removed, their state frozen
!!   rho*^{n+1}, h, Omega at x^{n+1}                                           (density)
!!   with self-gravity, its potential and acceleration g^{n+1} at x^{n+1}, once (it depends on
!!   the positions and h alone, so the corrector's force evaluations reuse it)
!!   p* = p^{n+1/2} + dt/2 f^n, en* likewise -> primitives -> f^{n+1}, den^{n+1}   (predictor, force)
!!   p^{n+1} = p^{n+1/2} + dt/2 f^{n+1}, en^{n+1} likewise                     (corrector)
!! The force is evaluated again from the corrected state while max_a |p_a - p*_a|^2 > tolv <p^2>
!! (PHANTOM's test, max |dv|^2/v_rms < tolv, with the rms momentum in place of its unit velocity
!! scale, so that it means the same in any units). The miss itself, dt/2 (f^{n+1} - f^n), is
!! the change of the force over the step, not an error: what is left in p^{n+1} is the
!! velocity dependence of the viscosity times the miss, about C_cour/2 |p - p*|.
!! Fixed particles (ifixed /= 0: walls of a shock tube) are neither kicked nor drifted.
!!
!! The metric at every particle is read from the metric cache (metric_cache.f90), valid at the
!! positions of the start of the step; the sub-steps leave the metric at the new positions in it
!! (their last evaluation), and in flat spacetime it does not change, so a step evaluates no metric
!! at a position where it is already known.
!!
!! Individual timesteps (docs/theory.md; PHANTOM's block scheme, Saitoh & Makino 2009): each
!! particle a takes the step above over its own Delta_a, on a grid of power-of-two bins
!! (block_steps.f90), and the routine here is one substep of that grid, from t to t + dt_sub,
!! the smallest step in use. A particle that begins a step at t gets its half kick and the whole
!! metric part of its step at once (begin_steps: x^{n+1}_a, p after the sub-steps), and is then
!! carried to each substep's end along that metric part: in Minkowski the straight line
!! x^n + tau v^{n+1/2} (tau = t - t^n_a, as a Newtonian leapfrog's drift), in a curved metric the
!! cubic Hermite interpolant between (x^n, v) at the start of the sub-steps and (x^{n+1}, v) at
!! their end (a straight chord of a long step on an orbit cuts inside it: 1 % of r over a 20-degree
!! step), and the momentum's metric change dp_metric alike with the metric force at both ends. Its
!! state at an intermediate time is then p_a(t) = p^n + tau f^n + dp_metric(tau), en_a(t) =
!! en^n + tau den^n (first order in the SPH force, as PHANTOM predicts inactive particles), and
!! these are the states its active neighbours see; its density, forces and closing kick come only
!! at the end of its own step, as above with the predictor p* = p^{n+1/2} + Delta/2 f^n.
!! With every particle beginning and ending its step in the same substep this is the global step.
module step_sph
 use grsph_kinds,  only: dp
 use errors,       only: ierr_ok, ierr_metric_singular, first_error
 use boundary,     only: wrap_position
 use metric,       only: has_gravity, metric_radius, get_metric, get_metric_derivs, imetric, metric_properties
 use metric_cache, only: metric_cache_t, slot
 use cons2prim,    only: cons2prim_fluid, conservative_to_primitive, ien_energy, ien_entropy
 use kernel,       only: radkern
 use eos,          only: entropy_from_pressure
 use density,      only: get_density, weighted_density, weight_of
 use force,        only: get_force
 use neighbours,   only: leaf_neighbours_t
 use fluid_state,  only: fluid_t
 use step_leapfrog, only: geo_state, init_fluid_state, leapfrog_substep
 use timestep,     only: dt_metric_substep, c_cour, c_force, tolv
 use selfgravity,  only: use_selfgravity, gravity_on_tree
 use softening,    only: softened
 implicit none
 private
 integer, parameter :: itsmax_corr = 10

 !> What a particle's step keeps while it spans several substeps (individual timesteps): its
 !! state at the start of the step (x0, p0, en0, and for the energy form its entropy ent0, the
 !! fall-back of cons2prim:dual_energy_primitive), the momentum after the half kick and the metric
 !! part (pm) and the energy variable after the half kick (enhalf), the position at the end of
 !! the step (xend, wrapped into a periodic box), and its self-gravity from the last time it was
 !! computed (gself, the grad-h coefficients gradh). With paths set (individual timesteps: a
 !! particle is seen between the ends of its step) also the displacement dx to xend (unwrapped)
 !! and the velocities (v0, v1) and metric forces (g0, g1) at the start and end of the metric part
 !! (the path between, module header). With accretion (entropy form or self-gravity), pend holds the energy
 !! each particle will lose when its density is next computed, for neighbours accreted since
 !! (add_removal_work). What a run does not read is not allocated (size 0): the path with global
 !! steps, gself and gradh without self-gravity (15 and 4 reals a particle), pend without accretion.
!! pairs: the self-gravity's softened pairs of the last density's tree, the force's neighbours
!! (unallocated without self-gravity).
 type, public :: step_state_t
    real(dp), allocatable :: x0(:,:), p0(:,:), en0(:), ent0(:), pm(:,:), enhalf(:), xend(:,:), dx(:,:)
    real(dp), allocatable :: v0(:,:), v1(:,:), g0(:,:), g1(:,:), gself(:,:), gradh(:), pend(:)
    type(leaf_neighbours_t), allocatable :: pairs(:)
    logical :: paths = .false.
 end type step_state_t

 !> The limiter's data of one substep (block_steps.f90): the particles' bins, and what the force
 !! pass gathers, the largest bin among each active particle's neighbours and the bin each
 !! particle must at least be woken to.
 type, public :: limiter_t
    integer, allocatable :: ibin(:), ibin_neigh(:), ibin_wake(:)
 end type limiter_t

 public :: derivs_hydro, step_hydro, step_block, begin_steps, allocate_step_state

contains

!> Space for the step state of the n particles of fluid fl, with their paths if paths is set and
!! the pending removal work if accreting (accretion in the entropy form or with self-gravity);
!! zero self-gravity until it is computed.
subroutine allocate_step_state(st, fl, paths, accreting)
 type(step_state_t), intent(out) :: st
 type(fluid_t),      intent(in)  :: fl
 logical,            intent(in)  :: paths, accreting
 integer :: n, np, ng, na
 n = fl%n
 np = merge(n, 0, paths)
 ng = merge(n, 0, use_selfgravity)
 na = merge(n, 0, accreting .and. has_gravity() .and. (fl%ien_type == ien_entropy .or. use_selfgravity))
 st%paths = paths
 allocate(st%x0(3,n), st%p0(3,n), st%en0(n), st%ent0(n), st%pm(3,n), st%enhalf(n), st%xend(3,n), st%dx(3,np), &
          st%v0(3,np), st%v1(3,np), st%g0(3,np), st%g1(3,np), st%gself(3,ng), st%gradh(ng), st%pend(na))
 st%pend = 0._dp
 st%x0 = 0._dp
 st%p0 = 0._dp
 st%en0 = 0._dp
 st%ent0 = 0._dp
 st%pm = 0._dp
 st%enhalf = 0._dp
 st%xend = 0._dp
 st%dx = 0._dp
 st%v0 = 0._dp
 st%v1 = 0._dp
 st%g0 = 0._dp
 st%g1 = 0._dp
 st%gself = 0._dp
 st%gradh = 0._dp
end subroutine allocate_step_state

!> Density, primitives and forces for the current state of fl: what a step needs to start (the
!! metric cache mc holds the metric at the particles). dtpart, if present, gets each particle's
!! own allowed step.
subroutine derivs_hydro(fl, mc, dtcourant, ierr, ibad, dtpart)
 type(fluid_t),        intent(inout) :: fl
 type(metric_cache_t), intent(in)    :: mc
 real(dp),             intent(out)   :: dtcourant
 integer,              intent(out)   :: ierr, ibad
 real(dp), intent(out), optional     :: dtpart(:)
 integer, allocatable :: ierrs(:)
 real(dp), allocatable :: gself(:,:), gradh(:)
 type(leaf_neighbours_t), allocatable :: pairs(:)
 allocate(gself(3,merge(fl%n, 0, use_selfgravity)), gradh(merge(fl%n, 0, use_selfgravity)))
 gself = 0._dp
 gradh = 0._dp
 call density_and_gravity(fl, mc, gself, gradh, pairs, ierr, ibad)
 if (ierr /= ierr_ok) return
 allocate(ierrs(fl%n))
 call cons2prim_fluid(fl%n, mc, fl%h, fl%rhostar, fl%pxyz, fl%en, fl%ien_type, fl%w, fl%vxyz, fl%dens, fl%u, &
                      fl%pr, ierrs)
 call first_error(ierrs, ierr, ibad)
 if (ierr /= ierr_ok) return
 call get_force(fl, mc, gself, gradh, c_cour, c_force, dtcourant, ierr, ibad, dtpart=dtpart, pairs=pairs)
end subroutine derivs_hydro

!> Density at the current positions (which builds the tree the pair loops use) of the particles
!! with active set (all, if absent) and, with self-gravity on, their potential fl%phi,
!! acceleration gself on that tree and the coefficients gradh of its grad-h terms, which the
!! force pass adds (the others keep theirs; zero without gravity), and pairs, the softened pairs,
!! which are the force's neighbours (unallocated without gravity: an unallocated actual argument
!! is an absent optional one, so get_force(..., pairs=pairs) then searches the tree itself).
!! The density's weights, if any, are the lapse of the metric cache mc (valid at the current positions).
subroutine density_and_gravity(fl, mc, gself, gradh, pairs, ierr, ibad, active)
 type(fluid_t),        intent(inout) :: fl
 type(metric_cache_t), intent(in)    :: mc
 real(dp),             intent(inout) :: gself(:,:), gradh(:)
 type(leaf_neighbours_t), allocatable, intent(out) :: pairs(:)
 integer,              intent(out)   :: ierr, ibad
 logical,              intent(in), optional :: active(:)
 call density_of(fl, mc, fl%h, fl%rhostar, fl%omega, ierr, ibad, active)
 if (ierr /= ierr_ok .or. .not. use_selfgravity) return
 call gravity_on_tree(fl%n, fl%h, fl%pmass, fl%rhostar, fl%omega, fl%phi, gself, ierr, gradh, active, pairs)
end subroutine density_and_gravity

!> The density (rho*, Omega, h) of fl's particles with active set, or of all, into the arrays
!! given, weighted by the lapse of the metric cache mc if the density is (density.f90).
subroutine density_of(fl, mc, h, rhostar, omega, ierr, ibad, active)
 type(fluid_t),        intent(in)    :: fl
 type(metric_cache_t), intent(in)    :: mc
 real(dp),             intent(inout) :: h(:), rhostar(:), omega(:)
 integer,              intent(out)   :: ierr, ibad
 logical,              intent(in), optional :: active(:)
 real(dp), allocatable :: weight(:)
 integer :: i
 if (weighted_density()) then
    allocate(weight(fl%n))
    weight = 1._dp
    do i = 1, fl%n
       if (h(i) > 0._dp) weight(i) = weight_of(mc%gcon(0,0,slot(mc, i)))
    enddo
    call get_density(fl%n, fl%xyz, fl%pmass, h, rhostar, omega, ierr, ibad, active, weight)
 else
    call get_density(fl%n, fl%xyz, fl%pmass, h, rhostar, omega, ierr, ibad, active)
 endif
end subroutine density_of

!> Advance every live particle by dt (module header): one substep in which every moving particle
!! begins and ends its step. On entry fl%fxyz, fl%den are the forces of the current state and mc
!! the metric at the current positions; on exit those of the new one, and dtcourant the next
!! Courant step (on a cons2prim failure, ierr and ibad name the particle, whose p and en hold the
!! state that failed). nsub is the number of particle-sub-steps of the metric force taken (0 in
!! Minkowski); particles inside accradius after the drift are accreted (h < 0), with x, p, en and
!! the primitives frozen at that moment.
subroutine step_hydro(fl, mc, dt, accradius, dtcourant, nsub, ierr, ibad)
 type(fluid_t),        intent(inout) :: fl
 type(metric_cache_t), intent(inout) :: mc
 real(dp),             intent(in)    :: dt, accradius
 real(dp),             intent(out)   :: dtcourant
 integer,              intent(out)   :: nsub, ierr, ibad
 type(step_state_t) :: st
 real(dp), allocatable :: dtstep(:), dtpart(:)
 logical, allocatable  :: all_of_them(:)
 integer :: n
 n = fl%n
 allocate(dtstep(n), dtpart(n), all_of_them(n))
 call allocate_step_state(st, fl, .false., accradius > 0._dp)
 dtstep = dt
 all_of_them = .true.
 call step_block(fl, mc, st, all_of_them, all_of_them, dtstep, dtstep, accradius, dtpart, nsub, ierr, ibad)
 dtcourant = minval(dtpart, mask=(fl%h > 0._dp))
end subroutine step_hydro

!> Begin a step for the moving particles with begin set: the half kick p^{n+1/2} = p0 + Delta/2 f,
!! en^{n+1/2} = en0 + Delta/2 den, then the metric part of the whole step (sub-steps) or, in
!! Minkowski, the velocity of the half-step state; st gets pm, enhalf, xend, dx, v0, v1, g0, g1. The start
!! state (x0, p0, en0) is taken from fl, or, where restart is set (a step cut short by the
!! limiter, begun again over its new length), kept from st, the metric at x0 then evaluated anew.
!! For the steps that also end in this substep (ends_now) the cache keeps the metric the sub-steps
!! left at xend, marked in cached (module header).
subroutine begin_steps(fl, mc, st, begin, restart, ends_now, dtstep, accradius, cached, nsub, ierr, ibad)
 type(fluid_t),        intent(inout) :: fl
 type(metric_cache_t), intent(inout) :: mc
 type(step_state_t),   intent(inout) :: st
 logical,              intent(in)    :: begin(:), restart(:), ends_now(:)
 real(dp),             intent(in)    :: dtstep(:), accradius
 logical,              intent(inout) :: cached(:)
 integer,              intent(out)   :: nsub, ierr, ibad
 integer, allocatable :: ierrs(:)
 integer :: i, n
 logical :: energy_form
 n = fl%n
 energy_form = (fl%ien_type == ien_energy)
 nsub = 0
 allocate(ierrs(n))
 !$omp parallel do default(none) shared(n, fl, st, begin, restart, dtstep, energy_form) private(i)
 do i = 1, n
    if (.not. begin(i)) cycle
    if (.not. restart(i)) then
       st%x0(:,i) = fl%xyz(:,i)
       st%p0(:,i) = fl%pxyz(:,i)
       st%en0(i) = fl%en(i)
       if (energy_form .and. fl%dens(i) > 0._dp) st%ent0(i) = entropy_from_pressure(fl%pr(i), fl%dens(i))
    endif
    st%pm(:,i) = st%p0(:,i) + 0.5_dp*dtstep(i)*fl%fxyz(:,i)
    st%enhalf(i) = st%en0(i) + 0.5_dp*dtstep(i)*fl%den(i)
 enddo
 !$omp end parallel do
 if (has_gravity()) then
    ! the energy form's half-kicked state checked (and en reset where it cannot be trusted)
    ! before the sub-steps solve it at fixed en
    ierrs = ierr_ok
    if (energy_form) then
       call cons2prim_fluid(n, mc, fl%h, fl%rhostar, st%pm, st%enhalf, fl%ien_type, fl%w, fl%vxyz, fl%dens, fl%u, &
                            fl%pr, ierrs, begin, st%ent0)
    endif
    if (all(ierrs == ierr_ok .or. .not. begin)) then
       call metric_substeps(fl, mc, st, dtstep, accradius, begin, restart, ends_now, cached, nsub, ierrs)
    endif
 else
    call cons2prim_fluid(n, mc, fl%h, fl%rhostar, st%pm, st%enhalf, fl%ien_type, fl%w, fl%vxyz, fl%dens, fl%u, &
                         fl%pr, ierrs, begin, st%ent0)
    !$omp parallel do default(none) shared(n, fl, st, begin, dtstep, ierrs) private(i)
    do i = 1, n
       if (.not. begin(i) .or. ierrs(i) /= ierr_ok) cycle
       if (st%paths) then
          st%v0(:,i) = fl%vxyz(:,i)
          st%v1(:,i) = fl%vxyz(:,i)
          st%g0(:,i) = 0._dp
          st%g1(:,i) = 0._dp
          st%dx(:,i) = dtstep(i)*fl%vxyz(:,i)
       endif
       st%xend(:,i) = st%x0(:,i) + dtstep(i)*fl%vxyz(:,i)
       call wrap_position(st%xend(:,i))
    enddo
    !$omp end parallel do
 endif
 where (.not. begin) ierrs = ierr_ok
 call first_error(ierrs, ierr, ibad)
 if (ierr /= ierr_ok) then      ! the run stops: show the state that failed
    fl%pxyz(:,ibad) = st%pm(:,ibad)
    fl%en(ibad) = st%enhalf(ibad)
 endif
end subroutine begin_steps

!> One substep of the block scheme (module header), which ends at t_end: the moving particles
!! with starting set begin a step of length dtstep here (begin_steps), every moving particle is
!! carried to t_end (tau = t_end - the start of its step), and those with ending set finish their
!! step at t_end: accretion inside accradius, density (and self-gravity), the predictor-corrector
!! and the closing kick, with each one's next allowed step in dtpart. The others are left in their
!! predicted state at t_end. With lim present the limiter's data are gathered (get_force).
subroutine step_block(fl, mc, st, starting, ending, dtstep, tau, accradius, dtpart, nsub, ierr, ibad, lim)
 type(fluid_t),        intent(inout) :: fl
 type(metric_cache_t), intent(inout) :: mc
 type(step_state_t),   intent(inout) :: st
 logical,              intent(in)    :: starting(:), ending(:)
 real(dp),             intent(in)    :: dtstep(:), tau(:), accradius
 real(dp),             intent(out)   :: dtpart(:)
 integer,              intent(out)   :: nsub, ierr, ibad
 type(limiter_t),      intent(inout), optional :: lim
 real(dp), allocatable :: ppred(:,:), p2(:)
 integer, allocatable  :: ierrs(:)
 logical, allocatable  :: live(:), moving(:), fin(:), upd(:), cached(:), restart(:), gone(:), near(:)
 real(dp), allocatable :: rs_with(:), rs_without(:)
 real(dp) :: errmax, dtcourant, dpm(3), dwork
 integer  :: i, its, n
 logical  :: curved

 ibad = 0
 nsub = 0
 n = fl%n
 dtpart = huge(1._dp)
 allocate(ppred(3,n), p2(n), ierrs(n), live(n), moving(n), fin(n), upd(n), cached(n), restart(n), gone(n))
 live = (fl%h > 0._dp)
 moving = (live .and. fl%ifixed == 0)
 fin = ending .and. moving     ! kicked and corrected
 upd = ending .and. live       ! density and forces anew (walls: density only)
 cached = .false.
 restart = .false.
 call begin_steps(fl, mc, st, starting .and. moving, restart, fin, dtstep, accradius, cached, nsub, ierr, ibad)
 if (ierr /= ierr_ok) return
 ! every moving particle to t_end: the end of its step, or a point on its path (module header)
 curved = has_gravity()
 !$omp parallel do default(none) shared(n, fl, st, moving, fin, tau, dtstep, curved) private(i)
 do i = 1, n
    if (.not. moving(i)) cycle
    if (fin(i)) then
       fl%xyz(:,i) = st%xend(:,i)
    else
       if (curved) then
          fl%xyz(:,i) = st%x0(:,i) + hermite(tau(i)/dtstep(i), dtstep(i)*st%v0(:,i), st%dx(:,i), dtstep(i)*st%v1(:,i))
       else
          fl%xyz(:,i) = st%x0(:,i) + tau(i)*st%v0(:,i)
       endif
       call wrap_position(fl%xyz(:,i))
    endif
 enddo
 !$omp end parallel do
 if (has_gravity()) then
    call refresh_metric(fl, mc, moving .and. .not. cached, ierr, ibad)
    if (ierr /= ierr_ok) return
    if (accradius > 0._dp) then
       gone = fin
       do i = 1, n
          if (gone(i)) gone(i) = (metric_radius(fl%xyz(:,i)) < accradius)   ! of those whose step ends only
          if (gone(i)) call accrete(i, ierr)
          if (ierr /= ierr_ok) then
             ibad = i      ! no physical state: loudly, not a frozen NaN in the totals
             return
          endif
       enddo
       if (size(st%pend) > 0 .and. any(gone)) then
          dwork = 0._dp
          call add_removal_work(fl, mc, gone, upd, st%pend, dwork, near, rs_with, rs_without)
          fl%removal_work = fl%removal_work + dwork
       endif
    endif
 endif
 ! the predicted conserved state at t_end: the predictor of the finishing particles, the first-
 ! order prediction of the others (module header)
 !$omp parallel do default(none) shared(n, fl, st, moving, fin, tau, dtstep, ppred) private(i, dpm)
 do i = 1, n
    if (.not. moving(i)) cycle
    if (fin(i)) then
       fl%pxyz(:,i) = st%pm(:,i) + 0.5_dp*dtstep(i)*fl%fxyz(:,i)
       fl%en(i) = st%enhalf(i) + 0.5_dp*dtstep(i)*fl%den(i)
       ppred(:,i) = fl%pxyz(:,i)
    else
       dpm = st%pm(:,i) - (st%p0(:,i) + 0.5_dp*dtstep(i)*fl%fxyz(:,i))    ! the metric part's change
       fl%pxyz(:,i) = st%p0(:,i) + tau(i)*fl%fxyz(:,i) &
                      + hermite(tau(i)/dtstep(i), dtstep(i)*st%g0(:,i), dpm, dtstep(i)*st%g1(:,i))
       fl%en(i) = st%en0(i) + tau(i)*fl%den(i)
    endif
 enddo
 !$omp end parallel do
 call density_and_gravity(fl, mc, st%gself, st%gradh, st%pairs, ierr, ibad, upd)
 if (ierr /= ierr_ok) return
 call cons2prim_fluid(n, mc, fl%h, fl%rhostar, fl%pxyz, fl%en, fl%ien_type, fl%w, fl%vxyz, fl%dens, fl%u, &
                      fl%pr, ierrs, live, st%ent0)
 call first_error(ierrs, ierr, ibad)
 if (ierr /= ierr_ok) return
 ! the neighbours of the particles accreted here: their loss at fixed p and K (add_removal_work)
 if (allocated(near)) call pdv_of_removal(fl, mc, near, upd, rs_with, rs_without, st%pend)
 ! the energies of the particles whose density is new now hold the loss from neighbours accreted
 ! since their last one (in one order: the sum repeats bit for bit)
 do i = 1, size(st%pend)
    if (.not. upd(i)) cycle
    fl%removal_work = fl%removal_work + st%pend(i)
    st%pend(i) = 0._dp
 enddo
 if (.not. any(upd)) return
 do its = 1, itsmax_corr
    if (present(lim)) then
       call get_force(fl, mc, st%gself, st%gradh, c_cour, c_force, dtcourant, ierr, ibad, upd, dtpart, lim%ibin, &
                      lim%ibin_neigh, lim%ibin_wake, pairs=st%pairs)
    else
       call get_force(fl, mc, st%gself, st%gradh, c_cour, c_force, dtcourant, ierr, ibad, upd, dtpart, pairs=st%pairs)
    endif
    if (ierr /= ierr_ok) return
    ! corrector of the finishing particles
    errmax = 0._dp
    !$omp parallel do default(none) shared(n, dtstep, fin, st, fl, ppred, p2) private(i) reduction(max:errmax)
    do i = 1, n
       p2(i) = 0._dp
       if (.not. fin(i)) cycle
       fl%pxyz(:,i) = st%pm(:,i) + 0.5_dp*dtstep(i)*fl%fxyz(:,i)
       fl%en(i) = st%enhalf(i) + 0.5_dp*dtstep(i)*fl%den(i)
       errmax = max(errmax, sum((fl%pxyz(:,i) - ppred(:,i))**2))
       p2(i) = sum(fl%pxyz(:,i)**2)
    enddo
    !$omp end parallel do
    ! summed in one order (an OpenMP sum's order varies from run to run, and with it, where the
    ! test is close, the number of corrections: runs would not repeat bit for bit)
    if (errmax <= tolv*sum(p2)/max(count(fin), 1)) exit
    ppred = fl%pxyz
    call cons2prim_fluid(n, mc, fl%h, fl%rhostar, fl%pxyz, fl%en, fl%ien_type, fl%w, fl%vxyz, fl%dens, fl%u, &
                         fl%pr, ierrs, fin, st%ent0)
    call first_error(ierrs, ierr, ibad)
    if (ierr /= ierr_ok) return
 enddo
 ! primitives of the final state
 call cons2prim_fluid(n, mc, fl%h, fl%rhostar, fl%pxyz, fl%en, fl%ien_type, fl%w, fl%vxyz, fl%dens, fl%u, &
                      fl%pr, ierrs, upd, st%ent0)
 call first_error(ierrs, ierr, ibad)

contains

 !> Remove particle k: h < 0, and its state (x^{n+1}, p and en after the metric drift, the
 !! primitives of that state, from the metric at x^{n+1}) frozen, so that what it carried in stays
 !! in the totals; ierrk from cons2prim of that state.
subroutine accrete(k, ierrk)
 integer, intent(in)  :: k
 integer, intent(out) :: ierrk
 fl%pxyz(:,k) = st%pm(:,k)
 fl%en(k) = st%enhalf(k)
 call conservative_to_primitive(mc%gcon(:,:,k), mc%sqrtg(k), fl%rhostar(k), fl%pxyz(:,k), fl%en(k), fl%ien_type, &
                                 fl%w(k), fl%vxyz(:,k), fl%dens(k), fl%u(k), fl%pr(k), ierrk)
 if (ierrk /= ierr_ok) return
 fl%h(k) = -abs(fl%h(k))
 live(k) = .false.
 moving(k) = .false.
 fin(k) = .false.
 upd(k) = .false.
 fl%fxyz(:,k) = 0._dp
 fl%den(k) = 0._dp
end subroutine accrete

end subroutine step_block

!> The energy the live gas loses, besides the accreted particles' own, when the particles with
!! gone set are accreted (just now: h < 0; docs/theory.md, accretion), as the .ev measures it
!! (sum m e + E_pot of the live gas, each particle's e and phi as last computed). In the entropy
!! form the neighbours a of the particles gone (those in a's kernel: near) lose density, and with
!! it energy at fixed p_a and K_a (LP19's Hamiltonian H = sum m e changes by m sqrt(-g) P/rho*^2
!! per unit rho*, the derivative that gives the pressure force): m [e_a(rho*_with) -
!! e_a(rho*_without)], both at the present positions, rs_with solved here with the particles gone
!! put back, rho*_without by the substep's own density where it computes a's (upd), else solved
!! here too, into rs_without (before the substep's density, whose tree the forces reuse; the first-order
!! estimate, m sqrt(-g) P/(rho*^2 Omega) m W_ab, overstates the loss by 3-13 % where h responds
!! strongly: 1-30 removals from the sparse gas at a horizon). With self-gravity, b's share
!! m phi_b/2 leaves E_pot at once (in either form) and each live particle's share of the pair,
!! m^2 psi_ab/2 (the softened pair potential), when its potential is next computed. So work +=
!! sum_b m phi_b/2 and pend_a gets the rest, which step_block counts when a's density (and
!! potential) is next computed; what was pending on the particles gone is dropped, since their
!! frozen states never saw it. The neighbours are found in the box of the particles gone; the
!! potentials take every live particle against every one gone (few at a time), the softening
!! evaluated only for the pairs within a kernel (beyond both the pair potential is -1/r).
subroutine add_removal_work(fl, mc, gone, upd, pend, work, near, rs_with, rs_without)
 type(fluid_t),        intent(in)    :: fl
 type(metric_cache_t), intent(in)    :: mc
 logical,              intent(in)    :: gone(:), upd(:)
 real(dp),             intent(inout) :: pend(:), work
 logical,  allocatable, intent(out)  :: near(:)
 real(dp), allocatable, intent(out)  :: rs_with(:), rs_without(:)
 integer, allocatable :: bs(:)
 real(dp), allocatable :: h1(:), om1(:)
 real(dp) :: r, r2, psi_a, fa, pa, ia, fb, pb, ib, lo(3), hi(3), reach
 integer  :: a, j, ierr, ibad
 bs = pack([(a, a = 1, fl%n)], gone)
 allocate(near(fl%n))
 if (use_selfgravity) then
    do j = 1, size(bs)
       work = work + 0.5_dp*fl%pmass*fl%phi(bs(j))
    enddo
 endif
 ! the box of the particles gone: a neighbour's kernel reaches it (no pair is tested outside)
 lo = minval(fl%xyz(:,bs), dim=2)
 hi = maxval(fl%xyz(:,bs), dim=2)
 !$omp parallel do default(none) shared(fl, bs, near, pend, radkern, use_selfgravity, lo, hi) &
 !$omp private(a, j, r, r2, psi_a, fa, pa, ia, fb, pb, ib, reach)
 do a = 1, fl%n
    near(a) = .false.
    if (.not. (fl%h(a) > 0._dp)) cycle
    reach = radkern*fl%h(a)
    if (all(fl%xyz(:,a) > lo - reach .and. fl%xyz(:,a) < hi + reach)) then
       do j = 1, size(bs)
          near(a) = near(a) .or. sum((fl%xyz(:,a) - fl%xyz(:,bs(j)))**2) < reach**2
       enddo
    endif
    if (.not. use_selfgravity) cycle
    psi_a = 0._dp
    do j = 1, size(bs)
       r2 = sum((fl%xyz(:,a) - fl%xyz(:,bs(j)))**2)
       if (r2 >= (radkern*max(fl%h(a), abs(fl%h(bs(j)))))**2) then
          psi_a = psi_a - 1._dp/sqrt(r2)     ! beyond both kernels the softened pair is -1/r (softening.f90)
       else
          r = sqrt(r2)
          call softened(r/fl%h(a), fa, pa, ia)
          call softened(r/abs(fl%h(bs(j))), fb, pb, ib)
          psi_a = psi_a + 0.5_dp*(pa/fl%h(a) + pb/abs(fl%h(bs(j))))
       endif
    enddo
    pend(a) = pend(a) + 0.5_dp*fl%pmass**2*psi_a
 enddo
 !$omp end parallel do
 where (gone) pend = 0._dp
 near = near .and. fl%pr > 0._dp
 if (fl%ien_type /= ien_entropy .or. .not. any(near)) then
    deallocate(near)            ! nothing for pdv_of_removal
    return
 endif
 h1 = merge(abs(fl%h), fl%h, gone)        ! the particles gone put back
 rs_with = fl%rhostar
 om1 = fl%omega
 call density_of(fl, mc, h1, rs_with, om1, ierr, ibad, near)
 rs_without = fl%rhostar
 if (ierr == ierr_ok .and. any(near .and. .not. upd)) then
    h1 = fl%h
    om1 = fl%omega
    call density_of(fl, mc, h1, rs_without, om1, ierr, ibad, near .and. .not. upd)
 endif
 if (ierr /= ierr_ok) deallocate(near)    ! a diagnostic: no count rather than a failed run
end subroutine add_removal_work

!> The pdV part of add_removal_work, once the substep's density is solved (the particles with upd
!! set) and the primitives are of the predicted state: pend_a += m [e_a(rs_with) - e_a(rho*_without)]
!! for the neighbours (near) of the particles accreted in this substep, both at a's present p and K,
!! rho*_without the substep's own where a's density is new (upd), else add_removal_work's rs_without.
subroutine pdv_of_removal(fl, mc, near, upd, rs_with, rs_without, pend)
 type(fluid_t),        intent(in)    :: fl
 type(metric_cache_t), intent(in)    :: mc
 logical,              intent(in)    :: near(:), upd(:)
 real(dp),             intent(in)    :: rs_with(:), rs_without(:)
 real(dp),             intent(inout) :: pend(:)
 integer :: a
 !$omp parallel do default(none) shared(fl, mc, near, upd, rs_with, rs_without, pend) private(a)
 do a = 1, fl%n
    if (near(a)) pend(a) = pend(a) + fl%pmass*(energy_at(fl, mc, a, rs_with(a)) &
                                               - energy_at(fl, mc, a, merge(fl%rhostar(a), rs_without(a), upd(a))))
 enddo
 !$omp end parallel do
end subroutine pdv_of_removal

!> The canonical energy e = p_i v^i + (1 + u)/U^0 of particle k of fl at its p and K with rho* = rs.
real(dp) function energy_at(fl, mc, k, rs)
 type(fluid_t),        intent(in) :: fl
 type(metric_cache_t), intent(in) :: mc
 integer,              intent(in) :: k
 real(dp),             intent(in) :: rs
 real(dp) :: w, v(3), dens, u, pr, u0
 integer  :: m, ierr
 m = slot(mc, k)
 w = fl%w(k)
 call conservative_to_primitive(mc%gcon(:,:,m), mc%sqrtg(m), rs, fl%pxyz(:,k), fl%en(k), fl%ien_type, w, v, &
                                dens, u, pr, ierr, u0=u0)
 energy_at = merge(dot_product(fl%pxyz(:,k), v) + (1._dp + u)/u0, 0._dp, ierr == ierr_ok)
end function energy_at

!> The cubic Hermite interpolant at s in [0, 1] of a change from 0 (slope d0) to d1 (slope e1),
!! slopes in units of the interval: s(1-s)^2 d0 + s^2(3-2s) d1 + s^2(s-1) e1.
pure function hermite(s, d0, d1, e1) result(y)
 real(dp), intent(in) :: s, d0(3), d1(3), e1(3)
 real(dp) :: y(3)
 y = s*(1._dp - s)**2*d0 + s*s*(3._dp - 2._dp*s)*d1 + s*s*(s - 1._dp)*e1
end function hermite

!> The metric (not its derivatives: those are read only where a step begins, and the sub-steps
!! leave them at the step's end) at the current positions of the particles with which set.
subroutine refresh_metric(fl, mc, which, ierr, ibad)
 type(fluid_t),        intent(in)    :: fl
 type(metric_cache_t), intent(inout) :: mc
 logical,              intent(in)    :: which(:)
 integer,              intent(out)   :: ierr, ibad
 integer, allocatable :: ierrs(:)
 integer :: i
 allocate(ierrs(fl%n))
 !$omp parallel do default(none) shared(fl, mc, which, ierrs) private(i)
 do i = 1, fl%n
    ierrs(i) = ierr_ok
    if (which(i)) call get_metric(fl%xyz(:,i), mc%gcov(:,:,i), mc%gcon(:,:,i), mc%sqrtg(i), ierrs(i))
 enddo
 !$omp end parallel do
 call first_error(ierrs, ierr, ibad)
end subroutine refresh_metric

!> The metric part of the step for the particles with begin set: equal sub-steps of the
!! generalised leapfrog over dtstep at fixed rho* and en (module header), from x0 and the
!! half-kicked momentum st%pm (updated in place); xend, dx, v0, v1, g0, g1 and the enthalpy guess w are set,
!! and the cache gets the metric derivatives at xend (read where the next step begins) and, for
!! a step that ends in this substep (its length is the substep's: every particle's, with global
!! steps; marked in cached), the metric at xend too. The start metric is the cache's, or, where
!! restart is set, evaluated at x0. Each particle takes its own number of sub-steps,
!! ceiling(Delta/dt_ext) from its own metric force at the start of the step: the metric part
!! couples no particles, so the gas far from the hole need not take the sub-steps of the gas
!! closest to it. Where dt_ext falls along the way (a plunge), the rest of the step is cut into
!! more sub-steps. A particle inside accradius is accreted where its step ends; until then its
!! neighbours see it. Where the horizon is a coordinate singularity (Boyer-Lindquist) it stops
!! where it falls inside accradius (a plunge on a long step of its own would otherwise go on
!! through the horizon, where the coordinates end), and a sub-step that would jump from within
!! twice accradius into the horizon is halved until it lands inside accradius. Where the
!! coordinates go on through the horizon (Kerr-Schild) it runs on, and stops only where a sub-step
!! from inside accradius fails or lands within accradius/2 (that sub-step undone: the singularity
!! at r = 0 is near): one that stopped at accradius sat still for the rest of its step while the
!! gas fell onto it, and a plunge's energy budget missed by 0.67 Delta-epsilon instead of 0.28
!! (first order in the step; docs/theory.md, accretion). nsub returns the particle-sub-steps taken.
subroutine metric_substeps(fl, mc, st, dtstep, accradius, begin, restart, ends_now, cached, nsub, ierrs)
 type(fluid_t),        intent(inout) :: fl
 type(metric_cache_t), intent(inout) :: mc
 type(step_state_t),   intent(inout) :: st
 real(dp), intent(in)    :: dtstep(:), accradius
 logical,  intent(in)    :: begin(:), restart(:), ends_now(:)
 logical,  intent(inout) :: cached(:)
 integer,  intent(out)   :: nsub, ierrs(:)
 type(geo_state) :: s, sprev
 real(dp) :: dtext, ds, remaining, xnew(3), gcov(0:3,0:3), gcon(0:3,0:3), sqrtg, dgcov(0:3,0:3,3)
 integer  :: i, k, nsubi, ierr
 real(dp) :: rnow, rprev
 logical  :: rotating, singular_horizon, curved
 nsub = 0
 call metric_properties(imetric, rotating, singular_horizon, curved, ierr)
 !$omp parallel do default(none) schedule(dynamic, 64) &
 !$omp shared(fl, mc, st, dtstep, accradius, begin, restart, ends_now, cached, ierrs, singular_horizon) &
 !$omp private(i, k, s, sprev, dtext, nsubi, ds, remaining, xnew, gcov, gcon, sqrtg, dgcov, rnow, rprev) &
 !$omp reduction(+:nsub)
 do i = 1, fl%n
    ierrs(i) = ierr_ok
    if (.not. begin(i)) cycle
    if (restart(i)) then
       call get_metric(st%x0(:,i), gcov, gcon, sqrtg, ierrs(i))
       if (ierrs(i) == ierr_ok) call get_metric_derivs(st%x0(:,i), dgcov, ierrs(i))
    else
       gcov = mc%gcov(:,:,i)
       gcon = mc%gcon(:,:,i)
       sqrtg = mc%sqrtg(i)
       dgcov = mc%dgcov(:,:,:,i)
    endif
    if (ierrs(i) /= ierr_ok) cycle
    call init_fluid_state(st%x0(:,i), st%pm(:,i), fl%rhostar(i), st%enhalf(i), fl%ien_type, fl%w(i), gcov, gcon, &
                          sqrtg, dgcov, s, ierrs(i))
    if (ierrs(i) /= ierr_ok) cycle
    if (st%paths) then
       st%v0(:,i) = s%v
       st%g0(:,i) = s%fnow
    endif
    rnow = metric_radius(s%x)
    dtext = dt_metric_substep(rnow, fl%h(i), norm2(s%fnow))
    nsubi = 1
    if (dtext < dtstep(i)) nsubi = ceiling(dtstep(i)/dtext)
    ds = dtstep(i)/nsubi
    remaining = dtstep(i)
    k = 0
    do while (nsubi > 0)
       sprev = s
       rprev = rnow      ! the metric radius of each state, evaluated once
       call leapfrog_substep(ds, s, ierrs(i), last=(nsubi == 1))    ! (its end read for the path only)
       if (ierrs(i) == ierr_ok) rnow = metric_radius(s%x)
       if (rprev < accradius .and. .not. singular_horizon) then
          if (ierrs(i) /= ierr_ok .or. rnow < 0.5_dp*accradius) then
             s = sprev      ! inside a regular horizon: it stops where it was (routine header)
             rnow = rprev
             ierrs(i) = ierr_ok
             exit
          endif
       endif
       if (ierrs(i) == ierr_metric_singular .and. rprev < 2._dp*accradius .and. ds > 1.e-8_dp*dtstep(i)) then
          ! the sub-step jumped the accretion radius into the horizon: halve it and go again,
          ! until one lands inside accradius (outside the horizon) and the plunge stops there
          s = sprev
          rnow = rprev
          ierrs(i) = ierr_ok
          ds = 0.5_dp*ds
          nsubi = ceiling(remaining/ds)
          cycle
       endif
       if (ierrs(i) /= ierr_ok) exit
       k = k + 1
       nsubi = nsubi - 1
       remaining = remaining - ds
       if (nsubi == 0 .or. (rnow < accradius .and. singular_horizon)) exit
       ! a particle falling into a stronger field (a plunge inside one long step of its own) gets
       ! more, shorter sub-steps for the rest of the step; never fewer
       dtext = dt_metric_substep(rnow, fl%h(i), norm2(s%fnow))
       if (remaining > nsubi*dtext) then
          nsubi = ceiling(remaining/dtext)
          ds = remaining/nsubi
       endif
    enddo
    nsub = nsub + k
    if (ierrs(i) /= ierr_ok) cycle
    xnew = s%x
    call wrap_position(xnew)
    st%xend(:,i) = xnew
    st%pm(:,i) = s%p
    if (st%paths) then
       st%dx(:,i) = s%x - st%x0(:,i)
       st%v1(:,i) = s%v
       st%g1(:,i) = s%fnow
    endif
    fl%w(i) = s%w
    ! the sub-steps' last evaluation is the metric at xend (unless wrapped into the box): its
    ! derivatives are read where the next step begins, the metric itself kept for a step that
    ! ends in this substep (the particle is at xend next)
    if (all(xnew == s%x)) then
       mc%dgcov(:,:,:,i) = s%dgcov
       if (ends_now(i)) then
          mc%gcov(:,:,i) = s%gcov
          mc%gcon(:,:,i) = s%gcon
          mc%sqrtg(i) = s%sqrtg
          cached(i) = .true.
       endif
    else
       call get_metric_derivs(xnew, mc%dgcov(:,:,:,i), ierrs(i))
    endif
 enddo
 !$omp end parallel do
end subroutine metric_substeps

end module step_sph
