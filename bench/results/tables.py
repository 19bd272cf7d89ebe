r"""The paper's LaTeX tables, as pure functions of the results DataFrame.

Every table reads episode rows (columns :data:`bench.results.schema.COLUMNS`) or training
records (:data:`bench.results.schema.TRAINING_COLUMNS`) and returns a LaTeX string laid out as
in the paper (booktabs rules, ``\multirow`` test sets, one column group per embodiment). The
string opens with a ``%`` comment block: the rows used, their commits, machines and creation
dates, and the packages it needs.

Cells (one formatter, :func:`metric_cells`, for every table):

- a success rate is the mean of the episodes' indicators pooled over seeds, in percent with
  one decimal (``32.0\%``); for a group of at least two episodes it is followed by
  ``{\scriptsize $\pm$h}``, ``h = (high − low) / 2`` the half-width, in percentage points,
  of the 95 % percentile bootstrap interval over episodes
  (:func:`bench.results.stats.bootstrap_ci`);
- ``E_p`` (m) and ``E_r`` (rad) are means over the episodes that followed their trajectory,
  three decimals (``0.083``), ``--`` when there are none;
- the best value per column block (max for success rates, min for errors, compared as shown,
  so ties are all bold) is in ``\textbf{}``; ``--`` is never bold.

Each table uses the rows of one budget: the one asked for, else the most thorough present
(:data:`BUDGETS` order); rows of other budgets are counted in the comment block.
"""

from __future__ import annotations

import re
from collections.abc import Collection, Iterable, Mapping, Sequence
from typing import Final

import numpy as np
import pandas as pd

from bench.errors import BenchError
from bench.eval.method_names import DISPLAY_NAMES
from bench.human.splits import TEST_SPLITS
from bench.results.stats import METRICS, RATE_METRICS, Estimate, summarize

METHODS: Final = DISPLAY_NAMES
"""Known method name → display name, in table order (unknown methods follow, sorted)."""

EMBODIMENTS: Final = {
    "leap_ur5e": "LEAP Hand",
    "allegro_gen3": "Allegro Hand",
    "shadow_ur10e": "Shadow Hand",
}
"""Known embodiment name → display name, in table order."""

SPLITS: Final = dict(zip(TEST_SPLITS, ("Seen objects", "Unseen objects"), strict=True))
"""Known test split → display name, in table order."""

BUDGETS: Final = ("paper", "cpu", "smoke")
"""Budgets from the most to the least thorough."""

DEFAULT_VARIANT: Final = "default"
DEFAULT_SWITCH_STEP: Final = 15
"""Switching step of the default configuration (variant ``default``)."""

METRIC_HEADERS: Final = {
    "sr_grasp": r"$\text{SR}_{\text{Grasp}}$ $\uparrow$",
    "sr_follow": r"$\text{SR}_{\text{Follow}}$ $\uparrow$",
    "e_p": r"$E_p$ $\downarrow$",
    "e_r": r"$E_r$ $\downarrow$",
}

ABLATIONS: Final = (
    (
        "a) Ablation studies on staging pipeline.",
        "table:pipeline",
        {"default": "Ours", "no_aug": "w/o data aug", "no_prim": "w/o prim actions"},
    ),
    (
        "b) Ablation studies on residual policy.",
        "table:residual",
        {"default": "Ours", "no_contact": "w/o contacts", "no_dense_reward": "w/o dense reward"},
    ),
)
"""The ablation sub-tables: caption, label, variant → row label."""

ABLATION_LABELS: Final = {v: label for *_, labels in ABLATIONS for v, label in labels.items()}
"""Variant → row label over both ablation sub-tables, in table order."""

ABLATION_VARIANTS: Final = tuple(v for v in ABLATION_LABELS if v != DEFAULT_VARIANT)
"""The component-ablation variants, in table order."""

PACKAGES: Final = r"\usepackage{amsmath,booktabs,multirow,makecell,graphicx,caption}"

