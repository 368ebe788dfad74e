"""Run safety under bad input and faults: each case ends in one line naming the file and the
problem (no traceback, non-zero exit), or in the right result; nothing written is lost.

Cases: strict .in reading, .in against its dump, malformed dumps, file-system faults, one run
per prefix, the .ev file after failures, kills and restarts, where restarts write, signals.
"""

from __future__ import annotations

import contextlib
import errno
import os
import random
import re
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from grsph import dump as dumpmod
from grsph import read_dump
from grsph.apps import cli
from grsph.dump import dump_numbers, latest_dump

# --- helpers --------------------------------------------------------------------------------


def _setup(directory: Path, scene: str = "orbit", *settings: str) -> Path:
    args = [scene, "--dir", str(directory)] + [a for s in settings for a in ("--set", s)]
    assert cli.setup_main(args) == 0
    return directory / f"{scene}.in"


def _short_orbit(directory: Path, ndumps: int = 10) -> Path:
    """A Kerr a = 0.9 circular orbit over a tenth of a period: a run of a fraction of a second."""
    return _setup(
        directory,
        "orbit",
        "orbit=circular",
        "r0=10.0",
        "norbits=0.1",
        f"ndumps={10 * ndumps}",
        "nfulldump=1",
    )


def _gas(directory: Path) -> Path:
    """A 32-particle sound wave: the smallest SPH scene."""
    return _setup(directory, "sinewave", "nx=32", "nperiods=0.05", "ndumps=2")


def _replace(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, 1))


def _set_key(infile: Path, key: str, value: str) -> None:
    """Set ``key = value`` in a .in file written by grsph-setup (one key per line)."""
    lines = infile.read_text().splitlines()
    for i, line in enumerate(lines):
        if line.strip().startswith(f"{key} ="):
            lines[i] = f"    {key} = {value}"
            break
    else:
        raise AssertionError(key)
    infile.write_text("\n".join(lines) + "\n")


def _run(capsys, *args: str) -> tuple[int, str]:
    code = cli.run_main([*map(str, args), "--quiet"])
    return code, capsys.readouterr().err


def _one_line_error(code: int, err: str, *fragments: str) -> None:
    """A failed run: exit 1, an error line holding every fragment, no traceback."""
    assert code == 1, err
    assert "Traceback" not in err, err
    line = next((x for x in err.splitlines() if "error:" in x), "")
    for fragment in fragments:
        assert fragment in line, (fragment, err)


def _state(directory: Path, prefix: str = "orbit") -> dict:
    """Every dump's arrays and time, and the .ev text, of a run directory."""
    out = {}
    for num, path in dump_numbers(directory / prefix).items():
        d = read_dump(path)
        out[num] = (
            d.time,
            d.header["nstep"],
            *(getattr(d, a).tobytes() for a in ("xyz", "pxyz", "h")),
        )
    traj = directory / f"{prefix}.traj"
    return {
        "dumps": out,
        "ev": (directory / f"{prefix}.ev").read_text(),
        "traj": traj.read_text() if traj.exists() else None,
    }


def _cli_process(args: list[str], cwd: Path, **kwargs) -> subprocess.Popen:
    code = f"import sys; from grsph.apps.cli import run_main; sys.exit(run_main({args!r}))"
    return subprocess.Popen(
        [sys.executable, "-c", code], cwd=cwd, stderr=subprocess.PIPE, text=True, **kwargs
    )


def _wait_for(predicate, timeout: float = 60.0) -> None:
    deadline = time.time() + timeout
    while not predicate():
        if time.time() > deadline:
            raise AssertionError("timed out")
        time.sleep(0.02)


