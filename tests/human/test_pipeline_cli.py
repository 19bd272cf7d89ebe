"""The data command end to end: python -m bench.human on a small synthetic set."""

import subprocess
import sys
from pathlib import Path

import pytest

from bench.config import ConfigError, dataclass_from_cfg
from bench.human.pipeline import DataConfig

REPO = Path(__file__).resolve().parents[2]
SMALL = [
    "data.synthetic.trajectories_per_object=2",
    "data.augmentation.samples_per_demo=1",
    "data.augmentation.max_tries_per_demo=2",
]


@pytest.mark.slow
def test_data_command_summarizes_and_draws_the_distribution(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    result = subprocess.run(
        [sys.executable, "-m", "bench.human", *SMALL, f"hydra.run.dir={run_dir}"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert "test_unseen" in result.stdout and "\ntotal " in result.stdout
    assert "loaded 40 demonstrations" in result.stdout
    summary = (run_dir / "data_summary.txt").read_text()
    assert "augmentation:" in summary
    figure = run_dir / "data_distribution.png"
    assert figure.stat().st_size > 10_000
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_data_command_rejects_an_unknown_embodiment(tmp_path: Path) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "bench.human", "embodiment.name=foo", f"hydra.run.dir={tmp_path}"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 2
    assert "Unknown embodiment 'foo'" in result.stderr
    assert "leap_ur5e" in result.stderr


def test_data_config_rejects_unknown_keys_with_the_valid_ones() -> None:
    with pytest.raises(ConfigError, match=r"Unknown data.synthetic config key\(s\) bogus"):
        dataclass_from_cfg(DataConfig, {"synthetic": {"bogus": 1}}, "data")
    with pytest.raises(
        ConfigError,
        match=r"data.source='mocap' is not valid: expected one of synthetic, dexycb, files\.",
    ):
        dataclass_from_cfg(DataConfig, {"source": "mocap"}, "data")


def test_dexycb_without_a_path_is_a_clear_error(tmp_path: Path) -> None:
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "bench.human",
            "data=dexycb",
            f"data.dexycb_path={tmp_path / 'nope'}",
            f"hydra.run.dir={tmp_path / 'run'}",
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 2
    assert str(tmp_path / "nope") in result.stderr


def test_prepared_data_is_cached_as_bundles(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from bench.human import pipeline
    from bench.human.augmentation import AugmentationConfig
    from bench.human.synthetic import SyntheticConfig

    monkeypatch.setenv("BENCH_CACHE_DIR", str(tmp_path))
    config = DataConfig(
        synthetic=SyntheticConfig(trajectories_per_object=1),
        augmentation=AugmentationConfig(samples_per_demo=1, max_tries_per_demo=2),
    )
    first = pipeline.prepare_data("leap_ur5e", config)

    def fail(*args, **kwargs):
        raise AssertionError("the pipeline ran again on a cached configuration")

    monkeypatch.setattr(pipeline, "load_source", fail)
    second = pipeline.prepare_data("leap_ur5e", config)
    assert second.summary() == first.summary()
    for name in ("train", "test_seen", "test_unseen"):
        a, b = first.split(name), second.split(name)
        assert [d.demo_id for d in a] == [d.demo_id for d in b]
        for x, y in zip(a, b, strict=True):
            assert (x.keypoints == y.keypoints).all() and x.metadata == y.metadata
            assert (x.object_quat == y.object_quat).all() and x.lift_frame == y.lift_frame
    # augmented copies are stored as (parent, transform) and rebuilt bit for bit
    assert any("parent_id" in d.metadata for d in second.train)
    assert not {d.object_name for d in first.train} & {d.object_name for d in first.test_unseen}
