"""MuJoCo Warp rates: training's env steps/s (the task's episodes through the framework: ``DeviceEnvTask``'s
policies, observation normalisation and ``DeviceEpisodes`` over a ``qe.envs.warp.WarpEnv``, all on one
device) against bare ``mujoco_warp.step`` on the same worlds and the same device (``WarpWorlds.step``:
``frame_skip`` steps and the contact forces, the controls set once), as a ratio, for each robot and world
count N; and the two forms of the N policies' forward pass on that device (``policy_forms``).

Falls do not end the episodes here, so both loops do the same physics. On the CPU device use small N
(``--worlds 8 32``); on a GPU the issue's sizes are 1,024, 4,096 and 10,000 (``--device cuda:0``), and
``--generation`` adds a paper-scale generation's time and peak memory (P = 10,000 offspring of the
Humanoid, 1000-step episodes: ``--generation-steps 1000``) and the same work on this machine's CPU path, one
core, for scale. Prints one JSON line.
"""

from __future__ import annotations

import argparse
import json
import time
from functools import partial

import torch

from qe.algorithm.noise import NoiseTable
from qe.evaluation.device import DeviceEpisodes, DevicePolicies
from qe.evaluation.policy import MLPPolicy
from qe.evaluation.records import Jobs
from qe.evaluation.rollout import EpisodeStream
from qe.evaluation.tasks import DeviceEnvTask, EnvTask
from qe.evaluation.work import LocalWork

ROBOTS = {"ant": "qe/MujocoAnt-v0", "humanoid": "qe/MujocoHumanoid-v0"}
NEVER_ENDING = {"terminate_when_unhealthy": False, "max_episode_steps": 10**9}


def sync(device: torch.device | str) -> None:
    """Waits for the device's queued work (a GPU's kernels run asynchronously).

    Args:
        device: the device.
    """
    if torch.device(device).type == "cuda":
        torch.cuda.synchronize(device)


def bare_rate(task: DeviceEnvTask, steps: int) -> float:
    """Env steps/s of the task's worlds stepped bare (random controls, set once), after one warm-up step.

    Args:
        task: the task, whose env's worlds are stepped.
        steps: the env steps timed.

    Returns:
        N × steps / seconds.
    """
    worlds = task.env.worlds
    controls = torch.rand(worlds.ctrl.shape, generator=torch.Generator().manual_seed(0)) * 0.8 - 0.4
    worlds.ctrl.copy_(controls.to(worlds.ctrl.device))
    worlds.step()
    sync(worlds.torch_device)
    start = time.perf_counter()
    for _ in range(steps):
        worlds.step()
    sync(worlds.torch_device)
    return worlds.nworld * steps / (time.perf_counter() - start)


def offspring_jobs(task: EnvTask, n: int, sigma: float = 0.02) -> Jobs:
    """``n`` offspring θ_i = θ_0 + σ·ε_i of the task's initial policy, built where they are asked for.

    Args:
        task: the task.
        n: how many.
        sigma: σ.

    Returns:
        The jobs, episode seeds 0..n − 1, none recorded.
    """
    theta = task.init_params(torch.Generator().manual_seed(0))
    eps = torch.randn(n, theta.numel(), generator=torch.Generator().manual_seed(1))
    rows = theta + sigma * eps
    record = torch.zeros(n, dtype=torch.bool)
    return Jobs(n, lambda idx, device=None: rows[idx].to(device), torch.arange(n), record)


def training_rate(task: DeviceEnvTask, steps: int) -> float:
    """Env steps/s of N episodes of ``steps`` steps through the framework (policies near the task's initial
    one, offsets of 0.02), as ``DeviceEnvTask.evaluate`` runs them.

    Args:
        task: the task of N worlds.
        steps: each episode's steps (``task.max_steps``).

    Returns:
        The episodes' env steps / seconds.
    """
    n = task.batch_size
    jobs = offspring_jobs(task, n)
    mean, std = task.obs_norm.frozen()
    sync(task.env.worlds.torch_device)
    start = time.perf_counter()
    ev = DeviceEpisodes(task.env, task.policy, jobs, LocalWork(n), mean, std, task.obs_norm.clip, steps).run()
    sync(task.env.worlds.torch_device)
    return ev.steps / (time.perf_counter() - start)


