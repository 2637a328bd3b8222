"""Training throughput against the physics: ``python -m qe.bench throughput``.

In one run, for each robot (the PyBullet Ant and Humanoid; ``--robots mujoco_ant,mujoco_humanoid`` for
gymnasium's MuJoCo ones, or any mix): (1) real training generations of ES (episodes of ``--steps``, 1000 by
default, falls not ending them, so the work is fixed; ``--episodes`` per worker) with 1 and 2 workers, as
env-steps/s over the generations after the first (the first, a process's warm-up, is not timed; each
generation's record included: metrics, population snapshot and checkpoint, the local logger), the slot
count K chosen by ``batch_size: auto`` (or ``--batch``), and the 2-worker runs' ``eval_balance`` (mean busy /
longest busy rank: what waiting for the last rank leaves); (2) the bare physics loop of the same robot on as
many cores, one process per core (the PyBullet robots' own ``env.step``; for the MuJoCo robots bare
``mujoco.mj_step`` at the env's frame skip, no gymnasium), replaying the very episodes of the timed
generations of the 1-worker run (same reset seeds and actions, so the same physics; the physics' cost depends
on the actions), the same episodes K at a time in K worlds stepped in turn as a worker steps its K slots (what
interleaving the worlds costs the physics, without any policy or wrapper), and for reference uniform random
actions on one core; (3) once, the non-rollout part of a generation at paper scale (P = 10,000, 82,193
parameters: noise offsets, episode seeds, scores, NSGA-II ranking, gradient, Adam, metrics) on one core; (4)
peak RSS per worker and the bytes all ranks send per generation, for the robot runs and for one P = 10,000
point-robot generation; (5) with ``--sweep 1,2,4``: the 1-worker training rate with each of those slot counts
on the same population, against the same bare rate; (6) for the MuJoCo robots, a step's cost split: µs per
env step of 1-worker training, of the bare loop, and of 1-worker training with ``mj_step`` a no-op (the
loop's, the policy's and the step's own Python; what is left over is the two sharing the core's caches).
Training and bare rates are the best of ``--rounds`` interleaved rounds (``robot_figures``).
``ratio_1w`` and ``scaling_2w`` are the smaller of the robots'. Prints a table, then one JSON line.
"""

from __future__ import annotations

import argparse
import functools
import json
import multiprocessing as mp
import resource
import tempfile
import time

import numpy as np
import torch
from hydra import compose, initialize_config_module

import qe.envs
from qe.algorithm.es import Sampling
from qe.algorithm.open_es import OpenES
from qe.algorithm.rankers import NSGA2Ranker
from qe.algorithm.selection import Selection
from qe.envs.bullet import WalkerEnv
from qe.evaluation.records import Evaluation
from qe.evaluation.tasks.gym import BatchedGymEnv
from qe.objectives import Fitness, VarianceEvolvability
from qe.run.launch import train
from qe.run.trainer import population_metrics
from qe.seeding import RECORD_STREAM, episode_seeds, generator


class RecordingGymEnv(BatchedGymEnv):
    """``BatchedGymEnv`` that keeps every episode's reset seed and actions (``RECORDED``), for replay.

    Args:
        *args (Any): ``BatchedGymEnv``'s positional arguments.
        **kwargs (Any): its keyword arguments.
    """

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._episodes: list[tuple[int, list[np.ndarray]] | None] = [None] * self.batch_size[0]

    def _reset(self, tensordict=None, **kwargs):
        n = self.batch_size[0]
        mask = tensordict["_reset"].reshape(n) if tensordict is not None else torch.ones(n, dtype=torch.bool)
        seeds = tensordict["episode_seed"].reshape(n) if tensordict is not None else torch.zeros(n)
        for i in torch.nonzero(mask).reshape(-1).tolist():
            self._episodes[i] = (int(seeds[i]), [])
            RECORDED.append(self._episodes[i])
        return super()._reset(tensordict, **kwargs)

    def _step(self, tensordict):
        actions = tensordict["action"].numpy()
        for i in np.flatnonzero(~(self._terminated | self._truncated)):
            self._episodes[i][1].append(actions[i].copy())
        return super()._step(tensordict)


RECORDED: list[tuple[int, list[np.ndarray]]] = []


