"""The built-in robots by the CLI's names: `Robot.builtin(name)` and
`Robot.from_toml("builtin:<name>")` are the files `cdpm --robot builtin:<name>` reads."""

import numpy as np
import pytest

import cdpm


@pytest.mark.parametrize("name", cdpm.Robot.builtin_names())
def test_builtin_names_give_the_cli_robots(name, tmp_path):
    a = cdpm.Robot.builtin(name)
    b = cdpm.Robot.from_toml(f"builtin:{name}")
    a.to_toml(tmp_path / "a.toml")
    b.to_toml(tmp_path / "b.toml")
    assert (tmp_path / "a.toml").read_text() == (tmp_path / "b.toml").read_text()
    poses = np.array([a.default_x0])
    for x, y in zip(a.measure(poses), b.measure(poses)):
        np.testing.assert_array_equal(x, y)


def test_builtin_names():
    assert cdpm.Robot.builtin_names() == ["paper_planar", "cogiro", "four_cable_pulleys"]
    assert cdpm.Robot.builtin("cogiro").cables == 8


def test_an_unknown_builtin_is_refused():
    with pytest.raises(cdpm.CdpmError, match="unknown built-in robot `spider`"):
        cdpm.Robot.builtin("spider")
    with pytest.raises(cdpm.CdpmError, match="unknown built-in robot"):
        cdpm.Robot.from_toml("builtin:spider")
