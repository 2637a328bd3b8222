"""The MuJoCo tasks on MuJoCo Warp (``qe.envs.warp``) against the C MuJoCo step of ``qe.envs.mujoco``, on the
CPU device (skipped where the ``[gpu]`` extra, ``mujoco_warp``, is absent).

Measured here (warp 1.20.1, mujoco-warp 4.2.0, CPU device, 4 worlds, seeds 10..13, uniform random actions):
MuJoCo Warp computes in float32, C MuJoCo in float64. From the same reset, whole episodes agree to about
1e-6 in qpos and 1e-4 in qvel until a contact starts or ends a substep apart in the two (the Ant's feet land
near step 25, the Humanoid's near step 18); past that the trajectories part (an impact one substep apart),
as two C MuJoCo runs in float32 and float64 would. So the episodes compared are the ones before that:
``FREE_STEPS`` steps, with ``TOLERANCE``. Over longer episodes, through the landings, each step is compared
from the C step's own state (``test_every_step_from_the_c_state_agrees``), ``ONE_STEP_TOLERANCE``.
"""

import numpy as np
import pytest
import torch

pytest.importorskip("mujoco_warp")

import gymnasium as gym  # noqa: E402
from tensordict import TensorDict  # noqa: E402

import qe.envs  # noqa: E402, F401  (registers the ids)
from qe.envs.warp import WarpEnv, make_warp_env, resolve, task_of, warp_solver  # noqa: E402
from qe.run.trainer import TIMING_KEYS  # noqa: E402

K = 4
SEEDS = torch.arange(K) + 10
#: steps before the first landing of the seeds' episodes (see the module docstring)
FREE_STEPS = {"qe/MujocoAnt-v0": 20, "qe/MujocoHumanoid-v0": 15}
#: the largest differences allowed: absolute, except ``obs`` (relative to 1 + |C's value|)
TOLERANCE = {"qpos": 2e-5, "qvel": 5e-4, "obs": 2e-3, "reward": 1e-4, "bc": 2e-5, "fitness": 2e-5}
ONE_STEP_TOLERANCE = {"qpos": 2e-6, "qvel": 5e-4, "obs": 1e-3, "reward": 1e-4, "bc": 2e-6, "fitness": 2e-6}
#: the maze's torso is 25–60 m from the origin, where float32's spacing is 2–4 µm: its positions to that,
#: and the forward reward (the x moved, over a step's simulated time) to that spacing over the step
MAZE_ONE_STEP = {**ONE_STEP_TOLERANCE, "qpos": 1e-5, "bc": 1e-5, "fitness": 1e-5, "reward": 5e-4}


def reset_all(env: WarpEnv) -> TensorDict:
    mask = torch.ones(K, 1, dtype=torch.bool)
    return env.reset(TensorDict({"_reset": mask, "episode_seed": SEEDS}, batch_size=[K]))


def c_tasks(env_id: str, **kwargs) -> list:
    tasks = [gym.make(env_id, disable_env_checker=True, **kwargs) for _ in range(K)]
    for task, seed in zip(tasks, SEEDS, strict=True):
        warp_solver(task.unwrapped.model)  # the same model as the warp worlds' (Humanoid-v5: Newton, not PGS)
        task.reset(seed=int(seed))
    return tasks


def differences(env: WarpEnv, nxt: TensorDict, i: int, c_step: tuple, c_data) -> dict:
    obs, reward, _, _, info = c_step
    warp_obs = nxt["observation"][i].numpy()
    return {
        "qpos": np.abs(env.worlds.qpos[i].numpy() - c_data.qpos).max(),
        "qvel": np.abs(env.worlds.qvel[i].numpy() - c_data.qvel).max(),
        "obs": (np.abs(warp_obs - obs) / (1 + np.abs(obs))).max(),
        "reward": abs(float(nxt["reward"][i]) - reward),
        "bc": np.abs(nxt["bc"][i].numpy() - info["bc"]).max(),
        "fitness": abs(float(nxt["fitness"][i]) - float(info["fitness"])),
    }


def actions(env: WarpEnv, steps: int) -> np.ndarray:
    return np.random.default_rng(0).uniform(-1, 1, (steps, *env.action_spec.shape)).astype(np.float32)


@pytest.mark.parametrize("env_id", sorted(FREE_STEPS))
def test_whole_episodes_agree_with_c_mujoco_before_the_first_landing(env_id):
    env, tasks = WarpEnv(K, env_id, ["fitness", "bc"]), c_tasks(env_id)
    td = reset_all(env)
    first = np.stack([task.unwrapped.data.qpos for task in tasks])
    assert np.abs(env.worlds.qpos.numpy() - first).max() < 1e-6  # gymnasium's reset, written into the worlds
    worst = dict.fromkeys(TOLERANCE, 0.0)
    for a in actions(env, FREE_STEPS[env_id]):
        td["action"] = torch.from_numpy(a)
        nxt = env.step(td)["next"]
        for i, task in enumerate(tasks):
            c_step = task.step(a[i])
            assert bool(nxt["terminated"][i]) == c_step[2] and bool(nxt["truncated"][i]) == c_step[3]
            for key, value in differences(env, nxt, i, c_step, task.unwrapped.data).items():
                worst[key] = max(worst[key], value)
        td = nxt
    assert all(worst[key] <= TOLERANCE[key] for key in TOLERANCE), worst