_CELL_NOTE: Final = (
    r"Success rates: mean over episodes pooled over seeds, $\pm$ half the width of the 95\,\% "
    r"percentile bootstrap interval over episodes (percentage points) for groups of at least "
    r"two episodes. $E_p$ (m) and $E_r$ (rad): mean over the episodes that followed their "
    r"trajectory (-- where none did)."
)
_BOLD_NOTE: Final = r"Best per column in bold (ties all bold)."
_SWITCH_VARIANT: Final = re.compile(r"switch_(\d+)")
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


class TableDataError(BenchError, ValueError):
    """The results hold no rows for a table (or figure); the message names what is missing."""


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


def display_name(name: str, known: Mapping[str, str]) -> str:
    """The display name of a known method, embodiment or split; other names verbatim."""
    return known.get(name, name)


def ordered(names: Iterable[str], known: Mapping[str, str]) -> list[str]:
    """The distinct ``names``: known ones in ``known``'s order, then the others sorted."""
    present = set(names)
    return [n for n in known if n in present] + sorted(present - set(known))


def where(df: pd.DataFrame, **conditions: str | Collection[str]) -> pd.DataFrame:
    """Rows whose column equals the value (a string) or is one of the values (a collection)."""
    mask = np.ones(len(df), dtype=bool)
    for column, value in conditions.items():
        values = [value] if isinstance(value, str) else list(value)
        mask &= df[column].isin(values).to_numpy()
    return df[mask]


def one_budget(
    rows: pd.DataFrame,
    budget: str | None,
    caller: str,
    deciding: pd.DataFrame | None = None,
) -> pd.DataFrame:
    """The rows of ``budget``; when ``None``, of the most thorough budget of ``deciding``.

    Args:
        rows: The candidate rows.
        budget: A budget name, or ``None`` to choose one.
        caller: Names the table in error messages.
        deciding: The rows whose budgets are candidates (default ``rows``): a study picks the
            budget of its variant rows, not of the default rows it compares them with.

    Raises:
        TableDataError: no row (of ``deciding``) has ``budget``.
    """
    decide = rows if deciding is None else deciding
    present = ordered(decide["budget"], dict.fromkeys(BUDGETS, ""))
    chosen = present[0] if budget is None and present else budget
    if chosen not in present:
        raise TableDataError(
            f"{caller}: no rows of budget {budget} (budgets present: {', '.join(present)})"
        )
    return rows[rows["budget"] == chosen]


def select_default(df: pd.DataFrame, caller: str, budget: str | None = None) -> pd.DataFrame:
    """The default-variant episode rows of one budget.

    Raises:
        TableDataError: there are none.
    """
    candidates = where(df, variant=DEFAULT_VARIANT)
    if candidates.empty:
        raise TableDataError(f"{caller}: no rows with variant default in the results")
    return one_budget(candidates, budget, caller)


def switch_step(variant: str) -> int:
    """The switching step of a variant: ``switch_<k>`` → k, ``default`` → 15, else -1."""
    if variant == DEFAULT_VARIANT:
        return DEFAULT_SWITCH_STEP
    match = _SWITCH_VARIANT.fullmatch(variant)
    return int(match.group(1)) if match else -1


def select_switching(
    df: pd.DataFrame, embodiment: str, split: str, caller: str, budget: str | None = None
) -> pd.DataFrame:
    """The ``dexh2r`` rows of the switching-step study, with a ``step`` column.

    Variant ``switch_<k>`` has step ``k``; ``default`` has :data:`DEFAULT_SWITCH_STEP`, on the
    seeds of the ``switch_*`` rows only (:func:`matched_seeds`).

    Raises:
        TableDataError: no row has a ``switch_*`` variant.
    """
    rows = where(df, method="dexh2r", embodiment=embodiment, split=split)
    rows = rows.assign(step=rows["variant"].map(switch_step))
    switched = rows[rows["variant"] != DEFAULT_VARIANT]
    switched = switched[switched["step"] >= 0]
    if switched.empty:
        raise TableDataError(
            f"{caller}: no dexh2r rows with variants switch_* for embodiment {embodiment}, "
            f"split {split} in the results"
        )
    rows = one_budget(rows[rows["step"] >= 0], budget, caller, deciding=switched)
    return matched_seeds(rows, rows[rows["variant"] != DEFAULT_VARIANT])


