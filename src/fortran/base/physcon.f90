!> Mathematical constants of the core. Code units are G = c = 1 with lengths in GM/c^2 and
!! times in GM/c^3 of the central mass; the cgs units of the dumps are set in grsph/dump.py.
module physcon
 use grsph_kinds, only: dp
 implicit none
 private
 real(dp), parameter, public :: pi = 3.141592653589793238462643383279502884_dp
 real(dp), parameter, public :: twopi = 2._dp*pi
end module physcon
