"""Environment tasks stepped wholly on one device: ``EnvTask`` with its episodes run by ``DeviceEpisodes``."""

from __future__ import annotations

from collections.abc import Callable, Sequence

from torchrl.envs import EnvBase

from qe import checks
from qe.evaluation.device import DeviceEpisodes

from .env import EnvTask


class DeviceEnvTask(EnvTask):
    """``EnvTask`` on an env whose worlds, task quantities and outputs live on a torch device
    (``qe.envs.warp.WarpEnv``): the policies run there too, N offspring as one batched product a layer
    (``DeviceEpisodes``), so no observation or action crosses to the host per step. The observation
    statistics, their recording and everything else are ``EnvTask``'s.

    Args:
        make_env: ``make_env(N)`` returns the env of N slots (``qe.envs.warp.make_warp_env``, partially
            applied).
        policy: ``MLPPolicy``'s settings; None: the paper's 2 × 256 tanh MLP.
        max_steps: The most env steps of an episode, at least 1 (the robots' 1000).
        batch_size: N, the worlds a wave runs in, an integer at least 1 (on a GPU thousands; the whole
            population in one wave where it fits).
        obs_record_prob: The probability that an episode records its observations, in [0, 1] (the paper's
            0.01).
        extra_keys: The env's reports kept per episode as extras.
        obs_norm: ``ObsNormalizer``'s settings; None: its defaults.

    Raises:
        ValueError: A setting that is not allowed (``auto`` among them: the device's rate is not a core's).
    """

    def __init__(
        self,
        make_env: Callable[[int], EnvBase],
        policy: dict | None = None,
        max_steps: int = 1000,
        batch_size: int = 1024,
        obs_record_prob: float = 0.01,
        extra_keys: Sequence[str] = (),
        obs_norm: dict | None = None,
    ) -> None:
        if not (checks.is_integer(batch_size) and batch_size >= 1):
            raise checks.refuse("batch_size", batch_size, "an integer >= 1 (a wave's worlds on the device)")
        super().__init__(make_env, policy, max_steps, batch_size, obs_record_prob, extra_keys, obs_norm)

    episodes = DeviceEpisodes  # waves of N on the device (``EnvTask.evaluate`` runs it)
    memory_items = ("the task's host copies of a wave's results", "env.task.batch_size")

    def memory_bytes(self) -> int:
        """What a wave keeps on the host (its results and observation sums); the policies' parameters and
        the worlds live on the device.

        Returns:
            N × (2 × obs_dim × 8 + 64) bytes.
        """
        return self.batch_size * (2 * self.policy.obs_dim * 8 + 64)