# --- strict .in reading -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("edit", "fragments"),
    [
        (lambda t: t + "&metric\n spin = 0.5\n/\n", ["group &metric appears twice"]),
        (lambda t: t.replace("tmax = ", "tmax = 5.0\n tmax = ", 1), ["&run tmax is set twice"]),
        (
            lambda t: re.sub(r"^/$", "", t, count=1, flags=re.M),
            ["&run (opened on line", "no closing '/' before &metric"],
        ),
        (lambda t: t[: t.index("&metric")] + t[t.index("&eos") :], ["missing group &metric"]),
        (lambda t: "", ["no namelist groups"]),
        (lambda t: "! only comments\n", ["no namelist groups"]),
        (lambda t: t.replace("tmax = ", "tmax = nan !", 1), ["&run tmax: expected a finite real"]),
        (
            lambda t: t.replace("dtmax = ", "dtmax = nan !", 1),
            ["&run dtmax: expected a finite real"],
        ),
        (
            lambda t: t.replace("C_force = ", "C_force = inf !", 1),
            ["&timestep C_force: expected a finite"],
        ),
        (lambda t: "spin = 0.5\n" + t, ["line 1: 'spin =' is outside any group"]),
    ],
    ids=[
        "group-twice",
        "key-twice",
        "no-slash",
        "no-metric",
        "empty",
        "comments",
        "tmax-nan",
        "dtmax-nan",
        "inf",
        "outside",
    ],
)
def test_malformed_in_file_is_refused(tmp_path, capsys, edit, fragments):
    """A .in file f90nml would read differently from how it is written is refused, naming the line."""
    infile = _short_orbit(tmp_path)
    infile.write_text(edit(infile.read_text()))
    code, err = _run(capsys, infile)
    _one_line_error(code, err, "orbit.in", *fragments)
    assert sorted(dump_numbers(tmp_path / "orbit")) == [0]


@pytest.mark.parametrize(
    ("scene", "key", "value", "fragments"),
    [
        ("orbit", "ieos", "2", ["ieos = 2", "holds test particles", "use ieos = 11"]),
        ("gas", "ieos", "11", ["ieos = 11", "holds an SPH fluid"]),
        ("orbit", "spin", "0.5", ["&metric spin = 0.5", "was set up with spin = 0.9"]),
        (
            "orbit",
            "metric",
            "'kerrschild'",
            ["&metric metric = 'kerrschild'", "set up with metric = 'kerr'"],
        ),
        ("orbit", "mass1", "2.0", ["&metric mass1 = 2.0"]),
        ("gas", "gamma", "1.4", ["&eos gamma = 1.4", "was set up with gamma"]),
        (
            "gas",
            "ien_type",
            "'energy'",
            ["&cons2prim ien_type = 'energy'", "set up with ien_type = 'entropy'"],
        ),
    ],
)
def test_in_file_must_match_its_dump(tmp_path, capsys, scene, key, value, fragments):
    """Physics a dump was set up with (matter, EoS, spacetime, energy variable) cannot change in a run."""
    infile = _short_orbit(tmp_path) if scene == "orbit" else _gas(tmp_path)
    _set_key(infile, key, value)
    code, err = _run(capsys, infile)
    _one_line_error(code, err, *fragments)


def test_missing_metric_group_on_a_kerr_dump(tmp_path, capsys):
    """Without &metric a Kerr run is refused for the missing group, not run in Schwarzschild."""
    infile = _short_orbit(tmp_path)
    text = infile.read_text()
    infile.write_text(
        text[: text.index("! the spacetime")] + text[text.index("! equation of state") :]
    )
    code, err = _run(capsys, infile)
    _one_line_error(code, err, "missing group &metric")
    assert "accradius1" not in err


def test_from_errors_name_the_option(tmp_path, capsys):
    """A bad --from is blamed on --from, not on &run dumpfile."""
    infile = _short_orbit(tmp_path)
    code, err = _run(capsys, infile, "--from", tmp_path / "nothere_00003.h5")
    _one_line_error(code, err, "--from", "nothere_00003.h5: no such dump")
    assert "dumpfile" not in err


