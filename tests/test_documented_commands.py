"""Every shell command and Python block shown in README.md and docs/*.md runs as documented.

Commands are the lines starting with ``tibpm `` or ``python `` in fenced ``sh``, ``bash`` or
``console`` blocks (a trailing ``\\`` joins the next line). A line may carry, as a trailing
comment, ``# test: SHORT FORM`` (the test runs SHORT FORM instead: the same command made short,
or a ``describe`` of the same scene and overrides) and ``# exit: N`` (the exit status the doc
shows; default 0). Fenced ``python`` blocks run as scripts. Install and test commands are
skipped by name; commands that need a remote scheduler or a GPU are listed in ``SKIP`` with the
reason. Everything runs in order (README first, then docs/*.md by name) in one temporary folder
that holds links to the checkout's ``scenes/`` and ``tests/``, so a command may read what an
earlier one wrote (``out/oscillatory_shear.nc``, ``params.toml``); a command whose effective
form already ran is not run twice.
"""
from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BIN = Path(sys.executable).parent

# first words of set-up commands, not run here (.ci/run runs them)
INSTALL = ("pip", "python3 -m venv", ". .venv/bin/activate", ".ci/run", "pytest",
           "python -m pytest", "python3 -m venv")
# commands that cannot run here: the start of the command -> why
SKIP = {
    "tibpm sweep oscillatory_shear --over run.omega=0.6,3.4,19,111,632 --over packing.radius":
        "needs a running remote Dask scheduler with TLS certificates (--scheduler "
        "tls://HEAD:8786); tests/study/test_tls.py runs a sweep against one on 127.0.0.1",
    "tibpm sweep oscillatory_shear --over run.omega=1,10,100 --over bonds.alpha":
        "a second LocalCluster sweep (about 60 s on 2 cores); the README's sweep runs the same path",
    "tibpm scene run scenes/gravity_flow_outlet.toml":
        "even its describe solves the volumetric target on 525 particles (about 40 s); "
        "scenes/gravity_flow_friction.toml runs the same user-scene path",
}
TIMEOUT_S = 300


def _blocks(path: Path):
    """(language, first line number, lines) of every fenced block of a Markdown file."""
    lang, start, lines = None, 0, []
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        fence = re.match(r"^\s*```(\w*)\s*$", line)
        if fence and lang is None:
            lang, start, lines = fence.group(1).lower(), number + 1, []
        elif fence:
            yield lang, start, lines
            lang = None
        elif lang is not None:
            lines.append(line)


def _split_marks(line: str):
    """(command shown, short form or None, expected exit status) of one command line."""
    code = 0
    exit_mark = re.search(r"#\s*exit:\s*(\d+)\s*$", line)
    if exit_mark:
        code, line = int(exit_mark.group(1)), line[:exit_mark.start()].rstrip()
    short = None
    test_mark = re.search(r"#\s*test:\s*(.+)$", line)
    if test_mark:
        short, line = test_mark.group(1).strip(), line[:test_mark.start()].rstrip()
    return line, short, code


def _cases():
    seen, cases = set(), []
    for doc in DOCS:
        name = doc.relative_to(ROOT).as_posix()
        for lang, start, lines in _blocks(doc):
            if lang == "python":
                cases.append(pytest.param("python", "\n".join(lines), 0,
                                          id=f"{name}:{start}:python"))
                continue
            if lang not in ("sh", "bash", "console", "shell"):
                continue
            joined, first = [], None
            for offset, raw in enumerate(lines):
                text = raw.strip()
                if text.startswith("$ "):
                    text = text[2:]
                if joined:
                    joined.append(text)
                else:
                    joined, first = [text], start + offset
                if text.endswith("\\"):
                    joined[-1] = text[:-1].rstrip()
                    continue
                line, joined = " ".join(joined), []
                shown, short, code = _split_marks(line)
                if shown.startswith(INSTALL):
                    continue
                if not shown.startswith(("tibpm ", "python ")):
                    continue
                words = shlex.split(shown, comments=True)
                case_id = f"{name}:{first}:" + " ".join(words[:4])
                reason = next((why for key, why in SKIP.items() if shown.startswith(key)), None)
                if reason:
                    cases.append(pytest.param("skip", reason, code, id=case_id))
                    continue
                command = short or shown
                key = shlex.join(shlex.split(command, comments=True))
                if key in seen:
                    continue
                seen.add(key)
                cases.append(pytest.param("sh", command, code, id=case_id))
    return cases


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    work = tmp_path_factory.mktemp("documented")
    for name in ("scenes", "tests"):
        (work / name).symlink_to(ROOT / name, target_is_directory=True)
    return work


@pytest.mark.parametrize("kind, text, code", _cases())
def test_documented_command(kind, text, code, workdir):
    if kind == "skip":
        pytest.skip(text)
    env = dict(os.environ, PATH=f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}",
               PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT),
                                                        os.environ.get("PYTHONPATH")])),
               MPLBACKEND="Agg")
    if kind == "python":
        script = workdir / "documented_block.py"
        script.write_text(text, encoding="utf-8")
        argv = [sys.executable, str(script)]
    else:
        argv = ["bash", "-c", text]
    proc = subprocess.run(argv, cwd=workdir, env=env, capture_output=True, text=True,
                          timeout=TIMEOUT_S)
    assert proc.returncode == code, (
        f"{text}\nexit status {proc.returncode}, documented {code}\n"
        f"stdout:\n{proc.stdout[-3000:]}\nstderr:\n{proc.stderr[-3000:]}")