def make_recording_env(
    num_envs: int, env_id: str, info_keys, outcome=None, gym_kwargs: dict | None = None, **kwargs
) -> RecordingGymEnv:
    """``make_gym_env``'s env, recording (the configs' ``make_env`` target for the recording rerun).

    Args:
        num_envs: the slots K.
        env_id: the gymnasium id.
        info_keys (Sequence[str]): the keys each step's ``info`` gives the run.
        outcome (dict | None): ``EpisodeOutcome``'s settings, or None.
        gym_kwargs: ``gymnasium.make``'s keyword arguments.
        **kwargs (Any): further ``gymnasium.make`` keyword arguments.

    Returns:
        The recording env.
    """
    return RecordingGymEnv(num_envs, env_id, info_keys, outcome, **dict(gym_kwargs or {}), **kwargs)


def training_episodes(robot: str, generations: int, batch: int, episodes: int, steps: int) -> list:
    """(reset seed, actions) of every episode of the timed generations of the 1-worker benchmark run,
    recorded in a rerun of it (the run is deterministic), so the bare loop can replay exactly the physics
    that training did. The first generation's ``episodes`` episodes come first, and are left out.

    Args:
        robot: the env config (``ant``, ``mujoco_humanoid``).
        generations: the run's generations.
        batch: the slot count K.
        episodes: episodes per worker and generation.
        steps: env steps per episode.

    Returns:
        [(reset seed, actions (steps, act_dim))] of the timed generations' episodes.
    """
    RECORDED.clear()
    extra = [f"env.task.make_env._target_={__name__}.make_recording_env"]
    training_rate(robot, 1, generations, str(batch), episodes, steps, extra)
    stepped = [(seed, np.stack(actions)) for seed, actions in RECORDED if actions]
    return stepped[episodes:]


class BareMujoco:
    """A MuJoCo robot's bare physics: gymnasium's reset (its seeded initial state), then each step the
    actions written to ``ctrl`` (MuJoCo clamps them to the actuators' range, as the env's clip does) and
    ``mj_step`` ``frame_skip`` times, nothing else.

    Args:
        robot: the env config of a MuJoCo robot (``mujoco_ant``).
    """

    def __init__(self, robot: str) -> None:
        import mujoco

        from qe.envs.mujoco import MujocoTask

        kwargs = dict(qe.envs.registry_kwargs(env_id(robot)))
        self._env = MujocoTask(**kwargs, terminate_when_unhealthy=False, max_episode_steps=10**9)
        inner = self._env.unwrapped
        self._model, self._data, self._skip = inner.model, inner.data, inner.frame_skip
        self._mj_step = mujoco.mj_step

    def reset(self, seed: int) -> None:
        """gymnasium's seeded reset of the robot.

        Args:
            seed: the episode's seed.
        """
        self._env.reset(seed=seed)

    def step(self, action: np.ndarray) -> None:
        """The action written to ``ctrl``, then ``mj_step`` ``frame_skip`` times.

        Args:
            action: the actions, (act_dim,).
        """
        self._data.ctrl[:] = action
        self._mj_step(self._model, self._data, nstep=self._skip)


@functools.cache
def env_id(robot: str) -> str:
    """The gymnasium id of the env config ``robot`` (``conf/env/<robot>.yaml``).

    Args:
        robot: the env config's name.

    Returns:
        The id (``qe/Ant-v0``).
    """
    with initialize_config_module("qe.conf", version_base="1.3"):
        return str(compose("config", overrides=[f"env={robot}"]).env.id)


def is_mujoco(robot: str) -> bool:
    """Whether the env config ``robot`` is one of gymnasium's MuJoCo robots.

    Args:
        robot: the env config's name.

    Returns:
        True for a MuJoCo robot.
    """
    return env_id(robot) in qe.envs.MUJOCO_IDS


def physics(robot: str):
    """The robot's bare physics loop, stepped as ``_bare_rate`` steps it.

    Args:
        robot: the env config's name.

    Returns:
        (BareMujoco | WalkerEnv): A ``BareMujoco``, or a ``WalkerEnv`` whose falls do not end episodes; each
            with ``reset(seed=)`` and ``step(action)``.
    """
    if is_mujoco(robot):
        return BareMujoco(robot)
    return WalkerEnv(robot, terminate_on_fall=False, max_steps=10**9)


