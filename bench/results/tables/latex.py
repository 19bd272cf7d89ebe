r"""The LaTeX of every table: metric cells, bold best values, tabulars, captions, provenance.

Cell format, rounding and the provenance comment block are described in
:mod:`bench.results.tables`.
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Mapping, Sequence
from typing import Final

import pandas as pd

from bench.results.stats import METRICS, RATE_METRICS, Estimate, summarize
from bench.results.tables.selection import EMBODIMENTS, SPLITS, display_name, ordered

METRIC_HEADERS: Final = {
    "sr_grasp": r"$\text{SR}_{\text{Grasp}}$ $\uparrow$",
    "sr_follow": r"$\text{SR}_{\text{Follow}}$ $\uparrow$",
    "e_p": r"$E_p$ $\downarrow$",
    "e_r": r"$E_r$ $\downarrow$",
}


PACKAGES: Final = r"\usepackage{amsmath,booktabs,multirow,makecell,graphicx,caption}"


CELL_NOTE: Final = (
    r"Success rates: mean over episodes pooled over seeds, $\pm$ half the width of the 95\,\% "
    r"percentile bootstrap interval over episodes (percentage points) for groups of at least "
    r"two episodes. $E_p$ (m) and $E_r$ (rad): mean over the episodes that followed their "
    r"trajectory (-- where none did)."
)


BOLD_NOTE: Final = r"Best per column in bold (ties all bold)."


_LATEX_SPECIALS: Final = {
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
}


STALE_NOTE: Final = (
    "rows marked {mark} hold cells computed by other code and not verified at the current "
    "code (`python -m bench.verify` checks them)"
)
"""Caption and report note of the rows :func:`stale_mark` marks."""


def stale_mark(rows: pd.DataFrame, latex: bool = True) -> str:
    """A dagger when some of ``rows`` come from cells that are neither from nor verified at the
    current code (the ``current`` column that ``python -m bench.tables`` adds), else ""."""
    if "current" not in rows or bool(rows["current"].all()):
        return ""
    return r"$^\dagger$" if latex else " †"


def latex_escape(text: str) -> str:
    """``text`` with LaTeX's special characters escaped (``a_b`` → ``a\\_b``)."""
    return "".join(_LATEX_SPECIALS.get(char, char) for char in text)


def metric_cells(estimates: Mapping[str, Estimate], bold: Collection[str] = ()) -> list[str]:
    """The four LaTeX cells of a group's metrics (format in the module docstring).

    Args:
        estimates: Metric → estimate, as :func:`bench.results.stats.summarize` returns.
        bold: Metrics whose cell is set in bold (ignored for ``--``).
    """
    cells = []
    for metric in METRICS:
        estimate = estimates[metric]
        if estimate.n == 0:
            cells.append("--")
            continue
        text = number(metric, estimate.value) + (r"\%" if metric in RATE_METRICS else "")
        if metric in bold:
            text = rf"\textbf{{{text}}}"
        if estimate.half_width is not None:
            text += rf" {{\scriptsize $\pm${100 * estimate.half_width:.1f}}}"
        cells.append(text)
    return cells


def best_metrics(groups: Mapping[object, Mapping[str, Estimate]]) -> dict[object, set[str]]:
    """For each group, the metrics on which it is best among ``groups``.

    Best is the largest shown success rate and the smallest shown error; groups tied on the
    shown (rounded) value are all best; a group without a value (``--``) never is.
    """
    best: dict[object, set[str]] = {key: set() for key in groups}
    for metric in METRICS:
        shown = {
            key: float(number(metric, est[metric].value))
            for key, est in groups.items()
            if est[metric].n > 0
        }
        if not shown:
            continue
        target = max(shown.values()) if metric in RATE_METRICS else min(shown.values())
        for key, value in shown.items():
            if value == target:
                best[key].add(metric)
    return best


NO_DATA: Final = {metric: Estimate(value=float("nan"), n=0) for metric in METRICS}


def number(metric: str, value: float) -> str:
    """A metric's value as shown: percent with one decimal, or three decimals."""
    return f"{100 * value:.1f}" if metric in RATE_METRICS else f"{value:.3f}"


def summaries(rows: pd.DataFrame, keys: list[str]) -> dict[object, dict[str, Estimate]]:
    """Group key (a tuple for several keys) → :func:`summarize` of its rows."""
    by = keys if len(keys) > 1 else keys[0]
    return {key: summarize(group) for key, group in rows.groupby(by, sort=True)}


def grouped(
    rows: pd.DataFrame, column: str, known: Mapping[str, str]
) -> list[tuple[str, pd.DataFrame]]:
    """``rows`` split by ``column``, in :func:`ordered` order."""
    return [(value, rows[rows[column] == value]) for value in ordered(rows[column], known)]


def row(cells: Sequence[str]) -> str:
    return " & ".join(cells) + r" \\"


def multirow(rows: int, text: str) -> str:
    return rf"\multirow{{{rows}}}{{*}}{{{text}}}"


