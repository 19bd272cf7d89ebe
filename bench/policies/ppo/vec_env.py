"""Vectorised environments in fewer processes (or threads) than environments.

SB3's ``SubprocVecEnv`` runs one environment per process and steps them in lockstep, so each
batch of steps waits for its slowest step. DexH2R's steps vary several-fold with contact
(``benchmarks/train_speed.py``), and one environment per process leaves a core idle whenever
the processes still stepping are fewer than the cores. :class:`GroupedSubprocVecEnv` gives
each of ``workers`` processes a contiguous group of environments that it steps one after the
other, with SB3's per-environment semantics (auto-reset on ``done``, the final observation
in ``info["terminal_observation"]``, ``info["TimeLimit.truncated"]``), so that a process's
batch time is a sum over its group and the variation averages out. For the same environment
functions and seeds it returns exactly what ``SubprocVecEnv`` returns.

:class:`ThreadedVecEnv` keeps every environment in this process and steps them on a pool of
``threads`` threads, each taking the next environment not yet stepped, so a batch waits for
no fixed group: MuJoCo releases the GIL inside ``mj_step``, where a step spends most of its
time, and the threads contend only for the Python around it (observation, reward,
bookkeeping). No pipes, no pickling, one copy of every scene. It returns what
:class:`GroupedSubprocVecEnv` returns, as long as the environments share no mutable state
(ours share compiled models only, which stepping reads).

:meth:`GroupedSubprocVecEnv.run_in_workers` runs a function in every worker on its
:class:`WorkerGroup` (its envs and their latest observations), such as a whole rollout of
``collection="workers"`` (:mod:`bench.policies.ppo.worker_rollouts`).
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from itertools import pairwise
from multiprocessing.connection import Connection
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.env_util import is_wrapped
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv
from stable_baselines3.common.vec_env.base_vec_env import (
    CloudpickleWrapper,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

StepAnswer = tuple[Any, float, bool, dict, dict]
"""One env's answer to a step (:func:`step_env`): ``(obs, reward, done, info, reset_info)``."""


def env_groups(n_envs: int, workers: int) -> list[range]:
    """Contiguous groups of env indices, one per worker, sizes differing by at most one."""
    if not 1 <= workers <= n_envs:
        raise ValueError(f"workers must be between 1 and n_envs = {n_envs}, got {workers}")
    bounds = np.linspace(0, n_envs, workers + 1).round().astype(int)
    return [range(int(start), int(stop)) for start, stop in pairwise(bounds)]


def step_env(env: gym.Env, action: np.ndarray, reset_info: dict) -> StepAnswer:
    """One SB3 VecEnv step of ``env``: ``(obs, reward, done, info, reset_info)``, where
    ``reset_info`` is that of the env's latest reset (``SubprocVecEnv``'s workers do the same)."""
    observation, reward, terminated, truncated, info = env.step(action)
    done = terminated or truncated
    info["TimeLimit.truncated"] = truncated and not terminated
    if done:
        info["terminal_observation"] = observation
        observation, reset_info = env.reset()
    return observation, reward, done, info, reset_info


@dataclass
class WorkerGroup:
    """A worker process's environments, with their latest observations and reset infos.

    Attributes:
        start: The index of the first env among all the vectorised env's.
        envs: The group's environments, in env order.
        observations: Each env's observation after its latest reset or step.
        reset_infos: Each env's info of its latest reset.
    """

    start: int
    envs: list[gym.Env]
    observations: list[Any] = field(default_factory=list)
    reset_infos: list[dict] = field(default_factory=list)


