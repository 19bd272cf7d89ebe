"""The human-data pipeline: load, filter, split, anchor in front of a robot, augment.

    source (synthetic | dexycb) → filter (paper's two criteria) → split (train / test_seen /
    test_unseen) → anchor (one shift putting the data set in front of the embodiment) →
    augment train (rigid transforms over the embodiment's workspace, IK-feasible only)

Every stage is deterministic and cached where it is costly (the synthetic set, the
augmented set), so a second call costs the loading only.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from collections import Counter
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

from bench.config import ConfigError, dataclass_from_cfg, without_left_out
from bench.embodiments import EMBODIMENTS
from bench.errors import DataFormatError, MissingAssetError
from bench.fingerprint import code_fingerprint
from bench.human.augmentation import (
    CACHE_VERSION,
    AugmentationConfig,
    AugmentationResult,
    ObjectCounts,
    anchor_to_workspace,
    augment,
    rigid_transform,
)
from bench.human.demonstration import (
    Demonstration,
    HandSide,
    load_demonstrations,
    save_demonstrations,
)
from bench.human.dexycb import load_dexycb
from bench.human.files import load_demonstration_folder
from bench.human.filtering import FilterConfig, filter_demonstrations
from bench.human.mirroring import as_hand, mirror_demonstration
from bench.human.splits import SPLIT_NAMES, TEST_SPLITS, SplitConfig, split_demonstrations
from bench.human.synthetic import GENERATOR_VERSION, SyntheticConfig, load_or_generate
from bench.objects import (
    DEFAULT_OBJECT_SET,
    MIRRORED_SUFFIX,
    OBJECT_SETS,
    mirrored_object,
    object_key,
)
from bench.objects.config import held_out_objects, object_set_from_cfg
from bench.paths import cache_dir, content_key, file_lock

PIPELINE_VERSION = 3
"""Bumped whenever a stage changes what it produces (invalidates prepared-data caches)."""

log = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class DataConfig:
    """Where the human demonstrations come from and how they are prepared.

    Attributes:
        source: ``synthetic`` (the embedded default), ``dexycb``, or ``files`` (your own
            recordings: :mod:`bench.human.files`).
        dexycb_path: Root of a DexYCB copy (``source=dexycb``).
        files_path: Folder of your recordings (``source=files``).
        dexycb_camera: Camera serial whose labels are read (None: the master camera).
        synthetic: Generator settings (``source=synthetic``).
        filter: The two filtering criteria's thresholds.
        split: Held-out fraction and seed of the seen-object split.
        augment: Augment the train split (``no_aug`` ablation: False).
        augmentation: Augmentation settings.
        objects: The object set whose demonstrations are loaded (``objects=...`` of a job;
            :mod:`bench.objects.config`); ``split.unseen_objects`` says which are held out.
    """

    source: Literal["synthetic", "dexycb", "files"] = "synthetic"
    dexycb_path: str | None = None
    dexycb_camera: str | None = None
    synthetic: SyntheticConfig = field(default_factory=SyntheticConfig)
    filter: FilterConfig = field(default_factory=FilterConfig)
    split: SplitConfig = field(default_factory=SplitConfig)
    augment: bool = True
    augmentation: AugmentationConfig = field(default_factory=AugmentationConfig)
    objects: str = DEFAULT_OBJECT_SET
    files_path: str | None = None


@dataclass(frozen=True)
class PreparedData:
    """The splits of one embodiment, in its table frame, with what was dropped and why.

    Attributes:
        embodiment: Embodiment name.
        train: Anchored train demonstrations plus their augmented copies.
        test_seen: Held-out trajectories of the seen objects (anchored, not augmented).
        test_unseen: Trajectories of the unseen objects (anchored, not augmented).
        loaded: Demonstrations read from the source.
        dropped: Count per reason of demonstrations or sequences dropped before splitting.
        augmentation: Counts of the augmentation (None when ``augment`` is off).
    """

    embodiment: str
    train: tuple[Demonstration, ...]
    test_seen: tuple[Demonstration, ...]
    test_unseen: tuple[Demonstration, ...]
    loaded: int
    dropped: dict[str, int]
    augmentation: AugmentationResult | None

    def split(self, name: str) -> tuple[Demonstration, ...]:
        """The split called ``name`` (train, test_seen, test_unseen)."""
        splits = {name: getattr(self, name) for name in SPLIT_NAMES}
        if name not in splits:
            raise KeyError(f"Unknown split '{name}'. Valid splits: {', '.join(splits)}.")
        return splits[name]

    def report_line(self) -> str:
        """One line: what was loaded, dropped (per reason) and kept per split."""
        dropped = ", ".join(f"{k} {v}" for k, v in sorted(self.dropped.items())) or "none"
        return (
            f"{self.loaded} demonstrations loaded, dropped: {dropped}; kept: train "
            f"{len(self.train)}, test_seen {len(self.test_seen)}, test_unseen {len(self.test_unseen)}"
        )

    def summary(self) -> str:
        """A readable per-object table of counts, then what was dropped and why."""
        originals = Counter(d.object_name for d in self.train if "parent_id" not in d.metadata)
        augmented = Counter(d.object_name for d in self.train if "parent_id" in d.metadata)
        seen = Counter(d.object_name for d in self.test_seen)
        unseen = Counter(d.object_name for d in self.test_unseen)
        names = sorted(set(originals) | set(seen) | set(unseen))
        rows = [("object", "train", "+augmented", "test_seen", "test_unseen")]
        rows += [
            (n, str(originals[n]), str(augmented[n]), str(seen[n]), str(unseen[n])) for n in names
        ]
        total = (
            "total",
            str(sum(originals.values())),
            str(sum(augmented.values())),
            str(len(self.test_seen)),
            str(len(self.test_unseen)),
        )
        rows.append(total)
        widths = [max(len(r[i]) for r in rows) for i in range(5)]
        lines = [
            "  ".join(
                [r[0].ljust(widths[0])]
                + [c.rjust(w) for c, w in zip(r[1:], widths[1:], strict=True)]
            )
            for r in rows
        ]
        lines.insert(1, "  ".join("-" * w for w in widths))
        lines.append(
            f"\nloaded {self.loaded} demonstrations; dropped before splitting: "
            + (", ".join(f"{k}: {v}" for k, v in sorted(self.dropped.items())) or "none")
        )
        if self.augmentation is not None:
            rejections = (
                ", ".join(f"{k}: {v}" for k, v in sorted(self.augmentation.rejections.items()))
                or "none"
            )
            lines.append(
                f"augmentation: {self.augmentation.accepted} accepted of {self.augmentation.tried} candidates tried (rejected: {rejections})"
            )
        return "\n".join(lines)


def data_settings(config: DataConfig) -> dict[str, Any]:
    """``config`` as the dict that enters cell, run and cache keys: the object set is its
    objects (:func:`~bench.objects.object_key`: names, mesh digests), left out for the default
    set, so that the keys of cells stored before object sets were configurable stand."""
    settings = _settings(config)
    objects = settings.pop("objects")
    if objects != DEFAULT_OBJECT_SET:
        settings["objects"] = object_key(OBJECT_SETS.get(objects))
    if config.source == "files":  # the recordings' bytes, not only their folder's name
        settings["files_sha256"] = folder_digest(Path(str(config.files_path)))
    return settings


SETTINGS_LEFT_OUT = {"files_path": None}
"""Data fields added after cells were stored, left out of keys at the value those cells used."""


def _settings(config: DataConfig) -> dict[str, Any]:
    return without_left_out(asdict(config), SETTINGS_LEFT_OUT)


def folder_digest(root: Path) -> str:
    """SHA-256 over the relative paths and bytes of the ``.npz`` and ``.json`` files under ``root``."""
    digest = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.suffix in (".npz", ".json")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def data_from_cfg(data: Any, objects: Any = None) -> DataConfig:
    """The :class:`DataConfig` of a job's ``data`` node on its ``objects`` node's set
    (registered, with the objects it defines, if new; None: the default set). A set that says
    which of its members are unseen sets ``split.unseen_objects``.

    Raises:
        ConfigError: a bad key or value, ``data.objects`` (the set is ``objects=<set>``), or
            held-out objects given both by the set and by ``data.split.unseen_objects``.
    """
    if data is not None and "objects" in data:
        raise ConfigError(
            "data.objects is not a data key: the object set is chosen with objects=<set> "
            "(conf/objects/<set>.yaml, or a set of your own on Hydra's search path)."
        )
    objects = objects if objects is not None else DEFAULT_OBJECT_SET
    config = replace(
        dataclass_from_cfg(DataConfig, data, "data"), objects=object_set_from_cfg(objects)
    )
    unseen = held_out_objects(objects)
    if unseen is None:
        return config
    if data is not None and "unseen_objects" in (data.get("split") or {}):
        raise ConfigError(
            "data.split.unseen_objects and objects.unseen both say which objects are held out: "
            "set one of them."
        )
    return replace(config, split=replace(config.split, unseen_objects=unseen))


def load_source(
    config: DataConfig, objects: tuple[str, ...], side: HandSide = "right"
) -> tuple[list[Demonstration], dict[str, int]]:
    """Demonstrations of ``objects`` from the configured source, and skip counts per reason.

    Recorded data comes as recorded (either hand). Synthetic data comes as ``side`` hands: the
    generator's right hands, or for a left hand its right hands' grasps of each object's mirror
    image, mirrored (:func:`bench.objects.mirrored_object`): left-hand grasps of the object
    itself (a right hand's grasp mirrored would hold the object's mirror image).
    """
    if config.source == "synthetic":
        if side == "right":
            return load_or_generate(objects, config.synthetic), {}
        images = load_or_generate([mirrored_object(n) for n in objects], config.synthetic)
        return [_mirrored_back(d) for d in images], {}
    if config.source == "files":
        if not config.files_path:
            raise MissingAssetError(
                "data.source=files needs data.files_path: your recordings' folder"
            )
        files = load_demonstration_folder(config.files_path, objects)
        return list(files.demos), files.summary()
    if not config.dexycb_path:
        raise MissingAssetError(
            "data.source=dexycb needs data.dexycb_path: the root of a DexYCB copy"
        )
    result = load_dexycb(Path(config.dexycb_path), camera=config.dexycb_camera, objects=objects)
    return list(result.demos), result.summary()


def _mirrored_back(demo: Demonstration) -> Demonstration:
    """A right hand's demonstration of an object's mirror image as a left hand's of the object."""
    name = demo.object_name.removesuffix(MIRRORED_SUFFIX)
    return mirror_demonstration(demo, about="origin").with_updates(
        object_name=name, demo_id=demo.demo_id.replace(demo.object_name, name)
    )