def test_a_typo_does_not_claim_a_dump_was_written(tmp_path, capsys):
    """An error before the run starts says what is wrong, without the restart advice."""
    infile = _short_orbit(tmp_path)
    _replace(infile, "C_force = ", "C_forc = ")
    code, err = _run(capsys, infile)
    _one_line_error(code, err, "did you mean 'C_force'")
    assert "--from" not in err and "intact" not in err


# --- malformed dumps ----------------------------------------------------------------------------


def _edit_dump(path: Path, fn) -> None:
    with h5py.File(path, "r+") as f:
        fn(f)


def _setitem(name, fn):
    def edit(f):
        data = f[name][()]
        del f[name]
        f.create_dataset(name, data=fn(data))

    return edit


def _nan_at_0(a):
    a = a.copy()
    a[0] = np.nan
    return a


@pytest.mark.parametrize(
    ("scene", "edit", "fragments"),
    [
        ("orbit", lambda f: f["particles"].__delitem__("pxyz"), ["particles/pxyz is missing"]),
        ("orbit", lambda f: f["header"].__delitem__("time"), ["header/time is missing"]),
        ("orbit", lambda f: f["header"].__delitem__("spin"), ["header/spin is missing"]),
        ("orbit", _setitem("particles/h", lambda a: a[:-1]), ["particles/h has shape"]),
        (
            "orbit",
            _setitem("particles/pxyz", _nan_at_0),
            ["particles/pxyz of particle 0", "not finite"],
        ),
        ("orbit", _setitem("particles/h", lambda a: 0 * a), ["particles/h of particle 0 is 0"]),
        ("orbit", _setitem("header/massoftype", lambda a: 0 * a), ["header/massoftype[0] = 0.0"]),
        (
            "orbit",
            _setitem("particles/itype", lambda a: 0 * a + 9),
            ["particles/itype of particle 0 is 9"],
        ),
        (
            "orbit",
            _setitem("particles/h", lambda a: -a),
            ["particle 0 has h = ", "outside accradius1"],
        ),
        (
            "gas",
            _setitem("particles/en", lambda a: -a),
            ["particles/en of live particle 0", "entropy K must be >= 0 (to round-off"],
        ),
        (
            "gas",
            _setitem("particles/rhostar", lambda a: 0 * a),
            ["particles/rhostar of live particle 0"],
        ),
        ("gas", lambda f: f["particles"].__delitem__("omega"), ["particles/omega is missing"]),
    ],
)
def test_malformed_dump_is_refused(tmp_path, capsys, scene, edit, fragments):
    """A dump a run cannot trust is refused, naming the dataset (and the particle)."""
    infile = _short_orbit(tmp_path) if scene == "orbit" else _gas(tmp_path)
    _edit_dump(tmp_path / f"{infile.stem}_00000.h5", edit)
    code, err = _run(capsys, infile)
    _one_line_error(code, err, f"{infile.stem}_00000.h5", *fragments)


def test_dump_with_no_particles_is_refused(tmp_path, capsys):
    """A dump with zero particles is a clear error."""
    infile = _short_orbit(tmp_path)

    def empty(f):
        for name in list(f["particles"]):
            data = f["particles"][name][()]
            del f["particles"][name]
            f["particles"].create_dataset(name, data=data[:0])
        del f["header/nparttot"]
        f["header"].create_dataset("nparttot", data=0)

    _edit_dump(tmp_path / "orbit_00000.h5", empty)
    _one_line_error(*_run(capsys, infile), "holds no particles")


def test_not_a_dump(tmp_path, capsys):
    """A file that is not HDF5 is named as such."""
    infile = _short_orbit(tmp_path)
    (tmp_path / "orbit_00000.h5").write_text("not hdf5")
    _one_line_error(*_run(capsys, infile), "orbit_00000.h5: cannot read as HDF5")


# --- file-system faults -------------------------------------------------------------------------


