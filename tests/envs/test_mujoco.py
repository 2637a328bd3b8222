"""gymnasium's MuJoCo robots with the paper's task semantics (skipped where the [mujoco] extra is absent)."""

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from gymnasium.envs.mujoco.humanoid_v5 import mass_center  # noqa: E402

import qe.envs  # noqa: E402, F401  (registers the ids)
from qe.envs.mujoco import (  # noqa: E402
    ANT_MAZE,
    CONTI_TRAP,
    GYMNASIUM_IDS,
    MAZE_GOAL,
    MAZE_START,
    GymnasiumSettings,
    InPlaceStep,
    MujocoTask,
)
from tests.conftest import FAST, ROOT, run_cli  # noqa: E402


def final(env, action, steps):
    env.reset(seed=4)
    for _ in range(steps):
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    return obs, info


def robot_xy(env) -> np.ndarray:
    """The task's (x, y) read from the physics: the Ant's torso, the Humanoid's centre of mass."""
    inner = env.unwrapped
    if "Humanoid" in inner.spec.id:
        return mass_center(inner.model, inner.data).astype(np.float32)
    return inner.data.qpos[:2].astype(np.float32)


@pytest.mark.parametrize("env_id", qe.envs.MUJOCO_IDS)
def test_every_mujoco_id_reports_fitness_and_bc_of_the_robots_position(env_id):
    env = gym.make(env_id)
    obs, info = final(env, np.zeros(env.action_space.shape), 20)
    xy = robot_xy(env)
    assert np.array_equal(info["bc"], xy) and info["bc"].dtype == np.float32
    if "Humanoid" in env_id:  # the centre of mass, not gymnasium's torso x_position
        assert info["bc"][0] != np.float32(info["x_position"])
    else:
        assert np.array_equal(xy, np.array([info["x_position"], info["y_position"]], np.float32))
    if env_id == "qe/MujocoAntMaze-v0":  # minus the distance to the goal
        assert info["fitness"] == pytest.approx(-float(np.hypot(*(xy - MAZE_GOAL))))
    else:
        direction = info.get("direction", np.array([1.0, 0.0], np.float32))
        assert info["fitness"] == pytest.approx(float(xy @ direction))
    assert obs.shape == env.observation_space.shape
    env.close()


@pytest.mark.parametrize(
    "robot, kwargs",
    [
        ("ant", {}),
        ("humanoid", {}),
        ("ant", {"directional": True}),
        ("humanoid", {"deceptive": True, "max_episode_steps": 25}),
        ("ant", {"maze": True, "max_episode_steps": 60}),
        (
            "ant",
            {"include_cfrc_ext_in_observation": False, "exclude_current_positions_from_observation": False},
        ),
        ("humanoid", {"include_cinert_in_observation": False, "include_cvel_in_observation": False}),
        ("ant", {"terminate_when_unhealthy": False, "max_episode_steps": 120, "ctrl_cost_weight": 0.1}),
    ],
)
def test_the_in_place_step_is_gymnasiums_step_bit_for_bit(robot, kwargs):
    fast, slow = MujocoTask(robot, **kwargs), MujocoTask(robot, gymnasium_step=True, **kwargs)
    rng = np.random.default_rng(3)
    obs_a, _ = fast.reset(seed=8)
    obs_b, _ = slow.reset(seed=8)
    assert np.array_equal(obs_a, obs_b)
    steps, ends = 0, (False, False)
    while not any(ends):
        action = rng.uniform(-1.5, 1.5, fast.action_space.shape)  # past the bounds too
        *a, info_a = fast.step(action)
        *b, info_b = slow.step(action)
        assert np.array_equal(a[0], b[0]) and a[0].dtype == b[0].dtype and a[1:] == b[1:]
        assert {"x_velocity", "reward_forward", "reward_ctrl", "reward_contact", "fitness"} <= info_a.keys()
        assert info_a.keys() <= info_b.keys()  # gymnasium's keys it reports, and the task's: all equal
        assert all(np.array_equal(value, info_b[key]) for key, value in info_a.items())
        steps, ends = steps + 1, a[2:4]
    assert ends[0] or (ends[1] and steps == kwargs.get("max_episode_steps", 1000))  # a fall, or the limit


