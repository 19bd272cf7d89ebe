"""Tables, report, figures and the ``python -m bench.tables`` CLI on a hand-built results set.

The fixture: LEAP and Allegro, Position / GeoRT / DexH2R, seen and unseen, seeds 0 and 1
alternating over the episodes of each group. Each group's outcomes are listed below, so every
success rate and error is known by hand (``F(e_p, e_r)``: followed; ``G``: grasped, then lost;
``N``: never grasped).
"""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd
import pytest

from bench.errors import DataFormatError
from bench.fingerprint import code_fingerprint
from bench.paths import REPO_ROOT
from bench.results import figures as figures_module
from bench.results import tables as tables_module
from bench.results.figures import (
    count_labels,
    plot_ablation,
    plot_failures,
    plot_learning_curves,
    plot_success,
    plot_switching,
)
from bench.results.report import load_reported, side_by_side, studies_side_by_side
from bench.results.schema import COLUMNS, SCHEMA_VERSION, TRAINING_COLUMNS
from bench.results.stats import bootstrap_ci, summarize
from bench.results.store import ResultsStore
from bench.results.tables import (
    METHODS,
    TableDataError,
    configured_switching_step,
    display_name,
    latex_escape,
    table_ablation,
    table_objects,
    table_simulation,
    table_switching,
    table_time,
)
from bench.tables import main

NAN = math.nan
G = (True, False, NAN, NAN)
N = (False, False, NAN, NAN)
OBJECTS = {"test_seen": ("002_master_chef_can", "037_scissors"), "test_unseen": ("025_mug",)}


def F(e_p: float, e_r: float) -> tuple[bool, bool, float, float]:
    return (True, True, e_p, e_r)


