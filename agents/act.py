"""A trained SB3 policy's deterministic action, as ``policy.predict`` computes it, 2–3× faster.

``policy.predict(obs, deterministic=True)`` checks and reshapes the observation, switches the
policy to evaluation mode, and for PPO's ``ActorCriticPolicy`` builds a Gaussian distribution only
to return its mean: 240–340 µs a call for the shipped models on this project's machine, against
84–200 µs for the same forward pass alone (``docs/benchmarks.md``, "Evaluating a trained model"). A
whole UDDS is 13,690 sequential calls, so evaluations and the learning curves of Cycle-v0 spent
most of their time there. :class:`DeterministicActor` runs the forward pass directly:

* an ``ActorCriticPolicy`` whose action distribution is a diagonal Gaussian (PPO, and the
  evolution strategy's policies): the mean, ``action_net(forward_actor(features(obs)))``, the very
  tensor SB3's distribution would return as its mode;
* any other policy (SAC's and TD3's actors, gSDE): SB3's own ``_predict(obs, deterministic=True)``.

Then, as ``predict``, a squashing policy's action is unscaled to the box and any other is clipped
to it. The actions are bit-identical to ``predict``'s (``tests/test_act.py`` checks PPO, SAC,
TD3 and an evolution-strategy policy on random and boundary observations).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["DeterministicActor"]


class DeterministicActor:
    """``actor(obs)`` = ``policy.predict(obs, deterministic=True)[0]`` for a 2-D batch ``(n, n_obs)``."""

    def __init__(self, policy: Any) -> None:
        """Wrap an SB3 policy with a ``Box`` action space (put in evaluation mode once, here)."""
        import torch
        from stable_baselines3.common.distributions import DiagGaussianDistribution
        from stable_baselines3.common.policies import ActorCriticPolicy, BaseModel

        self.policy = policy
        self._torch = torch
        self._features = BaseModel.extract_features  # what get_distribution calls (super()'s)
        policy.set_training_mode(False)
        # The exact class: SquashedDiagGaussianDistribution, a subclass, applies a tanh to the mean.
        self._mean_only = (
            isinstance(policy, ActorCriticPolicy) and type(policy.action_dist) is DiagGaussianDistribution
        )
        self._shape = tuple(policy.observation_space.shape)
        self._act_shape = tuple(policy.action_space.shape)
        self._low, self._high = policy.action_space.low, policy.action_space.high

    def _forward(self, x: Any) -> Any:
        p = self.policy
        if self._mean_only:
            features = self._features(p, x, p.pi_features_extractor)
            return p.action_net(p.mlp_extractor.forward_actor(features))
        return p._predict(x, deterministic=True)

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        """Actions ``(n, n_act)`` for observations ``(n, *observation_space.shape)``."""
        obs = np.asarray(observation)
        if obs.shape[1:] != self._shape:
            raise ValueError(
                f"observation must have shape (n, {', '.join(map(str, self._shape))}), got {obs.shape}"
            )
        with self._torch.no_grad():
            actions = self._forward(self._torch.as_tensor(obs, device=self.policy.device))
        out = actions.cpu().numpy().reshape((-1, *self._act_shape))
        if self.policy.squash_output:
            return np.asarray(self.policy.unscale_action(out))
        return np.clip(out, self._low, self._high)