#: A value other than gymnasium's default for each setting ``GymnasiumSettings`` reads, by robot.
UNUSUAL = {
    "forward_reward_weight": 1.5,
    "healthy_reward": 0.25,
    "ctrl_cost_weight": 0.125,
    "contact_cost_weight": 3e-4,
    "healthy_z_range": (0.3, 2.5),
    "terminate_when_unhealthy": False,
    "exclude_current_positions_from_observation": False,
    "include_cfrc_ext_in_observation": False,
    "contact_force_range": (-0.5, 0.75),
    "main_body": "torso",  # (gymnasium's default: its id, 1)
    "contact_cost_range": (-1.0, 7.0),
    "include_cinert_in_observation": False,
    "include_cvel_in_observation": False,
    "include_qfrc_actuator_in_observation": False,
}


@pytest.mark.parametrize("robot", ["ant", "humanoid"])
def test_each_gymnasium_setting_is_read_as_the_keyword_argument_that_sets_it(robot):
    names = GymnasiumSettings.names(robot)
    kwargs = {name: UNUSUAL[name] for name in names}
    settings = GymnasiumSettings.of(gym.make(GYMNASIUM_IDS[robot], **kwargs).unwrapped, robot)
    assert {name: getattr(settings, name) for name in UNUSUAL} == {
        name: kwargs.get(name) for name in UNUSUAL
    }  # each read from its own attribute, the other robot's None
    defaults = GymnasiumSettings.of(gym.make(GYMNASIUM_IDS[robot]).unwrapped, robot)
    assert all(getattr(defaults, name) != value for name, value in kwargs.items())


def test_a_gymnasium_without_a_setting_is_refused_by_name():
    env = gym.make("Ant-v5").unwrapped
    del env._contact_force_range
    with pytest.raises(RuntimeError, match="AntEnv has no _contact_force_range: its step is computed here"):
        InPlaceStep(env, "ant")


@pytest.mark.parametrize(
    "robot, kwargs",
    [
        ("ant", {}),
        ("humanoid", {}),
        ("ant", {"healthy_z_range": (0.45, 1.0), "include_cfrc_ext_in_observation": False}),
        ("humanoid", {"include_cinert_in_observation": False, "include_qfrc_actuator_in_observation": False}),
    ],
)
def test_the_steps_computed_here_are_gymnasiums_own_step(robot, kwargs):
    """gymnasium's own ``Ant-v5`` / ``Humanoid-v5`` against ``InPlaceStep`` (bit for bit) and ``MujocoBatch``
    (the observation and ends bit for bit, the reward to float32 rounding) from the same state and actions:
    a gymnasium whose step computes anything differently fails here."""
    own = gym.make(GYMNASIUM_IDS[robot], **kwargs)
    in_place, batched = MujocoTask(robot, **kwargs), MujocoTask(robot, **kwargs)
    batch = MujocoTask.batched([batched], ["fitness", "bc"])
    obs = np.zeros((1, own.observation_space.shape[0]), np.float32)  # the buffers as BatchedGymEnv's
    info = {"fitness": np.zeros(1, np.float32), "bc": np.zeros((1, 2), np.float32)}
    reward, terminated, truncated = np.zeros(1, np.float32), np.zeros(1, bool), np.zeros(1, bool)
    batch.bind(obs, info, reward, terminated, truncated)
    first, _ = own.reset(seed=5)
    assert np.array_equal(in_place.reset(seed=5)[0], first)
    assert np.array_equal(batched.reset(seed=5)[0], first)
    batch.reset(0)
    rng, space, steps, end = np.random.default_rng(2), own.action_space, 0, False
    while not end and steps < 300:
        action = rng.uniform(space.low, space.high, (1, space.shape[0])).astype(np.float32)  # none clipped
        expected, r, end, _, gym_info = own.step(action[0].astype(np.float64))
        got, fell, x_velocity, y_velocity, terms = in_place.physics(action[0].astype(np.float64))
        assert np.array_equal(in_place.physics.obs, expected) and got == r and fell == end
        assert (x_velocity, y_velocity) == (gym_info["x_velocity"], gym_info["y_velocity"])
        assert terms == {key: gym_info[key] for key in terms} and len(terms) == 4
        batch.step(action, np.array([0]))
        assert np.array_equal(obs[0], expected.astype(np.float32)) and terminated[0] == end
        assert reward[0] == pytest.approx(r, rel=1e-6, abs=1e-6)
        steps += 1
    assert end and steps > 5  # an episode that ended by a fall, after steps of its own


