"""Run files that cannot run code when loaded: tensors, JSON and ``.npz``, never pickles.

A training run's folder lives in the bench cache (``BENCH_CACHE_DIR``), which may be shared.
Pickles, and stable-baselines3's zip files (their ``data`` entry is cloudpickled), execute
whatever a writer put in them when they are loaded, so the run keeps

- ``policy.pt`` / ``checkpoint.pt``: ``torch.save`` of plain containers of tensors, numbers
  and strings (parameters, optimiser state, spaces, network settings), read with
  ``torch.load(..., weights_only=True)``, which refuses anything else;
- ``normalizer.json``: the frozen observation normaliser (floats written by ``repr``, so they
  load bit for bit);
- ``checkpoint_normalizer.npz``: ``VecNormalize``'s running statistics, read with
  ``allow_pickle=False``.

The features extractor is named, and looked up in :data:`EXTRACTORS`, not unpickled.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.policies import MultiInputActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, CombinedExtractor
from stable_baselines3.common.vec_env import VecNormalize

from bench.errors import DataFormatError
from bench.policies.ppo.normalizer import ObservationNormalizer
from bench.registry import Registry

EXTRACTORS: Registry[type[BaseFeaturesExtractor]] = Registry("features extractor")
"""Features extractors a stored policy may name (a method's module registers its own)."""
EXTRACTORS.register("CombinedExtractor", CombinedExtractor)
FORMAT = 1


def _box(space: gym.spaces.Box) -> dict[str, torch.Tensor]:
    return {"low": torch.as_tensor(space.low), "high": torch.as_tensor(space.high)}


def _unbox(blob: Mapping[str, torch.Tensor]) -> gym.spaces.Box:
    low, high = blob["low"].numpy(), blob["high"].numpy()
    return gym.spaces.Box(low, high, dtype=low.dtype)


def policy_blob(policy: MultiInputActorCriticPolicy) -> dict[str, Any]:
    """Everything needed to rebuild ``policy``: its spaces, settings and parameters."""
    extractor = policy.features_extractor_class.__name__
    if extractor not in EXTRACTORS:
        raise ValueError(
            f"features extractor {extractor} is not in EXTRACTORS: {EXTRACTORS.names()}"
        )
    kwargs = {
        k: torch.as_tensor(np.asarray(v)) if isinstance(v, np.ndarray) else v
        for k, v in policy.features_extractor_kwargs.items()
    }
    return {
        "format": FORMAT,
        "observation_space": {k: _box(s) for k, s in policy.observation_space.spaces.items()},
        "action_space": _box(policy.action_space),
        "net_arch": dict(policy.net_arch),
        "log_std_init": float(policy.log_std_init),
        "extractor": extractor,
        "extractor_kwargs": kwargs,
        "state_dict": policy.state_dict(),
    }


def save_policy(path: Path, policy: MultiInputActorCriticPolicy) -> None:
    """Writes ``policy`` to ``path`` (``policy.pt``) atomically."""
    tmp = path.with_suffix(".tmp.pt")
    torch.save(policy_blob(policy), tmp)
    tmp.replace(path)


def _load(path: Path) -> dict[str, Any]:
    try:
        blob = torch.load(path, weights_only=True)
    except Exception as exc:  # an unpickling error names what was refused
        raise DataFormatError(f"{path}: not a bench policy file ({exc})") from exc
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise DataFormatError(f"{path}: not a bench policy file of format {FORMAT}")
    return blob


def load_policy_file(path: Path) -> MultiInputActorCriticPolicy:
    """The policy stored in ``path`` by :func:`save_policy`, on the CPU, in eval mode.

    Raises:
        DataFormatError: the file is not such a policy (or holds anything but tensors).
    """
    blob = _load(path)
    extractor = blob["extractor"]
    if extractor not in EXTRACTORS:
        raise DataFormatError(f"{path}: unknown features extractor {extractor!r}")
    kwargs = {
        k: v.numpy() if isinstance(v, torch.Tensor) else v
        for k, v in blob["extractor_kwargs"].items()
    }
    policy = MultiInputActorCriticPolicy(
        gym.spaces.Dict({k: _unbox(b) for k, b in blob["observation_space"].items()}),
        _unbox(blob["action_space"]),
        lr_schedule=lambda _: 0.0,
        net_arch=blob["net_arch"],
        log_std_init=blob["log_std_init"],
        features_extractor_class=EXTRACTORS.get(extractor),
        features_extractor_kwargs=kwargs,
    )
    policy.load_state_dict(blob["state_dict"])
    return policy.eval()


def parameter_digest(path: Path) -> str:
    """sha256 of a stored policy's parameters, in state-dict order (equal policies, equal
    digests: what the tests and ``benchmarks/train_speed.py`` compare)."""
    digest = hashlib.sha256()
    for name, tensor in _load(path)["state_dict"].items():
        digest.update(name.encode() + b"\0" + tensor.numpy().tobytes())
    return digest.hexdigest()


def save_normalizer(path: Path, normalizer: ObservationNormalizer) -> None:
    """Writes the frozen normaliser as JSON (``normalizer.json``)."""
    blob = {
        "clip": normalizer.clip,
        "eps": normalizer.eps,
        "stats": {
            k: {"mean": mean.tolist(), "var": var.tolist()}
            for k, (mean, var) in normalizer.stats.items()
        },
    }
    tmp = path.with_suffix(".tmp.json")
    tmp.write_text(json.dumps(blob))
    tmp.replace(path)


def load_normalizer(path: Path) -> ObservationNormalizer:
    """The normaliser written by :func:`save_normalizer`.

    Raises:
        DataFormatError: the file is not valid JSON of that form.
    """
    try:
        blob = json.loads(path.read_text())
        stats = {
            k: (np.asarray(v["mean"], float), np.asarray(v["var"], float))
            for k, v in blob["stats"].items()
        }
        return ObservationNormalizer(stats, float(blob["clip"]), float(blob["eps"]))
    except (ValueError, KeyError, TypeError) as exc:
        raise DataFormatError(f"{path}: not a normaliser file ({exc!r})") from exc


def save_training_state(run_dir: Path, model: OnPolicyAlgorithm) -> None:
    """The model's parameters, optimiser and counters (``checkpoint.tmp.pt``) and its env's
    running statistics (``checkpoint_normalizer.tmp.npz``); the caller renames them."""
    env = model.get_env()
    assert isinstance(env, VecNormalize)
    torch.save(
        {
            "format": FORMAT,
            "state_dict": model.policy.state_dict(),
            "optimizer": model.policy.optimizer.state_dict(),
            "num_timesteps": int(model.num_timesteps),
            "n_updates": int(model._n_updates),
        },
        run_dir / "checkpoint.tmp.pt",
    )
    arrays = {"ret_mean": env.ret_rms.mean, "ret_var": env.ret_rms.var}
    arrays["ret_count"] = np.asarray(env.ret_rms.count)
    for key, rms in env.obs_rms.items():
        arrays |= {f"obs/{key}/mean": rms.mean, f"obs/{key}/var": rms.var}
        arrays[f"obs/{key}/count"] = np.asarray(rms.count)
    np.savez(run_dir / "checkpoint_normalizer.tmp.npz", **arrays)


def restore_training_state(run_dir: Path, model: OnPolicyAlgorithm) -> None:
    """Loads :func:`save_training_state`'s files of ``run_dir`` into a fresh ``model``."""
    blob = _load(run_dir / "checkpoint.pt")
    model.policy.load_state_dict(blob["state_dict"])
    model.policy.optimizer.load_state_dict(blob["optimizer"])
    model.num_timesteps = int(blob["num_timesteps"])
    model._n_updates = int(blob["n_updates"])
    env = model.get_env()
    assert isinstance(env, VecNormalize)
    with np.load(run_dir / "checkpoint_normalizer.npz", allow_pickle=False) as data:
        env.ret_rms.mean, env.ret_rms.var = data["ret_mean"], data["ret_var"]
        env.ret_rms.count = float(data["ret_count"])
        for key, rms in env.obs_rms.items():
            rms.mean, rms.var = data[f"obs/{key}/mean"], data[f"obs/{key}/var"]
            rms.count = float(data[f"obs/{key}/count"])