def _worker(
    remote: Connection, parent: Connection, env_fns: CloudpickleWrapper, start: int
) -> None:
    """Serves one group's commands: ``(command, data)`` in, the group's list of answers out."""
    parent.close()
    group = WorkerGroup(start, [make() for make in env_fns.var])
    group.reset_infos = [{} for _ in group.envs]
    while True:
        try:
            command, data = remote.recv()
        except (EOFError, KeyboardInterrupt):
            break
        if command == "step":
            steps = [
                step_env(*args) for args in zip(group.envs, data, group.reset_infos, strict=True)
            ]
            group.observations = [step[0] for step in steps]
            group.reset_infos = [step[-1] for step in steps]
            remote.send(steps)
        elif command == "reset":
            answers = []
            for env, (seed, options) in zip(group.envs, data, strict=True):
                answers.append(env.reset(seed=seed, **({"options": options} if options else {})))
            group.observations = [obs for obs, _ in answers]
            group.reset_infos = [info for _, info in answers]
            remote.send(answers)
        elif command == "run":
            function, args = data
            remote.send(function(group, *args))
        elif command == "env_method":
            local, name, args, kwargs = data
            remote.send([group.envs[i].get_wrapper_attr(name)(*args, **kwargs) for i in local])
        elif command == "get_attr":
            local, name = data
            try:
                remote.send([group.envs[i].get_wrapper_attr(name) for i in local])
            except AttributeError as error:  # re-raised by the parent (VecEnv.has_attr)
                remote.send(error)
        elif command == "set_attr":
            local, name, value = data
            remote.send([setattr(group.envs[i], name, value) for i in local])
        elif command == "is_wrapped":
            local, wrapper = data
            remote.send([is_wrapped(group.envs[i], wrapper) for i in local])
        elif command == "spaces":
            remote.send((group.envs[0].observation_space, group.envs[0].action_space))
        elif command == "close":
            for env in group.envs:
                env.close()
            remote.close()
            break
        else:
            raise NotImplementedError(f"unknown command '{command}'")


def stack_observations(observations: Sequence[Any], space: spaces.Space) -> VecEnvObs:
    """Per-env observations stacked along a new first axis (per key for a Dict space)."""
    if isinstance(space, spaces.Dict):
        return {key: np.stack([obs[key] for obs in observations]) for key in space.spaces}
    return np.stack(observations)


def batch_steps(
    answers: Sequence[StepAnswer], space: spaces.Space
) -> tuple[VecEnvStepReturn, list]:
    """The envs' step answers, in env order, as SB3's ``(obs, rewards, dones, infos)``, and
    their reset infos."""
    obs, rewards, dones, infos, reset_infos = zip(*answers, strict=True)
    batch = (stack_observations(obs, space), np.stack(rewards), np.stack(dones), list(infos))
    return batch, list(reset_infos)