def test_setup_dir_naming_a_file(tmp_path, capsys):
    """grsph-setup --dir FILE: one line naming the path."""
    (tmp_path / "afile").write_text("x")
    code = cli.setup_main(["orbit", "--dir", str(tmp_path / "afile")])
    err = capsys.readouterr().err
    _one_line_error(code, err, "afile")


def _can_create(directory: Path) -> bool:
    probe = directory / ".probe"
    try:
        probe.touch()
    except OSError:
        return False
    probe.unlink()
    return True


@contextlib.contextmanager
def _read_only(directory: Path):
    """Make ``directory`` unwritable: chmod, or for root (whom chmod does not stop) chattr +i."""
    mode = directory.stat().st_mode
    directory.chmod(0o555)
    immutable = False
    try:
        if _can_create(directory):
            chattr = subprocess.run(["chattr", "+i", str(directory)], capture_output=True)
            immutable = chattr.returncode == 0
            if not immutable or _can_create(directory):
                pytest.skip("cannot make a directory read-only here (root, and no chattr +i)")
        yield
    finally:
        if immutable:
            subprocess.run(["chattr", "-i", str(directory)], check=True)
        directory.chmod(mode)


def test_read_only_directory(tmp_path, capsys):
    """A run in a read-only directory fails at once, naming the file it could not create."""
    infile = _short_orbit(tmp_path)
    before = _state_files(tmp_path)
    with _read_only(tmp_path):
        code, err = _run(capsys, infile)
    _one_line_error(code, err, "orbit.lock")
    assert _state_files(tmp_path) == before


def test_setup_into_read_only_directory(tmp_path, capsys):
    """grsph-setup into a read-only directory: one line, no traceback."""
    with _read_only(tmp_path):
        code = cli.setup_main(["orbit", "--dir", str(tmp_path)])
    _one_line_error(code, capsys.readouterr().err, str(tmp_path))


def _state_files(directory: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir()) if p.is_file()}


def test_file_size_limit(tmp_path):
    """A file-size limit reached mid-run: one line naming the dump and the limit, no .tmp, the
    earlier dumps and their .ev rows intact, and a restart command naming the last good dump."""
    _short_orbit(tmp_path, ndumps=30)
    size = (tmp_path / "orbit_00000.h5").stat().st_size

    def limit():  # small enough that dump files fail, large enough for the .ev and the lock
        resource.setrlimit(resource.RLIMIT_FSIZE, (size // 2, size // 2))

    proc = _cli_process(["orbit.in", "--quiet"], tmp_path, preexec_fn=limit)
    _, err = proc.communicate(timeout=120)
    _one_line_error(proc.returncode, err, "orbit_00001.h5: cannot write the dump: File too large")
    assert "the last good dump" in err and "orbit_00000.h5" in err
    assert not list(tmp_path.glob("*.tmp")) and not (tmp_path / "orbit.lock").exists()
    assert sorted(dump_numbers(tmp_path / "orbit")) == [0]


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES])
def test_write_fault_mid_run(tmp_path, capsys, monkeypatch, code):
    """Disk full, quota, read-only or permission fault at the 4th dump: a line naming the dump and
    the reason, dumps 0-3 and their .ev rows intact, no .tmp; a restart then ends as the straight run."""
    infile = _short_orbit(tmp_path, ndumps=6)
    write = dumpmod._write_hdf5
    calls = {"n": 0}

    def failing(tmp, dump):
        calls["n"] += 1
        if calls["n"] == 4:
            tmp.write_bytes(b"partial")
            raise OSError(code, os.strerror(code))
        write(tmp, dump)

    monkeypatch.setattr(dumpmod, "_write_hdf5", failing)
    code_, err = _run(capsys, infile)
    _one_line_error(code_, err, "orbit_00004.h5: cannot write the dump", os.strerror(code))
    assert "orbit_00003.h5" in err.splitlines()[-1]
    assert sorted(dump_numbers(tmp_path / "orbit")) == [0, 1, 2, 3]
    assert not list(tmp_path.glob("*.tmp"))
    assert len(np.loadtxt(tmp_path / "orbit.ev", ndmin=2)) == 4
    monkeypatch.setattr(dumpmod, "_write_hdf5", write)
    assert _run(capsys, infile, "--from", tmp_path / "orbit_00003.h5")[0] == 0
    straight = tmp_path / "straight"
    straight.mkdir()
    assert _run(capsys, _short_orbit(straight, ndumps=6))[0] == 0
    assert _state(tmp_path) == _state(straight)


