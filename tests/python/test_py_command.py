"""The `cdpm` command that `pip install ./crates/cdpm-py` installs runs the same CLI as the
cargo-built binary (`$CDPM_BIN`): same output, same files, same exit codes."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

BIN_DIR = Path(sys.executable).parent


@pytest.fixture(scope="module")
def installed() -> Path:
    """The console script of this interpreter's environment."""
    path = BIN_DIR / ("cdpm.exe" if sys.platform == "win32" else "cdpm")
    assert path.is_file(), f"the cdpm package installed no `cdpm` command into {BIN_DIR}"
    return path


def both(installed, cdpm_bin, *args, cwd=None):
    """Runs the installed command and the cargo binary on `args`; returns both results."""
    return [
        subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True, timeout=300,
                       cwd=cwd)
        for exe in (installed, cdpm_bin)
    ]


@pytest.mark.parametrize("args", [
    ["--help"], ["--version"], ["fuse", "--help"], ["simulate", "--help"], ["info", "--help"],
])
def test_help_is_the_binarys(installed, cdpm_bin, args):
    py, rs = both(installed, cdpm_bin, *args)
    assert (py.returncode, py.stdout, py.stderr) == (rs.returncode, rs.stdout, rs.stderr)
    assert py.returncode == 0 and "cdpm" in py.stdout


@pytest.mark.parametrize("args, code", [
    (["--bogus"], 2),                                               # unknown flag
    (["fuse", "x.mcap"], 2),                                        # missing --robot, -o
    (["fuse", "missing.mcap", "--robot", "builtin:paper_planar", "-o", "out.mcap"], 1),
    (["info", "missing.mcap"], 1),                                  # unreadable input
    (["simulate", "--robot", "no-such-robot.toml", "-o", "sim.mcap"], 2),  # invalid robot file
])
def test_errors_and_exit_codes_are_the_binarys(installed, cdpm_bin, tmp_path, args, code):
    py, rs = both(installed, cdpm_bin, *args, cwd=tmp_path)
    assert rs.returncode == code, rs.stderr
    assert (py.returncode, py.stdout, py.stderr) == (rs.returncode, rs.stdout, rs.stderr)
    assert list(tmp_path.iterdir()) == []                           # nothing written


def report(path):
    """The report without its wall time."""
    r = json.loads(path.read_text())
    assert r.pop("seconds") > 0
    return r


def test_simulate_info_fuse_give_the_same_bytes(installed, cdpm_bin, tmp_path):
    outputs = {}
    for exe in (installed, cdpm_bin):
        d = tmp_path / exe.name / ("py" if exe == installed else "rs")
        d.mkdir(parents=True)

        def run(*args):
            r = subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True,
                               timeout=300, cwd=d)
            assert r.returncode == 0, r.stderr
            return re.sub(r"in [0-9.]+ s\b", "in <time> s", r.stdout)  # the run's wall time

        sim = run("simulate", "--robot", "builtin:paper_planar", "-o", "sim.mcap",
                  "--samples", 200, "--seed", 3)
        info = run("info", "sim.mcap")
        fuse = run("fuse", "sim.mcap", "--robot", "builtin:paper_planar", "-o", "fused.mcap",
                   "--report", "report.json")
        outputs[exe] = (sim, info, fuse, (d / "sim.mcap").read_bytes(),
                        (d / "fused.mcap").read_bytes(), report(d / "report.json"))
    py, rs = outputs[installed], outputs[cdpm_bin]
    assert len(py[4]) > 1000 and "fusion" in py[2]
    assert py == rs


def test_python_dash_m_runs_the_command(cdpm_bin):
    py = subprocess.run([sys.executable, "-m", "cdpm", "--help"], capture_output=True, text=True,
                        timeout=60)
    rs = subprocess.run([str(cdpm_bin), "--help"], capture_output=True, text=True, timeout=60)
    assert (py.returncode, py.stdout) == (0, rs.stdout)
