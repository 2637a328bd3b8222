"""``python -m qe.render <run dir or checkpoint.pt>``: a GIF of the run's centre policy μ.

Rebuilds the run's env and policy from its ``.hydra/config.yaml``, normalises observations with the
checkpoint's statistics, and records frames with pybullet's software renderer (no display needed),
walls included. Works for the gymnasium-id envs (the PyBullet robots, ``env=gym``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from hydra.utils import instantiate
from omegaconf import OmegaConf
from PIL import Image

import envs  # noqa: F401  (registers the gymnasium ids)
from qe.meta import best_center
from qe.policy import one_blas_thread
from qe.trainer import task_state


def locate(path: Path) -> tuple[Path, Path]:
    """(checkpoint, run directory) from either of them."""
    path = Path(path)
    ckpt = path / "checkpoint.pt" if path.is_dir() else path
    if not ckpt.exists():
        raise SystemExit(f"error: no checkpoint at {ckpt}")
    return ckpt, ckpt.parent


def render_policy(run: Path, out: Path, seed: int = 0, frame_every: int = 10, max_steps: int = 1000) -> dict:
    ckpt_path, run_dir = locate(run)
    cfg = OmegaConf.load(run_dir / ".hydra" / "config.yaml")
    if "id" not in cfg.env:
        raise SystemExit(f"error: env {cfg.env.name!r} has no gymnasium id to render (robot and gym envs do)")
    state = torch.load(ckpt_path, weights_only=True)
    cfg.env.task.batch_size = 1  # the policy and its sizes, without the run's env slots
    task = instantiate(cfg.env.task)
    task.load_state_dict(task_state(state))
    norm = task.obs_norm
    mean, std = norm.frozen()
    policy = task.policy.bind(1)  # the centre, loaded once, computed as in training
    policy.load(np.arange(1), best_center(state)[None])
    env = gym.make(cfg.env.id, render_mode="rgb_array")
    obs, info = env.reset(seed=seed)
    frames = [env.render()]
    with one_blas_thread():
        for t in range(max_steps):
            o = norm.normalize(torch.as_tensor(obs, dtype=torch.float32)[None], mean, std)
            action = policy(o)[0].numpy().copy()
            obs, _, terminated, truncated, info = env.step(action)
            if (t + 1) % frame_every == 0:
                frames.append(env.render())
            if terminated or truncated:
                break
    frames.append(env.render())
    env.close()
    images = [Image.fromarray(np.asarray(f)) for f in frames]
    out.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(
        out, save_all=True, append_images=images[1:], duration=int(1000 * 0.0165 * frame_every), loop=0
    )
    images[len(images) // 2].save(out.with_suffix(".png"))
    return {
        "gif": str(out),
        "frame": str(out.with_suffix(".png")),
        "steps": t + 1,
        "fitness": float(info["fitness"]),
        "frames": len(images),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m qe.render", description=__doc__)
    parser.add_argument("run", type=Path, help="a run directory or its checkpoint.pt")
    parser.add_argument("--out", type=Path, default=None, help="GIF path (default: <run dir>/policy.gif)")
    parser.add_argument("--seed", type=int, default=0, help="episode seed")
    parser.add_argument("--frame-every", type=int, default=10, help="env steps between frames")
    parser.add_argument("--max-steps", type=int, default=1000)
    args = parser.parse_args(argv)
    _, run_dir = locate(args.run)
    out = args.out or run_dir / "policy.gif"
    result = render_policy(args.run, out, args.seed, args.frame_every, args.max_steps)
    print(
        f"wrote {result['gif']} ({result['frames']} frames, {result['steps']} steps, "
        f"fitness {result['fitness']:.3f}) and {result['frame']}"
    )


if __name__ == "__main__":
    main()
