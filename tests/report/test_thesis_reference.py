"""The thesis's Tables 4.1/4.2 next to ours: transcription and layout."""

import math
import re
from pathlib import Path

import pytest

from activeslam.report.tables import THESIS_ROWS, Cell, Table
from activeslam.report.thesis_reference import THESIS_TABLES, comparison_table

SEED = Path(__file__).parents[3] / "shared/seed/000_4a5077b9e126c939.txt"
_NAN = float("nan")


def _ours(noise: str, columns: list[str]) -> Table:
    """A table of ours whose (Bay)Avg is 2000 + 10 * column index, other rows 1."""
    rows = []
    for name in THESIS_ROWS:
        cells = [
            Cell(2000.0 + 10 * i if name == "(Bay)Avg" else 1.0, 0.0, 9999.0, 1)
            for i in range(len(columns))
        ]
        rows.append((name, cells, 1))
    rows.append(("(Bay)Collisions", [Cell(2.0, _NAN, _NAN, 1)] * len(columns), 2))
    return Table(noise, "Gaussian noise (thesis Table 4.1)", columns, rows)


def test_comparison_aligns_our_levels_with_the_thesis_levels():
    cols = ["clean", "gaussian:0.5", "gaussian:0.0001", "gaussian:0.1"]  # not all, any order
    c = comparison_table(_ours("gaussian", cols))
    assert c.columns[:7] == [f"gaussian:{x:g}" for x in (1e-4, 1e-3, 0.1, 0.2, 0.3, 0.4, 0.5)]
    assert c.columns[-1] == "0.0001 -> 0.5, %"
    rows = {name: cells for name, cells, _ in c.rows}
    assert [r for r in rows] == [f"{n} ({w})" for n in THESIS_ROWS for w in ("thesis", "ours")]
    ours = rows["(Bay)Avg (ours)"]
    assert ours[0].mean == 2020.0 and ours[2].mean == 2030.0 and ours[6].mean == 2010.0
    assert (ours[0].lo, ours[0].hi, ours[0].n_seeds) == (0.0, 9999.0, 1)  # ours keep the CI
    assert math.isnan(ours[1].mean)  # 1e-3 was not run: '-'
    assert ours[-1].mean == pytest.approx(100 * (2010 - 2020) / 2020)
    theirs = rows["(Bay)Avg (thesis)"]
    assert theirs[0].mean == 916.316 and theirs[-1].mean == pytest.approx(
        100 * (911.365 - 916.316) / 916.316
    )
    assert "(Bay)Collisions (ours)" not in rows  # only the thesis's rows
    md = c.markdown()
    assert "| (Bay)Avg (ours) | 2020.0 [0.0, 9999.0] | - | 2030.0 [0.0, 9999.0] |" in md
    assert "| (Bay)Avg (thesis) | 916.3 | 915.3 |" in md


def test_change_spans_the_levels_both_have():
    c = comparison_table(_ours("gaussian", ["clean", "gaussian:0.1", "gaussian:0.5"]))
    assert c.columns[-1] == "0.1 -> 0.5, %"
    rows = {name: cells for name, cells, _ in c.rows}
    assert rows["(Bay)Avg (ours)"][-1].mean == pytest.approx(100 * (2020 - 2010) / 2010)
    assert rows["(Bay)Avg (thesis)"][-1].mean == pytest.approx(100 * (911.365 - 913.596) / 913.596)


def test_no_table_without_thesis_levels():
    assert comparison_table(_ours("pgd", ["clean", "pgd:0.1"])) is None
    assert comparison_table(_ours("gaussian", ["clean", "gaussian:0.7"])) is None


@pytest.mark.skipif(not SEED.exists(), reason="the thesis text (shared/seed) is not here")
def test_transcription_matches_the_thesis_text():
    text = SEED.read_text()
    # the values are tab-separated lines next to the captions (4.1 before, 4.2 after)
    a, b = text.index("Table 4.1:"), text.index("Table 4.2:")
    windows = {"gaussian": text[max(0, a - 1500) : a], "fgsm": text[b : b + 1500]}
    for noise, window in windows.items():
        header = [ln for ln in window.splitlines() if ln.startswith("\t")]
        levels = [float(v) for v in header[0].split("\t") if v]
        assert levels == sorted(next(iter(THESIS_TABLES[noise].values()))), noise
        for row, values in THESIS_TABLES[noise].items():
            label = {"(Bay)Max": "(Bay)Max Reward", "(Bay)Avg": "(Bay)Avg Reward",
                     "(DET)Max": "(DET)Max Reward", "(DET)Avg": "(DET)Avg Reward"}.get(row, row)  # fmt: skip
            lines = [ln for ln in window.splitlines() if ln.startswith(label + "\t")]
            found = [[float(v) for v in re.split(r"\t", ln)[1:] if v] for ln in lines]
            assert list(values.values()) in found, (noise, row)