def select_ablation(
    df: pd.DataFrame,
    embodiment: str,
    split: str,
    caller: str,
    budget: str | None = None,
    *,
    variants: Sequence[str] = ABLATION_VARIANTS,
) -> pd.DataFrame:
    """The ``dexh2r`` rows of the component ablations ``variants`` and of the default, on the
    seeds of those ablation rows only (:func:`matched_seeds`).

    Raises:
        TableDataError: no row has one of ``variants``.
    """
    rows = where(df, method="dexh2r", embodiment=embodiment, split=split)
    studied = where(rows, variant=variants)
    if studied.empty:
        raise TableDataError(
            f"{caller}: no dexh2r rows with variants {', '.join(variants)} for "
            f"embodiment {embodiment}, split {split} in the results"
        )
    rows = where(rows, variant=[DEFAULT_VARIANT, *variants])
    rows = one_budget(rows, budget, caller, deciding=studied)
    return matched_seeds(rows, where(rows, variant=variants))


def ablation_panels(
    df: pd.DataFrame, embodiment: str, split: str, caller: str, budget: str | None = None
) -> list[tuple[tuple[str, str, dict[str, str]], pd.DataFrame]]:
    """``(sub_table, rows)`` for each entry of :data:`ABLATIONS` with rows of its ablation
    variants: :func:`select_ablation` of those variants, so that each sub-table compares the
    default on the seeds its own ablations ran. The budget is chosen once, over all ablation
    rows.

    Raises:
        TableDataError: no row has an ablation variant.
    """
    every = select_ablation(df, embodiment, split, caller, budget)
    chosen = str(every["budget"].iloc[0])
    present = set(every["variant"])
    panels = []
    for sub_table in ABLATIONS:
        studied = [v for v in sub_table[-1] if v != DEFAULT_VARIANT and v in present]
        if studied:
            rows = select_ablation(df, embodiment, split, caller, chosen, variants=studied)
            panels.append((sub_table, rows))
    return panels


def matched_seeds(rows: pd.DataFrame, studied: pd.DataFrame) -> pd.DataFrame:
    """``rows`` on the seeds of ``studied`` only.

    A study compares its variants with the default on the same seeds: the default usually ran
    more seeds than the variants, and pooling those would compare different training runs.
    """
    return rows[rows["seed"].isin(studied["seed"].unique())]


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
        text = _number(metric, estimate.value) + (r"\%" if metric in RATE_METRICS else "")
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
            key: float(_number(metric, est[metric].value))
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


def table_simulation(df: pd.DataFrame, budget: str | None = None) -> str:
    r"""The paper's main table: test set × method rows, one column group per embodiment.

    Only ``variant == "default"`` rows. Cells as in the module docstring; the best method per
    (test set, embodiment, metric) is bold. A method without episodes for an embodiment and
    test set shows ``--``.

    Raises:
        TableDataError: no default-variant rows (of ``budget``).
    """
    rows = select_default(df, "table_simulation", budget)
    embodiments = ordered(rows["embodiment"], EMBODIMENTS)
    groups = _summaries(rows, ["split", "method", "embodiment"])
    blocks = []
    for split in ordered(rows["split"], SPLITS):
        methods = ordered(where(rows, split=split)["method"], METHODS)
        bold = {
            emb: best_metrics({m: groups.get((split, m, emb), _NO_DATA) for m in methods})
            for emb in embodiments
        }
        block = []
        for i, method in enumerate(methods):
            cells = [_multirow(len(methods), _split_cell(split)) if i == 0 else ""]
            mark = stale_mark(where(rows, split=split, method=method))
            cells.append(latex_escape(display_name(method, METHODS)) + mark)
            for emb in embodiments:
                cells += metric_cells(groups.get((split, method, emb), _NO_DATA), bold[emb][method])
            block.append(_row(cells))
        blocks.append(block)
    width = len(METRICS)
    header = [
        _row(
            [r"\multicolumn{2}{c}{}"]
            + [
                rf"\multicolumn{{{width}}}{{|c}}{{{latex_escape(display_name(e, EMBODIMENTS))}}}"
                for e in embodiments
            ]
        ),
        r"\midrule",
        _row(["Test set", "Method", *[METRIC_HEADERS[m] for m in METRICS] * len(embodiments)]),
    ]
    spec = "c|c|" + "|".join(["c" * width] * len(embodiments))
    caption = (
        rf"Quantitative results on seen and unseen objects ({_budget_text(rows)}). "
        rf"{_CELL_NOTE} Best per test set, embodiment and metric in bold (ties all bold)."
        rf"{_subset_text(rows)}"
        + (
            " " + STALE_NOTE.format(mark=r"$\dagger$").replace("`", "").capitalize() + "."
            if stale_mark(rows)
            else ""
        )
    )
    body = _tabular(spec, r"\textwidth", header, blocks)
    return _document(rows, df, "table*", caption, "table:simulation", body)


