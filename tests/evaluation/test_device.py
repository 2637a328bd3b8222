"""Episodes wholly on one device (``qe.evaluation.device``), on MuJoCo Warp's CPU device (skipped where the
``[gpu]`` extra, ``mujoco_warp``, is absent): the batched policies against the CPU loop's, a wave's
episodes against ``EpisodeStream``'s on the same worlds, ended episodes masked, the recorded observations,
waves that repeat, worlds that outgrow their room, the task's host memory; and, on a GPU alone, a wave on
``cuda:0`` against the CPU device's and a short training run there."""

from functools import partial

import numpy as np
import pytest
import torch

from qe.evaluation.device import DeviceEpisodes, DevicePolicies
from qe.evaluation.policy import MLPPolicy
from qe.evaluation.records import EpisodeError, Jobs
from qe.evaluation.rollout import EpisodeStream
from qe.evaluation.tasks import DeviceEnvTask
from qe.evaluation.work import LocalWork


def test_the_batched_policies_compute_the_cpu_loop_s_actions():
    policy = MLPPolicy(5, 3, hidden=(8, 8))
    gen = torch.Generator().manual_seed(0)
    params = torch.stack([policy.init_params(gen) for _ in range(4)])
    obs = torch.randn(4, 5, generator=gen)
    # torch's tanh and summation order against the loop's fixed ones: float32 rounding apart
    assert torch.allclose(DevicePolicies(policy, params)(obs), policy(params, obs), atol=1e-6, rtol=1e-5)


def test_the_batched_policies_read_each_row_s_own_weights():
    policy = MLPPolicy(5, 3, hidden=(8,), activation="relu")
    params = torch.stack([policy.init_params(torch.Generator().manual_seed(s)) for s in range(3)])
    obs = torch.randn(3, 5, generator=torch.Generator().manual_seed(9))
    each = torch.cat([DevicePolicies(policy, params[i : i + 1])(obs[i : i + 1]) for i in range(3)])
    assert torch.equal(DevicePolicies(policy, params)(obs), each)


ANT = "qe/MujocoAnt-v0"


def make_warp_env(*args):
    pytest.importorskip("mujoco_warp")
    from qe.envs.warp import make_warp_env

    return make_warp_env(*args)


def jobs_of(policy: MLPPolicy, n: int, record=None) -> Jobs:
    theta = policy.init_params(torch.Generator().manual_seed(0))
    rows = theta + 0.05 * torch.randn(n, theta.numel(), generator=torch.Generator().manual_seed(1))
    record = torch.zeros(n, dtype=torch.bool) if record is None else record
    return Jobs(n, lambda idx, device=None: rows[idx].to(device), torch.arange(n) + 10, record)


def statistics(dim: int) -> tuple:
    return torch.zeros(dim, dtype=torch.float64), torch.ones(dim, dtype=torch.float64), 5.0


def run(runner, env, jobs: Jobs, max_steps: int):
    policy = MLPPolicy(env.obs_dim, env.action_spec.shape[-1])
    return runner(env, policy, jobs, LocalWork(jobs.total), *statistics(env.obs_dim), max_steps).run()


@pytest.fixture(scope="module")
def ant():
    env = make_warp_env(4, ANT, ["fitness", "bc"], {"max_episode_steps": 6})
    yield env
    env.close()


def test_a_wave_s_episodes_agree_with_the_cpu_loop_on_the_same_worlds(ant):
    policy = MLPPolicy(ant.obs_dim, 8)
    jobs = jobs_of(policy, 4, record=torch.tensor([True, False, True, False]))
    device = run(DeviceEpisodes, ant, jobs, max_steps=10)
    cpu = run(EpisodeStream, ant, jobs, max_steps=10)
    order = torch.argsort(cpu.indices)
    assert torch.equal(device.indices, torch.arange(4))
    # every episode ends at the task's time limit (6 steps), before max_steps, and waits after it
    assert device.extras["episode_length"].tolist() == [6] * 4 and device.steps == 24
    assert torch.equal(device.extras["episode_length"], cpu.extras["episode_length"][order])
    # the same physics and task from the same resets; the actions differ in float32's last bits
    assert torch.allclose(device.fitness, cpu.fitness[order], rtol=1e-4, atol=1e-5)
    assert torch.allclose(device.bc, cpu.bc[order], rtol=1e-4, atol=1e-5)
    assert device.obs_index.tolist() == [0, 2] and device.obs_count.tolist() == [6.0, 6.0]
    cpu_rec = torch.argsort(cpu.obs_index)
    assert torch.allclose(device.obs_sum, cpu.obs_sum[cpu_rec], rtol=1e-4, atol=1e-4)
    assert not device.extras["invalid"].any()


