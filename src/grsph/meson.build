py.install_sources(
  '__init__.py',
  'core.py',
  'metrics.py',
  'particles.py',
  'params.py',
  'dump.py',
  'evfile.py',
  'run.py',
  'scene.py',
  'docgen.py',
  'plot.py',
  'bench.py',
  'cli.py',
  'inject.py',
  subdir: 'grsph')
py.install_sources(
  'analytic/__init__.py',
  'analytic/kerr.py',
  'analytic/schwarzschild.py',
  'analytic/coordinates.py',
  'analytic/riemann.py',
  'analytic/bondi.py',
  subdir: 'grsph/analytic')