def table_objects(
    df: pd.DataFrame,
    embodiment: str = "leap_ur5e",
    method: str | None = None,
    *,
    budget: str | None = None,
) -> str:
    """The paper's "Performance of our method on different objects" table.

    Rows: the objects of each test split (sorted by name) and an ``Overall`` row per split (all
    its episodes), set in bold as in the paper; columns: the four metrics of ``method`` on
    ``embodiment``, default variant. ``method=None`` takes ``dexh2r`` if present, else the
    method with the highest SR_follow over all splits (ties: table order).

    Raises:
        TableDataError: no default-variant rows for ``embodiment`` (and ``method``).
    """
    caller = "table_objects"
    candidates = where(df, variant=DEFAULT_VARIANT, embodiment=embodiment)
    if method is not None:
        candidates = where(candidates, method=method)
    if candidates.empty:
        of = "" if method is None else f" of method {method}"
        raise TableDataError(
            f"{caller}: no default-variant rows{of} for embodiment {embodiment} in the results"
        )
    rows = one_budget(candidates, budget, caller)
    chosen = method or _leading_method(rows)
    rows = where(rows, method=chosen)
    blocks = []
    for split in ordered(rows["split"], SPLITS):
        in_split = where(rows, split=split)
        objects = sorted(in_split["object"].unique())
        block = []
        for i, obj in enumerate(objects):
            first = _multirow(len(objects) + 1, _split_cell(split)) if i == 0 else ""
            estimates = summarize(where(in_split, object=obj))
            block.append(_row([first, latex_escape(obj), *metric_cells(estimates)]))
        block.append(_row(["", "Overall", *metric_cells(summarize(in_split), METRICS)]))
        blocks.append(block)
    header = [_row([r"\multicolumn{2}{c}{Objects}", *METRIC_HEADERS.values()])]
    name = latex_escape(display_name(chosen, METHODS))
    hand = latex_escape(display_name(embodiment, EMBODIMENTS))
    caption = (
        rf"Performance of {name} on different objects ({hand}, {_budget_text(rows)}). "
        rf"{_CELL_NOTE} Overall rows in bold."
    )
    body = _tabular("c|c|cccc", r"\columnwidth", header, blocks)
    return _document(rows, df, "table", caption, "table:ablation_obj", body)