def _bare_rate(robot: str, episodes: list[tuple[int, np.ndarray]], worlds: int = 1) -> float:
    """Bare physics rate replaying ``episodes``, ``worlds`` at a time in as many envs stepped in turn (as
    a worker steps its slots): ``worlds > 1`` measures what interleaving the worlds costs the physics."""
    torch.set_num_threads(1)
    loops = [physics(robot) for _ in range(worlds)]
    steps, seconds = 0, 0.0
    for start in range(0, len(episodes), worlds):
        part = episodes[start : start + worlds]
        batch = list(zip(loops[: len(part)], part, strict=True))
        for env, (seed, _) in batch:
            env.reset(seed=seed)
        t0 = time.perf_counter()
        for t in range(max(len(actions) for _, (_, actions) in batch)):
            for env, (_, actions) in batch:
                if t < len(actions):
                    env.step(actions[t])
        seconds += time.perf_counter() - t0
        steps += sum(len(actions) for _, (_, actions) in batch)
    return steps / seconds


def bare_rate(robot: str, cores: int, episodes: list[tuple[int, np.ndarray]], worlds: int = 1) -> float:
    """env.step rate summed over ``cores`` processes replaying ``episodes`` at the same time.

    Args:
        robot: the env config's name.
        cores: how many processes, one a core.
        episodes: [(reset seed, actions)] each process replays.
        worlds: the worlds stepped in turn in each process.

    Returns:
        Env steps/s, summed over the processes.
    """
    with mp.get_context("spawn").Pool(cores) as pool:
        return float(sum(pool.starmap(_bare_rate, [(robot, episodes, worlds)] * cores)))