def test_the_directional_robot_sees_its_direction_and_draws_all_eight_from_the_seeds():
    env = MujocoTask("ant", directional=True)
    seen = set()
    for seed in range(40):
        obs, info = env.reset(seed=seed)
        assert np.array_equal(obs[-2:], info["direction"])
        seen.add(tuple(np.round(info["direction"], 3)))
    assert (
        len(seen) == 8 and env.observation_space.shape[0] == gym.make("Ant-v5").observation_space.shape[0] + 2
    )


def test_an_episode_is_a_pure_function_of_its_seed():
    env = MujocoTask("humanoid")
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.4, 0.4, (30, 17))
    runs = []
    for _ in range(2):
        env.reset(seed=11)
        runs.append([env.step(a)[4]["bc"].copy() for a in actions])
    assert np.array_equal(np.array(runs[0]), np.array(runs[1]))


def walls_and_contacts(env, x=None, y=None):
    """The model's wall geoms, and the geoms in contact once the torso is put at (x, y) at rest."""
    model, data = env.unwrapped.model, env.unwrapped.data
    walls = [
        g
        for g in range(model.ngeom)
        if (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or "").startswith("wall")
    ]
    qpos = data.qpos.copy()
    qpos[0] = qpos[0] if x is None else x
    qpos[1] = qpos[1] if y is None else y
    env.unwrapped.set_state(qpos, np.zeros_like(data.qvel))
    mujoco.mj_forward(model, data)
    touching = {data.contact[k].geom1 for k in range(data.ncon)} | {
        data.contact[k].geom2 for k in range(data.ncon)
    }
    return model, walls, touching


def test_the_trap_is_contis_three_boxes_and_stops_the_humanoid():
    env = MujocoTask("humanoid", deceptive=True)
    env.reset(seed=0)
    model, walls, touching = walls_and_contacts(env, x=5.3)  # just in front of the front wall (x = 5.4)
    assert [tuple(model.geom_pos[g][:2]) for g in walls] == [(x, y) for x, y, _, _ in CONTI_TRAP]
    assert [tuple(model.geom_size[g][:2]) for g in walls] == [(hx, hy) for _, _, hx, hy in CONTI_TRAP]
    assert walls[0] in touching
    assert env.geometry["boxes"][0] == [5.4, 5.6, -1.5, 1.5]
    _, info = env.reset(seed=0)
    assert info["escaped"] == np.False_


def test_the_ant_maze_is_me_es_walls_start_clock_and_length():
    env = gym.make("qe/MujocoAntMaze-v0")
    _, info = env.reset(seed=3)
    assert np.abs(info["bc"] - MAZE_START).max() < 0.2 and env.unwrapped.dt == pytest.approx(0.025)
    model, walls, touching = walls_and_contacts(env)
    assert [tuple(model.geom_pos[g][:2]) for g in walls] == [(x, y) for x, y, _, _ in ANT_MAZE]
    assert [tuple(model.geom_size[g][:2]) for g in walls] == [(hx, hy) for _, _, hx, hy in ANT_MAZE]
    assert not touching & set(walls)
    _, _, touching = walls_and_contacts(env, x=9.5, y=-15.0)  # beside the inner wall at x = 10
    assert walls[6] in touching
    geometry = (
        env.unwrapped.geometry if hasattr(env.unwrapped, "geometry") else env.get_wrapper_attr("geometry")
    )
    assert geometry["goal"] == list(MAZE_GOAL) and len(geometry["boxes"]) == len(ANT_MAZE)
    env.reset(seed=3)
    rng, steps = np.random.default_rng(0), 0
    while True:  # full torques at random: the Ant tumbles, and the episode still runs its 3,000 steps
        _, _, terminated, truncated, info = env.step(rng.choice([-1.0, 1.0], 8))
        steps += 1
        if terminated or truncated:
            break
    assert steps == 3000 and truncated and not terminated