def test_ev_write_fault_is_repaired_by_the_restart(tmp_path, capsys, monkeypatch):
    """The .ev cannot be written after dump 2: the error names it; the restart from dump 2 writes
    the missing row, so the .ev ends equal to the straight run's."""
    from grsph import evfile

    infile = _short_orbit(tmp_path, ndumps=4)
    append = evfile.EvFile.append
    calls = {"n": 0}

    def failing(self, row):
        calls["n"] += self.path.suffix == ".ev"
        if calls["n"] == 2 and self.path.suffix == ".ev":
            raise evfile.EvError(f"{self.path}: cannot write the .ev row: No space left on device")
        append(self, row)

    monkeypatch.setattr(evfile.EvFile, "append", failing)
    code, err = _run(capsys, infile)
    _one_line_error(code, err, "orbit.ev: cannot write the .ev row")
    monkeypatch.setattr(evfile.EvFile, "append", append)
    assert _run(capsys, infile, "--from", tmp_path / "orbit_00002.h5")[0] == 0
    straight = tmp_path / "straight"
    straight.mkdir()
    assert _run(capsys, _short_orbit(straight, ndumps=4))[0] == 0
    assert _state(tmp_path) == _state(straight)


def test_full_disk(tmp_path, capsys):
    """A real full disk (a 1 MB tmpfs, where mounting is allowed): the run stops with a message
    naming the dump, the earlier dumps readable, no .tmp left."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    if subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mnt)], capture_output=True
    ).returncode:
        pytest.skip(
            "mounting a small tmpfs is not allowed here (the ENOSPC case is simulated above)"
        )
    try:
        infile = _setup(
            mnt, "orbit", "orbit=circular", "r0=10.0", "norbits=1.0", "ndumps=400", "nfulldump=1"
        )
        code, err = _run(capsys, infile)
        _one_line_error(code, err, "cannot write", "No space left on device")
        assert not list(mnt.glob("*.tmp"))
        for path in dump_numbers(mnt / "orbit").values():
            read_dump(path)
    finally:
        subprocess.run(["umount", str(mnt)], check=True)


def test_debug_shows_the_traceback(tmp_path, capsys):
    """--debug adds the traceback to the one-line message."""
    infile = _short_orbit(tmp_path)
    _set_key(infile, "spin", "0.5")
    assert cli.run_main([str(infile), "--quiet", "--debug"]) == 1
    err = capsys.readouterr().err
    assert "Traceback" in err and "was set up with spin" in err


# --- one run per prefix ---------------------------------------------------------------------


def test_second_run_on_a_busy_prefix_refuses(tmp_path):
    """A run on a prefix another run is writing refuses at once, naming that run; the first is
    unharmed (its dumps and .ev those of a run alone)."""
    _setup(
        tmp_path, "orbit", "orbit=circular", "r0=10.0", "norbits=2000.0", "ndumps=1", "nfulldump=1"
    )
    first = _cli_process(["orbit.in", "--quiet"], tmp_path)
    _wait_for(lambda: (tmp_path / "orbit_00001.h5").exists())
    second = _cli_process(["orbit.in", "--quiet"], tmp_path)
    _, err = second.communicate(timeout=60)
    _one_line_error(
        second.returncode,
        err,
        "orbit.lock: another run is writing this output prefix",
        f"pid {first.pid}",
    )
    first.send_signal(signal.SIGTERM)
    _, err1 = first.communicate(timeout=60)
    assert first.returncode == 143, err1
    nums = sorted(dump_numbers(tmp_path / "orbit"))
    assert nums == list(range(len(nums)))
    ev_times = np.loadtxt(tmp_path / "orbit.ev", ndmin=2)[:, 0]
    assert len(ev_times) == len(nums) and np.all(np.diff(ev_times) > 0)
    assert not (tmp_path / "orbit.lock").exists()


def test_stale_lock_is_reported_and_taken_over(tmp_path, capsys):
    """A lock file left by a dead run (no process holds it) is named in a note and taken over."""
    infile = _short_orbit(tmp_path)
    (tmp_path / "orbit.lock").write_text(
        "grsph-run pid 999999 on elsewhere since 2026-01-01, x.in\n"
    )
    code, err = _run(capsys, infile)
    assert code == 0, err
    assert "stale lock" in err and "pid 999999" in err
    assert not (tmp_path / "orbit.lock").exists()


# --- the .ev file and restarts ------------------------------------------------------------------


def test_failed_restart_leaves_the_ev_untouched(tmp_path, capsys):
    """A restart that fails at once (bad .in) keeps the finished run's .ev and dumps as they were."""
    infile = _short_orbit(tmp_path, ndumps=4)
    assert _run(capsys, infile)[0] == 0
    before = _state_files(tmp_path)
    _set_key(infile, "C_force", "-1.0")
    code, err = _run(capsys, infile, "--from", tmp_path / "orbit_00002.h5")
    _one_line_error(code, err, "C_force")
    after = _state_files(tmp_path)
    assert after.pop("orbit.in") != before.pop("orbit.in") and after == before