def table_ablation(
    df: pd.DataFrame,
    embodiment: str = "leap_ur5e",
    split: str = "test_unseen",
    *,
    budget: str | None = None,
) -> str:
    """The paper's two ablation sub-tables of ``dexh2r`` (see :data:`ABLATIONS`).

    a) Ours / w/o data aug / w/o prim actions; b) Ours / w/o contacts / w/o dense reward, each
    on ``embodiment`` and ``split``. Each sub-table's "Ours" is the default on the seeds its
    own ablation variants ran (:func:`ablation_panels`); the caption names each row's seeds
    where they differ. Variants without rows are left out, and so is a sub-table with none of
    its ablation variants. Best per sub-table column in bold.

    Raises:
        TableDataError: no row has one of the ablation variants.
    """
    panels, seeds, shown = [], {}, []
    header = [_row(["Method", *METRIC_HEADERS.values()])]
    for (sub_caption, label, labels), rows in ablation_panels(
        df, embodiment, split, "table_ablation", budget
    ):
        groups = _summaries(rows, ["variant"])
        variants = [v for v in labels if v in groups]
        bold = best_metrics({v: groups[v] for v in variants})
        block = [_row([labels[v], *metric_cells(groups[v], bold[v])]) for v in variants]
        tabular = _tabular(
            "ccccc", r"\linewidth", header, [block], r"\cmidrule(lr){1-1} \cmidrule(lr){2-5}"
        )
        panels.append(_minipage(sub_caption, label, tabular))
        letter = sub_caption.split()[0]
        for j, (v, row_seeds) in enumerate(_seeds_per_row(rows, "variant", labels).items()):
            seeds[f"{letter} {labels[v]}" if j == 0 else labels[v]] = row_seeds
        shown.append(rows)
    rows = pd.concat(shown)
    rows = rows[~rows.index.duplicated()]  # the default's rows shared by both sub-tables
    hand = latex_escape(display_name(embodiment, EMBODIMENTS))
    on = latex_escape(display_name(split, SPLITS).lower())
    caption = (
        rf"Ablation studies of the two stages ({hand}, {on}, "
        rf"{_budget_text(rows, per_row='variant')}). "
        rf"{_CELL_NOTE} {_BOLD_NOTE}{_seeds_note(seeds)}"
    )
    return _document(rows, df, "table", caption, "table:ablation", _join_panels(panels))


def table_switching(
    df: pd.DataFrame,
    embodiment: str = "leap_ur5e",
    split: str = "test_seen",
    *,
    budget: str | None = None,
) -> str:
    """The paper's switching-step table: ``dexh2r`` for each switching step.

    Rows: the steps present in ascending order (variants ``switch_<k>``, and ``default`` for
    :data:`DEFAULT_SWITCH_STEP`), on the seeds the ``switch_*`` variants ran (the caption names
    each row's seeds where they differ); best per column in bold.

    Raises:
        TableDataError: no row has a ``switch_*`` variant.
    """
    rows = select_switching(df, embodiment, split, "table_switching", budget)
    groups = _summaries(rows, ["step"])
    steps = sorted(groups)
    bold = best_metrics(groups)
    block = [_row([str(step), *metric_cells(groups[step], bold[step])]) for step in steps]
    header = [_row(["Switching step", *METRIC_HEADERS.values()])]
    hand = latex_escape(display_name(embodiment, EMBODIMENTS))
    on = latex_escape(display_name(split, SPLITS).lower())
    seeds = {f"step {k}": v for k, v in _seeds_per_row(rows, "step", steps).items()}
    caption = (
        rf"DexH2R with different switching steps ({hand}, {on}, "
        rf"{_budget_text(rows, per_row='step')}; "
        rf"step {DEFAULT_SWITCH_STEP} is the default). {_CELL_NOTE} {_BOLD_NOTE}"
        f"{_seeds_note(seeds)}"
    )
    body = _tabular("c|cccc", r"\columnwidth", header, [block])
    return _document(rows, df, "table", caption, "table:switching", body)


