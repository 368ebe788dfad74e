!> Individual timesteps on power-of-two bins (PHANTOM's block scheme; docs/theory.md).
!!
!! One call advances the fluid over one grid interval [t0, t0 + L] (an output interval, PHANTOM's
!! dtmax): a particle in bin b steps by L/2^b. Times on the grid are counted in ticks of
!! L/2^maxbin, so a step of bin b is 2^(maxbin - b) ticks long, and every step ends on a multiple
!! of its own length. Each substep runs from the current tick to the nearest end of any particle's
!! step (step_sph:step_block: the particles whose step ends there get density, forces and their
!! closing kick; the others are carried on their predicted states). After its step a particle
!! takes the bin of its own allowed step (Courant, force), the smallest b with L/2^b <= dt_a,
!! subject to:
!!  - the Saitoh & Makino (2009) limiter, with PHANTOM's choice of one bin: a particle's step is
!!    at most twice the smallest step among its neighbours (b_a >= max_b b_neighbour - 1), and a
!!    particle in a step more than twice as long as that of an active neighbour is woken: its step
!!    is cut to end at the next grid point of bin b_active - 1 and begun again over that length
!!    (step_sph:begin_steps with restart), so that a blast reaching cold gas is felt at once;
!!  - a particle moves to a longer step only where the current tick is a grid point of the new
!!    bin (a synchronisation point); to a shorter one at once.
!! Wall particles (ifixed) are not stepped; their density is updated every substep. The call
!! ends when the interval does, or, if the caller's interrupt flag is set, at the first tick after
!! the start where every particle's step has ended (a synchronisation point).
module block_steps
 use grsph_kinds,  only: dp, i8, i1
 use errors,       only: ierr_ok, ierr_bad_param, ierr_interrupted, ierr_dt_too_small
 use fluid_state,  only: fluid_t
 use metric_cache, only: metric_cache_t
 use step_sph,     only: step_state_t, limiter_t, step_block, begin_steps, allocate_step_state
 use timestep,     only: dtfixed, use_limiter
 use selfgravity,  only: use_selfgravity, gravity_on_tree
 use neighbours,   only: build_tree
 implicit none
 private
 integer, parameter, public :: maxbin = 30   !< finest bin: L/2^30
 public :: evolve_blocks, bin_of_step, own_bin, next_bin

contains

!> The bin of a step dt in an interval of length dtmax: the smallest b >= 0 with dtmax/2^b <= dt
!! (maxbin + 1 if even the finest bin is too long).
pure integer function bin_of_step(dt, dtmax) result(ibin)
 real(dp), intent(in) :: dt, dtmax
 ibin = 0
 do while (dtmax*0.5_dp**ibin > dt .and. ibin <= maxbin)
    ibin = ibin + 1
 enddo
end function bin_of_step

!> The bin of a particle whose own conditions allow a step dtallowed (dtfixed instead, if set).
pure integer function own_bin(dtallowed, dtmax)
 real(dp), intent(in) :: dtallowed, dtmax
 own_bin = bin_of_step(merge(dtfixed, dtallowed, dtfixed > 0._dp), dtmax)
end function own_bin

!> The bin of a particle's next step at tick itick, where its last step (bin bold) ended: the bin
!! bwant it asks for if that step is shorter, or at most as long as the longest step whose grid
!! point itick is (a longer step begins only at a synchronisation point of its own bin).
pure integer function next_bin(bold, bwant, itick) result(b)
 integer,     intent(in) :: bold, bwant
 integer(i8), intent(in) :: itick
 b = bwant
 do while (b < bold .and. modulo(itick, ticks_of(max(b, 0))) /= 0)
    b = b + 1
 enddo
end function next_bin

!> Ticks in one step of bin b.
pure integer(i8) function ticks_of(b)
 integer, intent(in) :: b
 ticks_of = 2_i8**(maxbin - b)
end function ticks_of

!> Advance fl over the grid interval [t0, tout] from tick itick (0: its start; > 0: a
!! synchronisation point reached before, module header) to its end, or to a synchronisation
!! point if interrupt(1) /= 0 (ierr_interrupted; itick then the tick reached). fl%ibin holds each
!! particle's bin on entry (it must fit the grid at itick) and on exit. nsteps counts substeps,
!! nupdates particle-steps, nsubsteps particle-sub-steps of the metric force; accretion inside
!! accradius at the end of a particle's step (step_sph).
subroutine evolve_blocks(fl, mc, t0, tout, itick, accradius, interrupt, nsteps, nupdates, nsubsteps, ierr, ibad)
 type(fluid_t),        intent(inout) :: fl
 type(metric_cache_t), intent(inout) :: mc
 real(dp),             intent(in)    :: t0, tout, accradius
 integer(i8),          intent(inout) :: itick
 integer,              intent(inout), volatile :: interrupt(1)
 integer(i8),          intent(out)   :: nsteps, nupdates, nsubsteps
 integer,              intent(out)   :: ierr, ibad
 type(step_state_t) :: st
 type(limiter_t)    :: lim
 integer(i8), allocatable :: tick0(:), tick1(:)
 real(dp), allocatable :: dtstep(:), tau(:), dtpart(:)
 logical, allocatable  :: moving(:), starting(:), ending(:), woken(:), cached(:)
 integer(i8) :: tnext, tend
 real(dp)    :: dtmax, unit
 integer     :: i, n, nsub, b

 nsteps = 0
 nupdates = 0
 nsubsteps = 0
 ierr = ierr_ok
 ibad = 0
 n = fl%n
 dtmax = tout - t0
 tend = 2_i8**maxbin
 unit = dtmax/real(tend, dp)
 if (.not. (dtmax > 0._dp) .or. itick < 0 .or. itick > tend) then
    ierr = ierr_bad_param
    return
 endif
 allocate(tick0(n), tick1(n), dtstep(n), tau(n), dtpart(n), moving(n), starting(n), ending(n), woken(n), cached(n))
 allocate(lim%ibin(n), lim%ibin_neigh(n), lim%ibin_wake(n))
 call allocate_step_state(st, fl, .true., accradius > 0._dp)
 moving = (fl%h > 0._dp .and. fl%ifixed == 0)
 do i = 1, n
    b = fl%ibin(i)
    if (moving(i) .and. (b < 0 .or. b > maxbin .or. modulo(itick, ticks_of(max(0, min(b, maxbin)))) /= 0)) then
       ierr = ierr_bad_param      ! a bin that does not fit the grid: not a synchronisation point
       ibad = i
       return
    endif
 enddo
 lim%ibin = fl%ibin
 if (use_selfgravity) then
    ! the grad-h coefficients of every particle (its neighbours' force sums read them before its
    ! own step ends), from the state at this synchronisation point
    call build_tree(n, fl%xyz, fl%h, ierr)
    if (ierr == ierr_ok) call gravity_on_tree(n, fl%h, fl%pmass, fl%rhostar, fl%omega, fl%phi, st%gself, ierr, st%gradh)
    if (ierr /= ierr_ok) return
 endif
 tick0 = itick
 tick1 = itick + [(ticks_of(max(0, min(lim%ibin(i), maxbin))), i = 1, n)]
 starting = moving
 do while (itick < tend)
    if (.not. any(moving)) then        ! all accreted: the frozen state holds to the end
       itick = tend
       exit
    endif
    if (interrupt(1) /= 0 .and. nsteps > 0 .and. all(starting .or. .not. moving)) then
       ierr = ierr_interrupted
       exit
    endif
    tnext = minval(tick1, mask=moving)
    ending = (moving .and. tick1 == tnext) .or. (fl%h > 0._dp .and. fl%ifixed /= 0)
    dtstep = real(tick1 - tick0, dp)*unit
    tau = real(tnext - tick0, dp)*unit
    lim%ibin_wake = 0
    call step_block(fl, mc, st, starting, ending, dtstep, tau, accradius, dtpart, nsub, ierr, ibad, lim)
    nsubsteps = nsubsteps + nsub
    if (ierr /= ierr_ok) exit
    nsteps = nsteps + 1
    nupdates = nupdates + count(ending)          ! as with global steps: walls (density) included
    itick = tnext
    moving = (fl%h > 0._dp .and. fl%ifixed == 0)     ! less those just accreted
    starting = ending .and. moving
    ! the next step of each particle that finished one (module header)
    do i = 1, n
       if (.not. starting(i)) cycle
       b = own_bin(dtpart(i), dtmax)
       if (use_limiter) b = max(b, lim%ibin_neigh(i) - 1, lim%ibin_wake(i))
       if (b > maxbin) then
          ierr = ierr_dt_too_small
          ibad = i
          exit
       endif
       b = next_bin(lim%ibin(i), b, itick)
       lim%ibin(i) = b
       tick0(i) = itick
       tick1(i) = itick + ticks_of(b)
    enddo
    if (ierr /= ierr_ok) exit
    ! the limiter's wake-up: steps more than one bin longer than an active neighbour's, cut
    woken = .false.
    do i = 1, n
       if (.not. use_limiter) exit
       if (.not. moving(i) .or. starting(i) .or. lim%ibin_wake(i) <= lim%ibin(i)) cycle
       b = min(lim%ibin_wake(i), maxbin)
       tnext = (itick/ticks_of(b) + 1)*ticks_of(b)
       if (tnext >= tick1(i)) cycle
       lim%ibin(i) = b
       tick1(i) = tnext
       dtstep(i) = real(tick1(i) - tick0(i), dp)*unit
       woken(i) = .true.
    enddo
    if (any(woken)) then
       cached = .false.
       call begin_steps(fl, mc, st, woken, woken, [(.false., i = 1, n)], dtstep, accradius, cached, nsub, ierr, ibad)
       nsubsteps = nsubsteps + nsub
       if (ierr /= ierr_ok) exit
    endif
 enddo
 where (moving) fl%ibin = int(lim%ibin, i1)
end subroutine evolve_blocks

end module block_steps
