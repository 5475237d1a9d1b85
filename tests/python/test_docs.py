"""The documentation's examples are run, so that they cannot go stale: every ```python block
of the README and the Python README, and every `cdpm` command of the README and the CLI
README (in a temporary folder, with the binary the current source builds)."""

import re
import shlex
import subprocess
from pathlib import Path

import pytest

from conftest import REPO

PYTHON_DOCS = ["README.md", "crates/cdpm-py/README.md"]
COMMAND_DOCS = ["README.md", "crates/cdpm-cli/README.md"]


def fenced(doc, language):
    """The fenced code blocks of `language` in `doc`, as (first line number, text)."""
    text = (REPO / doc).read_text()
    return [(text[: m.start()].count("\n") + 2, m.group(1))
            for m in re.finditer(rf"^```{language}\n(.*?)^```$", text, re.S | re.M)]


def python_blocks():
    return [pytest.param(code, id=f"{doc}:{line}")
            for doc in PYTHON_DOCS for line, code in fenced(doc, "python")]


def command_blocks():
    out = []
    for doc in COMMAND_DOCS:
        for line, code in fenced(doc, "sh"):
            commands = [shlex.split(c, comments=True) for c in code.splitlines()]
            commands = [c for c in commands if c and c[0] == "cdpm"]
            if commands:
                out.append(pytest.param(commands, id=f"{doc}:{line}"))
    return out


def test_the_docs_have_examples():
    assert len(python_blocks()) >= 3
    assert len(command_blocks()) >= 2


@pytest.mark.parametrize("code", python_blocks())
def test_python_example_runs(code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "<doc example>", "exec"), {"__name__": "__doc_example__"})


@pytest.mark.parametrize("commands", command_blocks())
def test_cli_example_runs(commands, cdpm_bin, tmp_path):
    for argv in commands:
        r = subprocess.run([str(cdpm_bin), *argv[1:]], cwd=tmp_path, capture_output=True,
                           text=True, timeout=600)
        assert r.returncode == 0, f"{shlex.join(argv)}: exit {r.returncode}\n{r.stderr}"


def test_quick_start_commands_exist():
    """The README's install lines name a real package and a real binary target."""
    readme = (REPO / "README.md").read_text()
    assert "cargo install --path crates/cdpm-cli" in readme
    assert 'name = "cdpm"' in (REPO / "crates/cdpm-cli/Cargo.toml").read_text()
    assert "pip install ./crates/cdpm-py" in readme
    assert 'cdpm = "cdpm._cli:main"' in (REPO / "crates/cdpm-py/pyproject.toml").read_text()
    # Installing comes before the first use of the command.
    assert readme.index("pip install ./crates/cdpm-py") < readme.index("```sh\ncdpm demo\n```")
    for command in ["cdpm demo", "bash scripts/test-all.sh"]:
        assert f"```sh\n{command}\n```" in readme, command
    assert Path(REPO / "scripts/test-all.sh").is_file()