def test_lost_ev_row_is_rebuilt(tmp_path, capsys):
    """A kill between a dump's rename and its .ev row: the restart from that dump writes the row."""
    infile = _short_orbit(tmp_path, ndumps=6)
    assert _run(capsys, infile)[0] == 0
    full = _state(tmp_path)
    ev = tmp_path / "orbit.ev"
    ev.write_text("".join(ev.read_text().splitlines(keepends=True)[:-3]))  # rows 4, 5 and 6 gone
    for num in (5, 6):
        (tmp_path / f"orbit_0000{num}.h5").unlink()
    assert _run(capsys, infile, "--from", tmp_path / "orbit_00004.h5")[0] == 0
    assert _state(tmp_path) == full


def test_kill9_at_random_moments_then_restart_is_bitwise(tmp_path, capsys):
    """kill -9 at random moments (four times), each followed by a restart from the latest dump: the
    dumps (one every 10 outputs), the .ev and the .traj end exactly as the uninterrupted run's."""
    settings = ("orbit=eccentric", "rperi=8.0", "rapo=20.0", "norbits=1.5", "ndumps=200")
    straight = tmp_path / "straight"
    straight.mkdir()
    assert _run(capsys, _setup(straight, "orbit", *settings))[0] == 0
    killed = tmp_path / "killed"
    killed.mkdir()
    _setup(killed, "orbit", *settings)
    rng = random.Random(4)
    args = ["orbit.in", "--quiet"]
    for _ in range(4):
        proc = _cli_process(args, killed)
        started = len(dump_numbers(killed / "orbit"))
        _wait_for(
            lambda p=proc, n=started: (
                len(dump_numbers(killed / "orbit")) > n or p.poll() is not None
            )
        )
        time.sleep(rng.uniform(0.0, 0.4))
        proc.kill()
        proc.communicate()
        args = ["orbit.in", "--quiet", "--from", latest_dump(killed / "orbit").name]
    assert _run(capsys, killed / "orbit.in", "--from", latest_dump(killed / "orbit"))[0] == 0
    assert _state(killed) == _state(straight)
    assert not list(killed.glob("*.tmp")) and not (killed / "orbit.lock").exists()


