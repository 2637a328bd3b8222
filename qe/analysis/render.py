"""``python -m qe.analysis.render <run dir or checkpoint.pt>``: a GIF of the run's centre policy μ.

Reads plain values from the run's ``.hydra/config.yaml`` (the env's gymnasium id, the policy's sizes,
the observation clip) and builds nothing its config names (``qe.analysis.trust``): the env is made by its
id, which must be registered (the project's ids, or one named by ``--trust``), the policy is this
project's MLP, and observations are normalised with the checkpoint's statistics. Frames come from
pybullet's software renderer (no display needed), walls included. Works for the gymnasium-id envs (the
PyBullet robots, ``env=gym``). A run of an archive of policies (the ME-ES methods) shows any elite:
``--cell N`` (the archive's cell number, as ``parent_cell`` in metrics.jsonl) or ``--best`` (the elite
of the best return, which is also the checkpoint's centre).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from gymnasium.envs.registration import load_env_creator
from omegaconf import OmegaConf
from PIL import Image

import qe.envs  # noqa: F401  (registers the gymnasium ids)
from qe.evaluation.obs_norm import ObsNormalizer
from qe.evaluation.policy import BoundPolicy, MLPPolicy
from qe.run.files import UnsafeFile, read_yaml, write_atomic
from qe.run.outputs import CheckpointError, read_checkpoint

from .runs import BadRun, plain_value
from .trust import UntrustedConfig


def locate(path: Path) -> tuple[Path, Path]:
    """(checkpoint, run directory) from either of them.

    Args:
        path: a run directory or its checkpoint file.

    Returns:
        (the checkpoint's path, the run directory).

    Raises:
        SystemExit: no checkpoint there, in one line.
    """
    path = Path(path)
    ckpt = path / "checkpoint.pt" if path.is_dir() else path
    if not ckpt.exists():
        raise SystemExit(f"error: no checkpoint at {ckpt}")
    return ckpt, ckpt.parent


def run_config(run_dir: Path) -> dict:
    """The run's ``.hydra/config.yaml`` as a plain, unresolved mapping, read as untrusted data
    (``qe.run.files.read_yaml``: a bounded regular file without aliases).

    Args:
        run_dir: the run directory.

    Returns:
        The config.

    Raises:
        BadRun: a config that is not a mapping.
        UnsafeFile: a file that is not read.
    """
    path = run_dir / ".hydra" / "config.yaml"
    raw = OmegaConf.to_container(OmegaConf.create(read_yaml(path)), resolve=False)
    if not isinstance(raw, dict):
        raise BadRun(f"{path} does not hold a mapping")
    return raw


def env_id(cfg: dict, trusted: tuple[str, ...] = ()) -> str:
    """The run's gymnasium id, refused unless it is registered here or trusted: an id of the form
    ``module:Name`` makes gymnasium import that module.

    Args:
        cfg: the run's plain config.
        trusted: further gymnasium ids the user trusts (``--trust``).

    Returns:
        The id.

    Raises:
        UntrustedConfig: an id neither registered nor trusted.
        BadRun: an ``env.id`` that is not a string.
        SystemExit: an env without an id, or one that renders no images, in one line.
    """
    value = plain_value(cfg, "env.id")
    if value is None:
        name = plain_value(cfg, "env.name") or "?"
        raise SystemExit(f"error: env {name!r} has no gymnasium id to render (robot and gym envs do)")
    if not isinstance(value, str):
        raise BadRun(f"env.id={value!r} in the run's config is not a gymnasium id")
    if str(value) not in gym.registry and str(value) not in trusted:
        raise UntrustedConfig(
            f"env.id={value!r} is not a gymnasium id registered here, so it is not made from a run "
            f"directory (an id naming a module imports it); if you trust it, pass --trust {value}"
        )
    creator = load_env_creator(gym.spec(str(value)).entry_point)
    modes = getattr(creator, "metadata", {}).get("render_modes", [])
    if "rgb_array" not in modes:
        raise SystemExit(f"error: env {value!r} does not render images (its render modes: {modes})")
    return str(value)


def elite(state: dict, cell: int | None, best: bool) -> tuple[torch.Tensor, str]:
    """(θ, what it is) of the archive's elite in ``cell`` or of its best return (``best``).

    Args:
        state: the run's checkpoint.
        cell: the archive's cell number; None with ``best``.
        best: whether to take the elite of the best return.

    Returns:
        (θ, a (D,) tensor; "cell N, return R").

    Raises:
        BadRun: an archive without a finite objective per cell.
        SystemExit: a run without an archive, or a cell the archive does not fill, in one line.
    """
    saved = state.get("strategy", {}).get("archive")
    if saved is None:
        raise SystemExit(
            "error: --cell and --best need a run with an archive of policies (the ME-ES methods)"
        )
    index, objective = saved.get("index"), saved.get("objective")
    ok = isinstance(index, torch.Tensor) and isinstance(objective, torch.Tensor) and index.ndim == 1
    if not ok or objective.shape != index.shape or not objective.isfinite().all():
        raise BadRun("the checkpoint's archive has no finite objective per elite's cell index")
    index = index.tolist()
    if best:
        row = int(torch.argmax(objective))
    elif cell in index:
        row = index.index(cell)
    else:
        raise SystemExit(
            f"error: --cell {cell} is not allowed; the archive's {len(index)} elites are in cells "
            f"{index[:8]}{' ...' if len(index) > 8 else ''}"
        )
    return saved["solution"][row], f"cell {index[row]}, return {float(objective[row]):.3f}"


def centre_policy(
    cfg: dict, state: dict, obs_dim: int, act_dim: int, center: torch.Tensor | None = None
) -> tuple:
    """The run's policy shape from the config's plain values, its centre (or ``center``) loaded (as in
    training), and the run's observation normaliser with the checkpoint's statistics; each value checked
    before anything is allocated by it (``BadRun``).

    Args:
        cfg: the run's plain config.
        state: the run's checkpoint.
        obs_dim: the env's observation length.
        act_dim: the env's action length.
        center: the parameters to load; None: the checkpoint's centre.

    Returns:
        (the ``BoundPolicy`` of one slot, the ``ObsNormalizer``).

    Raises:
        BadRun: a config value or a checkpoint entry of the wrong kind or shape.
        SystemExit: a config without the policy's sizes, or a centre of another size, in one line.
    """
    sizes = plain_value(cfg, "env.task.policy")
    sizes = sizes if isinstance(sizes, dict) else {}
    missing = [k for k in ("hidden", "activation") if k not in sizes]
    if missing:
        raise SystemExit(f"error: the run's config has no env.task.policy.{missing[0]}")
    hidden = sizes["hidden"]
    if not isinstance(hidden, list) or not isinstance(sizes["activation"], str):
        raise BadRun(f"env.task.policy in the run's config is not layer sizes and an activation: {sizes}")
    try:
        policy = MLPPolicy(obs_dim, act_dim, hidden, sizes["activation"], 1.0)  # the scale: θ0 only
    except ValueError as err:
        raise BadRun(f"env.task.policy in the run's config: {err}") from None
    center = state.get("center") if center is None else center
    if not isinstance(center, torch.Tensor) or not center.is_floating_point():
        raise BadRun("the checkpoint holds no centre (a tensor of parameters)")
    if center.numel() != policy.num_params:
        raise SystemExit(
            f"error: the checkpoint's centre has {center.numel()} parameters, but the config's policy "
            f"({policy.sizes}) has {policy.num_params}"
        )
    bound = policy.bind(1)  # the centre, loaded once, computed as in training
    bound.load(np.arange(1), center[None])
    given = plain_value(cfg, "obs_norm")
    norm_cfg = {k: given[k] for k in ("clip", "min_var") if k in given} if isinstance(given, dict) else {}
    if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in norm_cfg.values()):
        raise BadRun(f"obs_norm in the run's config is not numbers: {norm_cfg}")
    norm = ObsNormalizer(obs_dim, **{k: float(v) for k, v in norm_cfg.items()})
    saved = (state.get("task") or {}).get("obs_norm") if isinstance(state.get("task"), dict) else None
    fields = ("sum", "sumsq", "count")
    if not isinstance(saved, dict) or not all(isinstance(saved.get(k), torch.Tensor) for k in fields):
        raise BadRun("the checkpoint holds no observation statistics (task.obs_norm)")
    if saved["sum"].shape != (obs_dim,) or saved["sumsq"].shape != (obs_dim,) or saved["count"].numel() != 1:
        raise BadRun(
            f"the checkpoint's observation statistics are for {tuple(saved['sum'].shape)} observations; "
            f"env {plain_value(cfg, 'env.id')!r} gives ({obs_dim},)"
        )
    norm.load_state_dict(saved)
    return bound, norm


def episode_frames(
    env: gym.Env, policy: BoundPolicy, norm: ObsNormalizer, seed: int, frame_every: int, max_steps: int
) -> tuple[list, int, float]:
    """One episode of ``policy`` in ``env``, its observations normalised by ``norm``'s frozen statistics,
    rendered at its start, every ``frame_every`` steps and at its end.

    Args:
        env: a gymnasium env made with ``render_mode="rgb_array"``; closed at the end.
        policy: the bound policy (one slot), as in training.
        norm: the run's observation normaliser.
        seed: the episode's seed.
        frame_every: env steps between frames.
        max_steps: the most env steps rendered.

    Returns:
        (the frames as images, the episode's steps, its fitness).
    """
    mean, std = norm.frozen()
    obs, info = env.reset(seed=seed)
    frames = [env.render()]
    for t in range(max_steps):
        o = norm.normalize(torch.as_tensor(obs, dtype=torch.float32)[None], mean, std)
        obs, _, terminated, truncated, info = env.step(policy(o)[0].numpy().copy())
        if (t + 1) % frame_every == 0:
            frames.append(env.render())
        if terminated or truncated:
            break
    frames.append(env.render())
    env.close()
    return [Image.fromarray(np.asarray(f)) for f in frames], t + 1, float(info["fitness"])


def write_animation(frames: list, out: Path, frame_every: int) -> None:
    """``frames`` as a GIF at ``out`` (at the env's 0.0165 s a step) and its middle frame as a PNG beside
    it, each written atomically and never through a link.

    Args:
        frames: the images.
        out: the GIF's path; the PNG is the same path with ``.png``.
        frame_every: env steps between frames.
    """
    duration = int(1000 * 0.0165 * frame_every)
    gif = {"format": "GIF", "save_all": True, "append_images": frames[1:], "duration": duration, "loop": 0}
    write_atomic(out, out.parent, lambda p: frames[0].save(p, **gif))
    frame = frames[len(frames) // 2]
    write_atomic(out.with_suffix(".png"), out.parent, lambda p: frame.save(p, format="PNG"))


def render_policy(
    run: Path,
    out: Path,
    seed: int = 0,
    frame_every: int = 10,
    max_steps: int = 1000,
    trusted: tuple[str, ...] = (),
    cell: int | None = None,
    best: bool = False,
) -> dict:
    """Renders one episode of the run's centre (or an elite) and writes it as a GIF, with its middle frame as
    a PNG beside it.

    Args:
        run: a run directory or its checkpoint file.
        out: the GIF's path; the PNG is the same path with ``.png``.
        seed: the episode's seed.
        frame_every: env steps between frames.
        max_steps: the most env steps rendered.
        trusted: further gymnasium ids the user trusts (``--trust``).
        cell: the archive's cell whose elite is shown; None: the centre (or ``best``).
        best: whether to show the archive's elite of the best return.

    Returns:
        ``{"gif", "frame", "steps", "fitness", "frames", "policy"}``: the files, the episode's length and
            fitness, the frames written and what was shown.

    Raises:
        UntrustedConfig: an env id neither registered nor trusted.
        UnsafeFile: a file that is not read, or a link where an output goes.
        BadRun: a config value or a checkpoint entry of the wrong kind.
        CheckpointError: a checkpoint that is damaged or of another format.
    """
    ckpt_path, run_dir = locate(run)
    cfg = run_config(run_dir)
    state = read_checkpoint(ckpt_path)  # a regular file of stored records, its format and digest checked
    theta, shown = elite(state, cell, best) if cell is not None or best else (None, "the centre")
    env = gym.make(env_id(cfg, trusted), render_mode="rgb_array")
    dims = env.observation_space.shape[0], env.action_space.shape[0]
    policy, norm = centre_policy(cfg, state, *dims, theta)
    frames, steps, fitness = episode_frames(env, policy, norm, seed, frame_every, max_steps)
    write_animation(frames, out, frame_every)
    return {
        "gif": str(out),
        "frame": str(out.with_suffix(".png")),
        "steps": steps,
        "fitness": fitness,
        "frames": len(frames),
        "policy": shown,
    }


def main(argv: list[str] | None = None) -> None:
    """The ``qe-render`` command: ``render_policy`` of the run given, each refusal one line and exit 2.

    Args:
        argv: the command line's arguments; None: ``sys.argv[1:]``.
    """
    parser = argparse.ArgumentParser(prog="python -m qe.analysis.render", description=__doc__)
    parser.add_argument("run", type=Path, help="a run directory or its checkpoint.pt")
    parser.add_argument("--out", type=Path, default=None, help="GIF path (default: <run dir>/policy.gif)")
    parser.add_argument("--seed", type=int, default=0, help="episode seed")
    parser.add_argument("--frame-every", type=int, default=10, help="env steps between frames")
    parser.add_argument("--max-steps", type=int, default=1000)
    parser.add_argument(
        "--trust", action="append", default=[], metavar="ID", help="a gymnasium id of yours the run may name"
    )
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--cell", type=int, help="an archive run's elite in this cell (parent_cell's numbers)")
    which.add_argument("--best", action="store_true", help="an archive run's elite of the best return")
    args = parser.parse_args(argv)
    _, run_dir = locate(args.run)
    out = args.out or run_dir / ("policy.gif" if args.cell is None else f"cell_{args.cell}.gif")
    try:
        result = render_policy(
            args.run,
            out,
            args.seed,
            args.frame_every,
            args.max_steps,
            tuple(args.trust),
            args.cell,
            args.best,
        )
    except (UntrustedConfig, UnsafeFile, BadRun, CheckpointError) as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    print(
        f"wrote {result['gif']} ({result['policy']}: {result['frames']} frames, {result['steps']} steps, "
        f"fitness {result['fitness']:.3f}) and {result['frame']}"
    )


if __name__ == "__main__":
    main()
