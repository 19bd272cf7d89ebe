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

One module per table (``simulation``, ``objects``, ``ablation``, ``switching``,
``training_time``) over two shared ones: ``selection`` (which rows a table uses) and
``latex`` (how they are written). Every public name is importable from here.
"""

from bench.results.tables.ablation import (
    ABLATION_LABELS,
    ABLATION_VARIANTS,
    ABLATIONS,
    ablation_panels,
    select_ablation,
    table_ablation,
)
from bench.results.tables.latex import (
    METRIC_HEADERS,
    PACKAGES,
    STALE_NOTE,
    best_metrics,
    latex_escape,
    metric_cells,
    seed_list,
    stale_mark,
)
from bench.results.tables.objects import table_objects
from bench.results.tables.selection import (
    BUDGETS,
    DEFAULT_VARIANT,
    EMBODIMENTS,
    METHODS,
    SPLITS,
    TableDataError,
    display_name,
    matched_seeds,
    one_budget,
    ordered,
    select_default,
    where,
)
from bench.results.tables.simulation import table_simulation
from bench.results.tables.switching import (
    SWITCHING_COLUMN,
    configured_switching_step,
    select_switching,
    table_switching,
)
from bench.results.tables.training_time import table_time

__all__ = [
    "ABLATIONS",
    "ABLATION_LABELS",
    "ABLATION_VARIANTS",
    "BUDGETS",
    "DEFAULT_VARIANT",
    "EMBODIMENTS",
    "METHODS",
    "METRIC_HEADERS",
    "PACKAGES",
    "SPLITS",
    "STALE_NOTE",
    "SWITCHING_COLUMN",
    "TableDataError",
    "ablation_panels",
    "best_metrics",
    "configured_switching_step",
    "display_name",
    "latex_escape",
    "matched_seeds",
    "metric_cells",
    "one_budget",
    "ordered",
    "seed_list",
    "select_ablation",
    "select_default",
    "select_switching",
    "stale_mark",
    "table_ablation",
    "table_objects",
    "table_simulation",
    "table_switching",
    "table_time",
    "where",
]