def training_rate(
    robot: str, workers: int, generations: int, batch: str, episodes: int, steps: int, extra: list[str] = ()
) -> dict:
    """A population plus 2 centre episodes that give each worker ``episodes`` episodes, on ``batch``
    slots per worker (a number, or ``auto``): env steps/s and mean ``eval_balance`` over the generations
    after the first, bytes sent, peak RSS and the slot count.

    Args:
        robot: the env config's name.
        workers: the run's workers.
        generations: its generations, at least 2.
        batch: the slot count K per worker, or ``auto``.
        episodes: episodes per worker and generation.
        steps: env steps per episode.
        extra: further overrides.

    Returns:
        ``{"steps_per_s", "balance", "bytes_per_gen", "peak_rss_mib", "batch"}``.
    """
    torch.set_num_threads(1)  # one worker, one core: the same as the bare loop it is compared with
    population = episodes * workers - 2
    if is_mujoco(robot):  # gymnasium's switches: no early end, its time limit at ``steps``
        no_falls = ["+env.kwargs.terminate_when_unhealthy=false", f"+env.kwargs.max_episode_steps={steps}"]
    else:
        no_falls = ["+env.task.make_env.terminate_on_fall=false"]
    overrides = [
        "objective=es", f"env={robot}", f"workers={workers}", f"population={population}",
        f"generations={generations}", "center_episodes=2", "progress=false", "output.histogram=false",
        "logger=local", f"env.task.batch_size={batch}", *no_falls, f"env.task.max_steps={steps}", *extra,
    ]  # fmt: skip
    with initialize_config_module("qe.conf", version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    with tempfile.TemporaryDirectory() as run_dir:
        trainer = train(cfg, run_dir)
        rows = trainer.outputs.read_metrics()
    timed = rows[1:]
    steps, wall = rows[-1]["env_steps"] - rows[0]["env_steps"], rows[-1]["wall_s"] - rows[0]["wall_s"]
    rss_children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    rss_self = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {
        "steps_per_s": steps / wall,
        "balance": sum(r["eval_balance"] for r in timed) / len(timed),
        "bytes_per_gen": bytes_sent(trainer, workers) / max(len(rows), 1),
        "peak_rss_mib": max(rss_self, rss_children if workers > 1 else 0.0),
        "batch": trainer.task.batch_size,
    }


def null_physics_us_per_step(robot: str, generations: int, batch: int, episodes: int, steps: int) -> float:
    """µs per env step of 1-worker training of a MuJoCo robot with ``mujoco.mj_step`` a no-op: what the
    rollout loop, the policy and the step's own Python cost beside the physics.

    Args:
        robot: the env config of a MuJoCo robot.
        generations: the run's generations.
        batch: the slot count K.
        episodes: episodes per worker and generation.
        steps: env steps per episode.

    Returns:
        The µs per env step.
    """
    import mujoco

    real = mujoco.mj_step
    mujoco.mj_step = lambda *args, **kwargs: None  # bound by each env as it is made, inside the run
    try:
        rate = training_rate(robot, 1, generations, str(batch), episodes, steps)["steps_per_s"]
    finally:
        mujoco.mj_step = real
    return 1e6 / rate


def bytes_sent(trainer, workers: int) -> float:
    """What all ranks sent: rank 0's count (its gathers, padded like every rank's, and its work claims)
    times the number of ranks.

    Args:
        trainer (Trainer): rank 0's trainer, after its run.
        workers: the number of ranks.

    Returns:
        The bytes; 0 for a run of one process.
    """
    context = trainer.evaluator.context
    return 0.0 if context is None else float(context.bytes_sent * workers)


def paper_population_bytes(workers: int = 2, population: int = 10_000) -> float:
    """Bytes all ranks send in one P = 10,000 generation (deceptive point robot: 2-D BC, escaped).

    Args:
        workers: the run's workers.
        population: the offspring P.

    Returns:
        The bytes.
    """
    overrides = [
        "objective=quality_evolvability", "env=deceptive_point", f"workers={workers}",
        f"population={population}", "generations=1", "progress=false", "output.histogram=false",
    ]  # fmt: skip
    with initialize_config_module("qe.conf", version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    with tempfile.TemporaryDirectory() as run_dir:
        return bytes_sent(train(cfg, run_dir), workers)


def paper_update(repeats: int = 3) -> dict:
    """``paper_update_seconds`` in a fresh process, so that its peak RSS is its own.

    Args:
        repeats: the generations timed, the best of which counts.

    Returns:
        What ``paper_update_seconds`` returns.
    """
    with mp.get_context("spawn").Pool(1) as pool:
        return pool.apply(paper_update_seconds, (repeats,))


def paper_update_seconds(repeats: int = 3) -> dict:
    """Non-rollout time of one paper-scale generation on one core (fitness and BC drawn at random).

    Args:
        repeats: the generations timed, the best of which counts.

    Returns:
        ``{"update_s_paper": the best seconds, "rss_mib": this process's peak RSS}``.
    """
    torch.set_num_threads(1)
    p, d = 10_000, 82_193
    es = OpenES(lambda generator: torch.zeros(d), Sampling(population=p))  # the paper's σ, Adam and noise
    objectives = {"fitness": Fitness(), "evolvability": VarianceEvolvability(centered_bc_ranks=False)}
    selection = Selection(objectives, NSGA2Ranker(normalization="population", crowding=True))
    best = float("inf")
    for g in range(repeats):
        fitness, bc = torch.randn(p, dtype=torch.float64), torch.randn(p, 2, dtype=torch.float64)
        t0 = time.perf_counter()
        request = es.ask(g)
        episode_seeds(0, g, torch.arange(p))
        torch.rand(p, generator=generator(0, g, RECORD_STREAM))
        ev = Evaluation(indices=torch.arange(p), fitness=fitness, bc=bc)
        es.tell(request, selection.utilities(ev), ev)
        population_metrics(ev)
        best = min(best, time.perf_counter() - t0)
    return {"update_s_paper": best, "rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def robot_figures(robot: str, args) -> dict:
    """Training and bare rates of one robot, keyed ``{robot}_…``. The first 1-worker run picks K (with
    ``--batch auto``); then ``--rounds`` rounds each time training on 1 and 2 workers with that K and the
    bare loop on 1 and 2 cores, and each rate is the best of its rounds (noise only slows a run).

    Args:
        robot: the env config's name.
        args (argparse.Namespace): the parsed command line.

    Returns:
        {``<robot>_<figure>``: value}.
    """
    first = training_rate(robot, 1, args.generations, args.batch, args.episodes, args.steps)
    k = first["batch"]
    episodes = training_episodes(robot, args.generations, k, args.episodes, args.steps)
    runs, bare = {1: [first], 2: []}, {1: [], 2: []}
    for round_ in range(args.rounds):
        for workers in (1, 2):
            if round_ or workers == 2:  # round 0's 1-worker run is `first`
                runs[workers].append(
                    training_rate(robot, workers, args.generations, str(k), args.episodes, args.steps)
                )
            bare[workers].append(bare_rate(robot, workers, episodes))
    one, two = (max(runs[w], key=lambda run: run["steps_per_s"]) for w in (1, 2))
    bare1, bare2 = max(bare[1]), max(bare[2])
    peak_rss = max(run["peak_rss_mib"] for run in (*runs[1], *runs[2]))
    random = [(seed, np.random.default_rng(seed).uniform(-1, 1, a.shape)) for seed, a in episodes]
    bare_random = bare_rate(robot, 1, random)
    bare_worlds = bare_rate(robot, 1, episodes, worlds=k)
    result = {
        "batch": k,
        "train_1w_steps_per_s": round(one["steps_per_s"], 1),
        "train_2w_steps_per_s": round(two["steps_per_s"], 1),
        "bare_1core_steps_per_s": round(bare1, 1),
        "bare_2core_steps_per_s": round(bare2, 1),
        "bare_1core_random_actions_steps_per_s": round(bare_random, 1),
        "bare_1core_k_worlds_steps_per_s": round(bare_worlds, 1),
        "ratio_1w": round(one["steps_per_s"] / bare1, 3),
        "ratio_2w": round(two["steps_per_s"] / bare2, 3),
        "ratio_1w_vs_random_actions": round(one["steps_per_s"] / bare_random, 3),
        "ratio_1w_vs_k_worlds": round(one["steps_per_s"] / bare_worlds, 3),
        "scaling_2w": round(two["steps_per_s"] / one["steps_per_s"], 3),
        "eval_balance_2w": round(two["balance"], 3),  # scaling_2w ≈ bare_scaling_2core × this
        "bare_scaling_2core": round(bare2 / bare1, 3),  # what the machine's 2 cores give the physics alone
        "peak_rss_mib": round(peak_rss, 1),
        "bytes_per_gen": int(two["bytes_per_gen"]),
    }
    if is_mujoco(robot):  # a step's cost: the bare physics + the loop's own (null physics) + the rest
        null = null_physics_us_per_step(robot, args.generations, k, args.episodes, args.steps)
        result["train_1w_us_per_step"] = round(1e6 / one["steps_per_s"], 1)
        result["bare_1core_us_per_step"] = round(1e6 / bare1, 1)
        result["null_physics_us_per_step"] = round(null, 1)
    for size in args.sweep:
        rate = training_rate(robot, 1, args.generations, str(size), args.episodes, args.steps)["steps_per_s"]
        result[f"ratio_1w_batch_{size}"] = round(rate / bare1, 3)
    return {f"{robot}_{key}": value for key, value in result.items()}


def main(argv: list[str] | None = None) -> dict:
    """The benchmark: ``robot_figures`` of each of ``--robots``, the paper-scale update and the bytes of a P =
    10,000 generation.

    Args:
        argv: the command line's arguments; None: ``sys.argv[1:]``.

    Returns:
        The JSON line's figures.
    """
    parser = argparse.ArgumentParser(prog="python -m qe.bench throughput")
    parser.add_argument("--robots", type=lambda text: text.split(","), default=["ant", "humanoid"])
    parser.add_argument("--batch", default="auto", help="env slots per worker: a number, or auto")
    parser.add_argument("--episodes", type=int, default=8, help="episodes per worker and generation")
    parser.add_argument("--generations", type=int, default=3, help="per run; the first is not timed")
    parser.add_argument("--steps", type=int, default=1000, help="env steps per episode (the env's limit)")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds of training and bare rates")
    parser.add_argument(
        "--sweep",
        type=lambda text: [int(k) for k in text.split(",")],
        default=[],
        help="also train with 1 worker and each of these slot counts, e.g. 1,2,4,8 (the same population)",
    )
    args = parser.parse_args(argv)
    if args.generations < 2:
        parser.error(f"--generations {args.generations}: at least 2 (the first is not timed)")
    robots = {robot: robot_figures(robot, args) for robot in args.robots}
    update = paper_update()
    result = {
        "ratio_1w": min(r[f"{robot}_ratio_1w"] for robot, r in robots.items()),
        "scaling_2w": min(r[f"{robot}_scaling_2w"] for robot, r in robots.items()),
        "update_s_paper": round(update["update_s_paper"], 3),
        "peak_rss_mib": max(r[f"{robot}_peak_rss_mib"] for robot, r in robots.items()),
        "update_rss_mib": round(update["rss_mib"], 1),
        "bytes_per_gen_p10000": int(paper_population_bytes()),
    }
    for figures in robots.values():
        result.update(figures)
    for key, value in result.items():
        print(f"{key:46s} {value}")
    print(json.dumps(result))
    return result
