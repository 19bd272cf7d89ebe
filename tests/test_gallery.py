"""``python -m bench.gallery``: every picture it promises, from episodes run as cells run them."""

from __future__ import annotations

import imageio.v3 as iio

from bench.embodiments import EMBODIMENTS
from bench.gallery import main
from bench.paths import cache_dir

from .eval import FAST_OVERRIDES


def test_the_gallery_writes_homes_grasps_and_outcomes(tmp_path, capsys):
    out = tmp_path / "gallery"
    assert (
        main(["--out", str(out), "--episodes", "1", *FAST_OVERRIDES, "method=[position,vector]"])
        == 0
    )
    names = sorted(p.name for p in out.glob("*.png"))
    homes = [f"home_{name}.png" for name in EMBODIMENTS.names()]
    assert set(homes) <= set(names) and "grasp_0.png" in names
    outcomes = [n for n in names if n.startswith("failure_")]
    assert outcomes  # at least the outcome of the one episode
    assert iio.imread(out / "grasp_0.png").shape == (360, 2 * 480, 3)  # two methods side by side
    assert iio.imread(out / homes[0]).shape == (480, 640, 3)
    assert f"gallery: {len(names)} pictures in" in capsys.readouterr().out


def test_bad_gallery_input_exits_2(tmp_path, capsys):
    assert main(["--out", str(tmp_path), "--episodes", "0"]) == 2
    assert capsys.readouterr().err == "error: --episodes 0: expected an integer >= 1\n"
    assert main(["--out", str(tmp_path), "method=nope"]) == 2
    assert capsys.readouterr().err.startswith("error: Unknown method 'nope'. Valid method names:")


def test_a_learned_map_trained_aside_is_the_one_its_episodes_use(tmp_path, capsys):
    out = tmp_path / "gallery"
    overrides = ["--episodes", "1", *FAST_OVERRIDES, "method=[position,geort]"]
    maps = sorted((cache_dir() / "geort").rglob("*.pt"))
    assert main(["--out", str(out), *overrides]) == 0
    assert iio.imread(out / "grasp_0.png").shape == (360, 2 * 480, 3)
    trained = sorted(set((cache_dir() / "geort").rglob("*.pt")) - set(maps))
    # one map (plus its FK when that was cold) for the job's config: the aside process and
    # the episode shared one cache entry; a second gallery trains nothing
    assert len([p for p in trained if not p.name.startswith("fk-")]) <= 1
    assert main(["--out", str(out), *overrides]) == 0
    assert sorted((cache_dir() / "geort").rglob("*.pt")) == sorted({*maps, *trained})
    assert capsys.readouterr().out.count("gallery: ") == 2