def test_max_steps_ends_the_episodes_the_env_would_continue(ant):
    policy = MLPPolicy(ant.obs_dim, 8)
    ev = run(DeviceEpisodes, ant, jobs_of(policy, 3), max_steps=2)  # 3 jobs in 4 worlds: one waits idle
    assert ev.extras["episode_length"].tolist() == [2, 2, 2] and ev.steps == 6
    assert torch.isfinite(ev.fitness).all() and ev.bc.shape == (3, 2)


def test_waves_repeat_exactly_whatever_their_size():
    one = make_warp_env(4, ANT, ["fitness", "bc"], {"max_episode_steps": 5})
    two = make_warp_env(2, ANT, ["fitness", "bc"], {"max_episode_steps": 5})
    try:
        jobs = jobs_of(MLPPolicy(one.obs_dim, 8), 4)
        first, again = run(DeviceEpisodes, one, jobs, 8), run(DeviceEpisodes, one, jobs, 8)
        halves = run(DeviceEpisodes, two, jobs, 8)  # two waves of 2
    finally:
        one.close()
        two.close()
    assert torch.equal(first.fitness, again.fitness) and torch.equal(first.bc, again.bc)
    order = torch.argsort(halves.indices)
    assert np.array_equal(first.fitness.numpy(), halves.fitness[order].numpy())
    assert torch.equal(first.bc, halves.bc[order])


def test_a_wave_whose_worlds_outgrow_their_constraint_rows_is_an_error_naming_the_setting():
    never = {"terminate_when_unhealthy": False}
    env = make_warp_env(2, "qe/MujocoHumanoid-v0", ["fitness", "bc"], never, "cpu", 64, 2)  # 2 rows a world
    try:
        jobs = jobs_of(MLPPolicy(env.obs_dim, 17), 2)
        with pytest.raises(EpisodeError) as err:
            run(DeviceEpisodes, env, jobs, max_steps=40)
    finally:
        env.close()
    assert "ran out of contacts or constraint rows in " in str(err.value.cause)
    assert "(nconmax=64, njmax=2 a world)" in str(err.value.cause)
    assert "env.task.make_env.njmax" in str(err.value)
    assert err.value.job in (0, 1) and err.value.seed == 10 + err.value.job


#: GPU-only tests, skipped without CUDA; on a GPU: ``python -m pytest tests/evaluation/test_device.py -k gpu``
needs_gpu = pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU")


@needs_gpu
def test_gpu_a_wave_agrees_with_the_cpu_device_s():
    settings = (["fitness", "bc"], {"max_episode_steps": 6})
    cpu, gpu = make_warp_env(4, ANT, *settings), make_warp_env(4, ANT, *settings, "cuda:0")
    try:
        jobs = jobs_of(MLPPolicy(cpu.obs_dim, 8), 4, record=torch.tensor([True, False, True, False]))
        on_cpu, on_gpu = run(DeviceEpisodes, cpu, jobs, 10), run(DeviceEpisodes, gpu, jobs, 10)
    finally:
        cpu.close()
        gpu.close()
    assert torch.equal(on_gpu.extras["episode_length"], on_cpu.extras["episode_length"])
    assert torch.allclose(on_gpu.fitness, on_cpu.fitness, rtol=1e-4, atol=1e-5)
    assert torch.allclose(on_gpu.bc, on_cpu.bc, rtol=1e-4, atol=1e-5)
    assert torch.allclose(on_gpu.obs_sum, on_cpu.obs_sum, rtol=1e-4, atol=1e-4)


@needs_gpu
def test_gpu_a_training_run_on_cuda_0_trains(compose_cfg, tmp_path):
    from qe.run.launch import train

    small = ["population=8", "generations=2", "center_episodes=1", "env.task.max_steps=20", "workers=1"]
    args = ["env=warp_ant", "env.task.make_env.device=cuda:0", *small, "logger=local", "progress=false"]
    rows = train(compose_cfg(*args), str(tmp_path)).outputs.read_metrics()
    assert len(rows) == 2 and all(np.isfinite(r["fitness_mean"]) for r in rows)


def test_a_device_task_counts_only_its_host_memory():
    pytest.importorskip("mujoco_warp")
    from qe.envs.warp import make_warp_env as make

    task = DeviceEnvTask(partial(make, env_id=ANT, info_keys=("fitness", "bc")), max_steps=5, batch_size=2)
    try:
        assert task.memory_bytes() == 2 * (2 * task.obs_dim * 8 + 64)  # θ and the worlds are on the device
        assert task.memory_items[1] == "env.task.batch_size"
    finally:
        task.env.close()
    with pytest.raises(ValueError, match="batch_size='auto' is not allowed; it must be an integer >= 1"):
        DeviceEnvTask(partial(make, env_id=ANT, info_keys=("fitness", "bc")), batch_size="auto")
