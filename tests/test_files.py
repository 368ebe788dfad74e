"""Parameter files, dumps and .ev files: validation errors, round trips, atomic writes."""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from grsph import core, params
from grsph.dump import Dump, DumpError, read_dump, split_dump_name, write_dump
from grsph.evfile import COLUMNS, EvFile, read_ev
from grsph.params import ParamError
from grsph.particles import Particles


def _write(tmp_path, text):
    path = tmp_path / "x.in"
    path.write_text(text)
    return path


def test_written_in_file_reads_back(tmp_path):
    """A written .in file has a comment per key and reads back to the same values."""
    values = params.defaults(params.RUN_SCHEMA)
    values["metric"]["metric"], values["metric"]["spin"] = "kerr", 0.7
    path = tmp_path / "a.in"
    params.write(path, values, params.RUN_SCHEMA, "test")
    text = path.read_text()
    assert "C_force = 0.25" in text and "! force timestep factor" in text
    assert params.read(path, params.RUN_SCHEMA) == values


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (
            "&timestep\n C_forc = 0.3\n/\n",
            r"(?i)x\.in: unknown key 'C_forc' in &timestep.*did you mean 'C_force'",
        ),
        ("&timstep\n C_force = 0.3\n/\n", r"unknown group &timstep.*did you mean 'timestep'"),
        (
            "&timestep\n C_force = 'fast'\n/\n",
            r"&timestep C_force: expected real, 0 < x <= 10, got 'fast'",
        ),
        (
            "&timestep\n C_force = -1.0\n/\n",
            r"&timestep C_force: expected real, 0 < x <= 10, got -1.0",
        ),
        ("&leapfrog\n iorder = 3\n/\n", r"&leapfrog iorder: expected one of 2 \| 4, got 3"),
        ("&leapfrog\n itsmax = 2.5\n/\n", r"&leapfrog itsmax: expected integer"),
        (
            "&accuracy\n C_forc = 0.3\n/\n",
            r"(?i)unknown key 'C_forc' in &accuracy \(an earlier group.*did you mean 'C_force'",
        ),
        (
            "&accuracy\n C_force = 0.3\n/\n&timestep\n C_force = 0.2\n/\n",
            r"C_force is set in both &accuracy and &timestep",
        ),
        (
            "&metric\n metric = 'ker'\n/\n",
            r"&metric metric: expected one of .* got 'ker'; did you mean 'kerr'",
        ),
        ("&metric\n spin = 1.5\n/\n", r"&metric spin: expected real, -1 <= x <= 1, got 1.5"),
        ("&run\n tmax = 1.0 2.0\n/\n", r"&run tmax: expected one real, 0 <= x, got a list"),
        ("tmax = 3\n", r"line 1: .tmax =. is outside any group"),
        ("", r"no namelist groups"),
    ],
)
def test_bad_input_names_file_group_key(tmp_path, text, match):
    """Unknown keys, wrong types and out-of-range values are errors naming file, group, key and what is allowed."""
    with pytest.raises(ParamError, match=match):
        params.read(_write(tmp_path, text), params.RUN_SCHEMA)


def test_earlier_in_layout_still_reads_with_a_note(tmp_path):
    """An .in file of the earlier layout (&hydro, &accuracy) reads into the groups that own its keys
    now, with a note naming each move."""
    path = _write(
        tmp_path,
        "&hydro\n alpha = 0.5\n kernel = 'cubic'\n/\n&accuracy\n tolh = 1e-5\n iorder = 4\n/\n",
    )
    notes: list[str] = []
    values = params.read(path, params.RUN_SCHEMA, notes)
    assert values["viscosity"]["alpha"] == 0.5 and values["kernel"]["kernel"] == "cubic"
    assert values["density"]["tolh"] == 1e-5 and values["leapfrog"]["iorder"] == 4
    assert len(notes) == 2 and "&viscosity (alpha)" in notes[0] and "&kernel (kernel)" in notes[0]
    assert "&leapfrog (iorder)" in notes[1] and "&density (tolh)" in notes[1]


def test_every_in_group_has_an_owner():
    """Each group of the .in schema names the core module (or the driver) that owns it."""
    assert set(params.RUN_SCHEMA) == set(params.GROUP_DOCS)
    for group, doc in params.GROUP_DOCS.items():
        assert group == "run" or ".f90" in doc, group


def test_saved_settings_restore_the_core():
    """core.saved_settings() puts every core setting back, even when the block raises."""
    core.set_metric("kerr", 1.0, 0.5)
    core.set_kernel("quintic", 2)
    before = core.current_settings()
    with pytest.raises(RuntimeError), core.saved_settings():
        core.set_metric("schwarzschild")
        core.set_kernel("wendlandc4", 3)
        core.set_viscosity(alpha=3.0, viscosity="reconstructed")
        raise RuntimeError("inside")
    assert core.current_settings() == before
    assert core.metric_radius(np.array([[5.0, 0, 0]]))[1] == pytest.approx(1 + np.sqrt(0.75))


