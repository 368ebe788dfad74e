# the scenes, installed as the package grsph.setups
py.install_sources(
  '__init__.py',
  'orbit.py',
  'shocktube.py',
  'sinewave.py',
  'blastwave.py',
  'bondi.py',
  'torus.py',
  'star.py',
  'disc.py',
  'tde.py',
  subdir: 'grsph/setups')
