"""The PyBullet robots: sizes, termination, fitness and BC, the variants, reproducibility."""

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from torchrl.envs.utils import check_env_specs

import qe.envs
from qe.envs.bullet import ANT, HUMANOID, WalkerEnv
from qe.evaluation.policy import MLPPolicy
from qe.evaluation.tasks import make_gym_env

SIZES = {
    "qe/Ant-v0": (28, 8, 75_272),
    "qe/Humanoid-v0": (44, 17, 81_681),
    "qe/DirectionalAnt-v0": (30, 8, 75_784),
    "qe/DirectionalHumanoid-v0": (46, 17, 82_193),
    "qe/DeceptiveAnt-v0": (28, 8, 75_272),
    "qe/DeceptiveHumanoid-v0": (44, 17, 81_681),
}


@pytest.mark.parametrize("env_id", qe.envs.BULLET_IDS)
def test_sizes_and_the_paper_network(env_id):
    obs_dim, act_dim, n_params = SIZES[env_id]
    env = gym.make(env_id)
    obs, info = env.reset(seed=0)
    assert obs.shape == (obs_dim,) and env.action_space.shape == (act_dim,)
    assert (
        MLPPolicy(obs_dim, act_dim, hidden=(256, 256), activation="tanh", output_init_scale=1.0).num_params
        == n_params
    )
    assert {"fitness", "bc"} <= set(info) and ("escaped" in info) == ("Deceptive" in env_id)
    env.close()


@pytest.mark.parametrize("env_id", qe.envs.BULLET_IDS)
def test_reachable_as_a_torchrl_env(env_id):
    keys = ["fitness", "bc", "escaped"] if "Deceptive" in env_id else ["fitness", "bc"]
    env = make_gym_env(1, env_id, info_keys=keys)
    check_env_specs(env)
    assert env.observation_spec["observation"].shape[-1] == SIZES[env_id][0]
    env.close()


def final_state(env, action, steps=2000):
    for _ in range(steps):
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return obs, terminated, truncated, info
    raise AssertionError("episode did not end")


@pytest.mark.parametrize("robot", ["ant", "humanoid"])
def test_no_torque_falls_and_terminates_with_fitness_and_bc_of_the_torso(robot):
    env = WalkerEnv(robot)
    env.reset(seed=1)
    _, terminated, truncated, info = final_state(env, np.zeros(env.action_space.shape))
    assert terminated and not truncated and info["fallen"]
    x, y, z = env.torso_xyz
    assert z <= env.spec_robot.fall_z
    assert info["fitness"] == pytest.approx(x) and np.allclose(info["bc"], [x, y])
    assert env._t < 200  # a torque-free robot collapses within a few seconds
    env.close()


def test_truncated_episode_reports_its_fitness():
    env = WalkerEnv("ant", max_steps=40, terminate_on_fall=False)
    env.reset(seed=2)
    rng = np.random.default_rng(0)
    for t in range(40):
        _, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, 8))
        assert truncated == (t == 39) and not terminated
    x, y, _ = env.torso_xyz
    assert info["fitness"] == pytest.approx(x) and np.allclose(info["bc"], [x, y])
    env.close()


def test_diagnostics_count_the_steps_the_clip_makes_an_actuator_ignore_its_action():
    env = WalkerEnv("ant", max_steps=40, terminate_on_fall=False, diagnostics=True)
    _, info = env.reset(seed=2)
    assert info["all_saturated"] == 0.0 and info["saturated"] == 0.0
    actions = [np.full(8, 1.5)] * 10 + [np.r_[np.full(6, -1.0), 0.5, 0.9]] * 10 + [np.full(8, 0.3)] * 20
    for a in actions:
        *_, info = env.step(a)
    assert info["all_saturated"] == pytest.approx(10 / 40)  # only the first ten steps have all 8 past ±1
    assert info["saturated"] == pytest.approx((10 * 8 + 10 * 6) / (40 * 8))
    env.reset(seed=2)
    *_, info = env.step(np.zeros(8))
    assert info["all_saturated"] == 0.0  # a new episode counts from zero
    assert "saturated" not in WalkerEnv("ant").reset(seed=0)[1]  # off by default: the info as before
    env.close()


def test_directional_fitness_is_the_projection_and_all_directions_occur():
    env = WalkerEnv("ant", directional=True, max_steps=20)
    seen = set()
    for seed in range(40):
        obs, info = env.reset(seed=seed)
        d = obs[-2:]
        assert np.allclose(d, info["direction"])
        seen.add(int(round(np.degrees(np.arctan2(d[1], d[0])))) % 360)
    assert seen == {0, 45, 90, 135, 180, 225, 270, 315}
    _, _, _, info = final_state(env, np.full(8, 0.5))
    assert info["fitness"] == pytest.approx(float(np.dot(info["bc"], info["direction"])), abs=1e-5)
    env.close()