def test_command_line_settings():
    """--set key=value finds the key's group, parses numbers and bare words, and validates."""
    base = params.defaults(params.RUN_SCHEMA)
    values = params.parse_settings(
        ["spin=0.5", "metric=kerr", "leapfrog.iorder=4"], params.RUN_SCHEMA, base
    )
    assert values["metric"] == {"metric": "kerr", "mass1": 1.0, "spin": 0.5}
    assert values["leapfrog"]["iorder"] == 4
    with pytest.raises(ParamError, match="did you mean 'spin'"):
        params.parse_settings(["spn=0.5"], params.RUN_SCHEMA, base)
    with pytest.raises(ParamError, match="expected key=value"):
        params.parse_settings(["spin"], params.RUN_SCHEMA, base)


def _particles(n=3):
    p = Particles.zeros(n, mass=0.5)
    rng = np.random.default_rng(0)
    p.xyz[:] = rng.normal(size=(n, 3))
    p.vxyz[:] = rng.normal(size=(n, 3)) * 0.1
    p.pxyz[:] = rng.normal(size=(n, 3))
    p.h[-1] = -1.0
    return p


def test_dump_round_trip_bitwise(tmp_path):
    """A dump reads back bit for bit, with header, units and parameters, in the PHANTOM-HDF5 layout."""
    p = _particles()
    header = {"time": 12.5, "nstep": 7, "metric": "kerr", "spin": 0.9, "udist": 1.5e11}
    values = params.defaults(params.RUN_SCHEMA)
    path = write_dump(tmp_path / "run_00003.h5", Dump(header, p, values))
    d = read_dump(path)
    for name in ("xyz", "vxyz", "pxyz", "h", "itype", "massoftype"):
        np.testing.assert_array_equal(getattr(d, name), getattr(p, name))
    assert d.time == 12.5 and d.header["metric"] == "kerr" and d.params == values
    with h5py.File(path) as f:  # the keys PHANTOM-HDF5 readers (plonk) require
        for key in (
            "udist",
            "umass",
            "utime",
            "time",
            "hfact",
            "gamma",
            "ieos",
            "nparttot",
            "massoftype",
            "nptmass",
        ):
            assert key in f["header"]
        assert f["particles/xyz"].shape == (3, 3) and "itype" in f["particles"]
    assert not list(tmp_path.glob("*.tmp"))


def test_dump_write_is_atomic(tmp_path, monkeypatch):
    """A write that fails half way leaves the previous file untouched and no .tmp behind."""
    path = write_dump(tmp_path / "run_00001.h5", Dump({"time": 1.0}, _particles()))
    before = path.read_bytes()

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(h5py.Group, "create_group", boom)
    with pytest.raises(DumpError, match=r"run_00001\.h5: cannot write the dump: disk full"):
        write_dump(path, Dump({"time": 2.0}, _particles()))
    assert path.read_bytes() == before
    assert not list(tmp_path.glob("*.tmp"))


def test_bad_dumps_are_clear_errors(tmp_path):
    """Missing, non-HDF5 and misnamed dumps raise DumpError naming the file."""
    with pytest.raises(DumpError, match="no such dump"):
        read_dump(tmp_path / "none_00000.h5")
    junk = tmp_path / "junk_00000.h5"
    junk.write_text("not hdf5")
    with pytest.raises(DumpError, match=r"junk_00000\.h5: cannot read"):
        read_dump(junk)
    with pytest.raises(DumpError, match=r"NAME_00012\.h5"):
        split_dump_name("orbit.h5")
    assert split_dump_name("dir/orbit_00012.h5")[1] == 12


def _row(t):
    return {name: t for name, _ in COLUMNS}


def test_ev_file_header_and_rebuild(tmp_path):
    """The .ev file names its columns in a # header; a rebuild for a restart at t keeps the rows
    before t, fills a missing earlier row, replaces the row at t, and writes nothing until the
    next row is appended."""
    path = tmp_path / "a.ev"
    ev = EvFile(path)
    ev.rebuild(0.0, _row(0.0), {})
    for t in (1.0, 3.0, 4.0):
        ev.append(_row(t))
    text = path.read_text()
    assert "[01 time]" in text and "etot" in text
    np.testing.assert_array_equal(read_ev(path)["time"], [0.0, 1.0, 3.0, 4.0])
    with path.open("a") as f:
        f.write(" 5.0 1.0")  # a row cut short by a kill
    again = EvFile(path)
    again.rebuild(3.0, {**_row(3.0), "etot": 7.0}, {2.0: lambda: _row(2.0), 1.0: lambda: 1 / 0})
    assert path.read_text().endswith(" 5.0 1.0")  # untouched until the run proceeds
    again.append(_row(4.0))
    ev_rows = read_ev(path)
    np.testing.assert_array_equal(ev_rows["time"], [0.0, 1.0, 2.0, 3.0, 4.0])
    assert ev_rows["etot"][3] == 7.0