def test_env_mujoco_ant_maze_builds_the_maze_with_episodes_as_long_as_its_time_limit():
    from hydra import compose, initialize_config_module
    from hydra.utils import instantiate

    from qe.envs.mujoco import MAZE_STEPS

    with initialize_config_module("qe.conf", version_base="1.3"):
        cfg = compose("config", overrides=["env=mujoco_ant_maze"])
    assert cfg.env.task.max_steps == MAZE_STEPS  # the loop's length is the env's own limit
    batched = instantiate(cfg.env.task.make_env)(num_envs=1)
    td = batched.reset()
    assert np.abs(td["bc"][0].numpy() - MAZE_START).max() < 0.2
    assert float(td["fitness"][0]) == pytest.approx(-float(np.hypot(*(td["bc"][0].numpy() - MAZE_GOAL))))
    batched.close()


def test_the_maze_is_the_ants_alone():
    with pytest.raises(ValueError, match="maze=True is the Ant's maze alone"):
        MujocoTask("humanoid", maze=True)


def test_actions_past_the_bounds_act_as_the_bounds():
    a, b = MujocoTask("ant"), MujocoTask("ant")
    assert np.array_equal(final(a, np.full(8, 1.0), 15)[0], final(b, np.full(8, 7.0), 15)[0])


def test_an_unknown_robot_is_refused():
    with pytest.raises(ValueError, match="robot='cheetah' is not allowed"):
        MujocoTask("cheetah")


def test_the_deceptive_mujoco_humanoid_trains_from_the_command_line_and_renders(tmp_path):
    args = ["env=deceptive_mujoco_humanoid", "objective=quality_evolvability", *FAST, "population=8",
            "center_episodes=1", "env.task.max_steps=50", "env.task.batch_size=2"]  # fmt: skip
    out = run_cli(*args, f"hydra.run.dir={tmp_path}")
    assert out.returncode == 0, out.stderr
    rows = (tmp_path / "metrics.jsonl").read_text().splitlines()
    assert len(rows) == 3 and '"escaped_frac": 0.0' in rows[-1]
    render = [sys.executable, "-m", "qe.analysis.render", str(tmp_path), "--max-steps", "20"]
    out = subprocess.run(render, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "policy.gif").stat().st_size > 0 and (tmp_path / "policy.png").stat().st_size > 0


def test_a_run_stepped_in_place_equals_one_stepped_by_gymnasium(tmp_path):
    """Through the whole framework (in this process): the same metrics, generation by generation."""
    from hydra import compose, initialize_config_module

    from qe.run.launch import train

    args = ["env=mujoco_humanoid", "objective=quality_evolvability", *FAST, "population=8", "generations=2",
            "center_episodes=1", "env.task.max_steps=40", "env.task.batch_size=2"]  # fmt: skip
    rows = {}
    for step in ("false", "true"):
        with initialize_config_module("qe.conf", version_base="1.3"):
            cfg = compose("config", overrides=[*args, f"env.kwargs.gymnasium_step={step}"])
        lines = train(cfg, str(tmp_path / step)).outputs.read_metrics()
        rows[step] = [{k: v for k, v in row.items() if "wall" not in k and "per_s" not in k
                       and "balance" not in k} for row in lines]  # fmt: skip
    assert len(rows["false"]) == 2 and rows["false"] == rows["true"]
    assert rows["false"][-1]["fitness_std"] > 0  # the offspring differ: the comparison has something to see


