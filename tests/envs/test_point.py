import functools

import numpy as np
import pytest
import torch
from tensordict import TensorDict

import envs  # noqa: F401
from envs import PointEnv, PointWorld, Trap
from qe.obs_norm import ObsNormalizer
from qe.policy import MLPPolicy
from qe.rollout import stream_episodes
from qe.tasks import EnvTask, Jobs, assemble, make_gym_env, make_torchrl_gym_env
from qe.work import LocalWork


def run(env, actions):
    td = env.reset()
    for a in actions:
        td["action"] = a
        td = env.step(td)["next"]
    return td


def test_free_point_moves_at_speed_and_reports_fitness_and_bc():
    env = PointEnv(2, max_steps=10, speed=0.1)
    td = run(env, [torch.tensor([[1.0, 0.0], [3.0, 4.0]])] * 10)
    assert torch.allclose(
        td["bc"], torch.tensor([[1.0, 0.0], [0.6, 0.8]]), atol=1e-5
    )  # projected on the disc
    assert torch.allclose(td["fitness"], td["bc"][:, 0])
    assert td["done"].all() and td["truncated"].all() and not td["terminated"].any()


def test_frozen_after_the_episode_ends():
    env = PointEnv(1, max_steps=3)
    td = run(env, [torch.tensor([[1.0, 0.0]])] * 6)
    assert float(td["bc"][0, 0]) == pytest.approx(0.3)


def test_trap_wall_stops_a_robot_driven_into_it_and_walls_slide():
    trap = Trap()
    env = PointEnv(3, max_steps=100, trap=trap, compliance=0.0)
    td = run(env, [torch.tensor([[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])] * 100)
    face = trap.front_x - trap.thickness / 2
    assert float(td["bc"][0, 0]) == pytest.approx(face)
    assert float(td["bc"][1, 0]) == pytest.approx(face)  # slid along the front wall ...
    assert float(td["bc"][1, 1]) == pytest.approx(trap.half_width - trap.thickness / 2)  # ... into the corner
    assert not td["escaped"][:2].any()
    assert float(td["bc"][2, 1]) == pytest.approx(10.0)  # outside the trap, unobstructed


def test_compliant_wall_grades_how_hard_a_pinned_robot_pushes():
    env = PointEnv(2, max_steps=100, trap=Trap(), compliance=0.5)
    td = run(env, [torch.tensor([[1.0, 0.0], [0.5, 0.0]])] * 100)
    assert float(td["fitness"][0]) > float(td["fitness"][1]) > Trap().front_x - 0.1
    assert float(td["fitness"][0]) < Trap().front_x  # still inside the wall: no tunnelling


def test_escape_by_a_detour():
    trap = Trap()
    up = [torch.tensor([[0.0, 1.0]])] * 40
    forward = [torch.tensor([[1.0, 0.0]])] * 60
    td = run(PointEnv(1, max_steps=100, trap=trap), up + forward)
    assert bool(td["escaped"][0]) and float(td["fitness"][0]) > trap.escape_x


def test_directional_variant_draws_all_eight_directions_from_episode_seeds():
    env = PointEnv(200, max_steps=5, directional=True)
    td = env.reset(TensorDict({"episode_seed": torch.arange(200)}, batch_size=[200]))
    dirs = td["observation"][:, 3:]
    angles = torch.round(torch.rad2deg(torch.atan2(dirs[:, 1], dirs[:, 0])) % 360).long()
    assert set(angles.tolist()) == {0, 45, 90, 135, 180, 225, 270, 315}
    td["action"] = torch.ones(200, 2)
    nxt = env.step(td)["next"]
    assert torch.allclose(nxt["fitness"], (nxt["bc"] * dirs).sum(1), atol=1e-6)


def test_world_rejects_a_speed_that_could_tunnel():
    with pytest.raises(ValueError, match="below the wall thickness"):
        PointWorld(speed=0.5, trap=Trap())


@pytest.mark.parametrize(
    "env_id, kwargs",
    [
        ("qe/DeceptivePoint-v0", {"trap": Trap()}),
        ("qe/DirectionalPoint-v0", {"directional": True}),
    ],
)
def test_gymnasium_env_through_torchrl_matches_the_batched_env(env_id, kwargs):
    keys = ["escaped"] if "trap" in kwargs else []
    info_keys = ["fitness", "bc", *keys]
    policy = {"hidden": [16]}
    batched = EnvTask(functools.partial(PointEnv, max_steps=100, **kwargs), policy, 100, 4, extra_keys=keys)
    single = EnvTask(
        functools.partial(make_torchrl_gym_env, env_id=env_id, info_keys=info_keys),
        policy,
        1000,
        1,
        extra_keys=keys,
    )
    ours = EnvTask(
        functools.partial(make_gym_env, env_id=env_id, info_keys=info_keys), policy, 1000, 4, extra_keys=keys
    )
    params = torch.stack([batched.init_params(torch.Generator().manual_seed(i)) for i in range(6)]) * 3
    jobs = Jobs(6, lambda idx: params[idx], torch.arange(6) * 7919, torch.tensor([True, False] * 3))
    norm = ObsNormalizer(batched.obs_dim)

    def run(task):
        return assemble([task.evaluate(jobs, LocalWork(6), norm)], 6)

    a, b, c = run(batched), run(single), run(ours)
    assert torch.allclose(a.fitness, b.fitness, atol=1e-4)
    assert torch.allclose(a.bc, b.bc, atol=1e-4)
    assert torch.allclose(b.fitness, c.fitness, atol=1e-6) and torch.allclose(b.bc, c.bc, atol=1e-6)
    assert torch.equal(a.extras["episode_length"], b.extras["episode_length"])
    assert a.obs_totals()[2] == b.obs_totals()[2] == c.obs_totals()[2] == 300
    assert torch.allclose(a.obs_totals()[0], b.obs_totals()[0], atol=1e-3)
    for key in keys:
        assert torch.equal(a.extras[key], b.extras[key]) and torch.equal(b.extras[key], c.extras[key])


def test_stream_records_only_chosen_episodes_and_refills_slots():
    env = PointEnv(3, max_steps=10)
    pol = MLPPolicy(3, 2, hidden=(4,))
    record = torch.tensor([True, False, False, True, False, False, True])
    jobs = Jobs(7, lambda idx: torch.zeros(idx.numel(), pol.num_params), torch.arange(7), record)
    out = stream_episodes(env, pol, jobs, LocalWork(7), torch.zeros(3), torch.ones(3), 5.0, 10)
    assert sorted(out.indices.tolist()) == list(range(7))  # 7 jobs through 3 slots
    assert torch.equal(out.extras["episode_length"], torch.full((7,), 10))
    total, _, count = assemble([out], 7).obs_totals()
    assert count == 30 and sorted(out.obs_index.tolist()) == [0, 3, 6]
    t = np.arange(10) / 10
    assert float(total[2]) == pytest.approx(3 * t.sum(), rel=1e-6)