def split_cell(split: str) -> str:
    r"""A split's label in a multirow cell: ``\makecell{Seen\\objects}`` for known splits."""
    if split in SPLITS:
        return r"\makecell{" + SPLITS[split].replace(" ", r"\\", 1) + "}"
    return latex_escape(split)


def tabular(
    spec: str,
    width: str,
    header: list[str],
    blocks: list[list[str]],
    first_rule: str = r"\midrule",
) -> list[str]:
    """A resized booktabs tabular: header, then the blocks separated by ``\\midrule``."""
    lines = [rf"\resizebox{{{width}}}{{!}}{{%", rf"\begin{{tabular}}{{{spec}}}", r"\toprule"]
    lines += header
    for i, block in enumerate(blocks):
        lines += [first_rule if i == 0 else r"\midrule", *block]
    return [*lines, r"\bottomrule", r"\end{tabular}%", "}"]


def minipage(caption: str, label: str, tabular: list[str]) -> list[str]:
    return [
        r"\begin{minipage}[t]{0.48\textwidth}",
        rf"\caption*{{{caption}}}",
        r"\centering",
        *tabular,
        rf"\label{{{label}}}",
        r"\end{minipage}",
    ]


def join_panels(panels: list[list[str]]) -> list[str]:
    lines: list[str] = []
    for i, panel in enumerate(panels):
        lines += ([r"\hfill"] if i else []) + panel
    return lines


def budget_text(rows: pd.DataFrame, noun: str = "episodes", *, per_row: str = "") -> str:
    """``budget cpu, 48 episodes, seeds 0, 1`` for a caption.

    With ``per_row`` (the column whose groups are the table's rows) and rows of equal size,
    the count is per row: ``budget cpu, 9 episodes per row, seed 0``.
    """
    budget = latex_escape(str(rows["budget"].iloc[0]))
    sizes = set(rows.groupby(per_row).size()) if per_row else set()
    count = f"{sizes.pop()} {noun} per row" if len(sizes) == 1 else f"{len(rows)} {noun}"
    return f"budget {budget}, {count}, {seed_list(rows['seed'].unique())}"


def seeds_per_row(
    rows: pd.DataFrame, column: str, order: Iterable[object]
) -> dict[object, tuple[int, ...]]:
    """The seeds of each table row (the groups of ``column``), in ``order`` (row keys)."""
    seeds = {key: tuple(sorted(group["seed"].unique())) for key, group in rows.groupby(column)}
    return {key: seeds[key] for key in order if key in seeds}


def seeds_note(seeds: Mapping[str, tuple[int, ...]]) -> str:
    """`` Seeds per row: Ours: 0, 1; w/o contacts: 0.`` for rows (named by the keys) that ran
    different seeds; empty when they all ran the same."""
    if len(set(seeds.values())) <= 1:
        return ""
    per_row = "; ".join(
        f"{latex_escape(label)}: {', '.join(map(str, row_seeds))}"
        for label, row_seeds in seeds.items()
    )
    return f" Seeds per row: {per_row}."


def seed_list(seeds: Iterable[int]) -> str:
    """``seed 0`` or ``seeds 0, 1``."""
    ordered_seeds = sorted(seeds)
    noun = "seed" if len(ordered_seeds) == 1 else "seeds"
    return f"{noun} {', '.join(map(str, ordered_seeds))}"


def seeds_text(rows: pd.DataFrame) -> str:
    """``seed 0`` or ``seeds 0, 1`` when every embodiment of ``rows`` ran the same seeds, else
    per embodiment: ``LEAP Hand seeds 0, 1; Allegro Hand seed 0``."""
    per_embodiment = {e: frozenset(g["seed"]) for e, g in rows.groupby("embodiment")}
    if len(set(per_embodiment.values())) == 1:
        return seed_list(next(iter(per_embodiment.values())))
    return "; ".join(
        f"{latex_escape(display_name(e, EMBODIMENTS))} {seed_list(per_embodiment[e])}"
        for e in ordered(per_embodiment, EMBODIMENTS)
    )


def document(
    rows: pd.DataFrame,
    source: pd.DataFrame,
    env: str,
    caption: str,
    label: str,
    body: list[str],
) -> str:
    """The float around ``body``, after the provenance comment block of ``rows``.

    The block also counts the records of ``source`` (the table's input) of other budgets.
    """
    budget = str(rows["budget"].iloc[0])
    others = source.loc[source["budget"] != budget, "budget"].value_counts().sort_index()
    created = rows["created"]
    comment = [
        f"% {len(rows)} records of budget {budget}"
        + (
            " (other budgets in the results: "
            + ", ".join(f"{b} {n}" for b, n in others.items())
            + ")"
            if len(others)
            else ""
        ),
        f"% commits: {', '.join(sorted(rows['commit'].unique()))}",
        f"% machines: {', '.join(sorted(rows['machine'].unique()))}",
        f"% created: {created.min()} to {created.max()}",
        f"% needs: {PACKAGES}",
    ]
    lines = [
        rf"\begin{{{env}}}[t]",
        r"\centering",
        rf"\caption{{{caption}}}",
        rf"\label{{{label}}}",
        *body,
        rf"\end{{{env}}}",
    ]
    return "\n".join(comment + lines) + "\n"
