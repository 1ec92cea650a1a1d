"""The Markdown tables of the results blocks, the campaign reports, the study commands and the
statistics table of a run (warpcat.post.en50318.statistics_table)."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

SEPARATORS = {"l": "---|", "r": "---:|"}
"""The separator cell of a column by its alignment: l (none given), r (right)."""


def markdown_table(
    header: Sequence[str], rows: Iterable[Sequence[str]] = (), align: str | None = None, empty: str = "  "
) -> str:
    """A Markdown table: the header line, a ``|---|`` separator with one ``---|`` per column
    (``---:|`` for a column that `align`, one letter per column, marks ``r``; None: no alignment
    colons), and a line per row, each line as ``| a | b |``; cells are written as given
    (formatted strings, not escaped), an empty cell as `empty` between its two pipes, and lines
    are joined by newlines, with none after the last."""

    def line(cells: Sequence[str]) -> str:
        return "|" + "|".join(f" {c} " if c else empty for c in cells) + "|"

    lines = [line(header), "|" + "".join(SEPARATORS[a] for a in (align or "l" * len(header)))]
    lines += [line(row) for row in rows]
    return "\n".join(lines)
