"""The main job's printed table (``tibpm scene run oscillatory_shear``) is the one
results/rheometer_default.md shows: β and, row by row, every printed digit of ω, G′sim/β,
G′law, G″sim/β, G″law, the error, ω/ω₁ and the steps (the wall time aside).

Each frequency starts from the reset slab, so a run of some of the frequencies prints the
same rows as the whole sweep: the quick test runs the lowest and the highest (about 26,000 of
the 94,464 steps), ``TIBPM_SLOW=1`` all five. β is the static β of the slab's bond-network
solve (5/9 on the default 6-layer cubic slab, α(N−1)/(2N−3)), which the page records.

Planted faults, once each: the default beta_method set back to "elastic" (β 0.555534, every
G/β digit moved) and the safety factor 0.7 → 0.69 (the step counts moved); both failed here.
"""

import os
import re
from pathlib import Path

import pytest

PAGE = Path(__file__).resolve().parents[2] / "results" / "rheometer_default.md"
QUICK_OMEGAS = ("0.6", "632.0")


def page_table() -> tuple[str, dict]:
    """(the β line without its wall time, {ω as printed: row line}) of the page's table."""
    text = PAGE.read_text(encoding="utf-8")
    block = re.search(r"```\n(micro-macro factor β = .*?)```", text, re.S)
    assert block, f"{PAGE.name}: no table block starting 'micro-macro factor β ='"
    lines = block.group(1).rstrip("\n").split("\n")
    rows = {line.split()[0]: line for line in lines[2:]}
    return _without_wall(lines[0]), rows


def _without_wall(line: str) -> str:
    return re.sub(r", wall time [0-9.]+ s", "", line)


def printed_table(tmp_path, capsys, omegas) -> tuple[str, dict]:
    from tibpm.cli.main import main

    rc = main(["scene", "run", "oscillatory_shear", "--quiet", "--out", str(tmp_path),
               "--set", f"run.omega=[{', '.join(omegas)}]"])
    out = capsys.readouterr().out
    assert rc == 0, out
    lines = out[out.index("micro-macro factor β ="):].split("\n")
    rows = {line.split()[0]: line for line in lines[2:2 + len(omegas)]}
    return _without_wall(lines[0]), rows


def _compare(tmp_path, capsys, omegas):
    beta_line, rows = page_table()
    printed_beta, printed_rows = printed_table(tmp_path, capsys, omegas)
    assert printed_beta == beta_line
    assert len(printed_rows) == len(omegas)
    for omega, line in printed_rows.items():
        assert omega in rows, f"ω = {omega}: not on the page ({sorted(rows)})"
        assert line == rows[omega], f"ω = {omega}:\n printed {line}\n page    {rows[omega]}"


def test_page_beta_is_the_static_slab_beta():
    from tibpm.mechanics.micro_macro import cubic_slab_beta

    beta_line, rows = page_table()
    beta = float(re.search(r"β = ([0-9.]+)", beta_line).group(1))
    assert f"{float(cubic_slab_beta(6, 1.0, 'shear')):.6g}" == f"{beta:.6g}"
    assert len(rows) == 5


def test_lowest_and_highest_rows_print_the_page_digits(taichi, tmp_path, capsys):
    _compare(tmp_path, capsys, QUICK_OMEGAS)


@pytest.mark.skipif(not os.environ.get("TIBPM_SLOW"), reason="the whole default sweep, "
                    "about 10 s on 2 cores: set TIBPM_SLOW=1")
def test_whole_default_sweep_prints_the_page_digits(taichi, tmp_path, capsys):
    from tibpm.scenes.loader import load_scene

    omegas = [repr(float(w)) for w in load_scene("oscillatory_shear", [])["run"]["omega"]]
    _compare(tmp_path, capsys, omegas)