def episodes(embodiment, method, split, outcomes, variant="default", budget="cpu") -> list[dict]:
    """Episode rows; episode i has seed i % 2 and object OBJECTS[split][i // 2 % len]."""
    objects = OBJECTS[split]
    return [
        {
            "cell": f"{embodiment}-{method}-{split}-{variant}-{budget}-{i % 2}",
            "embodiment": embodiment,
            "method": method,
            "split": split,
            "seed": i % 2,
            "variant": variant,
            "budget": budget,
            "object": objects[i // 2 % len(objects)],
            "demo_id": f"demo{i}",
            "sr_grasp": grasp,
            "sr_follow": follow,
            "e_p": e_p,
            "e_r": e_r,
            "failure": "none" if follow else ("dropped" if grasp else "never_grasped"),
            "message": "",
            "grasp_step": 10 if grasp else -1,
            "end_step": 100,
            "max_lift": 0.1 if grasp else 0.0,
            "method_failures": 0,
            "wall_s": 1.0,
            "target_penetration_steps": 0,
            "target_max_penetration": 0.0,
            "target_limit_violations": 0,
            "target_roughness": 0.01,
            "commit": "abc1234",
            "machine": f"host{i % 2}",
            "created": f"2025-01-0{1 + i % 3}T00:00:00+00:00",
            "schema_version": SCHEMA_VERSION,
        }
        for i, (grasp, follow, e_p, e_r) in enumerate(outcomes)
    ]


EPISODES = [
    *episodes("leap_ur5e", "position", "test_seen", [F(0.080, 0.3004), G, N, N]),
    *episodes("leap_ur5e", "geort", "test_seen", [F(0.050, 0.400), F(0.070, 0.500), G, N]),
    *episodes(
        "leap_ur5e", "dexh2r", "test_seen", [F(0.040, 0.200), F(0.050, 0.300), F(0.060, 0.400), G]
    ),
    *episodes("leap_ur5e", "position", "test_unseen", [N, N, N, N]),
    *episodes("leap_ur5e", "geort", "test_unseen", [F(0.090, 0.600), N, N, N]),
    *episodes("leap_ur5e", "dexh2r", "test_unseen", [F(0.070, 0.500), G, N, N]),
    *episodes("allegro_gen3", "position", "test_seen", [F(0.100, 0.700)]),
    *episodes("allegro_gen3", "dexh2r", "test_seen", [F(0.020, 0.100), G, G, N]),
    *episodes("allegro_gen3", "position", "test_unseen", [N, N]),
    *episodes("allegro_gen3", "dexh2r", "test_unseen", [F(0.030, 0.200), G]),
    *episodes("leap_ur5e", "dexh2r", "test_unseen", [G, N], variant="no_aug"),
    *episodes(
        "leap_ur5e", "dexh2r", "test_unseen", [F(0.080, 0.600), F(0.070, 0.500)], "no_contact"
    ),
    *episodes("leap_ur5e", "dexh2r", "test_seen", [F(0.030, 0.350), N], variant="switch_5"),
    *episodes("leap_ur5e", "dexh2r", "test_seen", [G, N], variant="switch_25"),
]

SEEN = r"\multirow{3}{*}{\makecell{Seen\\objects}}"
UNSEEN = r"\multirow{3}{*}{\makecell{Unseen\\objects}}"
PM = r"{\scriptsize $\pm$"


STEPS = {"default": 15, "switch_5": 5, "switch_25": 25}
"""The switching step each DexH2R variant's cells ran with, as their stored configs say."""


def frame(rows: list[dict]) -> pd.DataFrame:
    """Episode rows as ``python -m bench.tables`` reads them, with the switching-step column."""
    episodes = pd.DataFrame(rows, columns=list(COLUMNS)).astype(COLUMNS)
    steps = [
        STEPS.get(variant, 15) if method == "dexh2r" else -1
        for method, variant in zip(episodes["method"], episodes["variant"], strict=True)
    ]
    return episodes.assign(switching_step=pd.Series(steps, index=episodes.index, dtype="int64"))


def training(*records: tuple[str, str, int, float, int]) -> pd.DataFrame:
    """Training records of dexh2r from (embodiment, variant, seed, train_s, converged)."""
    rows = [
        {
            "run": f"run{i}",
            "embodiment": embodiment,
            "method": "dexh2r",
            "variant": variant,
            "budget": "cpu",
            "seed": seed,
            "train_s": train_s,
            "iterations": 4000,
            "converged_iteration": converged,
            "env_steps": 1000,
            "commit": "def5678",
            "machine": "gpu0",
            "created": "2025-02-01T00:00:00+00:00",
            "schema_version": 1,
        }
        for i, (embodiment, variant, seed, train_s, converged) in enumerate(records)
    ]
    return pd.DataFrame(rows, columns=list(TRAINING_COLUMNS)).astype(TRAINING_COLUMNS)


TRAINING = training(
    ("leap_ur5e", "default", 0, 16 * 3600.0, 2500),
    ("leap_ur5e", "default", 1, 17 * 3600.0, 2600),
    ("allegro_gen3", "default", 0, 7200.0, -1),
    ("leap_ur5e", "no_prim", 0, 36000.0, 3000),
)


@pytest.fixture
def df() -> pd.DataFrame:
    return frame(EPISODES)


def body_rows(tex: str) -> list[list[str]]:
    """The cells of every tabular row after the header (the lines ending in \\\\ after the
    first rule that follows the last header line)."""
    lines = tex.splitlines()
    start = max(i for i, line in enumerate(lines) if "$E_r$ $\\downarrow$" in line) + 1
    return [
        [cell.strip() for cell in line.removesuffix(r" \\").split(" & ")]
        for line in lines[start:]
        if line.endswith(r" \\")
    ]


def unbold(cell: str) -> str:
    """``cell`` without its ``\\textbf{...}``."""
    return re.sub(r"\\textbf\{([^}]*)\}", r"\1", cell)


def bold_cells(tex: str) -> set[tuple[str, str, int]]:
    """(split, method, metric column) of every bold cell of a table_simulation."""
    bold, split = set(), ""
    for row in body_rows(tex):
        split = {SEEN: "seen", UNSEEN: "unseen"}.get(row[0], split)
        bold |= {(split, row[1], j) for j, c in enumerate(row[2:]) if c.startswith(r"\textbf")}
    return bold


# --- stats -------------------------------------------------------------------------------


def test_bootstrap_ci_collapses_for_single_and_constant_samples():
    assert bootstrap_ci([0.25]) == (0.25, 0.25)
    assert bootstrap_ci([True, True, True]) == (1.0, 1.0)
    assert bootstrap_ci(np.full(7, 0.3)) == (0.3, 0.3)
    with pytest.raises(ValueError, match="non-empty 1-D sample"):
        bootstrap_ci([])


def test_bootstrap_ci_is_seeded_and_close_to_the_normal_interval():
    sample = np.random.default_rng(1).normal(2.0, 1.0, size=400)
    low, high = bootstrap_ci(sample)
    assert bootstrap_ci(sample) == (low, high)
    assert bootstrap_ci(sample, seed=1) != (low, high)
    half = 1.96 * sample.std(ddof=1) / np.sqrt(sample.size)
    assert low < sample.mean() < high
    assert (high - low) / 2 == pytest.approx(half, rel=0.1)
    median_low, median_high = bootstrap_ci(sample, statistic=np.median, confidence=0.5)
    assert median_low < np.median(sample) < median_high
    assert median_high - median_low < high - low


def test_summarize_pools_episodes_and_averages_errors_of_followed_ones(df):
    group = df[(df.embodiment == "leap_ur5e") & (df.method == "geort") & (df.split == "test_seen")]
    estimates = summarize(group)
    assert [estimates[m].value for m in ("sr_grasp", "sr_follow")] == [0.75, 0.5]
    assert estimates["e_p"].value == pytest.approx(0.060)
    assert estimates["e_r"].value == pytest.approx(0.450)
    assert [estimates[m].n for m in ("sr_grasp", "sr_follow", "e_p", "e_r")] == [4, 4, 2, 2]
    assert estimates["sr_grasp"].ci == bootstrap_ci([1, 1, 1, 0])
    assert estimates["e_p"].ci is None


# --- table_simulation ----------------------------------------------------------------------


def test_simulation_cells_are_formatted_exactly(df):
    tex = table_simulation(df)
    rows = body_rows(tex)
    assert [row[:2] for row in rows] == [
        [SEEN, "Position"],
        ["", "GeoRT"],
        ["", "DexH2R"],
        [UNSEEN, "Position"],
        ["", "GeoRT"],
        ["", "DexH2R"],
    ]
    assert rows[0][2:] == [
        rf"50.0\% {PM}50.0}}",
        rf"25.0\% {PM}37.5}}",
        "0.080",
        r"\textbf{0.300}",
        r"\textbf{100.0\%}",  # a single episode: no interval
        r"\textbf{100.0\%}",
        "0.100",
        "0.700",
    ]
    assert rows[1][6:] == ["--"] * 4  # GeoRT did not run on Allegro
    assert rows[3][2:6] == [rf"0.0\% {PM}0.0}}", rf"0.0\% {PM}0.0}}", "--", "--"]
    assert rows[5][2:6] == [
        rf"\textbf{{50.0\%}} {PM}50.0}}",
        rf"\textbf{{25.0\%}} {PM}37.5}}",
        r"\textbf{0.070}",
        r"\textbf{0.500}",
    ]


def test_simulation_ci_is_the_bootstrap_half_width_in_points(df):
    low, high = bootstrap_ci([1.0, 0.0, 0.0, 0.0])
    assert f"{100 * (high - low) / 2:.1f}" == "37.5"
    assert rf"25.0\% {PM}37.5}}" in table_simulation(df)


def test_simulation_bolds_exactly_the_best_including_ties_and_lower_is_better(df):
    assert bold_cells(table_simulation(df)) == {
        # seen, LEAP: DexH2R best on SR and E_p; E_r 0.300 ties Position and DexH2R
        ("seen", "Position", 3),
        ("seen", "DexH2R", 0),
        ("seen", "DexH2R", 1),
        ("seen", "DexH2R", 2),
        ("seen", "DexH2R", 3),
        # seen, Allegro: Position's single episode wins the rates, DexH2R the errors
        ("seen", "Position", 4),
        ("seen", "Position", 5),
        ("seen", "DexH2R", 6),
        ("seen", "DexH2R", 7),
        # unseen, LEAP: SR_follow 25.0 ties GeoRT and DexH2R; Position's -- never bold
        ("unseen", "GeoRT", 1),
        ("unseen", "DexH2R", 0),
        ("unseen", "DexH2R", 1),
        ("unseen", "DexH2R", 2),
        ("unseen", "DexH2R", 3),
        # unseen, Allegro: DexH2R on everything
        ("unseen", "DexH2R", 4),
        ("unseen", "DexH2R", 5),
        ("unseen", "DexH2R", 6),
        ("unseen", "DexH2R", 7),
    }


def test_simulation_header_provenance_and_default_variant_only(df):
    tex = table_simulation(df)
    assert tex.splitlines()[:5] == [
        "% 33 records of budget cpu",
        "% commits: abc1234",
        "% machines: host0, host1",
        "% created: 2025-01-01T00:00:00+00:00 to 2025-01-03T00:00:00+00:00",
        r"% needs: \usepackage{amsmath,booktabs,multirow,makecell,graphicx,caption}",
    ]
    assert (
        r"\multicolumn{2}{c}{} & \multicolumn{4}{|c}{LEAP Hand} & \multicolumn{4}{|c}{Allegro Hand} \\"
        in tex
    )
    assert r"\begin{tabular}{c|c|cccc|cccc}" in tex
    assert "(budget cpu, 33 episodes, seeds 0, 1)" in tex


def test_simulation_caption_names_methods_evaluated_on_fewer_episodes(df):
    # Allegro seen: Position 1 episode where DexH2R has 4; elsewhere the counts are equal
    assert (
        "Evaluated on fewer episodes than the most evaluated method of the same test set and "
        "embodiment (a seeded subset of each cell's demonstrations, or fewer seeds): "
        "Position 11 of 14 (seeds 0, 1)." in table_simulation(df)
    )
    equal = df[~((df["embodiment"] == "allegro_gen3") & (df["split"] == "test_seen"))]
    assert "fewer episodes" not in table_simulation(equal)
    # GeoRT's seed-1 episodes removed: fewer episodes, and the one seed left is named
    seed0 = df[~((df["method"] == "geort") & (df["seed"] == 1))]
    assert "Position 11 of 14 (seeds 0, 1), GeoRT 4 of 8 (seed 0)." in table_simulation(seed0)
    # Position's seed-1 episodes removed on LEAP only: its seeds are named per embodiment
    leap_seed0 = df[
        ~((df["method"] == "position") & (df["seed"] == 1) & (df["embodiment"] == "leap_ur5e"))
    ]
    assert "Position 7 of 14 (LEAP Hand seed 0; Allegro Hand seeds 0, 1)." in table_simulation(
        leap_seed0
    )


def test_simulation_orders_unknown_methods_last_and_escapes_them(df):
    plugin = frame(episodes("leap_ur5e", "my_scaled_position", "test_seen", [G, N]))
    tex = table_simulation(pd.concat([plugin, df], ignore_index=True))
    methods = [row[1] for row in body_rows(tex)][:4]
    assert methods == ["Position", "GeoRT", "DexH2R", r"my\_scaled\_position"]


def test_simulation_uses_one_budget(df):
    smoke = frame(episodes("leap_ur5e", "vector", "test_seen", [G], budget="smoke"))
    both = pd.concat([df, smoke], ignore_index=True)
    tex = table_simulation(both)
    assert (
        tex.splitlines()[0] == "% 33 records of budget cpu (other budgets in the results: smoke 1)"
    )
    assert "Vector" not in tex
    assert [row[1] for row in body_rows(table_simulation(both, budget="smoke"))] == ["Vector"]
    with pytest.raises(TableDataError) as error:
        table_simulation(both, budget="paper")
    assert (
        str(error.value)
        == "table_simulation: no rows of budget paper (budgets present: cpu, smoke)"
    )


def test_simulation_without_default_rows_raises(df):
    with pytest.raises(TableDataError) as error:
        table_simulation(df[df.variant != "default"])
    assert str(error.value) == "table_simulation: no rows with variant default in the results"


# --- table_objects ---------------------------------------------------------------------------


def test_objects_table_escapes_names_and_bolds_overall(df):
    tex = table_objects(df)
    assert body_rows(tex) == [
        [
            r"\multirow{3}{*}{\makecell{Seen\\objects}}",
            r"002\_master\_chef\_can",
            rf"100.0\% {PM}0.0}}",
            rf"100.0\% {PM}0.0}}",
            "0.045",
            "0.250",
        ],
        ["", r"037\_scissors", rf"100.0\% {PM}0.0}}", rf"50.0\% {PM}50.0}}", "0.060", "0.400"],
        [
            "",
            "Overall",
            rf"\textbf{{100.0\%}} {PM}0.0}}",
            rf"\textbf{{75.0\%}} {PM}37.5}}",
            r"\textbf{0.050}",
            r"\textbf{0.300}",
        ],
        [
            r"\multirow{2}{*}{\makecell{Unseen\\objects}}",
            r"025\_mug",
            rf"50.0\% {PM}50.0}}",
            rf"25.0\% {PM}37.5}}",
            "0.070",
            "0.500",
        ],
        [
            "",
            "Overall",
            rf"\textbf{{50.0\%}} {PM}50.0}}",
            rf"\textbf{{25.0\%}} {PM}37.5}}",
            r"\textbf{0.070}",
            r"\textbf{0.500}",
        ],
    ]
    assert r"\caption{Performance of DexH2R on different objects (LEAP Hand, budget cpu" in tex


def test_objects_table_picks_the_method_with_the_highest_sr_follow_without_dexh2r(df):
    tex = table_objects(df[df.method != "dexh2r"])  # GeoRT 3/8 followed, Position 1/8
    assert "Performance of GeoRT on different objects" in tex
    assert "Performance of Position on different objects" in table_objects(df, method="position")


def test_objects_table_errors_name_what_is_missing(df):
    with pytest.raises(TableDataError) as error:
        table_objects(df, embodiment="shadow_ur10e")
    assert str(error.value) == (
        "table_objects: no default-variant rows for embodiment shadow_ur10e in the results"
    )
    with pytest.raises(TableDataError) as error:
        table_objects(df, embodiment="allegro_gen3", method="geort")
    assert str(error.value) == (
        "table_objects: no default-variant rows of method geort for embodiment allegro_gen3 "
        "in the results"
    )


def test_latex_escape_covers_the_special_characters():
    assert latex_escape("a_b&c%d$e#f{g}h~i^j\\k") == (
        r"a\_b\&c\%d\$e\#f\{g\}h\textasciitilde{}i\textasciicircum{}j\textbackslash{}k"
    )


# --- ablation, switching, time -------------------------------------------------------------


def test_ablation_keeps_present_variants_in_two_sub_tables(df):
    tex = table_ablation(df)
    tabulars = tex.split(r"\begin{minipage}")[1:]
    assert [body_rows(t) for t in tabulars] == [
        [
            [
                "Ours",
                rf"\textbf{{50.0\%}} {PM}50.0}}",
                rf"\textbf{{25.0\%}} {PM}37.5}}",
                r"\textbf{0.070}",
                r"\textbf{0.500}",
            ],
            ["w/o data aug", rf"\textbf{{50.0\%}} {PM}50.0}}", rf"0.0\% {PM}0.0}}", "--", "--"],
        ],
        [
            [
                "Ours",
                rf"50.0\% {PM}50.0}}",
                rf"25.0\% {PM}37.5}}",
                r"\textbf{0.070}",
                r"\textbf{0.500}",
            ],
            [
                "w/o contacts",
                rf"\textbf{{100.0\%}} {PM}0.0}}",
                rf"\textbf{{100.0\%}} {PM}0.0}}",
                "0.075",
                "0.550",
            ],
        ],
    ]
    assert r"\caption*{a) Ablation studies on staging pipeline.}" in tabulars[0]
    assert r"\label{table:residual}" in tabulars[1]


def test_ablation_leaves_out_a_sub_table_without_its_variants(df):
    tex = table_ablation(df[df.variant != "no_contact"])
    assert tex.count(r"\begin{minipage}") == 1
    assert "w/o contacts" not in tex and r"\hfill" not in tex


def test_ablation_without_variants_raises(df):
    with pytest.raises(TableDataError) as error:
        table_ablation(df, split="test_seen")
    assert str(error.value) == (
        "table_ablation: no dexh2r rows with variants no_aug, no_prim, no_contact, "
        "no_dense_reward for embodiment leap_ur5e, split test_seen in the results"
    )


def test_ablation_compares_the_default_on_the_seeds_the_variants_ran(df):
    # The ablation variants on seed 0 only: "Ours" is the default's seed-0 episodes
    # (F(0.070, 0.500) and N), not its seeds 0 and 1 pooled (F, G, N, N).
    on_seed_0 = df[(df.variant == "default") | (df.seed == 0)]
    tex = table_ablation(on_seed_0)
    ours = [unbold(cell) for cell in body_rows(tex.split(r"\begin{minipage}")[1])[0]]
    assert ours == ["Ours", rf"50.0\% {PM}50.0}}", rf"50.0\% {PM}50.0}}", "0.070", "0.500"]
    assert "4 episodes, seed 0)" in tex and "Seeds per row" not in tex


def test_each_ablation_sub_table_compares_the_default_on_its_own_seeds(df):
    # w/o data aug on seed 0, w/o contacts on seeds 0 and 1: a)'s "Ours" is the default's
    # seed-0 episodes, b)'s its seeds 0 and 1 pooled, and the caption names both.
    tex = table_ablation(df[(df.variant != "no_aug") | (df.seed == 0)])
    ours = [body_rows(t)[0] for t in tex.split(r"\begin{minipage}")[1:]]
    assert [[unbold(cell) for cell in row[1:3]] for row in ours] == [
        [rf"50.0\% {PM}50.0}}", rf"50.0\% {PM}50.0}}"],
        [rf"50.0\% {PM}50.0}}", rf"25.0\% {PM}37.5}}"],
    ]
    assert "Seeds per row: a) Ours: 0; w/o data aug: 0; b) Ours: 0, 1; w/o contacts: 0, 1." in tex


def test_switching_compares_the_default_on_the_seeds_the_steps_ran(df):
    rows = body_rows(table_switching(df[(df.variant == "default") | (df.seed == 0)]))
    assert [row[0] for row in rows] == ["5", "15", "25"]
    assert [unbold(cell) for cell in rows[1]] == [
        "15",
        rf"100.0\% {PM}0.0}}",
        rf"100.0\% {PM}0.0}}",
        "0.050",
        "0.300",
    ]
    tex = table_switching(df[(df.variant != "switch_5") | (df.seed == 0)])
    assert "Seeds per row: step 5: 0; step 15: 0, 1; step 25: 0, 1." in tex


def test_study_captions_count_episodes_per_row_where_rows_are_equal(df):
    # Each step's row has 2 episodes here (default on seed 0 only); in the full fixture the
    # default has 4 and the steps 2 each, so the caption gives the total.
    equal = table_switching(df[(df.variant != "default") | (df.seed == 0)])
    assert "(LEAP Hand, seen objects, budget cpu, 2 episodes per row, seeds 0, 1;" in equal
    assert "budget cpu, 8 episodes, seeds 0, 1;" in table_switching(df)


def test_switching_rows_are_the_steps_in_order(df):
    rows = body_rows(table_switching(df))
    assert rows == [
        ["5", rf"50.0\% {PM}50.0}}", rf"50.0\% {PM}50.0}}", r"\textbf{0.030}", "0.350"],
        [
            "15",
            rf"\textbf{{100.0\%}} {PM}0.0}}",
            rf"\textbf{{75.0\%}} {PM}37.5}}",
            "0.050",
            r"\textbf{0.300}",
        ],
        ["25", rf"50.0\% {PM}50.0}}", rf"0.0\% {PM}0.0}}", "--", "--"],
    ]


def test_switching_steps_are_the_ones_the_cells_ran_with(df):
    # a switch_5 cell that ran with another step shows that step, not its variant's name
    moved = df.assign(switching_step=df["switching_step"].mask(df["variant"] == "switch_5", 7))
    assert [row[0] for row in body_rows(table_switching(moved))] == ["7", "15", "25"]
    report = studies_side_by_side(
        moved, load_reported(REPO_ROOT / "paper_tables" / "paper_reported.csv")
    )
    assert "| step 7 | SR_grasp | 50.0% |" in report
    # a variant of the paper that has no rows gets the step its config file gives
    assert "| step 10 | SR_grasp | not run |" in report
    with pytest.raises(TableDataError) as error:
        table_switching(df.drop(columns="switching_step"))
    assert str(error.value) == (
        "table_switching: the rows have no switching_step column; read them with "
        "bench.tables.with_switching_steps, which takes it from each cell's stored config"
    )


def test_configured_switching_steps_come_from_the_variant_files():
    assert [configured_switching_step(v) for v in ("switch_5", "switch_25", "default")] == [
        5,
        25,
        15,
    ]
    assert configured_switching_step("no_aug") == 15  # a variant that leaves the step as it is


def test_cli_refuses_a_cell_stored_twice_under_two_keys(tmp_path, capsys):
    results = tmp_path / "results"
    write_store(results, EPISODES)
    key = "leap_ur5e-position-test_seen-default-cpu-0"
    rows = pd.DataFrame(EPISODES)
    twice = rows[rows["cell"] == key].assign(cell="an-older-key").to_dict("records")
    ResultsStore(results).write_cell("an-older-key", twice, {"cell": "an-older-key"})
    assert main(["--results", str(results), "--out", str(tmp_path / "out")]) == 1
    assert capsys.readouterr().err == (
        f"error: 1 cell(s) of {results} are stored more than once under different keys, so "
        "their episodes would count twice: leap_ur5e position test_seen 0 default cpu: "
        f"an-older-key, {key}. `python -m bench.verify --results-dir {results} --migrate` "
        "re-keys cells that only a legacy option moved; remove the other copies you do not "
        "want.\n"
    )
    assert not (tmp_path / "out").exists()


def test_cli_names_a_dexh2r_cell_without_a_stored_switching_step(tmp_path, capsys):
    results = tmp_path / "results"
    write_store(results, EPISODES)
    key = "leap_ur5e-dexh2r-test_seen-switch_5-cpu-0"
    rows = pd.DataFrame(EPISODES)
    ResultsStore(results).write_cell(
        key, rows[rows["cell"] == key].to_dict("records"), {"cell": key}
    )
    assert main(["--results", str(results), "--out", str(tmp_path / "out")]) == 1
    assert capsys.readouterr().err == (
        f"error: cannot read the results store {results}: {results}/cells/{key}.parquet: "
        "the cell's stored config has no method_config.switching_step\n"
    )


def test_switching_without_switch_rows_raises(df):
    for call in (table_switching, lambda d: plot_switching(d, "/nonexistent/x.png")):
        with pytest.raises(TableDataError) as error:
            call(df[~df.variant.str.startswith("switch_")])
        name = "table_switching" if call is table_switching else "plot_switching"
        assert str(error.value) == (
            f"{name}: no dexh2r rows with variants switch_* for embodiment leap_ur5e, "
            "split test_seen in the results"
        )


def test_time_table_hours_and_iterations():
    tex = table_time(TRAINING)
    tabulars = tex.split(r"\begin{minipage}")[1:]
    rows = [
        [line.removesuffix(r" \\").split(" & ") for line in t.splitlines() if line.endswith(r" \\")]
        for t in tabulars
    ]
    assert rows == [
        [
            ["Policy", "Training Time", "Iterations for converge"],
            ["LEAP Hand", "16.50h", "2550"],
            ["Allegro Hand", "2.00h", "--"],
        ],
        [
            ["Policy", "Training Time", "Iterations for converge"],
            # on the seed no_prim ran: LEAP default seed 0 only (16 h, 2500), not seeds 0-1
            ["w prim", "16.00h", "2500"],
            ["w/o prim", "10.00h", "3000"],
        ],
    ]
    assert "primitive actions (LEAP Hand, seed 0)." in tex
    assert tex.splitlines()[0] == "% 4 records of budget cpu"


def test_time_table_without_records_raises():
    with pytest.raises(TableDataError) as error:
        table_time(TRAINING.iloc[:0])
    assert str(error.value) == (
        "table_time: no dexh2r training records with variant default or no_prim in the results"
    )


# --- the paper's numbers and the report ------------------------------------------------------

REPORTED = REPO_ROOT / "paper_tables" / "paper_reported.csv"


def test_paper_reported_has_every_simulation_cell_once():
    reported = load_reported(REPORTED)
    simulation = reported[reported.table == "table_simulation"]
    assert len(simulation) == 144
    assert not simulation.duplicated(["embodiment", "split", "method", "metric"]).any()
    assert set(simulation.method) == set(tables_module.METHODS)
    # the paper's three hands (our left ones are mirror images it did not run)
    assert set(simulation.embodiment) == {
        name for name in tables_module.EMBODIMENTS if not name.endswith("_left")
    }

    def value(table, metric, **where):
        rows = reported[(reported.table == table) & (reported.metric == metric)]
        for column, wanted in where.items():
            rows = rows[rows[column] == wanted]
        assert len(rows) == 1
        return rows.value.iloc[0]

    assert (
        value(
            "table_simulation",
            "sr_grasp",
            embodiment="leap_ur5e",
            split="test_seen",
            method="position",
        )
        == 0.320
    )
    assert (
        value(
            "table_simulation",
            "e_r",
            embodiment="shadow_ur10e",
            split="test_unseen",
            method="dexh2r",
        )
        == 0.808
    )
    assert value("table_objects", "e_p", split="test_seen", object="035_power_drill") == 0.050
    assert value("table_ablation", "sr_follow", variant="no_dense_reward") == 0.027
    assert value("table_switching", "e_r", variant="switch_20") == 0.420
    assert value("table_time", "train_h", embodiment="leap_ur5e", variant="default") == 16.53
    # the paper repeats its LEAP DexH2R numbers in the object, ablation and switching tables
    leap = simulation[(simulation.embodiment == "leap_ur5e") & (simulation.method == "dexh2r")]
    overall = reported[(reported.table == "table_objects") & (reported.object == "")]
    for other, split in ((overall, "test_seen"), (overall, "test_unseen")):
        mine = leap[leap.split == split].set_index("metric").value
        theirs = other[other.split == split].set_index("metric").value
        assert mine.sort_index().tolist() == theirs.sort_index().tolist()
    for table, split in (("table_ablation", "test_unseen"), ("table_switching", "test_seen")):
        rows = reported[(reported.table == table) & (reported.variant == "default")]
        mine = leap[leap.split == split].set_index("metric").value.sort_index()
        assert rows.set_index("metric").value.sort_index().tolist() == mine.tolist()


def test_report_puts_ours_next_to_the_paper(df):
    plugin = frame(episodes("leap_ur5e", "my_scaled_position", "test_seen", [G, N]))
    report = side_by_side(pd.concat([df, plugin], ignore_index=True), load_reported(REPORTED))
    lines = report.splitlines()
    assert "| Position | SR_grasp | 50.0% | [0.0, 100.0] | 32.0% | +18.0 | 4 |" in lines
    assert "| Position | E_p (m) | 0.080 |  | 0.083 | -0.003 | 1 |" in lines
    assert "| Position | E_p (m) | -- |  | 0.091 |  | 0 |" in lines  # unseen: none followed
    assert "| Vector | SR_grasp | not run |  | 32.7% |  |  |" in lines
    assert "| my_scaled_position | SR_grasp | 50.0% | [0.0, 100.0] | not in paper |  | 2 |" in lines
    sections = [line for line in lines if line.startswith("## ")]
    assert sections == [
        "## LEAP Hand, Seen objects",
        "## LEAP Hand, Unseen objects",
        "## Allegro Hand, Seen objects",
        "## Allegro Hand, Unseen objects",
        "## Shadow Hand, Seen objects",
        "## Shadow Hand, Unseen objects",
    ]
    assert sum(line.startswith("| ") and "| Method |" not in line for line in lines) == 4 * (36 + 1)


def test_report_puts_our_studies_next_to_the_paper(df):
    lines = studies_side_by_side(df, load_reported(REPORTED)).splitlines()
    assert [line for line in lines if line.startswith("# ") or line.startswith("Ours:")] == [
        "# table_ablation: ours versus the paper (LEAP Hand, Unseen objects, DexH2R)",
        "Ours: budget cpu, seeds 0, 1; success rates pooled over seeds, as in `table_ablation.tex`.",
        "# table_switching: ours versus the paper (LEAP Hand, Seen objects, DexH2R)",
        "Ours: budget cpu, seeds 0, 1; success rates pooled over seeds, as in `table_switching.tex`.",
    ]
    assert "| Ours | SR_grasp | 50.0% | [0.0, 100.0] | 70.9% | -20.9 | 4 |" in lines
    assert "| w/o data aug | SR_follow | 0.0% | [0.0, 0.0] | 34.1% | -34.1 | 2 |" in lines
    assert "| w/o contacts | E_p (m) | 0.075 |  | 0.056 | +0.019 | 2 |" in lines
    assert "| w/o prim actions | SR_grasp | not run |  | 66.3% |  |  |" in lines
    assert "| step 15 (default) | E_p (m) | 0.050 |  | 0.048 | +0.002 | 3 |" in lines
    assert "| step 10 | SR_grasp | not run |  | 68.8% |  |  |" in lines
    labels = [line.split(" | ")[0][2:] for line in lines if line.startswith("| ")]
    assert list(dict.fromkeys(labels)) == [
        "Variant",
        "Ours",
        "w/o data aug",
        "w/o prim actions",
        "w/o contacts",
        "w/o dense reward",
        "step 5",
        "step 10",
        "step 15 (default)",
        "step 20",
        "step 25",
    ]
    assert sum(label != "Variant" for label in labels) == 10 * 4


def test_report_marks_studies_without_rows_not_run(df):
    lines = studies_side_by_side(df[df.variant == "default"], load_reported(REPORTED)).splitlines()
    assert [line for line in lines if line.startswith("Ours:")] == [
        "Ours: not run; success rates pooled over seeds, as in `table_ablation.tex`.",
        "Ours: not run; success rates pooled over seeds, as in `table_switching.tex`.",
    ]
    rows = [line for line in lines if line.startswith("| ") and "| Variant |" not in line]
    assert len(rows) == 40
    assert all(" | not run | " in line for line in rows)


# --- figures ------------------------------------------------------------------------------


def test_figures_are_png_files(df, tmp_path):
    for plot in (plot_success, plot_switching, plot_failures, plot_ablation):
        path = plot(df, tmp_path / f"{plot.__name__}.png")
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_success_bars_are_labelled_with_their_episode_counts(df):
    # Allegro seen holds 1 Position episode, 4 DexH2R episodes and no GeoRT episode
    groups = df[(df["embodiment"] == "allegro_gen3") & (df["split"] == "test_seen")]
    methods = ["position", "geort", "dexh2r"]
    estimates = [summarize(groups[groups["method"] == m]) for m in methods]
    names = [display_name(m, METHODS) for m in methods]
    assert count_labels(names, estimates) == [
        "Position (1)",
        "GeoRT (not run)",
        "DexH2R (4)",
    ]


def test_ablation_bars_are_the_table_rows_on_their_split(df, tmp_path, monkeypatch):
    drawn = {}
    monkeypatch.setattr(figures_module, "_save", lambda fig, path: drawn.setdefault("fig", fig))
    plot_ablation(df, tmp_path / "x.png")
    # only test_unseen has ablation rows: one panel, the variants in table order
    (ax,) = drawn["fig"].axes
    assert ax.get_title() == "DexH2R, LEAP Hand, Unseen objects"
    labels = [tick.get_text() for tick in ax.get_xticklabels()]
    assert labels == ["Ours (4)", "w/o data aug (2)", "w/o contacts (2)"]
    heights = [patch.get_height() for patch in ax.patches]
    assert heights == [50.0, 50.0, 100.0, 25.0, 0.0, 100.0]  # SR_grasp bars, then SR_follow
    # w/o data aug on seed 0 only: each sub-table's "Ours" on its own seeds, named by them
    drawn.clear()
    plot_ablation(df[(df.variant != "no_aug") | (df.seed == 0)], tmp_path / "x.png")
    labels = [tick.get_text() for tick in drawn["fig"].axes[0].get_xticklabels()]
    assert labels == [
        "Ours, seed 0 (2)",
        "w/o data aug (1)",
        "Ours, seeds 0, 1 (4)",
        "w/o contacts (2)",
    ]
    with pytest.raises(TableDataError) as error:
        plot_ablation(df, tmp_path / "y.png", embodiment="allegro_gen3")
    assert str(error.value) == (
        "plot_ablation: no dexh2r rows with variants no_aug, no_prim, no_contact, "
        "no_dense_reward for embodiment allegro_gen3 in the results"
    )


def curve(sr_follow: list[float]) -> pd.DataFrame:
    """A learning curve of 10 iterations of 100 env steps with SR_grasp = 2 × SR_follow."""
    iterations = np.arange(1, len(sr_follow) + 1)
    follow = np.array(sr_follow)
    return pd.DataFrame(
        {"iteration": iterations, "env_steps": 100 * iterations, "sr_grasp": 2 * follow}
    ).assign(sr_follow=follow)


def test_learning_curves_draw_a_smoothed_line_per_training_record(tmp_path, monkeypatch):
    drawn = {}
    monkeypatch.setattr(figures_module, "_save", lambda fig, path: drawn.setdefault("fig", fig))
    curves = {"run3": curve([0.0] * 5 + [0.1] * 5), "run0": curve([0.05] * 10)}
    # TRAINING's run3 (LEAP no_prim seed 0) and run0 (LEAP default seed 0); run2 has no curve
    plot_learning_curves(TRAINING, curves, tmp_path / "x.png")
    axes = drawn["fig"].axes
    assert [ax.get_title() for ax in axes] == ["LEAP Hand", "LEAP Hand"]
    grasp, follow = ([(line.get_label(), line.get_linestyle()) for line in ax.lines] for ax in axes)
    assert grasp == follow == [("seed 0", "-"), ("no_prim, seed 0", "--")]
    line = axes[1].lines[1]
    # a rolling mean over w = max(5, 10 // 10) = 5 iterations, partial at the start
    assert np.allclose(line.get_xdata(), np.arange(1, 11) / 10)  # thousands of env steps
    expected = [0, 0, 0, 0, 0, 2, 4, 6, 8, 10]
    assert np.allclose(line.get_ydata(), expected)
    assert np.allclose(axes[0].lines[1].get_ydata(), 2 * np.array(expected))


def test_learning_curves_without_curves_raise():
    with pytest.raises(TableDataError) as error:
        plot_learning_curves(TRAINING, {}, "/nonexistent/x.png")
    assert str(error.value) == (
        "plot_learning_curves: no dexh2r training records with learning curves in the results"
    )


def test_store_reads_learning_curves_and_names_a_bad_file(tmp_path):
    (tmp_path / "training").mkdir()
    curve([0.1, 0.2]).to_csv(tmp_path / "training" / "good.csv", index=False)
    pd.DataFrame({"iteration": [1]}).to_csv(tmp_path / "training" / "bad.csv", index=False)
    store = ResultsStore(tmp_path)
    loaded = store.load_curves(["good", "absent"])
    assert list(loaded) == ["good"] and loaded["good"]["sr_follow"].tolist() == [0.1, 0.2]
    with pytest.raises(DataFormatError) as error:
        store.load_curves(["bad"])
    assert str(error.value) == (
        f"learning-curve file {tmp_path / 'training' / 'bad.csv'} lacks the columns "
        "env_steps, sr_grasp, sr_follow"
    )


# --- the CLI --------------------------------------------------------------------------------


def write_store(root, rows) -> None:
    store = ResultsStore(root)
    for cell, group in pd.DataFrame(rows).groupby("cell"):
        config = {
            "cell": cell,
            "method_config": {"switching_step": STEPS.get(group["variant"].iloc[0], 15)},
        }
        store.write_cell(str(cell), group.to_dict("records"), config)


def test_cli_writes_tables_report_and_figures(tmp_path, capsys):
    results, out = tmp_path / "results", tmp_path / "out"
    write_store(results, EPISODES)
    status = main(["--results", str(results), "--out", str(out)])
    printed = capsys.readouterr().out.splitlines()
    assert status == 0
    assert printed == [
        f"wrote {out}/table_simulation.tex",
        f"wrote {out}/table_objects.tex",
        f"wrote {out}/table_ablation.tex",
        f"wrote {out}/table_switching.tex",
        f"skipped {out}/table_time.tex: table_time: no dexh2r training records with variant "
        "default or no_prim in the results",
        f"wrote {out}/report.md",
        f"wrote {out}/figures/success.png",
        f"wrote {out}/figures/switching.png",
        f"wrote {out}/figures/failures.png",
        f"wrote {out}/figures/ablation.png",
        f"skipped {out}/figures/learning_curves.png: plot_learning_curves: no dexh2r training "
        "records with learning curves in the results",
    ]
    tex = (out / "table_simulation.tex").read_text()
    assert tex.splitlines()[:3] == [
        f"% regenerate: python -m bench.tables --results {results} --out {out}",
        "% 33 records of budget cpu",
        "% commits: abc1234",
    ]
    assert tex.split("\n", 1)[1] == table_simulation(frame(EPISODES))
    report = (out / "report.md").read_text()
    assert "| DexH2R | SR_grasp | 100.0% | [100.0, 100.0] | 69.8% | +30.2 | 4 |" in report


def test_cli_on_an_empty_store_says_how_to_fill_it(tmp_path, capsys):
    status = main(["--results", str(tmp_path / "empty"), "--out", str(tmp_path / "out")])
    captured = capsys.readouterr()
    assert status == 1
    assert captured.err == (
        f"error: no episode rows in {tmp_path / 'empty'}; fill it with "
        "`python -m bench +sweep=table_simulation`\n"
    )
    assert not (tmp_path / "out").exists()


def test_cli_without_default_rows_exits_1(tmp_path, capsys):
    results = tmp_path / "results"
    write_store(results, [row for row in EPISODES if row["variant"] != "default"])
    status = main(["--results", str(results), "--out", str(tmp_path / "out"), "--budget", "cpu"])
    printed = capsys.readouterr().out
    assert status == 1
    assert re.search(r"^skipped .*table_simulation\.tex: table_simulation: no rows", printed, re.M)
    assert (tmp_path / "out" / "table_ablation.tex").is_file()


def test_cli_marks_rows_of_cells_from_other_code_until_verified(tmp_path, capsys):
    results, out = tmp_path / "results", tmp_path / "out"
    write_store(results, EPISODES)
    store = ResultsStore(results)
    rows = pd.DataFrame(EPISODES)
    default = rows[(rows["variant"] == "default") & (rows["method"] == "dexh2r")]
    key = str(default["cell"].iloc[0])
    config = {"cell": key, "method_config": {"switching_step": 15}}
    store.write_cell(key, rows[rows["cell"] == key].to_dict("records"), config, "0" * 16)
    assert main(["--results", str(results), "--out", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed[0].startswith(
        f"note: 1 of {rows['cell'].nunique()} cells were computed by other code and are not "
        "verified at this code ("
    )
    tex = (out / "table_simulation.tex").read_text()
    assert r"DexH2R$^\dagger$" in tex and tex.count(r"$^\dagger$") == 1  # the one row
    assert r"Rows marked $\dagger$ hold cells computed by other code and not verified" in tex
    assert "| DexH2R † | SR_grasp |" in (out / "report.md").read_text()
    store.mark_verified(key, code_fingerprint())
    assert main(["--results", str(results), "--out", str(out)]) == 0
    assert "dagger" not in (out / "table_simulation.tex").read_text()