def test_restart_from_the_last_dump_before_its_ev_row_completes_the_ev(tmp_path, capsys):
    """A run killed between its last dump and that dump's .ev and .traj rows (the kill -9 test's
    rare moment, made certain), restarted from that dump, ends with the uninterrupted run's files."""
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    for d in (straight, killed):
        d.mkdir()
        _short_orbit(d, ndumps=4)
        _set_key(d / "orbit.in", "traj", ".true.")
    assert _run(capsys, straight / "orbit.in")[0] == 0
    assert _run(capsys, killed / "orbit.in")[0] == 0
    for name in ("orbit.ev", "orbit.traj"):  # the kill: the last rows never written
        lines = (killed / name).read_text().splitlines(keepends=True)
        (killed / name).write_text("".join(lines[:-1]))
    assert _run(capsys, killed / "orbit.in", "--from", latest_dump(killed / "orbit"))[0] == 0
    assert _state(killed) == _state(straight)


def test_restart_from_another_runs_dump_writes_to_its_own_prefix(tmp_path, capsys):
    """grsph-run other.in --from ../a/orbit_00005.h5 writes other_00006.h5..., leaving ../a as it was."""
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    assert _run(capsys, _short_orbit(a, ndumps=10))[0] == 0
    before = _state_files(a)
    other = _short_orbit(b, ndumps=10)
    other.rename(b / "other.in")
    _replace(b / "other.in", "dumpfile = 'orbit_00000.h5'", "dumpfile = 'other_00000.h5'")
    assert _run(capsys, b / "other.in", "--from", a / "orbit_00005.h5")[0] == 0
    assert _state_files(a) == before
    assert sorted(dump_numbers(b / "other")) == list(range(6, 11))
    assert (
        read_dump(b / "other_00010.h5").xyz.tobytes()
        == read_dump(a / "orbit_00010.h5").xyz.tobytes()
    )


def test_restart_over_a_finished_run_needs_overwrite(tmp_path, capsys):
    """A run that would overwrite a finished run's dumps refuses, naming them; --overwrite replaces
    them (and removes the superseded ones a shorter run does not reach)."""
    infile = _short_orbit(tmp_path, ndumps=10)
    assert _run(capsys, infile)[0] == 0
    before = _state_files(tmp_path)
    code, err = _run(capsys, infile, "--from", tmp_path / "orbit_00005.h5")
    _one_line_error(
        code, err, "orbit_00006.h5 to orbit_00010.h5 (5 dumps)", "finished", "--overwrite"
    )
    assert _state_files(tmp_path) == before
    _set_key(infile, "tmax", repr(read_dump(tmp_path / "orbit_00008.h5").time))
    assert _run(capsys, infile, "--from", tmp_path / "orbit_00005.h5", "--overwrite")[0] == 0
    assert sorted(dump_numbers(tmp_path / "orbit")) == list(range(9))
    assert len(np.loadtxt(tmp_path / "orbit.ev", ndmin=2)) == 9


def test_speed_after_a_restart_counts_this_run_only(tmp_path, capsys):
    """The particle-steps/s printed after a restart divides this run's steps by its wall time."""
    infile = _short_orbit(tmp_path, ndumps=10)
    assert cli.run_main([str(infile), "--quiet"]) == 0
    capsys.readouterr()
    (tmp_path / "orbit_00010.h5").unlink()
    from grsph.run import run

    result = run(infile, tmp_path / "orbit_00009.h5", progress=False)
    total = read_dump(tmp_path / "orbit_00010.h5").header["nstep"]
    assert 0 < result.steps_this_run < total / 5


# --- signals ------------------------------------------------------------------------------------


