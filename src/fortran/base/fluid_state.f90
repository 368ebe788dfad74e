!> The fluid state as one record: every per-particle array of an SPH fluid, owned by Python and
!! bound here by pointer for the duration of one core call (api.f90:api_hydro), so that the core
!! routines take one argument instead of twenty arrays.
!!
!! fluid_fields names the fluid arrays in the order api_hydro takes them (after xyz, pxyz, vxyz,
!! h and ifixed), with ":3" for vectors and "@i1" for 1-byte integers (the others are reals);
!! grsph.particles builds its fluid dictionary from it, so
!! a new per-particle field is declared in two places only: a component and its name here, an
!! argument and its binding in api_hydro (docs/design.md).
module fluid_state
 use grsph_kinds, only: dp, i1
 implicit none
 private
 character(len=*), parameter, public :: fluid_fields = 'en rhostar omega dens u pr w fxyz:3 den phi ibin@i1'

 !> n particles of mass pmass evolving the energy variable ien_type (cons2prim:ien_*):
 !! positions, canonical momenta p_i, coordinate velocities, smoothing lengths (< 0: accreted),
 !! wall flags (/= 0: not moved), then the fluid fields: entropy K or energy e, rho*, Omega,
 !! rho, u, P, the enthalpy w (also the next cons2prim guess), dp_i/dt and d(en)/dt, the
 !! self-gravity potential phi (0 without self-gravity) and, with individual timesteps, the bin
 !! of each particle's next step (block_steps.f90). removal_work accumulates the energy that
 !! accretion takes from the live gas besides the accreted particles' own (entropy form:
 !! step_sph.f90:add_removal_work), carried from call to call by the caller.
 type, public :: fluid_t
    integer  :: n = 0
    real(dp) :: pmass = 0._dp
    integer  :: ien_type = 0
    real(dp) :: removal_work = 0._dp
    real(dp),    pointer, contiguous :: xyz(:,:) => null(), pxyz(:,:) => null(), vxyz(:,:) => null()
    real(dp),    pointer, contiguous :: h(:) => null()
    integer(i1), pointer, contiguous :: ifixed(:) => null()
    real(dp),    pointer, contiguous :: en(:) => null(), rhostar(:) => null(), omega(:) => null()
    real(dp),    pointer, contiguous :: dens(:) => null(), u(:) => null(), pr(:) => null(), w(:) => null()
    real(dp),    pointer, contiguous :: fxyz(:,:) => null(), den(:) => null(), phi(:) => null()
    integer(i1), pointer, contiguous :: ibin(:) => null()
 end type fluid_t

end module fluid_state