@pytest.mark.parametrize("env_id", [*sorted(FREE_STEPS), "qe/MujocoAntMaze-v0"])
def test_every_step_from_the_c_state_agrees(env_id):
    """40 steps, landings and falls included (falls do not end these episodes): each warp step starts from
    the C world's state after its step."""
    never = {"terminate_when_unhealthy": False}
    env, tasks = WarpEnv(K, env_id, ["fitness", "bc"], **never), c_tasks(env_id, **never)
    td, rows = reset_all(env), torch.arange(K)
    worst = dict.fromkeys(ONE_STEP_TOLERANCE, 0.0)
    for a in actions(env, 40):
        datas = [task.unwrapped.data for task in tasks]
        env.worlds.set_state(
            rows, *(torch.from_numpy(np.stack([getattr(d, n) for d in datas])) for n in ("qpos", "qvel"))
        )
        env.worlds.qacc_warmstart.copy_(torch.from_numpy(np.stack([d.qacc_warmstart for d in datas])))
        env.before.copy_(torch.tensor([task_of(task)[0].physics.position() for task in tasks]))
        td["action"] = torch.from_numpy(a)
        nxt = env.step(td)["next"]
        for i, task in enumerate(tasks):
            c_step = task.step(a[i])
            for key, value in differences(env, nxt, i, c_step, task.unwrapped.data).items():
                worst[key] = max(worst[key], value)
        td = nxt
    tolerance = MAZE_ONE_STEP if "Maze" in env_id else ONE_STEP_TOLERANCE
    assert all(worst[key] <= tolerance[key] for key in tolerance), {k: float(v) for k, v in worst.items()}


def test_ended_episodes_wait_and_a_slot_resets_alone():
    env = make_warp_env(2, "qe/MujocoAnt-v0", ["fitness", "bc"], {"max_episode_steps": 3})
    td = reset_all_two(env)
    for _ in range(3):
        td["action"] = torch.ones(2, 8)
        td = env.step(td)["next"]
    assert td["truncated"].all() and td["done"].all()
    held, bc = env.worlds.qpos.clone(), td["bc"].clone()
    td["action"] = torch.ones(2, 8)
    td = env.step(td)["next"]  # no slot runs: every world waits in its final state, its outputs as they were
    assert torch.equal(env.worlds.qpos, held) and torch.equal(td["bc"], bc)
    mask = torch.tensor([[True], [False]])
    ends = {key: td[key].clone() for key in ("done", "terminated", "truncated")}
    td = env.reset(TensorDict({"_reset": mask, "episode_seed": torch.tensor([5, 0]), **ends}, batch_size=[2]))
    assert not td["done"][0] and td["done"][1]
    td["action"] = torch.ones(2, 8)
    td = env.step(td)["next"]
    assert torch.equal(env.worlds.qpos[1], held[1]) and not torch.equal(env.worlds.qpos[0], held[0])


def reset_all_two(env: WarpEnv) -> TensorDict:
    mask = torch.ones(2, 1, dtype=torch.bool)
    return env.reset(TensorDict({"_reset": mask, "episode_seed": torch.tensor([1, 2])}, batch_size=[2]))


def test_the_device_can_follow_torchruns_local_rank(monkeypatch):
    monkeypatch.setenv("LOCAL_RANK", "3")
    assert resolve("cuda:local_rank") == "cuda:3" and resolve("cpu") == "cpu"


def test_a_seeded_training_run_on_the_cpu_device_repeats_exactly_whatever_the_split(compose_cfg, tmp_path):
    from qe.run.launch import train

    args = ["env=warp_ant", "population=8", "generations=2", "center_episodes=1", "env.task.max_steps=20",
            "logger=local", "progress=false"]  # fmt: skip

    def rows(where: str, *split: str) -> list[dict]:
        lines = train(compose_cfg(*args, *split), str(tmp_path / where)).outputs.read_metrics()
        return [{k: v for k, v in row.items() if k not in TIMING_KEYS} for row in lines]

    first = rows("one", "workers=1")
    # run again as two processes taking waves of 4 worlds in turn: each episode is the same in any wave
    assert len(first) == 2 and rows("split", "workers=2", "env.task.batch_size=4") == first
    assert first[-1]["fitness_std"] > 0  # the offspring differ: the comparison has something to see
