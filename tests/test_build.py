"""Build contract: the extension, OpenMP, the array boundary, and registries kept in step."""

from __future__ import annotations

import importlib
import os
import pkgutil
import re
from pathlib import Path

import numpy as np
import pytest

import grsph
from grsph import core, setups, variants

ROOT = Path(__file__).resolve().parents[1]


def test_every_module_imports():
    """Every module of the package (and every scene) is installed and imports (catches files missing from meson.build)."""
    names = [m.name for m in pkgutil.walk_packages(grsph.__path__, "grsph.")]
    for name in names:
        importlib.import_module(name)
    installed = {n.rsplit(".", 1)[-1] for n in names}
    sources = {p.stem for p in (ROOT / "src" / "grsph").rglob("*.py")} | {
        p.stem for p in (ROOT / "setups").glob("*.py")
    }
    assert sources - {"__init__"} <= installed


def test_openmp_threads_follow_environment():
    """OpenMP is really compiled in: the core uses OMP_NUM_THREADS threads (make test sets 2)."""
    want = int(os.environ.get("OMP_NUM_THREADS", "0") or 0)
    if want == 0:
        pytest.skip("OMP_NUM_THREADS not set")
    assert core.omp_max_threads() == want


def test_c_ordered_transpose_refused():
    """An intent(inout) array in the wrong memory order is refused, never silently copied."""
    xyz = np.zeros((2, 3))
    bad = np.zeros((3, 2))  # C-ordered (3, n): not Fortran-contiguous
    with pytest.raises(ValueError, match="fortran contiguous"):
        core.api.api_prim2cons_dust(xyz.T, xyz.T, bad)
    with pytest.raises(TypeError):
        core.prim2cons_dust(xyz, xyz, np.zeros((2, 3), dtype=np.float32))


def test_arrays_updated_in_place():
    """Particle arrays pass to Fortran without a copy: results land in the caller's arrays."""
    core.set_metric("schwarzschild")
    xyz = np.array([[10.0, 0, 0]])
    v = np.array([[0.0, 0.3, 0]])
    p = np.zeros((1, 3))
    core.prim2cons_dust(xyz, v, p)
    assert p[0, 1] > 0.3


@pytest.mark.parametrize("family", list(variants.FAMILY_IDS))
def test_variant_registry_matches_core(family):
    """Each registry of grsph.variants holds exactly the core's selectors of its family, once each."""
    registry = variants.REGISTRIES[family]
    ids = [v.id for v in registry.values()]
    assert len(set(ids)) == len(ids)
    assert set(ids) == variants.core_ids(family)


def test_kernel_and_metric_properties_come_from_the_core():
    """The registry's kernel radii and hfact are the core's, and the spin rule is the core's too."""
    for k in variants.KERNELS.values():
        core.set_kernel(k.name, 3)
        _, _, radkern, _, hfact = core.kernel_values(np.zeros(1))
        assert (radkern, hfact) == (k.radkern, k.hfact)
    for m in variants.METRICS.values():
        if m.rotating:
            core.set_metric(m.name, 1.0, 0.5)
        else:
            with pytest.raises(core.GrsphError, match="spin"):
                core.set_metric(m.name, 1.0, 0.5)
            assert m.spin_error(0.5) is not None


def test_error_messages_match_fortran_codes():
    """Every named ierr code of errors.f90 has a message in grsph.core.ERROR_MESSAGES."""
    text = (ROOT / "src" / "fortran" / "base" / "errors.f90").read_text()
    codes = {int(v) for v in re.findall(r"::\s*ierr_\w+\s*=\s*(\d+)", text)} - {0}
    assert codes == set(core.ERROR_MESSAGES)


def test_scene_registry():
    """Each registered scene has a summary, a schema, a make function and a figure grsph-plot knows."""
    from grsph.apps.plot import FIGURES

    for name in setups.SCENES:
        module = setups.get(name)
        assert module.SUMMARY and module.SCHEMA and callable(module.make)
        assert module.FIGURE in FIGURES
    with pytest.raises(ValueError, match="available"):
        setups.get("nonexistent")


@pytest.mark.skipif(
    not core.DEBUG_BUILD, reason="FP traps are armed only in the debug build (make debug)"
)
def test_debug_build_traps_floating_point_errors():
    """make debug: an invalid operation inside the core raises SIGFPE instead of returning NaN."""
    import signal
    import subprocess
    import sys

    code = (
        "import numpy as np; from grsph import core; core.set_metric('kerr', 1.0, 0.5); "
        "core.metric_at(np.array([[np.nan, 0.0, 0.0]]))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True)
    assert proc.returncode == -signal.SIGFPE