@pytest.mark.parametrize("spec", [ANT, HUMANOID], ids=["ant", "humanoid"])
def test_deceptive_wall_stops_a_robot_driven_into_it(spec):
    front = spec.trap[0]
    face = front.center[0] - front.half_extents[0]

    def launch(deceptive):
        env = WalkerEnv(spec.name, deceptive=deceptive, terminate_on_fall=False, max_steps=150)
        env.reset(seed=0)
        p = env._p
        p.resetBasePositionAndOrientation(env.robot, [face - 2.0, 0.0, 1.5], [0, 0, 0, 1])
        p.resetBaseVelocity(env.robot, [12.0, 0.0, 0.0], [0, 0, 0])
        max_x = max(env.step(np.zeros(env.action_space.shape))[4]["bc"][0] for _ in range(150))
        env.close()
        return max_x

    assert launch(deceptive=True) < face
    assert launch(deceptive=False) > face + 0.5


def episode(env, seed, steps=120):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = [obs]
    for _ in range(steps):
        obs, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, env.action_space.shape))
        out.append(obs)
        if terminated or truncated:
            break
    return np.stack(out)


@pytest.mark.parametrize("robot", ["ant", "humanoid"])
def test_seeded_episodes_repeat_exactly(robot):
    env = WalkerEnv(robot, deceptive=True)
    first = episode(env, 5)
    episode(env, 6)
    again = episode(env, 5)
    fresh = episode(WalkerEnv(robot, deceptive=True), 5)
    assert np.array_equal(first, again) and np.array_equal(first, fresh)
    assert not np.array_equal(first[:20], episode(env, 7)[:20])


@pytest.mark.parametrize("robot", ["ant", "humanoid"])
def test_an_episode_does_not_depend_on_the_episodes_its_world_ran_before(robot):
    """Random torques, so the robot falls and touches itself: the broadphase's contact pairs of a world
    with a history are sorted as a fresh world's (seed 103 differed before they were)."""
    actions = np.random.default_rng(0).uniform(-1, 1, (300, len(WalkerEnv(robot).motors))).astype(np.float32)

    def run(env, seed, acts):
        env.reset(seed=seed)
        out = []
        for a in acts:
            obs, _, terminated, truncated, _ = env.step(a)
            out.append(obs)
            if terminated or truncated:
                break
        return np.stack(out)

    used = WalkerEnv(robot)
    for seed in (100, 101, 102):
        run(used, seed, actions[::-1])
    for seed in (103, 7):
        assert np.array_equal(run(used, seed, actions), run(WalkerEnv(robot), seed, actions))


@pytest.mark.parametrize("robot", ["ant", "humanoid"])
def test_after_a_non_finite_episode_the_next_equals_a_fresh_worlds(robot):
    env = WalkerEnv(robot)
    env.reset(seed=1)
    _, _, terminated, _, info = env.step(np.full(env.action_space.shape, np.nan))  # the physics blows up
    assert info["non_finite"] and terminated
    assert np.array_equal(episode(env, 123), episode(WalkerEnv(robot), 123))


def test_episode_is_the_same_in_another_process():
    code = (
        "import numpy as np; from tests.envs.test_bullet import episode; "
        "from qe.envs.bullet import WalkerEnv; "
        "print(episode(WalkerEnv('humanoid', directional=True), 11).tobytes().hex())"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    here = episode(WalkerEnv("humanoid", directional=True), 11).tobytes().hex()
    assert out == here + "\n"  # and nothing else: pybullet's own lines are not on stdout


def test_a_world_writes_nothing_to_stdout():
    """pybullet's C code prints ``argv[0]=`` at a connect given an options string: once per world."""
    code = (
        "from qe.envs.bullet import WalkerEnv\n"
        "for env in (WalkerEnv('ant'), WalkerEnv('humanoid', deceptive=True)):\n"
        "    env.reset(seed=0); env._tainted = True; env.reset(seed=0); env.close()  # a world rebuilt too\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout == ""


def test_importing_the_robots_prints_nothing():
    """pybullet's C code prints its build time on import: kept out of a run's output."""
    out = subprocess.run([sys.executable, "-c", "import qe.envs.bullet"], capture_output=True, text=True,
                         timeout=120)  # fmt: skip
    assert out.returncode == 0 and out.stdout == "" and out.stderr == "", out.stderr