class GroupedSubprocVecEnv(VecEnv):
    """``len(env_fns)`` environments in ``workers`` processes (:func:`env_groups`).

    Args:
        env_fns: Environment constructors, called in the worker processes.
        workers: Processes; each steps its group of environments in turn.
        start_method: ``multiprocessing`` start method (``fork`` works inside Hydra's
            launchers, ``research/harness.md``).
    """

    def __init__(
        self, env_fns: list[Callable[[], gym.Env]], workers: int, start_method: str = "fork"
    ):
        self.groups = env_groups(len(env_fns), workers)
        context = mp.get_context(start_method)
        self.remotes: list[Connection] = []
        self.processes = []
        for group in self.groups:
            remote, work_remote = context.Pipe()
            fns = CloudpickleWrapper([env_fns[i] for i in group])
            process = context.Process(
                target=_worker, args=(work_remote, remote, fns, group.start), daemon=True
            )
            process.start()
            work_remote.close()
            self.remotes.append(remote)
            self.processes.append(process)
        self.closed = False
        self.waiting = False
        self.remotes[0].send(("spaces", None))
        observation_space, action_space = self.remotes[0].recv()
        super().__init__(len(env_fns), observation_space, action_space)

    def _gather(self) -> list[Any]:
        """Every worker's answer list, concatenated in env order."""
        return [answer for remote in self.remotes for answer in remote.recv()]

    def step_async(self, actions: np.ndarray) -> None:
        for remote, group in zip(self.remotes, self.groups, strict=True):
            remote.send(("step", [actions[i] for i in group]))
        self.waiting = True

    def step_wait(self) -> VecEnvStepReturn:
        batch, self.reset_infos = batch_steps(self._gather(), self.observation_space)
        self.waiting = False
        return batch

    def reset(self) -> VecEnvObs:
        for remote, group in zip(self.remotes, self.groups, strict=True):
            remote.send(("reset", [(self._seeds[i], self._options[i]) for i in group]))
        obs, self.reset_infos = zip(*self._gather(), strict=True)
        self._reset_seeds()
        self._reset_options()
        return stack_observations(obs, self.observation_space)

    def close(self) -> None:
        if self.closed:
            return
        if self.waiting:
            self._gather()
        for remote in self.remotes:
            remote.send(("close", None))
        for process in self.processes:
            process.join()
        for remote in self.remotes:
            remote.close()
        self.closed = True

    def run_in_workers(self, function: Callable[..., Any], *args: Any) -> list[Any]:
        """``function(group, *args)`` in every worker on its :class:`WorkerGroup`, at once;
        the answers in worker order. ``function`` must be importable (it is pickled by name)."""
        for remote in self.remotes:
            remote.send(("run", (function, args)))
        return [remote.recv() for remote in self.remotes]

    def _ask(self, command: str, indices: VecEnvIndices, *data: Any) -> list[Any]:
        """``command`` for the envs ``indices``, routed to their workers; answers in env order."""
        wanted = list(self._get_indices(indices))
        asked = []
        for remote, group in zip(self.remotes, self.groups, strict=True):
            members = [i for i in wanted if i in group]
            if members:
                remote.send((command, ([i - group.start for i in members], *data)))
                asked.append((remote, members))
        replies = [(members, remote.recv()) for remote, members in asked]  # all, then raise
        answers = {}
        for members, reply in replies:
            if isinstance(reply, AttributeError):
                raise reply
            answers.update(zip(members, reply, strict=True))
        return [answers[i] for i in wanted]

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs
    ) -> list[Any]:
        return self._ask("env_method", indices, method_name, method_args, method_kwargs)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return self._ask("get_attr", indices, attr_name)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        self._ask("set_attr", indices, attr_name, value)

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        return self._ask("is_wrapped", indices, wrapper_class)


class ThreadedVecEnv(DummyVecEnv):
    """``len(env_fns)`` environments in this process, stepped by ``threads`` threads.

    Each step submits one task per environment to a thread pool, in env order; a free thread
    takes the next one, so a slow step holds up one thread, not a fixed group. Resets run in
    this thread and return what :class:`GroupedSubprocVecEnv` returns (the envs' own
    observation dtypes, not ``DummyVecEnv``'s buffers); method calls and attributes are
    ``DummyVecEnv``'s.

    Args:
        env_fns: Environment constructors, called here, in order.
        threads: Threads stepping them (MuJoCo releases the GIL in ``mj_step``).
    """

    def __init__(self, env_fns: list[Callable[[], gym.Env]], threads: int):
        if not 1 <= threads <= len(env_fns):
            raise ValueError(
                f"threads must be between 1 and n_envs = {len(env_fns)}, got {threads}"
            )
        super().__init__(env_fns)
        self.pool = ThreadPoolExecutor(threads, thread_name_prefix="env")
        self.pending: list[Future[StepAnswer]] = []

    def step_async(self, actions: np.ndarray) -> None:
        self.pending = [
            self.pool.submit(step_env, env, action, reset_info)
            for env, action, reset_info in zip(self.envs, actions, self.reset_infos, strict=True)
        ]

    def step_wait(self) -> VecEnvStepReturn:
        answers = [future.result() for future in self.pending]
        self.pending = []
        batch, self.reset_infos = batch_steps(answers, self.observation_space)
        return batch

    def reset(self) -> VecEnvObs:
        answers = [
            env.reset(
                seed=self._seeds[i], **({"options": self._options[i]} if self._options[i] else {})
            )
            for i, env in enumerate(self.envs)
        ]
        obs, reset_infos = zip(*answers, strict=True)
        self.reset_infos = list(reset_infos)
        self._reset_seeds()
        self._reset_options()
        return stack_observations(obs, self.observation_space)

    def close(self) -> None:
        for future in self.pending:
            future.result()
        self.pool.shutdown()
        super().close()