def test_sighup_stops_with_a_final_dump(tmp_path):
    """SIGHUP (a closed terminal) ends the run as SIGTERM does: a final dump and exit 128 + 1."""
    _setup(
        tmp_path, "orbit", "orbit=circular", "r0=10.0", "norbits=20000.0", "ndumps=2", "nfulldump=1"
    )
    proc = _cli_process(["orbit.in", "--quiet"], tmp_path)
    _wait_for(lambda: (tmp_path / "orbit_00001.h5").exists())
    proc.send_signal(signal.SIGHUP)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 129 and "stopped by SIGHUP" in err
    read_dump(latest_dump(tmp_path / "orbit"))


@pytest.mark.parametrize("scene", ["gas", "orbit"])
def test_second_ctrl_c_stops_within_one_step(tmp_path, scene):
    """Two Ctrl-C during a long interval stop the run within one step, not at the interval's end:
    the fluid with a final dump at the step reached, test particles back at their last dump."""
    if scene == "gas":
        infile = _setup(tmp_path, "sinewave", "nx=64", "nperiods=1000.0", "ndumps=1")
    else:
        infile = _setup(tmp_path, "orbit", "orbit=circular", "r0=10.0,10.5,11.0", "ndumps=1")
        _set_key(infile, "C_force", "1e-5")  # an interval (one orbit) of ~1e8 steps
    proc = _cli_process([infile.name, "--quiet"], tmp_path)
    _wait_for(lambda: infile.with_suffix(".lock").exists())
    time.sleep(1.0)  # inside the first interval (minutes long)
    proc.send_signal(signal.SIGINT)
    time.sleep(0.3)
    t0 = time.time()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert time.time() - t0 < 10, "did not stop within a step"
    assert proc.returncode == 130 and "a second signal" in err, err
    last = latest_dump(tmp_path / infile.stem)
    if scene == "gas":
        d = read_dump(last)
        assert last.name == "sinewave_00001.h5" and 0 < d.time < d.params["run"]["dtmax"]
    else:
        assert last.name == "orbit_00000.h5"


def test_file_system_without_locks_runs_with_a_warning(tmp_path, capsys, monkeypatch):
    """Where flock is not supported (ENOLCK, some network mounts) the run goes ahead and says that
    nothing stops a second run on the prefix."""
    import fcntl

    infile = _short_orbit(tmp_path)

    def no_locks(fd, op):
        raise OSError(errno.ENOLCK, os.strerror(errno.ENOLCK))

    monkeypatch.setattr(fcntl, "flock", no_locks)
    code, err = _run(capsys, infile)
    assert code == 0, err
    assert "cannot lock files" in err and "No locks available" in err


def test_run_in_a_thread_other_than_the_main_one(tmp_path):
    """grsph.run.run from a worker thread (signals reach only the main thread) runs to the end."""
    import threading

    from grsph.run import run

    infile = _short_orbit(tmp_path)
    out = {}
    worker = threading.Thread(target=lambda: out.setdefault("result", run(infile, progress=False)))
    worker.start()
    worker.join(timeout=120)
    assert out["result"].outputs == 10 and out["result"].stopped_by is None


def test_ev_row_of_a_particle_without_finite_energy_fails_loudly():
    """A particle whose state has no finite energy (an accreted one frozen here at a superluminal velocity) stops
    the .ev row with an error that names it and its state, instead of a NaN in the totals."""
    from grsph import core, evfile
    from grsph.particles import Particles

    core.set_metric("minkowski", 1.0, 0.0)
    p = Particles.zeros(3)
    p.add_fluid()
    p.vxyz[2] = [2.0, 0.0, 0.0]
    p.h[2] = -1.0
    with pytest.raises(
        core.GrsphError,
        match=r"1 particle\(s\) without a finite energy .* the first 2 \(accreted\)",
    ):
        evfile.diagnostics(p, 1.0, 0)
    p.vxyz[2] = [0.5, 0.0, 0.0]
    assert np.isfinite(evfile.diagnostics(p, 1.0, 0)["etot"])
