py.install_sources(
  '__init__.py',
  'core.py',
  'variants.py',
  'particles.py',
  'params.py',
  'dump.py',
  'evfile.py',
  'run.py',
  'runlock.py',
  'stopsignals.py',
  'scene.py',
  'inject.py',
  'spheres.py',
  'relax.py',
  subdir: 'grsph')
py.install_sources(
  'analytic/__init__.py',
  'analytic/kerr.py',
  'analytic/schwarzschild.py',
  'analytic/coordinates.py',
  'analytic/riemann.py',
  'analytic/bondi.py',
  'analytic/torus.py',
  'analytic/polytrope.py',
  subdir: 'grsph/analytic')
py.install_sources(
  'apps/__init__.py',
  'apps/cli.py',
  'apps/plot.py',
  'apps/bench.py',
  'apps/docgen.py',
  'apps/benchmarks_template.md',
  subdir: 'grsph/apps')
