"""The results store: one Parquet file of episode records per finished cell, content-addressed.

A *cell* is one (embodiment, method, split, seed, configuration) evaluation. Its key is the
first 16 hex digits of sha256 over the canonical JSON of its resolved config (every value
that changes its numbers, plus :data:`~bench.results.schema.SCHEMA_VERSION`), so a rerun of
a sweep finds finished cells by key and recomputes nothing. Layout::

    <root>/cells/<key>.parquet       the cell's episode rows; its metadata holds the config
    <root>/cells/<key>.failed.json   a crashed cell: config and traceback (retried on rerun)
    <root>/training/<key>.json       one training record per trained policy (table_time)
    <root>/training/<key>.csv        its learning curves, one row per PPO iteration
    <root>/verified/<key>.json       the code fingerprints that recomputed the cell exactly

Every cell's metadata holds the fingerprint of the code that computed it
(:mod:`bench.fingerprint`); the key stays a function of the config alone, so a refactor
never forces a recomputation, but a reused cell from other code is reported as such.

Writes go to a temporary file in the same folder, then ``os.replace``: a killed run leaves
at most a ``*.tmp`` file, which is never read, so a half-written cell is never taken as done.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from bench.errors import BenchError, DataFormatError
from bench.fingerprint import code_fingerprint
from bench.paths import content_key
from bench.provenance import code_commit, machine, now_utc
from bench.results.schema import (
    COLUMNS,
    CURVE_COLUMNS,
    READABLE_VERSIONS,
    SCHEMA_VERSION,
    TARGET_QUALITY_COLUMNS,
    TRAINING_COLUMNS,
)

_META_KEY = b"bench"


class StoreSchemaError(BenchError, RuntimeError):
    """A stored file was written with another schema version than this code reads."""


def cell_key(config: Mapping[str, Any]) -> str:
    """16 hex digits of sha256(canonical JSON of ``config`` + schema version)."""
    return content_key({"schema": SCHEMA_VERSION, "config": config})


def _atomic_write_bytes(path: Path, write: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def typed_frame(rows: list[dict[str, Any]], columns: Mapping[str, str]) -> pd.DataFrame:
    """``rows`` as a DataFrame with exactly ``columns`` in order and dtype.

    Raises:
        DataFormatError: a row lacks a column or has one the schema does not know.
    """
    for row in rows:
        if set(row) != set(columns):
            missing = sorted(set(columns) - set(row))
            extra = sorted(set(row) - set(columns))
            raise DataFormatError(
                f"record does not match the schema: missing {missing}, unknown {extra}"
            )
    frame = pd.DataFrame(rows, columns=list(columns))
    return frame.astype(dict(columns))


@dataclass(frozen=True)
class ResultsStore:
    """The store under ``root``.

    Args:
        root: Store folder (``results/`` of the checkout for published runs).
    """

    root: Path

    @property
    def cells_dir(self) -> Path:
        return self.root / "cells"

    def cell_path(self, key: str) -> Path:
        return self.cells_dir / f"{key}.parquet"

    def failure_path(self, key: str) -> Path:
        return self.cells_dir / f"{key}.failed.json"

    def has_cell(self, key: str) -> bool:
        """The cell finished and its file is readable with this schema."""
        path = self.cell_path(key)
        if not path.is_file():
            return False
        self._check_version(path, self._metadata(path))
        return True

    def write_cell(
        self,
        key: str,
        rows: list[dict[str, Any]],
        config: Mapping[str, Any],
        fingerprint: str | None = None,
    ) -> Path:
        """Writes the episode ``rows`` of cell ``key`` atomically, its ``config`` and the code's
        fingerprint (default: this process's, :func:`~bench.fingerprint.code_fingerprint`) in
        the metadata."""
        fingerprint = fingerprint or code_fingerprint()
        frame = typed_frame(rows, COLUMNS)
        table = pa.Table.from_pandas(frame, preserve_index=False)
        meta = {"schema_version": SCHEMA_VERSION, "config": config, "fingerprint": fingerprint}
        table = table.replace_schema_metadata(
            {**(table.schema.metadata or {}), _META_KEY: json.dumps(meta, default=str).encode()}
        )
        path = self.cell_path(key)
        _atomic_write_bytes(path, lambda tmp: pq.write_table(table, tmp))
        self.failure_path(key).unlink(missing_ok=True)
        return path

    def write_failure(self, key: str, config: Mapping[str, Any], error: str) -> Path:
        """Records that cell ``key`` crashed, with ``error`` (its traceback)."""
        blob = {
            "schema_version": SCHEMA_VERSION,
            "config": config,
            "error": error,
            "commit": code_commit(),
            "machine": machine(),
            "created": now_utc(),
        }
        path = self.failure_path(key)
        text = json.dumps(blob, indent=2, default=str)
        _atomic_write_bytes(path, lambda tmp: tmp.write_text(text))
        return path

    def failures(self) -> list[dict[str, Any]]:
        """Every recorded crashed cell (config, error, provenance)."""
        return [json.loads(p.read_text()) for p in sorted(self.cells_dir.glob("*.failed.json"))]

    def cell_config(self, key: str) -> dict[str, Any]:
        """The resolved config stored with finished cell ``key``."""
        return self._metadata(self.cell_path(key))["config"]

    def quarantine(self, key: str, reason: str) -> Path:
        """Moves cell ``key``'s unreadable file to ``quarantine/`` with a note of ``reason``.

        The cell then counts as not computed, so a resumed sweep recomputes it.
        """
        folder = self.root / "quarantine"
        folder.mkdir(parents=True, exist_ok=True)
        stamp = now_utc().replace(":", "")
        target = folder / f"{key}.{stamp}.parquet"
        os.replace(self.cell_path(key), target)
        target.with_suffix(".txt").write_text(f"{reason}\n")
        return target

    def cell_fingerprint(self, key: str) -> str:
        """The code fingerprint cell ``key`` was computed with ("unknown" before they existed)."""
        return str(self._metadata(self.cell_path(key)).get("fingerprint", "unknown"))

    def verified_path(self, key: str) -> Path:
        return self.root / "verified" / f"{key}.json"

    def verified_fingerprints(self, key: str) -> list[str]:
        """The fingerprints at which ``python -m bench.verify`` recomputed cell ``key`` exactly."""
        path = self.verified_path(key)
        if not path.is_file():
            return []
        try:
            return list(json.loads(path.read_text())["fingerprints"])
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise DataFormatError(f"verification record {path} is unreadable ({exc})") from exc

    def mark_verified(self, key: str, fingerprint: str) -> Path:
        """Records that the code ``fingerprint`` recomputes cell ``key`` exactly."""
        fingerprints = [f for f in self.verified_fingerprints(key) if f != fingerprint]
        blob = {"fingerprints": [*fingerprints, fingerprint], "last_verified": now_utc()}
        path = self.verified_path(key)
        text = json.dumps(blob, indent=2)
        _atomic_write_bytes(path, lambda tmp: tmp.write_text(text))
        return path

    def is_current(self, key: str, fingerprint: str | None = None) -> bool:
        """Cell ``key`` was computed, or verified, at ``fingerprint`` (default: this code's)."""
        fingerprint = fingerprint or code_fingerprint()
        return self.cell_fingerprint(
            key
        ) == fingerprint or fingerprint in self.verified_fingerprints(key)

    def training_path(self, key: str) -> Path:
        return self.root / "training" / f"{key}.json"

    def curves_path(self, key: str) -> Path:
        """``training/<key>.csv``: the learning curves of run ``key``."""
        return self.training_path(key).with_suffix(".csv")

    def has_training(self, key: str) -> bool:
        """A training record of run ``key`` is stored."""
        return self.training_path(key).is_file()

    def write_training(self, key: str, record: Mapping[str, Any]) -> Path:
        """Writes one training record (columns of :data:`TRAINING_COLUMNS`)."""
        typed_frame([dict(record)], TRAINING_COLUMNS)  # validates the columns
        path = self.training_path(key)
        text = json.dumps(dict(record), indent=2, default=str)
        _atomic_write_bytes(path, lambda tmp: tmp.write_text(text))
        return path

    def load_curves(self, keys: Iterable[str]) -> dict[str, pd.DataFrame]:
        """The learning curves (``training/<key>.csv``) of the runs ``keys`` that have them.

        Raises:
            DataFormatError: a curve file is unreadable or lacks a column of
                :data:`CURVE_COLUMNS`; the message names it.
        """
        curves = {}
        for key in keys:
            path = self.curves_path(key)
            if not path.is_file():
                continue
            try:
                table = pd.read_csv(path)
            except (OSError, ValueError) as exc:
                raise DataFormatError(f"learning-curve file {path} is unreadable ({exc})") from exc
            missing = [c for c in CURVE_COLUMNS if c not in table.columns]
            if missing:
                raise DataFormatError(
                    f"learning-curve file {path} lacks the columns {', '.join(missing)}"
                )
            curves[key] = table
        return curves

    def load_cell(self, key: str) -> pd.DataFrame:
        """The episode records of finished cell ``key``."""
        return self._read(self.cell_path(key)).astype(COLUMNS)

    def _read(self, path: Path) -> pd.DataFrame:
        self._check_version(path, self._metadata(path))
        try:
            frame = pq.read_table(path).to_pandas()
        except (OSError, pa.ArrowException) as exc:
            raise DataFormatError(
                f"results file {path} is unreadable ({exc}); a job moves it to quarantine/ and "
                "recomputes the cell, or delete it to recompute"
            ) from exc
        for column, dtype in TARGET_QUALITY_COLUMNS.items():  # schema 1: not recorded
            if column not in frame:
                frame[column] = -1 if dtype == "int64" else np.nan
        return frame[list(COLUMNS)]

    def load(self) -> pd.DataFrame:
        """Every stored episode record (columns of :data:`COLUMNS`).

        Raises:
            StoreSchemaError: a file was written with another schema version.
            DataFormatError: a file is corrupt; the message names it.
        """
        frames = [self._read(path) for path in sorted(self.cells_dir.glob("*.parquet"))]
        if not frames:
            return typed_frame([], COLUMNS)
        return pd.concat(frames, ignore_index=True).astype(COLUMNS)

    def load_training(self) -> pd.DataFrame:
        """Every training record (columns of :data:`TRAINING_COLUMNS`)."""
        rows = []
        for path in sorted((self.root / "training").glob("*.json")):
            try:
                record = json.loads(path.read_text())
            except (OSError, ValueError) as exc:
                raise DataFormatError(
                    f"training record {path} is unreadable ({exc}); restore or delete it"
                ) from exc
            record.setdefault("fingerprint", "unknown")  # recorded since fingerprints exist
            self._check_version(path, record)
            rows.append(record)
        return typed_frame(rows, TRAINING_COLUMNS)

    @staticmethod
    def _metadata(path: Path) -> dict[str, Any]:
        try:
            raw = pq.read_schema(path).metadata or {}
        except (OSError, pa.ArrowInvalid) as exc:
            raise DataFormatError(
                f"results file {path} is unreadable ({exc}); a job moves it to quarantine/ and "
                "recomputes the cell, or delete it to recompute"
            ) from exc
        if _META_KEY not in raw:
            raise DataFormatError(
                f"{path} is not a bench results file (no '{_META_KEY.decode()}' metadata)"
            )
        return json.loads(raw[_META_KEY])

    @staticmethod
    def _check_version(path: Path, meta: Mapping[str, Any]) -> None:
        version = meta.get("schema_version")
        if version not in READABLE_VERSIONS:
            raise StoreSchemaError(
                f"{path} was written with results schema {version}, this code reads schemas "
                f"{', '.join(map(str, READABLE_VERSIONS))}. Move the old results folder away (or delete it) and rerun the "
                "sweep; old and new records are never mixed."
            )


def load_results(root: Path) -> pd.DataFrame:
    """Every episode record of the store under ``root``."""
    return ResultsStore(Path(root)).load()


def load_training(root: Path) -> pd.DataFrame:
    """Every training record of the store under ``root``."""
    return ResultsStore(Path(root)).load_training()


def load_curves(root: Path, keys: Iterable[str]) -> dict[str, pd.DataFrame]:
    """The learning curves of the runs ``keys`` that have them, in the store under ``root``."""
    return ResultsStore(Path(root)).load_curves(keys)