def _prepared_dir(embodiment: str, config: DataConfig) -> Path:
    settings = _settings(config)
    del settings["objects"]  # the set enters as its objects
    key = content_key(
        {
            "pipeline": PIPELINE_VERSION,
            "generator": GENERATOR_VERSION,
            "augmentation": CACHE_VERSION,
            "embodiment": repr(EMBODIMENTS.get(embodiment)),
            "objects": object_key(OBJECT_SETS.get(config.objects)),
            "config": settings,
        }
    )
    return cache_dir() / "human" / "prepared" / embodiment / key


def _save_prepared(folder: Path, prepared: PreparedData) -> None:
    """Bundles of the original demonstrations; augmented copies as (parent, id, metadata) only.

    An augmented copy is ``rigid_transform(parent, (dx, dy), yaw)`` with the floats kept in
    its metadata (``str(float)`` round-trips exactly), so it is rebuilt on load bit for bit
    instead of storing ~12x the keypoints.
    """
    originals = [d for d in prepared.train if "parent_id" not in d.metadata]
    copies = [
        {"demo_id": d.demo_id, "metadata": d.metadata}
        for d in prepared.train
        if "parent_id" in d.metadata
    ]
    save_demonstrations(originals, folder / "train.npz")
    for name in TEST_SPLITS:
        save_demonstrations(list(prepared.split(name)), folder / f"{name}.npz")
    aug = prepared.augmentation
    manifest = {
        "fingerprint": code_fingerprint(),  # the code that prepared it (provenance, not a key)
        "loaded": prepared.loaded,
        "dropped": prepared.dropped,
        "augmented_copies": copies,
        "augmentation": None
        if aug is None
        else {
            "per_object": {k: asdict(v) for k, v in aug.per_object.items()},
            "rejections": aug.rejections,
        },
    }
    tmp = folder / f".manifest.{os.getpid()}.tmp"
    tmp.write_text(json.dumps(manifest, sort_keys=True))
    os.replace(tmp, folder / "manifest.json")  # written last: its presence marks a complete set


