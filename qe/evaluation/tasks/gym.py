"""Gymnasium environments as TorchRL envs: K copies stepped behind one TensorDict, or TorchRL's GymEnv.

``make_gym_env`` (what the robots' configs use) is a TorchRL ``EnvBase`` of this project over K
gymnasium envs: one TensorDict per step for all K, slots reset alone with their own seeds, finished slots
left alone. ``make_torchrl_gym_env`` is TorchRL's own ``GymEnv`` wrapper, one episode at a time.
Both read the episode's ``fitness``, ``bc`` (and other ``info_keys``) from the env's ``info``; for an env
that does not report them, ``make_gym_env``'s ``outcome`` adds them (``EpisodeOutcome``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase, GymEnv
from torchrl.envs.gym_like import default_info_dict_reader

import qe.envs  # noqa: F401  (registers the qe/* gymnasium ids)
from qe import checks
from qe.evaluation.records import SlotError

from .outcome import EpisodeOutcome, check_spaces


def make(env_id: str, outcome: dict | None, kwargs: dict, flatten: bool = False) -> gym.Env:
    """One env as the task steps it.

    Args:
        env_id: The gymnasium id.
        outcome: ``EpisodeOutcome``'s settings, or None for an env that reports its fitness and BC itself.
        kwargs: ``gymnasium.make``'s keyword arguments.
        flatten: Wrap the env in ``gymnasium.wrappers.FlattenObservation`` (below ``EpisodeOutcome``, so
            the outcome's ``obs`` is the flat observation).

    Returns:
        ``gym.make(env_id, **kwargs)``, flattened where ``flatten`` says, wrapped in
            ``EpisodeOutcome(**outcome)`` where ``outcome`` is given.
    """
    env = _flattened(gym.make(env_id, **kwargs), flatten)
    return env if outcome is None else EpisodeOutcome(env, **outcome)


def _flattened(env: gym.Env, flatten: bool) -> gym.Env:
    return gym.wrappers.FlattenObservation(env) if flatten else env


def _probe(
    env_id: str, info_keys: Sequence[str], kwargs: dict, outcome: dict | None = None, flatten: bool = False
) -> tuple[dict, object]:
    """One env's first ``info`` (its reset's): checks the spaces and the keys (the outcome's and
    ``info_keys``), gives each key's example value and the env's geometry."""
    checks.boolean("flatten", flatten)
    probe = _flattened(gym.make(env_id, **kwargs), flatten)
    check_spaces(env_id, probe)
    if outcome is not None:
        probe = EpisodeOutcome(probe, **outcome)
    try:
        obs, info = probe.reset(seed=0)
    except KeyError as err:  # the outcome reads an info key the env does not report
        raw = probe.env.reset(seed=0)[1]
        raise ValueError(
            f"env {env_id!r} does not report {err.args[0]!r} in its info (it reports {sorted(raw)})"
        ) from None
    try:  # on the env or on any of its wrappers (a task such as qe.envs.mujoco.MujocoTask wraps gymnasium's)
        geometry = probe.get_wrapper_attr("geometry")
    except AttributeError:
        geometry = None
    probe.close()
    missing = [k for k in info_keys if k not in info]
    if missing:
        raise ValueError(f"env {env_id!r} does not report {missing} in its info (it reports {sorted(info)})")
    return {k: np.asarray(info[k]) for k in info_keys}, geometry


def _spec(value: np.ndarray, batch: tuple[int, ...]):
    if value.dtype == np.bool_:
        return Categorical(2, shape=(*batch, *value.shape), dtype=torch.bool)
    return Unbounded(shape=(*batch, *value.shape), dtype=torch.float32)


class BatchedGymEnv(EnvBase):
    """``num_envs`` gymnasium envs as one TorchRL env of batch size [num_envs].

    ``reset`` resets the slots in ``_reset`` (all if absent), each with its ``episode_seed``; ``step``
    steps the slots whose episode is still running and leaves finished ones as they ended.

    Where the envs' task steps K of them as one (``batched_stepper``: the MuJoCo robots), ``step`` hands
    it the running slots instead of stepping each env.

    With ``reuse_outputs`` set (the rollout loop sets it while it runs), ``_step`` returns one
    TensorDict made once whose entries are views of the env's own numpy buffers, overwritten by the
    next step: no TensorDict and no copies per step. Off (the default), every step returns new tensors,
    as TorchRL callers expect. The env checker runs on the probe copy; the K working copies skip it.

    Args:
        num_envs: The slots K.
        env_id: The gymnasium id.
        info_keys: The keys each step's ``info`` gives the run (``fitness``, ``bc`` and any others).
        outcome: ``EpisodeOutcome``'s settings; None for an env that reports ``fitness`` and ``bc`` itself.
        flatten: Whether to flatten each copy's observations (``gymnasium.wrappers.FlattenObservation``).
        **kwargs: ``gymnasium.make``'s keyword arguments.

    Raises:
        ValueError: A space the MLP policies cannot take, or an ``info`` key the env does not report.
    """

    reuse_outputs: bool = False

    def __init__(
        self,
        num_envs: int,
        env_id: str,
        info_keys: Sequence[str],
        outcome: dict | None = None,
        flatten: bool = False,
        **kwargs: Any,
    ) -> None:
        super().__init__(batch_size=torch.Size([num_envs]))
        example, self.geometry = _probe(env_id, info_keys, kwargs, outcome, flatten)
        unchecked = {**kwargs, "disable_env_checker": True}
        self.envs = [make(env_id, outcome, unchecked, flatten) for _ in range(num_envs)]
        self.info_keys = tuple(info_keys)
        n, space = num_envs, self.envs[0].observation_space
        obs = Composite(observation=Unbounded(shape=(n, *space.shape)), shape=(n,))
        for key, value in example.items():
            obs[key] = _spec(value, (n,))
        self.observation_spec = obs
        act = self.envs[0].action_space
        self._action_shape = (n, *act.shape)  # every step's actions' shape (a stepper's kernel reads them)
        self.action_spec = Bounded(
            low=torch.as_tensor(act.low).expand(n, *act.shape),
            high=torch.as_tensor(act.high).expand(n, *act.shape),
        )
        self.reward_spec = Unbounded(shape=(n, 1))
        flag = Categorical(2, shape=(n, 1), dtype=torch.bool)
        self.done_spec = Composite(done=flag, terminated=flag.clone(), truncated=flag.clone(), shape=(n,))
        self._obs = np.zeros((n, *space.shape), np.float32)
        self._info = {k: np.zeros((n, *v.shape), v.dtype) for k, v in example.items()}
        self._reward = np.zeros(n, np.float32)
        self._terminated = np.zeros(n, bool)
        self._truncated = np.ones(n, bool)  # a slot is idle (never stepped) until it is reset
        self._done = np.ones(n, bool)
        self._running: list[int] = []  # the slots whose episode goes on: not done
        self._running_slots = np.zeros(0, np.int64)  # the same, as an array
        self._action, self._action_np = None, None  # the last action tensor and its numpy view
        views = {
            "observation": self._obs,
            "reward": self._reward[:, None],
            "done": self._done[:, None],
            "terminated": self._terminated[:, None],
            "truncated": self._truncated[:, None],
            **self._info,
        }
        self._outputs = TensorDict._new_unsafe(
            {key: torch.from_numpy(value) for key, value in views.items()}, batch_size=self.batch_size
        )
        self.batch = batched_stepper(self.envs, self.info_keys)
        if self.batch is not None:
            self.batch.bind(self._obs, self._info, self._reward, self._terminated, self._truncated)

    def _record(self, i: int, obs, info: dict) -> None:
        self._obs[i] = obs
        for key in self.info_keys:
            self._info[key][i] = info[key]

    def _update_done(self) -> None:
        np.logical_or(self._terminated, self._truncated, out=self._done)
        self._running_slots = np.flatnonzero(~self._done)
        self._running = self._running_slots.tolist()

    def _state(self, reward: bool) -> TensorDict:
        out = {
            "observation": torch.from_numpy(self._obs.copy()),
            "done": torch.from_numpy(self._done.copy())[:, None],
            "terminated": torch.from_numpy(self._terminated.copy())[:, None],
            "truncated": torch.from_numpy(self._truncated.copy())[:, None],
        }
        for key, value in self._info.items():
            out[key] = torch.from_numpy(value.copy())
        if reward:
            out["reward"] = torch.from_numpy(self._reward.copy())[:, None]
        return TensorDict._new_unsafe(out, batch_size=self.batch_size)

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        n = self.batch_size[0]
        mask = np.ones(n, bool)
        seeds = [None] * n
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict["_reset"].reshape(n).numpy()
        if tensordict is not None and "episode_seed" in tensordict.keys():
            seeds = tensordict["episode_seed"].reshape(n).tolist()
        for i in np.flatnonzero(mask):
            try:
                obs, info = self.envs[i].reset(seed=seeds[i])
            except Exception as err:
                raise SlotError(int(i), err) from err
            self._record(i, obs, info)
            self._terminated[i] = self._truncated[i] = False
            self._reward[i] = 0.0
            if self.batch is not None:
                self.batch.reset(int(i))
        self._update_done()
        return self._state(reward=False)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action")
        if action is not self._action:  # a new action tensor (once per rollout): its shape checked once
            if tuple(action.shape) != self._action_shape:
                raise ValueError(
                    f"actions of shape {tuple(action.shape)}; the {self._action_shape[0]} slots of this env"
                    f" take actions of shape {self._action_shape}"
                )
            self._action, self._action_np = action, action.numpy()
        actions, ended = self._action_np, False
        if self.batch is not None:
            if self.batch.step(actions, self._running_slots):
                self._update_done()
            return self._outputs if self.reuse_outputs else self._state(reward=True)
        for i in self._running:
            try:
                obs, reward, terminated, truncated, info = self.envs[i].step(actions[i])
            except Exception as err:
                raise SlotError(int(i), err) from err
            self._record(i, obs, info)
            self._reward[i] = reward
            if terminated or truncated:
                self._terminated[i], self._truncated[i], ended = terminated, truncated, True
        if ended:
            self._update_done()
        return self._outputs if self.reuse_outputs else self._state(reward=True)

    def _set_seed(self, seed: int | None) -> None:
        for i, env in enumerate(self.envs):
            env.reset(seed=None if seed is None else seed + i)

    def close(self, *, raise_if_closed: bool = True) -> None:
        """Closes the K envs, then the TorchRL env.

        Args:
            raise_if_closed: Passed to TorchRL's ``EnvBase.close``.
        """
        for env in self.envs:
            env.close()
        super().close(raise_if_closed=raise_if_closed)


def batched_stepper(copies: list[gym.Env], info_keys: Sequence[str]):  # noqa: ANN201 - the task's own type
    """The envs' own way to step all of them as one, where their task offers it (a ``batched(copies,
    info_keys)`` class method on a layer of the first env, such as ``qe.envs.mujoco.MujocoTask``'s, that
    returns None where it cannot take these envs); None steps them one by one. Such a stepper has
    ``bind(obs, info, reward, terminated, truncated)`` (the buffers every step writes, given once),
    ``reset(slot)`` and ``step(actions, slots) -> ended``.

    Args:
        copies: The K envs, wrapped alike.
        info_keys: The keys each step's ``info`` gives the run.

    Returns:
        (Any): The stepper, or None.
    """
    layer = copies[0]
    while True:
        batched = getattr(type(layer), "batched", None)
        if batched is not None:
            return batched(copies, info_keys)
        if not isinstance(layer, gym.Wrapper):
            return None
        layer = layer.env


def make_gym_env(
    num_envs: int,
    env_id: str,
    info_keys: Sequence[str],
    outcome: dict | None = None,
    gym_kwargs: dict | None = None,
    flatten: bool = False,
    **kwargs: Any,
) -> BatchedGymEnv:
    """``num_envs`` copies of a gymnasium env behind one TorchRL env (see ``BatchedGymEnv``).

    Args:
        num_envs: The copies (the slots K).
        env_id: The gymnasium id.
        info_keys: The keys each step's ``info`` gives the run (``fitness``, ``bc`` and any others).
        outcome: ``{"fitness": ..., "bc": [...]}``: each copy is wrapped in ``EpisodeOutcome``, so any env
            with 1-D Box spaces is a task; None: the env reports ``fitness`` and ``bc`` itself.
        gym_kwargs: ``gymnasium.make``'s keyword arguments (with ``kwargs``).
        flatten: Flatten each copy's observations (``gymnasium.wrappers.FlattenObservation``): an image,
            a matrix, a Dict or Tuple space becomes one 1-D Box. Without it such a space is refused.
        **kwargs: Further ``gymnasium.make`` keyword arguments.

    Returns:
        The batched env.

    Raises:
        ValueError: In one line, for a space the MLP policies cannot take (``check_spaces``) or an
            ``info`` key the env does not report.
    """
    return BatchedGymEnv(num_envs, env_id, info_keys, outcome, flatten, **dict(gym_kwargs or {}), **kwargs)


def make_torchrl_gym_env(num_envs: int, env_id: str, info_keys: Sequence[str], **kwargs: Any) -> GymEnv:
    """TorchRL's ``GymEnv`` for ``env_id``, one episode at a time (``num_envs`` must be 1).

    Args:
        num_envs: Must be 1.
        env_id: The gymnasium id.
        info_keys: The keys each step's ``info`` gives the run.
        **kwargs: ``GymEnv``'s and ``gymnasium.make``'s keyword arguments.

    Returns:
        The ``GymEnv``, its info reader set for ``info_keys`` and its ``geometry`` the env's.

    Raises:
        ValueError: ``num_envs`` is not 1, or an ``info`` key the env does not report.
    """
    if num_envs != 1:
        raise ValueError(
            f"TorchRL's GymEnv runs one env at a time; set the task's batch_size to 1, not {num_envs}"
        )
    example, geometry = _probe(env_id, info_keys, kwargs)
    env = GymEnv(env_id, **kwargs)
    env.set_info_dict_reader(
        default_info_dict_reader(list(info_keys), spec={k: _spec(v, ()) for k, v in example.items()})
    )
    env.geometry = geometry
    return env