def table_time(
    training: pd.DataFrame, embodiment: str = "leap_ur5e", *, budget: str | None = None
) -> str:
    """The paper's training-time table of ``dexh2r`` policies.

    a) per embodiment (variant ``default``); b) with and without primitive actions (variants
    ``default`` and ``no_prim``) on ``embodiment``, both on the seeds ``no_prim`` ran
    (:func:`matched_seeds`), left out without ``no_prim`` records.
    Training time: mean of ``train_s`` over seeds, in hours with two decimals (``16.53h``);
    iterations to converge: mean of the known ``converged_iteration`` (``≥ 0``) over seeds,
    rounded, ``--`` when none is known.

    Raises:
        TableDataError: no ``dexh2r`` record with variant ``default`` or ``no_prim``.
    """
    caller = "table_time"
    candidates = where(training, method="dexh2r", variant=[DEFAULT_VARIANT, "no_prim"])
    if candidates.empty:
        raise TableDataError(
            f"{caller}: no dexh2r training records with variant default or no_prim in the results"
        )
    rows = one_budget(candidates, budget, caller)
    header = [_row(["Policy", "Training Time", "Iterations for converge"])]
    panels = []
    default = where(rows, variant=DEFAULT_VARIANT)
    if not default.empty:
        block = [
            _row([latex_escape(display_name(emb, EMBODIMENTS)), *_time_cells(records)])
            for emb, records in _grouped(default, "embodiment", EMBODIMENTS)
        ]
        tabular = _tabular("c|cc", r"\linewidth", header, [block])
        panels.append(
            _minipage(
                "a) Time performance of our method across different embodiments.",
                "table:timea",
                tabular,
            )
        )
    without = where(rows, embodiment=embodiment, variant="no_prim")
    if not without.empty:
        on_hand = matched_seeds(where(rows, embodiment=embodiment), without)
        labels = {DEFAULT_VARIANT: "w prim", "no_prim": "w/o prim"}
        block = [
            _row([label, *_time_cells(where(on_hand, variant=v))])
            for v, label in labels.items()
            if not where(on_hand, variant=v).empty
        ]
        tabular = _tabular("c|cc", r"\linewidth", header, [block])
        hand = latex_escape(display_name(embodiment, EMBODIMENTS))
        panels.append(
            _minipage(
                f"b) With ('w prim') and without ('w/o prim') primitive actions ({hand}, "
                f"{seed_list(without['seed'].unique())}).",
                "table:timeb",
                tabular,
            )
        )
    caption = (
        rf"Training time and iterations to converge of DexH2R policies ({_budget_text(rows, 'policies')}; "
        r"means over seeds)."
    )
    return _document(rows, training, "table", caption, "table:time", _join_panels(panels))


_NO_DATA: Final = {metric: Estimate(value=float("nan"), n=0) for metric in METRICS}


def _number(metric: str, value: float) -> str:
    """A metric's value as shown: percent with one decimal, or three decimals."""
    return f"{100 * value:.1f}" if metric in RATE_METRICS else f"{value:.3f}"


def _summaries(rows: pd.DataFrame, keys: list[str]) -> dict[object, dict[str, Estimate]]:
    """Group key (a tuple for several keys) → :func:`summarize` of its rows."""
    by = keys if len(keys) > 1 else keys[0]
    return {key: summarize(group) for key, group in rows.groupby(by, sort=True)}


def _grouped(
    rows: pd.DataFrame, column: str, known: Mapping[str, str]
) -> list[tuple[str, pd.DataFrame]]:
    """``rows`` split by ``column``, in :func:`ordered` order."""
    return [(value, rows[rows[column] == value]) for value in ordered(rows[column], known)]


def _leading_method(rows: pd.DataFrame) -> str:
    """``dexh2r`` if present, else the method with the highest SR_follow (ties: table order)."""
    methods = ordered(rows["method"], METHODS)
    if "dexh2r" in methods:
        return "dexh2r"
    rates = rows.groupby("method")["sr_follow"].mean()
    return max(methods, key=lambda m: (rates[m], -methods.index(m)))


def _time_cells(records: pd.DataFrame) -> list[str]:
    """Training time (``16.53h``) and iterations to converge of a group of records."""
    hours = records["train_s"].mean() / 3600
    known = records.loc[records["converged_iteration"] >= 0, "converged_iteration"]
    iterations = f"{round(known.mean()):d}" if len(known) else "--"
    return [f"{hours:.2f}h", iterations]


def _row(cells: Sequence[str]) -> str:
    return " & ".join(cells) + r" \\"


def _multirow(rows: int, text: str) -> str:
    return rf"\multirow{{{rows}}}{{*}}{{{text}}}"