def _load_prepared(folder: Path, embodiment: str) -> PreparedData | None:
    if not (folder / "manifest.json").is_file():
        return None
    try:
        manifest = json.loads((folder / "manifest.json").read_text())
        splits = {name: tuple(load_demonstrations(folder / f"{name}.npz")) for name in SPLIT_NAMES}
        parents = {d.demo_id: d for d in splits["train"]}
        copies = tuple(
            rigid_transform(
                parents[c["metadata"]["parent_id"]],
                (float(c["metadata"]["dx"]), float(c["metadata"]["dy"])),
                float(c["metadata"]["yaw"]),
            ).with_updates(demo_id=c["demo_id"], metadata=c["metadata"])
            for c in manifest["augmented_copies"]
        )
        splits["train"] = splits["train"] + copies
    except (DataFormatError, ValueError, KeyError) as exc:
        log.warning("prepared data cache %s is unreadable (%s); recomputing", folder, exc)
        return None
    aug = manifest["augmentation"]
    augmentation = None
    if aug is not None:
        augmentation = AugmentationResult(
            demos=tuple(d for d in splits["train"] if "parent_id" in d.metadata),
            per_object={k: ObjectCounts(**v) for k, v in aug["per_object"].items()},
            rejections=aug["rejections"],
        )
    return PreparedData(
        embodiment=embodiment,
        **splits,
        loaded=manifest["loaded"],
        dropped=manifest["dropped"],
        augmentation=augmentation,
    )