def batched_episodes(env_id: str, keys: list, batched: bool, kwargs: dict, steps: int = 150) -> list:
    """Every step's outputs of 3 slots under random actions, finished slots reset with new seeds."""
    import torch
    from tensordict import TensorDict

    from qe.evaluation.tasks.gym import BatchedGymEnv

    k = 3
    env = BatchedGymEnv(k, env_id, keys, **kwargs)
    if batched:
        assert env.batch is not None
    else:
        env.batch = None  # each env's own step
    rng, seed, out = np.random.default_rng(0), 10, []
    mask = torch.ones(k, 1, dtype=torch.bool)
    for _ in range(steps):
        if mask.any():
            seeds = torch.arange(seed, seed + k)
            state = TensorDict({"_reset": mask, "episode_seed": seeds}, batch_size=[k])
            for key in ("done", "terminated", "truncated"):
                state[key] = torch.zeros(k, 1, dtype=torch.bool)
            env.reset(state)
            seed += k
        action = torch.as_tensor(rng.uniform(-1.5, 1.5, (k, env.action_spec.shape[-1])), dtype=torch.float32)
        step = env._step(TensorDict({"action": action}, batch_size=[k]))
        out.append({key: step[key].clone() for key in ("observation", "done", "reward", *keys)})
        mask = step["done"].clone()
    env.close()
    return out


@pytest.mark.parametrize(
    "env_id, keys, kwargs",
    [
        ("qe/MujocoAnt-v0", ["fitness", "bc"], {"max_episode_steps": 40}),
        ("qe/DeceptiveMujocoHumanoid-v0", ["fitness", "bc", "escaped"], {}),
        ("qe/DirectionalMujocoAnt-v0", ["fitness", "bc", "direction"], {"max_episode_steps": 30}),
        ("qe/DirectionalMujocoHumanoid-v0", ["fitness", "bc", "direction"], {}),
        ("qe/MujocoAntMaze-v0", ["fitness", "bc"], {"max_episode_steps": 25}),
        (
            "qe/MujocoHumanoid-v0",
            ["fitness", "bc"],
            {"terminate_when_unhealthy": False, "max_episode_steps": 20},
        ),
    ],
)
def test_k_robots_stepped_as_one_equal_k_stepped_one_by_one(env_id, keys, kwargs):
    """MujocoBatch against MujocoTask.step: the same observations, ends and task keys bit for bit over
    episodes that end and restart (falls and time limits), the reward to rounding."""
    fast, slow = (batched_episodes(env_id, keys, batched, kwargs) for batched in (True, False))
    assert sum(bool(s["done"].any()) for s in fast) >= 2  # episodes ended and slots restarted
    for a, b in zip(fast, slow, strict=True):
        assert all(torch_equal(a[key], b[key]) for key in ("observation", "done", *keys))
        assert np.allclose(a["reward"].numpy(), b["reward"].numpy(), rtol=1e-5, atol=1e-5)


def torch_equal(a, b) -> bool:
    return a.shape == b.shape and a.dtype == b.dtype and bool((a == b).all())


def test_only_envs_it_can_step_as_one_are_stepped_as_one():
    from qe.evaluation.tasks.gym import BatchedGymEnv

    assert BatchedGymEnv(2, "qe/MujocoAnt-v0", ["fitness", "bc"]).batch is not None
    assert BatchedGymEnv(2, "qe/MujocoAnt-v0", ["fitness", "x_position"]).batch is None  # not its key
    assert BatchedGymEnv(2, "qe/MujocoAnt-v0", ["fitness", "bc"], gymnasium_step=True).batch is None
    outcome = {"fitness": "return", "bc": ["x_position"]}  # EpisodeOutcome around it: stepped one by one
    assert BatchedGymEnv(2, "qe/MujocoAnt-v0", ["fitness", "bc"], outcome).batch is None


def test_the_training_loop_sees_the_tasks_walls_start_and_goal():
    from qe.evaluation.tasks.gym import BatchedGymEnv

    maze = BatchedGymEnv(1, "qe/MujocoAntMaze-v0", ["fitness", "bc"]).geometry
    assert maze["start"] == list(MAZE_START) and maze["goal"] == list(MAZE_GOAL) and len(maze["boxes"]) == 7
    assert len(BatchedGymEnv(1, "qe/DeceptiveMujocoHumanoid-v0", ["fitness", "bc"]).geometry["boxes"]) == 3
    assert BatchedGymEnv(1, "qe/MujocoAnt-v0", ["fitness", "bc"]).geometry is None
