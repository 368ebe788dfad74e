!> Kind parameters for grsph: every real in the core is real(dp) (IEEE double) but the
!! self-gravity's Newtonian pair sums beyond the kernels, which are real(sp) (selfgravity.f90).
!! f2py maps `dp` to C double and `i8` to int64 through the committed `.f2py_f2cmap`; see docs/building.md (f2py traps).
module grsph_kinds
 implicit none
 private
 integer, parameter, public :: dp = kind(1.d0)
 integer, parameter, public :: sp = kind(1.0)
 integer, parameter, public :: i8 = selected_int_kind(18)   !< step counters (int64)
 integer, parameter, public :: i1 = selected_int_kind(2)    !< particle flags (int8)
end module grsph_kinds