def prepare_data(embodiment: str, config: DataConfig | None = None) -> PreparedData:
    """Runs the pipeline for ``embodiment`` on the object set ``config.objects``.

    With the synthetic source the result is cached as three bundles under
    ``cache_dir()/human/prepared/<embodiment>/<key>/`` (key: a hash of the config, the
    embodiment spec, the object set and the stage versions), so a second call only loads them.
    """
    config = config or DataConfig()
    EMBODIMENTS.get(embodiment)  # an unknown name fails before any work
    if config.source != "synthetic":
        return _run_pipeline(embodiment, config)
    folder = _prepared_dir(embodiment, config)
    with file_lock(folder.with_name(folder.name + ".lock")):  # parallel cells prepare it once
        cached = _load_prepared(folder, embodiment)
        if cached is not None:
            return cached
        prepared = _run_pipeline(embodiment, config)
        _save_prepared(folder, prepared)
    return prepared


def _run_pipeline(embodiment: str, config: DataConfig) -> PreparedData:
    spec = EMBODIMENTS.get(embodiment)
    names = OBJECT_SETS.get(config.objects)
    demos, dropped = load_source(config, names, spec.side)
    demos = [as_hand(d, spec.side) for d in demos]  # a recording of the other hand mirrored
    filtered = filter_demonstrations(demos, config.filter)
    dropped = dict(Counter(dropped) + Counter(filtered.counts))
    anchored = {d.demo_id: d for d in anchor_to_workspace(filtered.kept, spec)}
    splits = split_demonstrations(list(anchored.values()), config.split)
    splits.assert_disjoint()
    augmentation = (
        augment(splits.train, embodiment, config.augmentation)
        if config.augment and splits.train
        else None
    )
    train = tuple(splits.train) + (augmentation.demos if augmentation else ())
    log.info(
        "%s: %d train (%d augmented), %d test_seen, %d test_unseen",
        embodiment,
        len(train),
        len(train) - len(splits.train),
        len(splits.test_seen),
        len(splits.test_unseen),
    )
    return PreparedData(
        embodiment=embodiment,
        train=train,
        test_seen=tuple(splits.test_seen),
        test_unseen=tuple(splits.test_unseen),
        loaded=len(demos),
        dropped=dropped,
        augmentation=augmentation,
    )
