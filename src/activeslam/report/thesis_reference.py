"""The thesis's published Tables 4.1 and 4.2, and our tables side by side with them.

Pedraza (2023), Tables 4.1 (Gaussian noise) and 4.2 (FGSM attacks): single runs of
200 epochs per level, no clean column, no intervals; Gazebo + gmapping rewards, so
their scale differs from ours (compare shapes: the change from the first to the last
level). :func:`comparison_table` puts a thesis-format :class:`~activeslam.report.tables.Table`
of ours next to them: for each thesis row its thesis values, ours, and a last column
with the relative change of each from the first to the last level that both have.
"""

from __future__ import annotations

import math

from activeslam.report.tables import THESIS_ROWS, Cell, Table

__all__ = ["THESIS_TABLES", "comparison_table"]

_NAN = float("nan")

_GAUSSIAN_LEVELS = (1e-4, 1e-3, 0.1, 0.2, 0.3, 0.4, 0.5)
_FGSM_LEVELS = (1e-4, 1e-3, 0.01, 0.05, 0.1, 0.2)
_TABLE_4_1 = {
    "Variance": (21.306, 21.306, 21.635, 21.782, 21.791, 21.9, 22.054),
    "SNR": (83.8, 63.8, 23.8, 17.8, 14.3, 11.7, 9.8),
    "(Bay)Max": (916.7, 915.423, 914.288, 913.864, 912.926, 909.846, 909.011),
    "(Bay)Avg": (916.316, 915.313, 913.596, 913.379, 913.127, 912.864, 911.365),
    "(DET)Max": (846.197, 838.76, 832.301, 808.853, 771.164, 730.738, 683.2),
    "(DET)Avg": (836.894, 832.734, 825.627, 812.423, 774.136, 734.537, 682.93),
}
_TABLE_4_2 = {
    "Variance": (20.941, 20.96, 21.136, 22.67, 24.535, 26.081),
    "SNR": (83.811, 63.811, 43.81, 29.831, 23.81, 17.79),
    "(Bay)Max": (921.269, 918.518, 917.844, 915.77, 886.264, 837.315),
    "(Bay)Avg": (918.213, 917.156, 916.469, 913.695, 880.293, 841.899),
    "(DET)Max": (883.674, 877.642, 873.43, 868.769, 853.136, 827.648),
    "(DET)Avg": (878.989, 868.454, 863.324, 862.221, 858.373, 802.962),
}
THESIS_TABLES: dict[str, dict[str, dict[float, float]]] = {
    noise: {row: dict(zip(levels, values, strict=True)) for row, values in table.items()}
    for noise, levels, table in (
        ("gaussian", _GAUSSIAN_LEVELS, _TABLE_4_1),
        ("fgsm", _FGSM_LEVELS, _TABLE_4_2),
    )
}
"""noise -> row -> level -> value, transcribed from the thesis's Tables 4.1 and 4.2."""

_DIGITS = {"Variance": -4, "SNR": 1}


def _level(label: str) -> float | None:
    """``gaussian:0.1`` -> 0.1; ``clean`` -> None."""
    _, _, value = label.partition(":")
    return float(value) if value else None


def _change(first: float, last: float) -> Cell:
    """Relative change first -> last in percent (NaN where undefined)."""
    if not (math.isfinite(first) and math.isfinite(last)) or first == 0:
        return Cell(_NAN, _NAN, _NAN, 0)
    return Cell(100.0 * (last - first) / abs(first), _NAN, _NAN, 0)


def comparison_table(ours: Table) -> Table | None:
    """``ours`` next to the thesis's table for its noise; None if the thesis has no table
    for the noise or ours has none of its levels.

    Columns: the thesis's levels (ours at the same level, with its interval; '-' where we
    did not run it) and the change in percent from the first to the last of the thesis's
    levels that ours has, for both rows (the header names the two levels). Rows:
    ``<row> (thesis)`` and ``<row> (ours)`` for each of
    :data:`~activeslam.report.tables.THESIS_ROWS` that ours has.
    """
    ref = THESIS_TABLES.get(ours.noise)
    if ref is None:
        return None
    levels = sorted(next(iter(ref.values())))
    index = {}  # thesis level -> our column
    for i, label in enumerate(ours.columns):
        lv = _level(label)
        match = [t for t in levels if lv is not None and math.isclose(t, lv)]
        if match:
            index[match[0]] = i
    if not index:
        return None
    first, last = levels.index(min(index)), levels.index(max(index))
    missing = Cell(_NAN, _NAN, _NAN, 0)
    rows: list[tuple[str, list[Cell], int]] = []
    for name, cells, _ in ours.rows:
        if name not in THESIS_ROWS:
            continue
        digits = _DIGITS.get(name, 1)
        theirs = [Cell(ref[name][lv], _NAN, _NAN, 0) for lv in levels]
        mine = [cells[index[lv]] if lv in index else missing for lv in levels]
        for who, row in (("thesis", theirs), ("ours", mine)):
            change = _change(row[first].mean, row[last].mean)
            rows.append((f"{name} ({who})", row + [change], digits))
    span = f"{levels[first]:g} -> {levels[last]:g}, %"
    columns = [f"{ours.noise}:{lv:g}" for lv in levels] + [span]
    number = "4.1" if ours.noise == "gaussian" else "4.2"
    title = f"{ours.title.split(' (')[0]}: ours against the thesis's Table {number}"
    return Table(ours.noise, title, columns, rows)