def _split_cell(split: str) -> str:
    r"""A split's label in a multirow cell: ``\makecell{Seen\\objects}`` for known splits."""
    if split in SPLITS:
        return r"\makecell{" + SPLITS[split].replace(" ", r"\\", 1) + "}"
    return latex_escape(split)


def _tabular(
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


def _minipage(caption: str, label: str, tabular: list[str]) -> list[str]:
    return [
        r"\begin{minipage}[t]{0.48\textwidth}",
        rf"\caption*{{{caption}}}",
        r"\centering",
        *tabular,
        rf"\label{{{label}}}",
        r"\end{minipage}",
    ]


def _join_panels(panels: list[list[str]]) -> list[str]:
    lines: list[str] = []
    for i, panel in enumerate(panels):
        lines += ([r"\hfill"] if i else []) + panel
    return lines


def _budget_text(rows: pd.DataFrame, noun: str = "episodes", *, per_row: str = "") -> str:
    """``budget cpu, 48 episodes, seeds 0, 1`` for a caption.

    With ``per_row`` (the column whose groups are the table's rows) and rows of equal size,
    the count is per row: ``budget cpu, 9 episodes per row, seed 0``.
    """
    budget = latex_escape(str(rows["budget"].iloc[0]))
    sizes = set(rows.groupby(per_row).size()) if per_row else set()
    count = f"{sizes.pop()} {noun} per row" if len(sizes) == 1 else f"{len(rows)} {noun}"
    return f"budget {budget}, {count}, {seed_list(rows['seed'].unique())}"


def _subset_text(rows: pd.DataFrame) -> str:
    """`` Evaluated on fewer episodes ...: ViViDex-SP 24 of 126 (seed 0).`` for each method with
    fewer episodes than the most evaluated method in some (test set, embodiment) where it ran (a
    per-cell subset such as ViViDex-SP's ``max_trajectories``, or fewer seeds); "of" sums those
    maxima, the parenthesis names the method's seeds (per embodiment where they differ). Empty
    when no method has fewer."""
    counts = rows.groupby(["split", "embodiment", "method"]).size()
    most = counts.groupby(level=["split", "embodiment"]).transform("max")
    ran = counts.groupby(level="method").sum()
    possible = most.groupby(level="method").sum()
    fewer = [
        f"{latex_escape(display_name(m, METHODS))} {int(ran[m])} of {int(possible[m])} "
        f"({_seeds_text(rows[rows['method'] == m])})"
        for m in ordered(ran.index, METHODS)
        if ran[m] < possible[m]
    ]
    if not fewer:
        return ""
    return (
        " Evaluated on fewer episodes than the most evaluated method of the same test set and "
        "embodiment (a seeded subset of each cell's demonstrations, or fewer seeds): "
        f"{', '.join(fewer)}."
    )


def _seeds_per_row(
    rows: pd.DataFrame, column: str, order: Iterable[object]
) -> dict[object, tuple[int, ...]]:
    """The seeds of each table row (the groups of ``column``), in ``order`` (row keys)."""
    seeds = {key: tuple(sorted(group["seed"].unique())) for key, group in rows.groupby(column)}
    return {key: seeds[key] for key in order if key in seeds}


def _seeds_note(seeds: Mapping[str, tuple[int, ...]]) -> str:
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


def _seeds_text(rows: pd.DataFrame) -> str:
    """``seed 0`` or ``seeds 0, 1`` when every embodiment of ``rows`` ran the same seeds, else
    per embodiment: ``LEAP Hand seeds 0, 1; Allegro Hand seed 0``."""
    per_embodiment = {e: frozenset(g["seed"]) for e, g in rows.groupby("embodiment")}
    if len(set(per_embodiment.values())) == 1:
        return seed_list(next(iter(per_embodiment.values())))
    return "; ".join(
        f"{latex_escape(display_name(e, EMBODIMENTS))} {seed_list(per_embodiment[e])}"
        for e in ordered(per_embodiment, EMBODIMENTS)
    )


def _document(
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
