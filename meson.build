project('grsph', ['c', 'fortran'],
  version: '0.1.0',
  meson_version: '>= 1.1',
  default_options: ['buildtype=release', 'b_ndebug=if-release', 'warning_level=1', 'b_lto=true'])

py = import('python').find_installation(pure: false)
py_dep = py.dependency()
fc = meson.get_compiler('fortran')
cc = meson.get_compiler('c')

# --- compiler flags -------------------------------------------------------------------------
# -fno-semantic-interposition with LTO lets calls across modules (kernel, min_image) inline
# inside the extension; without them every pair of every neighbour loop paid a PLT call
fflags = ['-fno-semantic-interposition', '-ffree-line-length-none', '-Wno-unused-dummy-argument', '-Wno-conversion']
# the debug build's checks at -O2 without vectorisation (no masked-out SIMD lane to raise a
# spurious trap; -ftrapping-math, the default, keeps trapping operations where the source has
# them): the same checks and traps as -O0, the debug tier in half its time (docs/building.md)
if get_option('checks')
  fflags += ['-O2', '-fno-tree-vectorize', '-g', '-fcheck=all', '-finit-real=snan', '-fbacktrace', '-Wno-maybe-uninitialized']
endif
if get_option('native')
  fflags += ['-march=native']
endif
add_project_arguments(fc.get_supported_arguments(fflags), language: 'fortran')
# f2py's generated C is not ours to fix: silence what it trips
add_project_arguments(cc.get_supported_arguments(['-Wno-unused-function', '-Wno-misleading-indentation',
  '-Wno-unused-variable', '-Wno-cpp']), language: 'c')

omp_dep = dependency('openmp', language: 'fortran', required: get_option('openmp'))

# --- numpy / f2py ---------------------------------------------------------------------------
incdir_numpy = run_command(py, ['-c', 'import numpy; print(numpy.get_include())'], check: true).stdout().strip()
incdir_f2py = run_command(py, ['-c', 'import numpy.f2py; print(numpy.f2py.get_include())'], check: true).stdout().strip()
# compile args, not include_directories(): the venv (and so numpy) may live inside the source tree
np_dep = declare_dependency(compile_args: ['-I' + incdir_numpy, '-I' + incdir_f2py])

# --- the core -------------------------------------------------------------------------------
build_config = configure_file(input: 'src/fortran/base/build_config.f90.in', output: 'build_config.f90',
  configuration: {'DEBUG_BUILD': get_option('checks') ? '.true.' : '.false.'})

# one folder per layer (docs/design.md); meson's scanner orders the modules by their use statements
core_sources = files(
  # base: kinds, constants, error codes, OpenMP and FP-trap helpers
  'src/fortran/base/grsph_kinds.f90',
  'src/fortran/base/physcon.f90',
  'src/fortran/base/errors.f90',
  'src/fortran/base/omp_info.f90',
  'src/fortran/base/fpe_traps.f90',
  'src/fortran/base/fluid_state.f90',
  # metric: every spacetime behind one interface, and the 3+1 tools
  'src/fortran/metric/kerr_radius.f90',
  'src/fortran/metric/metric_minkowski.f90',
  'src/fortran/metric/metric_schwarzschild.f90',
  'src/fortran/metric/metric_kerr.f90',
  'src/fortran/metric/metric_kerrschild.f90',
  'src/fortran/metric/metric.f90',
  'src/fortran/metric/metric_tools.f90',
  'src/fortran/metric/metric_cache.f90',
  # matter: equation of state, primitive <-> conserved variables
  'src/fortran/matter/eos.f90',
  'src/fortran/matter/cons2prim.f90',
  # sph: kernels, box, neighbour tree, density, forces
  'src/fortran/sph/kernel.f90',
  'src/fortran/sph/boundary.f90',
  'src/fortran/sph/linklist.f90',
  'src/fortran/sph/neighbours.f90',
  'src/fortran/sph/viscosity.f90',
  'src/fortran/sph/density.f90',
  'src/fortran/sph/force.f90',
  # gravity: the metric source term, the gas's self-gravity (later: approximate gravity models)
  'src/fortran/gravity/extern_gr.f90',
  'src/fortran/gravity/softening.f90',
  'src/fortran/gravity/selfgravity.f90',
  # integrate: timesteps, the leapfrog, the SPH step, the loops to the next output time
  'src/fortran/integrate/step_leapfrog.f90',
  'src/fortran/integrate/timestep.f90',
  'src/fortran/integrate/step_sph.f90',
  'src/fortran/integrate/block_steps.f90',
  'src/fortran/integrate/evolve.f90',
  # render: pictures of particles on pixels (column integrals, cross sections)
  'src/fortran/render/render.f90',
)
core_lib = static_library('grsphcore', [core_sources, build_config],
  dependencies: omp_dep, pic: true)

api_src = files('src/fortran/api/api.f90')
f2py_map = meson.project_source_root() / '.f2py_f2cmap'
core_c = custom_target('_coremodule.c',
  input: api_src,
  output: ['_coremodule.c', '_core-f2pywrappers2.f90'],
  command: [py, '-m', 'numpy.f2py', '@INPUT@', '-m', '_core', '--lower',
            '--build-dir', '@OUTDIR@', '--f2cmap', f2py_map])

py.extension_module('_core',
  [api_src, core_c, incdir_f2py / 'fortranobject.c'],
  link_with: core_lib,
  dependencies: [py_dep, np_dep, omp_dep],
  link_language: 'fortran',
  install: true,
  subdir: 'grsph')

subdir('src/grsph')
subdir('setups')