def policy_forms(policy: MLPPolicy, n: int, device: torch.device | str, rounds: int = 5) -> dict:
    """The N policies' forward pass on ``device`` in the two forms a mirrored population allows, timed
    on the same observations (best of ``rounds``), in microseconds a pass (a pass is an env step's):

    - ``materialised``: θ_i = μ + σ·s_i·ε_i built once as N rows (``build_us``, once a wave), then each
      layer one ``baddbmm`` over the N weight matrices (``DevicePolicies``, what training runs);
    - ``paired``: never building θ_i: x·W_μ for all N in one product, plus σ·s_i·(x_i·E_i) with each
      pair's noise matrices E_i read once for both signs (half the weights' bytes a pass).

    Args:
        policy: the network's shape.
        n: N, even.
        device: the device.
        rounds: the timed rounds.

    Returns:
        {"build_us", "materialised_us", "paired_us", "paired_vs_materialised" (a time ratio),
            "max_abs_difference"}.
    """
    d, sigma = policy.num_params, 0.02
    mu = policy.init_params(torch.Generator().manual_seed(0)).to(device)
    table = NoiseTable(max(4 * d, 100_000), seed=3)
    offsets = table.sample_offsets(n // 2, d, torch.Generator().manual_seed(4))
    signs = torch.tensor([1.0, -1.0], device=device).repeat(n // 2)  # (+ε_j, −ε_j) pairs
    eps = table.get(offsets, d, device)  # (N/2, D)
    obs = torch.randn(n, policy.obs_dim, generator=torch.Generator().manual_seed(5)).to(device)
    scale = (sigma * signs).reshape(n // 2, 2, 1)
    state: dict = {}

    def build() -> None:
        state["policies"] = DevicePolicies(policy, mu + sigma * signs[:, None] * eps.repeat_interleave(2, 0))

    def materialised() -> torch.Tensor:
        return state["policies"](obs)

    def paired() -> torch.Tensor:
        return paired_forward(policy, mu, eps, scale, obs)

    best = {"build": float("inf"), "materialised": float("inf"), "paired": float("inf")}
    for _ in range(rounds):
        for name, fn in (("build", build), ("materialised", materialised), ("paired", paired)):
            sync(device)
            start = time.perf_counter()
            fn()
            sync(device)
            best[name] = min(best[name], time.perf_counter() - start)
    difference = float((materialised() - paired()).abs().max())
    return {
        "build_us": round(best["build"] * 1e6, 1),
        "materialised_us": round(best["materialised"] * 1e6, 1),
        "paired_us": round(best["paired"] * 1e6, 1),
        "paired_vs_materialised": round(best["paired"] / best["materialised"], 3),
        "max_abs_difference": difference,
    }


def paired_forward(policy: MLPPolicy, mu: torch.Tensor, eps: torch.Tensor, scale: torch.Tensor,
                   obs: torch.Tensor) -> torch.Tensor:  # fmt: skip
    """The actions of N mirrored tanh policies θ = μ ± σ·ε_j without building them: x·W_μ for all N in one
    product, plus each pair's noise product x·E_j for both signs at once, scaled by ±σ.

    Args:
        policy: the network's shape.
        mu: μ (D,).
        eps: the pairs' noise rows ε_j (N/2, D).
        scale: σ·s_i, (N/2, 2, 1): the pair's + and − offspring.
        obs: the observations (N, obs_dim), offspring 2j and 2j + 1 sharing ε_j.

    Returns:
        The actions (N, act_dim).
    """
    h, half = obs, eps.shape[0]
    last = len(policy.layers) - 1
    for i, (w_off, n_in, n_out, b_off) in enumerate(policy.layers):
        w_mu, b_mu = mu[w_off:b_off].view(n_in, n_out), mu[b_off : b_off + n_out]
        e_w = eps[:, w_off:b_off].view(half, n_in, n_out)
        e_b = eps[:, b_off : b_off + n_out].unsqueeze(1)
        noise = torch.baddbmm(e_b, h.view(half, 2, n_in), e_w)  # (N/2, 2, out): both signs at once
        h = torch.addmm(b_mu, h, w_mu) + (scale * noise).view(2 * half, n_out)
        if i < last:
            h = torch.tanh(h)
    return h


def peak_memory(device: torch.device | str) -> int | None:
    """The device's peak allocated bytes since the last reset (CUDA's allocator).

    Args:
        device: the device.

    Returns:
        The bytes; None on the CPU.
    """
    return torch.cuda.max_memory_allocated(device) if torch.device(device).type == "cuda" else None


def make_task(robot: str, worlds: int, steps: int, device: str) -> DeviceEnvTask:
    """The robot's never-ending task of N worlds on ``device``.

    Args:
        robot: ``ant`` or ``humanoid``.
        worlds: N.
        steps: each episode's steps.
        device: the warp device.

    Returns:
        The task.
    """
    from qe.envs.warp import make_warp_env

    make = partial(make_warp_env, env_id=ROBOTS[robot], info_keys=("fitness", "bc"), gym_kwargs=NEVER_ENDING,
                   device=device)  # fmt: skip
    return DeviceEnvTask(make, max_steps=steps, batch_size=worlds)


def measure(robot: str, worlds: int, steps: int, rounds: int, device: str) -> dict:
    """One robot at N worlds: the best of ``rounds`` interleaved rounds of each loop, and the policy forms.

    Args:
        robot: ``ant`` or ``humanoid``.
        worlds: N.
        steps: env steps per timing (each episode's length).
        rounds: the interleaved rounds; the best counts.
        device: the warp device.

    Returns:
        {figure: value}, rounded: both rates, their ratio, and ``policy_forms``.
    """
    task = make_task(robot, worlds, steps, device)
    bare = training = 0.0
    for _ in range(rounds):
        training = max(training, training_rate(task, steps))
        bare = max(bare, bare_rate(task, steps))
    forms = policy_forms(task.policy, worlds + worlds % 2, task.env.worlds.torch_device)
    task.env.close()
    return {
        "bare_steps_per_s": round(bare, 1),
        "training_steps_per_s": round(training, 1),
        "ratio": round(training / bare, 3),
        "policy_forms": forms,
    }


def cpu_path_seconds(population: int, steps: int, slots: int = 8) -> float:
    """The same generation on this machine's CPU path, for scale: ``env=mujoco_humanoid``'s C MuJoCo
    worlds (``K = slots``, one core) and the rollout loop's compiled policies (``EnvTask``).

    Args:
        population: P.
        steps: each episode's steps (falls not ending them).
        slots: K.

    Returns:
        The generation's seconds on one core.
    """
    from qe.evaluation.tasks import make_gym_env

    make = partial(make_gym_env, env_id=ROBOTS["humanoid"], info_keys=("fitness", "bc"),
                   gym_kwargs=NEVER_ENDING)  # fmt: skip
    task = EnvTask(make, max_steps=steps, batch_size=slots)
    jobs = offspring_jobs(task, population)
    mean, std = task.obs_norm.frozen()
    start = time.perf_counter()
    EpisodeStream(
        task.env, task.policy, jobs, LocalWork(population), mean, std, task.obs_norm.clip, steps
    ).run()
    seconds = time.perf_counter() - start
    task.env.close()
    return seconds


def generation(population: int, worlds: int, steps: int, device: str) -> dict:
    """A generation of ``population`` Humanoid offspring in waves of N worlds, ``steps``-step episodes
    that end only at the limit: its seconds and the device's peak memory, and the same work's seconds on
    this machine's CPU path (``cpu_path_seconds``, one core).

    Args:
        population: P.
        worlds: N.
        steps: each episode's steps.
        device: the device.

    Returns:
        {"population", "worlds", "steps", "seconds", "peak_memory_bytes" (None on the CPU),
            "cpu_path_seconds_one_core"}.
    """
    task = make_task("humanoid", worlds, steps, device)
    dev = task.env.worlds.torch_device
    if torch.device(dev).type == "cuda":
        torch.cuda.reset_peak_memory_stats(dev)
    jobs = offspring_jobs(task, population)
    mean, std = task.obs_norm.frozen()
    sync(dev)
    start = time.perf_counter()
    work = LocalWork(population)
    DeviceEpisodes(task.env, task.policy, jobs, work, mean, std, task.obs_norm.clip, steps).run()
    sync(dev)
    seconds = time.perf_counter() - start
    task.env.close()
    return {"population": population, "worlds": worlds, "steps": steps, "seconds": round(seconds, 4),
            "peak_memory_bytes": peak_memory(dev),
            "cpu_path_seconds_one_core": round(cpu_path_seconds(population, steps), 4)}  # fmt: skip


def main(argv: list[str] | None = None) -> dict:
    """The benchmark: each robot of ``--robots`` at each N of ``--worlds``; with ``--generation``, a
    generation of ``--population`` Humanoid offspring too.

    Args:
        argv: the command line's arguments; None: ``sys.argv[1:]``.

    Returns:
        {robot: {N: figures}, "device": the device, "generation": its figures where asked}.
    """
    parser = argparse.ArgumentParser(prog="python -m qe.bench gpu")
    parser.add_argument("--worlds", type=int, nargs="+", default=[8, 32], help="N (GPU: 1024 4096 10000)")
    parser.add_argument("--robots", nargs="+", default=sorted(ROBOTS), choices=sorted(ROBOTS))
    parser.add_argument("--steps", type=int, default=20, help="env steps per timing")
    parser.add_argument("--rounds", type=int, default=2, help="interleaved rounds; the best counts")
    parser.add_argument("--device", default="cpu", help="the warp device (cpu, cuda:0)")
    parser.add_argument("--generation", action="store_true", help="time a generation of --population too")
    parser.add_argument("--population", type=int, default=10_000, help="P of --generation")
    parser.add_argument("--generation-worlds", type=int, default=10_000, help="N of --generation")
    parser.add_argument("--generation-steps", type=int, default=1000, help="episode steps of --generation")
    args = parser.parse_args(argv)
    import warp

    warp.config.quiet = True  # warp's module-load lines would go to stdout, before the JSON line
    warp.config.log_level = getattr(warp, "LOG_WARNING", 30)  # (the setting warp 1.20 reads)
    torch.set_num_threads(1)
    results: dict = {"device": args.device}
    for robot in args.robots:
        results[robot] = {
            str(n): measure(robot, n, args.steps, args.rounds, args.device) for n in args.worlds
        }
    if args.generation:
        results["generation"] = generation(
            args.population, args.generation_worlds, args.generation_steps, args.device
        )
    print(json.dumps(results))
    return results
