"""Evolution strategies: a deterministic MLP policy trained from scratch on the native vector env.

``cvpst train --algo es`` (config ``es.yml``) trains the policy by the evolution strategy of
Salimans et al. (2017, "Evolution Strategies as a Scalable Alternative to Reinforcement
Learning"): each generation perturbs the policy's parameters θ along ``pairs`` antithetic Gaussian
directions θ ± σε (σ constant, or shrinking to ``sigma_final`` over the run: :func:`noise_scale`),
drives every perturbed policy through the same episodes in one native vector
env (one car per policy and episode: :class:`~cvpst_gym.envs.vector_env.CVPSTVectorEnv`), ranks
their undiscounted returns (centred ranks in [-0.5, 0.5]), and moves θ with Adam along

    g = Σᵢ (rank(θ + σεᵢ) − rank(θ − σεᵢ)) εᵢ / (2 · pairs · σ) − weight_decay · θ.

Why an evolution strategy here: PPO optimises a stochastic policy's discounted return. On
EcoAccel the discount pays for arriving early (progress is worth more the sooner it comes), so
PPO drives the fast, fuel-hungry end of the fuel-vs-time front however the reward is weighted
(``docs/results.md``). An evolution strategy scores the deterministic policy on the undiscounted
return of whole episodes, which is exactly what the evaluation measures, and explores in parameter
space, from a start at half throttle. Each generation is a few hundred cars stepped together by
the compiled vector env, so a million env steps take seconds.

The episodes of a generation: the task's nominal start (the registered default, with the training
reward: ``nominal_episode``) and ``episodes`` episodes drawn from the training ``env_kwargs``
(``randomize`` ranges, random cycle windows), with the same draws for every member of the
population (common random numbers; new draws each generation). The fitness is the mean return over
them.

A section may set ``env_wrapper: agents.setpoint.EngineSpeedWrapper``: the policy's first action is
then a target engine speed, turned into the env's rate action by the ratio controller of
:mod:`agents.setpoint` (in the population's rollouts, the evaluations and ``cvpst evaluate``, which
reads it from the run's ``action_map``). No residual: the policy is trained from scratch.

The policy is stable-baselines3's ``ActorCriticPolicy`` (``MlpPolicy``: a tanh MLP of
``policy_kwargs.net_arch`` and a linear output; its value head is not trained; ``policy_kwargs.symlog``,
a list of observation entries, appends their symlog in physical units to its input:
:mod:`agents.features`), saved with SB3's
``policy.save``: ``ActorCriticPolicy.load(path)`` reads a model, and ``cvpst evaluate --agents
es:PATH`` evaluates its deterministic action (the Gaussian's mean clipped to the box) as it does
PPO's. The observation is not normalised (the env scales it to [-1, 1]). The population's actions
are computed here from the flat parameter vector in NumPy (float64); the saved policy computes in
torch (float32), and the evaluation, the choice of the best model and every reported number use
the saved policy.

A run directory has the layout of the SB3 runs (:mod:`agents.train`): ``config.yml`` (``algo:
es``), ``versions.json``, ``checkpoints/es_<steps>_steps.zip`` with ``es_state_<steps>_steps.npz``
beside each (θ, Adam's moments, the generator, the counters: ``--resume`` continues from them,
to the same numbers as an uninterrupted run), ``best_model.zip`` (the best evaluation of the
registered default task, deterministic, every ``--eval-freq`` steps, as SB3's ``EvalCallback``),
``final_model.zip`` and ``progress.csv`` (one row per generation, rewritten every
:data:`PROGRESS_EVERY_S` seconds while the run trains). Every file is written
atomically, a model and its state in one uninterruptible block (:mod:`cvpst_gym.atomic`). A
generation's update, evaluation, progress row and saves are one uninterruptible block too: a Ctrl-C
during its rollouts drops the generation, and ``interrupted_model.zip`` holds the state it started
from, so ``--resume`` from it, as from a checkpoint, ends with the numbers of an uninterrupted run
(tested). Steps are env steps of the population's cars.
"""

from __future__ import annotations

import copy
import json
import sys
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.algos import learning_rate
from cvpst_gym import atomic

__all__ = [
    "ES",
    "MLP",
    "es_state_path",
    "make_policy",
    "train_es",
]

DEFAULTS: dict[str, Any] = {  # one entry per key of ES_KEYS
    "pairs": 32,
    "sigma": 0.02,
    "sigma_final": None,
    "learning_rate": 0.01,
    "weight_decay": 0.005,
    "episodes": 1,
    "nominal_episode": True,
    "policy_kwargs": {"net_arch": [32, 32]},
}
"""The values of the ES keys (:data:`agents.algos.ES_KEYS`) a section leaves out."""
ADAM_BETAS = (0.9, 0.999)
ADAM_EPS = 1e-8


class ES:
    """The ``es`` algorithm as :func:`agents.algos.algo_class` hands it out: what loads its models."""

    @staticmethod
    def load(path: str | Path, device: str = "cpu", **_: Any) -> Any:
        """The saved policy (SB3's ``ActorCriticPolicy.load``)."""
        from stable_baselines3.common.policies import ActorCriticPolicy

        return ActorCriticPolicy.load(str(path), device=device)


@dataclass(frozen=True)
class MLP:
    """The actor of an ``MlpPolicy`` as one flat parameter vector, and its forward pass in NumPy.

    θ holds, layer by layer, the weights ``(n_in, n_out)`` then the biases; hidden layers apply
    tanh, the output is linear (the Gaussian's mean). :meth:`to_policy` and :meth:`from_policy`
    convert to and from SB3's ``ActorCriticPolicy`` (torch's weights are ``(n_out, n_in)``).
    """

    sizes: tuple[int, ...]
    """Units per layer, the observation first and the action last."""

    @property
    def shapes(self) -> list[tuple[int, ...]]:
        """The shape of each parameter block, in θ's order."""
        out: list[tuple[int, ...]] = []
        for a, b in zip(self.sizes[:-1], self.sizes[1:], strict=True):
            out += [(a, b), (b,)]
        return out

    @property
    def size(self) -> int:
        """The number of parameters."""
        return sum(int(np.prod(s)) for s in self.shapes)

    def blocks(self, theta: np.ndarray) -> list[np.ndarray]:
        """θ ``(n, size)`` as its blocks, each ``(n, *shape)`` (views)."""
        out, o = [], 0
        for s in self.shapes:
            z = int(np.prod(s))
            out.append(theta[:, o : o + z].reshape((theta.shape[0], *s)))
            o += z
        return out

    def init(self, rng: np.random.Generator) -> np.ndarray:
        """A start θ: weights N(0, 1/n_in) (the output layer's scaled by 0.1), biases 0."""
        theta = np.zeros(self.size)
        o, last = 0, len(self.shapes) - 2
        for k, s in enumerate(self.shapes):
            z = int(np.prod(s))
            if len(s) == 2:
                scale = (0.1 if k == last else 1.0) / np.sqrt(s[0])
                theta[o : o + z] = rng.standard_normal(z) * scale
            o += z
        return theta

    def act(self, theta: np.ndarray, obs: np.ndarray) -> np.ndarray:
        """Actions of policy ``theta[i]`` for observation ``obs[i]``, clipped to [-1, 1], float32."""
        blocks = self.blocks(theta)
        h = np.asarray(obs, dtype=np.float64)
        for k in range(0, len(blocks), 2):
            h = np.einsum("ni,nij->nj", h, blocks[k]) + blocks[k + 1]
            if k + 2 < len(blocks):
                h = np.tanh(h)
        return np.clip(h, -1.0, 1.0).astype(np.float32)

    def _layers(self, policy: Any) -> list[Any]:
        import torch

        linear = [m for m in policy.mlp_extractor.policy_net if isinstance(m, torch.nn.Linear)]
        return [*linear, policy.action_net]

    def to_policy(self, theta: np.ndarray, policy: Any) -> Any:
        """Write θ into ``policy``'s actor (in place); returns ``policy``."""
        import torch

        blocks = self.blocks(theta[None, :])
        with torch.no_grad():
            for layer, w, b in zip(self._layers(policy), blocks[::2], blocks[1::2], strict=True):
                layer.weight.copy_(torch.as_tensor(w[0].T, dtype=layer.weight.dtype))
                layer.bias.copy_(torch.as_tensor(b[0], dtype=layer.bias.dtype))
        return policy

    def from_policy(self, policy: Any) -> np.ndarray:
        """θ of ``policy``'s actor."""
        parts = []
        for layer in self._layers(policy):
            parts += [layer.weight.detach().cpu().numpy().T.ravel(), layer.bias.detach().cpu().numpy()]
        return np.concatenate(parts).astype(np.float64)


def make_policy(
    observation_space: Any,
    action_space: Any,
    net_arch: list[int],
    features: dict[str, list[Any]] | None = None,
) -> Any:
    """SB3's ``ActorCriticPolicy`` with a tanh actor of ``net_arch`` (the value head: linear, unused).

    ``features`` (:func:`agents.features.symlog_spec`) makes the policy's input the observation with
    the symlog of those entries appended (:class:`agents.features.SymlogFeatures`); None: the
    observation itself.

    Torch initialises the layers from a fixed seed (the process's generator is left as it was): the
    actor's weights are always overwritten from θ, and the unused value head is then the same in
    every run, so two runs that reach the same θ save the same tensors (the zip's entry names still
    follow its temporary file's name).
    """
    import torch
    from stable_baselines3.common.policies import ActorCriticPolicy

    extractor: dict[str, Any] = {}
    if features is not None:
        from agents.features import SymlogFeatures

        extractor = {"features_extractor_class": SymlogFeatures, "features_extractor_kwargs": features}
    with torch.random.fork_rng(devices=[]):
        torch.default_generator.manual_seed(0)  # the CPU generator only, restored by fork_rng
        return ActorCriticPolicy(
            observation_space,
            action_space,
            lr_schedule=ActorCriticPolicy._dummy_schedule,
            net_arch={"pi": list(net_arch), "vf": []},
            activation_fn=torch.nn.Tanh,
            ortho_init=False,
            **extractor,
        )


def features_spec(env_id: str, cfg: dict[str, Any]) -> dict[str, list[Any]] | None:
    """The policy's symlog inputs (:func:`agents.features.symlog_spec`) on the training env's scaling.

    None without ``policy_kwargs.symlog``. The population's observations come from the training
    env, and the evaluations map theirs to its scaling (:mod:`agents.obs_map`), so one spec serves
    both.
    """
    names = settings(cfg)["policy_kwargs"].get("symlog")
    if names is None:
        return None
    from agents.features import symlog_spec
    from agents.obs_map import training_params

    return symlog_spec(training_params(env_id, cfg["env_kwargs"]), names)


def policy_input(features: dict[str, list[Any]] | None) -> Any:
    """``f(obs)``: the population's MLP input for scaled observations (the observation without features)."""
    if features is None:
        return lambda obs: obs
    from agents.features import symlog_features

    cols, half, centre = features["columns"], features["half"], features["centre"]
    return lambda obs: symlog_features(obs, cols, half, centre)


def input_size(n_obs: int, cfg: dict[str, Any]) -> int:
    """The MLP's input width: ``n_obs`` observation entries and one per ``policy_kwargs.symlog`` entry."""
    return int(n_obs) + len(settings(cfg)["policy_kwargs"].get("symlog") or ())


def _recorded_features(model: Any) -> dict[str, Any] | None:
    """The symlog inputs a loaded ES model was saved with (None: the observation alone)."""
    from agents.features import SymlogFeatures

    ext = getattr(model, "features_extractor", None)
    if not isinstance(ext, SymlogFeatures):
        return None
    return {"names": ext.names, "columns": ext.columns, "half": ext.half, "centre": ext.centre}


def es_state_path(model: str | Path) -> Path:
    """The optimiser state saved with a model: ``es_500_steps.zip`` → ``es_state_500_steps.npz``."""
    model = Path(model)
    stem = model.stem
    if stem.startswith("es_") and stem.endswith("_steps"):
        return model.with_name(f"es_state_{stem[3:]}.npz")
    return model.with_name(f"{stem.removesuffix('_model')}_state.npz")


def settings(cfg: dict[str, Any]) -> dict[str, Any]:
    """The ES settings of a resolved section, defaults filled (:data:`DEFAULTS`)."""
    out = {k: cfg.get(k, v) for k, v in DEFAULTS.items()}
    out["policy_kwargs"] = {**DEFAULTS["policy_kwargs"], **(cfg.get("policy_kwargs") or {})}
    return out


def check_settings(cfg: dict[str, Any], where: str) -> None:
    """``ValueError`` naming the key for a section ES cannot run (the numbers: :mod:`agents.hyperparams`)."""
    if cfg.get("normalize", False):
        raise ValueError(
            f"{where}: normalize must be false for es (the env scales its observation to [-1, 1]; "
            f"returns are ranked), got normalize={cfg['normalize']!r}"
        )
    if cfg.get("residual") is not None:
        raise ValueError(f"{where}: es trains from scratch, it takes no residual, got {cfg['residual']!r}")
    s = settings(cfg)
    arch = s["policy_kwargs"].get("net_arch")
    if not (
        isinstance(arch, list)
        and arch
        and all(isinstance(u, int) and not isinstance(u, bool) and u >= 1 for u in arch)
    ):
        raise ValueError(f"{where}: policy_kwargs.net_arch must be a list of integers >= 1, got {arch!r}")
    extra = sorted(set(s["policy_kwargs"]) - {"net_arch", "symlog"})
    if extra:
        raise ValueError(f"{where}: es's policy_kwargs may only set net_arch and symlog, got {extra}")
    symlog = s["policy_kwargs"].get("symlog")
    if symlog is not None and not (
        isinstance(symlog, list) and symlog and all(isinstance(n, str) for n in symlog)
    ):
        raise ValueError(
            f"{where}: policy_kwargs.symlog must be a non-empty list of observation entry names, "
            f"got symlog={symlog!r}"
        )
    if cfg.get("policy", "MlpPolicy") != "MlpPolicy":
        raise ValueError(f"{where}: es trains an MlpPolicy, got policy={cfg['policy']!r}")
    if s["sigma_final"] is not None and s["sigma_final"] > s["sigma"]:
        raise ValueError(
            f"{where}: sigma_final must be <= sigma (the noise shrinks over a run), got "
            f"sigma_final={s['sigma_final']!r} with sigma={s['sigma']!r}"
        )
    if not isinstance(s["nominal_episode"], bool):
        raise ValueError(f"{where}: nominal_episode must be true or false, got {s['nominal_episode']!r}")
    if s["episodes"] == 0 and not s["nominal_episode"]:
        raise ValueError(
            f"{where}: es needs an episode per generation: episodes must be >= 1 with nominal_episode false"
        )


def noise_scale(sigma: float, sigma_final: float | None, progress: float) -> float:
    """σ at ``progress`` (0 … 1) of the run: ``sigma``, or from it to ``sigma_final`` geometrically.

    The population scores the objective smoothed over σ: near a cliff (the redline's overspeed
    penalty) the smoothed optimum keeps a margin of the order of σ's effect, which a shrinking σ
    takes away at the end of a run.
    """
    if sigma_final is None:
        return float(sigma)
    return float(sigma) * (float(sigma_final) / float(sigma)) ** min(max(progress, 0.0), 1.0)


def _nominal_kwargs(env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The training env's keywords at the registered start: without the randomisation."""
    return {k: v for k, v in env_kwargs.items() if k != "randomize"}


class Population:
    """The cars of one generation: ``members`` policies × the generation's episodes, in vector envs.

    ``features`` (:func:`features_spec`; None: none) are the symlog inputs the policies' MLP reads
    beside the observation (:func:`policy_input`).
    """

    def __init__(
        self,
        env_id: str,
        env_kwargs: dict[str, Any],
        members: int,
        s: dict[str, Any],
        action_map: dict[str, Any] | None = None,
        features: dict[str, list[Any]] | None = None,
    ) -> None:
        import gymnasium as gym

        import cvpst_gym  # noqa: F401

        self.members = members
        self.k = int(s["episodes"])
        self.envs: list[tuple[Any, int, bool]] = []  # (env, episodes per member, drawn)
        if s["nominal_episode"]:
            kw = _nominal_kwargs(env_kwargs)
            env = gym.make_vec(env_id, num_envs=members, vectorization_mode="vector_entry_point", **kw)
            self.envs.append((env.unwrapped, 1, False))
        if self.k:
            n = members * self.k
            env = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **env_kwargs)
            self.envs.append((env.unwrapped, self.k, True))
        self.maps = [_action_map(action_map, env) for env, _, _ in self.envs]
        self.inputs = policy_input(features)
        first = self.envs[0][0]
        self.observation_space = first.single_observation_space
        self.action_space = first.single_action_space

    def returns(self, mlp: MLP, thetas: np.ndarray, seeds: list[int]) -> tuple[np.ndarray, int]:
        """Each policy's mean undiscounted return over the generation's episodes, and the env steps.

        ``seeds`` are the seeds of the ``episodes`` drawn episodes, the same for every member (the
        nominal episode is the registered start, seeded 0).
        """
        feed = self.inputs
        total = np.zeros(self.members)
        steps = count = 0
        for (env, per, drawn), amap in zip(self.envs, self.maps, strict=True):
            episode_seeds = [seeds[j] if drawn else 0 for _ in range(self.members) for j in range(per)]
            repeated = np.repeat(thetas, per, axis=0)
            act = lambda obs, th=repeated, m=amap: m(obs, mlp.act(th, feed(obs)))  # noqa: E731
            r, n = _rollout(env, act, episode_seeds)
            total += r.reshape(self.members, per).sum(axis=1)
            steps += n
            count += per
        return total / count, steps

    def close(self) -> None:
        """Close the envs."""
        for env, _, _ in self.envs:
            env.close()


def _action_map(spec: dict[str, Any] | None, env: Any) -> Any:
    """``f(obs, a)``: the env actions of policy actions ``a`` (``a`` itself without an action map).

    With the engine-speed action (:mod:`agents.setpoint`) ``a``'s first entry is a target engine
    speed, turned into the rate action on ``env``'s own observation.
    """
    if spec is None:
        return lambda obs, a: a
    from agents.setpoint import make_action_map

    return make_action_map(spec, env.params).compose


def _rollout(env: Any, act: Any, seeds: list[int]) -> tuple[np.ndarray, int]:
    """Every car of ``env`` from a reset seeded ``seeds[i]`` to its episode's end, ``act(obs)`` acting.

    Returns each car's undiscounted return and the env steps taken (a car's steps end with its
    episode; the vector env resets it on the next step, whose reward is not counted).
    """
    obs, _ = env.reset(seed=list(seeds))
    n = env.num_envs
    ret = np.zeros(n)
    live = np.ones(n, dtype=bool)
    steps = 0
    while live.any():
        obs, reward, term, trunc, _ = env.step(act(obs))
        ret[live] += reward[live]
        steps += int(live.sum())
        live &= ~(term | trunc)
    return ret, steps


def centred_ranks(x: np.ndarray) -> np.ndarray:
    """The ranks of ``x`` scaled to [-0.5, 0.5], ties given their mean rank: the fitness shaping of ES.

    Equal returns (actions saturated at the box's ends) get equal ranks, so an antithetic pair that
    ties contributes nothing to the step.
    """
    n = x.size
    order = np.argsort(x, kind="stable")
    ranks = np.empty(n)
    ranks[order] = np.arange(n, dtype=float)
    xs = x[order]
    first = 0
    for i in range(1, n + 1):
        if i == n or xs[i] != xs[first]:
            ranks[order[first:i]] = 0.5 * (first + i - 1)
            first = i
    return ranks / max(n - 1, 1) - 0.5


def es_gradient(fitness: np.ndarray, eps: np.ndarray, sigma: float) -> np.ndarray:
    """The ascent direction of the population's returns: Σ (rank(θ + σεᵢ) − rank(θ − σεᵢ)) εᵢ / (2 n σ).

    ``fitness`` holds the returns of θ + σεᵢ for the ``n`` rows of ``eps``, then those of θ − σεᵢ.
    """
    pairs = eps.shape[0]
    ranks = centred_ranks(fitness)
    return (ranks[:pairs] - ranks[pairs:]) @ eps / (2 * pairs * sigma)


@dataclass
class Optimizer:
    """θ, Adam's moments and the counters: everything a resumed run needs (:meth:`save`, :meth:`load`)."""

    theta: np.ndarray
    m: np.ndarray
    v: np.ndarray
    rng: np.random.Generator
    generation: int = 0
    timesteps: int = 0
    best: float = -np.inf
    """The best evaluation so far (mean return on the eval episodes)."""
    last_eval: int = 0
    """Steps at the last evaluation."""
    last_checkpoint: int = 0
    """Steps at the last checkpoint."""

    @classmethod
    def start(cls, theta: np.ndarray, rng: np.random.Generator) -> Optimizer:
        """A fresh optimiser at ``theta``."""
        return cls(theta, np.zeros_like(theta), np.zeros_like(theta), rng)

    def step(self, grad: np.ndarray, rate: float) -> None:
        """One Adam ascent step of size ``rate`` along ``grad``."""
        b1, b2 = ADAM_BETAS
        self.generation += 1
        self.m = b1 * self.m + (1.0 - b1) * grad
        self.v = b2 * self.v + (1.0 - b2) * grad * grad
        m_hat = self.m / (1.0 - b1**self.generation)
        v_hat = self.v / (1.0 - b2**self.generation)
        self.theta = self.theta + rate * m_hat / (np.sqrt(v_hat) + ADAM_EPS)

    def save(self, path: Path) -> None:
        """Write the state to ``path`` (.npz), atomically."""
        with atomic.replace_path(path) as tmp, tmp.open("wb") as fh:
            np.savez(
                fh, theta=self.theta, m=self.m, v=self.v, generation=self.generation,
                timesteps=self.timesteps, best=self.best, last_eval=self.last_eval,
                last_checkpoint=self.last_checkpoint, rng=json.dumps(self.rng.bit_generator.state),
            )  # fmt: skip

    @classmethod
    def load(cls, path: Path) -> Optimizer:
        """The state :meth:`save` wrote."""
        with np.load(path) as z:
            rng = np.random.default_rng()
            rng.bit_generator.state = json.loads(str(z["rng"]))
            return cls(
                theta=z["theta"], m=z["m"], v=z["v"], rng=rng, generation=int(z["generation"]),
                timesteps=int(z["timesteps"]), best=float(z["best"]), last_eval=int(z["last_eval"]),
                last_checkpoint=int(z["last_checkpoint"]),
            )  # fmt: skip


def policy_sizes(env_id: str, cfg: dict[str, Any]) -> tuple[int, ...]:
    """The MLP's layer sizes for ``env_id`` built with the section's ``env_kwargs``, which are checked here.

    The training and the evaluation envs are built once (one car each), so that keywords they
    refuse are one ``ValueError`` before the run directory is written.
    """
    import gymnasium as gym

    import cvpst_gym  # noqa: F401

    sizes: tuple[int, ...] = ()
    for key in ("env_kwargs", "eval_env_kwargs"):
        try:
            env = gym.make_vec(env_id, num_envs=1, vectorization_mode="vector_entry_point", **cfg[key])
        except TypeError as exc:  # an unknown keyword
            raise ValueError(f"{key} must be keywords of {env_id}'s env, got {cfg[key]!r} ({exc})") from None
        if not sizes:
            n_obs, n_act = env.single_observation_space.shape[0], env.single_action_space.shape[0]
            sizes = (input_size(n_obs, cfg), *settings(cfg)["policy_kwargs"]["net_arch"], int(n_act))
        env.close()
    features_spec(env_id, cfg)  # the symlog entries' names, before anything is written
    return sizes


def check_resume(path: Path, cfg: dict[str, Any], env_id: str) -> None:
    """A ``--resume`` of ``es`` must be one of its models with the optimiser state beside it, steps left.

    Its parameters must fit the section's ``net_arch`` and ``symlog`` inputs on ``env_id``, its
    saved symlog inputs must be the section's (entries and scaling), and the state's θ must be the
    model's actor (θ is float64, the saved policy float32).
    """
    from cvpst_gym.cli import checks

    checks.input_file("--resume", path)
    state = es_state_path(path)
    if not state.is_file():
        raise ValueError(
            f"--resume {path} must be an es model saved with its optimiser state; {state.name} is "
            f"missing beside it"
        )
    try:
        opt = Optimizer.load(state)
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise ValueError(f"--resume {path}: its state {state.name} cannot be read ({exc})") from None
    mlp = MLP(policy_sizes(env_id, cfg))
    pk = settings(cfg)["policy_kwargs"]
    if opt.theta.size != mlp.size:
        raise ValueError(
            f"--resume {path} has {opt.theta.size} parameters; policy_kwargs.net_arch and symlog must give "
            f"as many, got net_arch={pk['net_arch']}, symlog={pk.get('symlog')} ({mlp.size} parameters)"
        )
    try:
        model = ES.load(path)
    except Exception as exc:  # torch's and zipfile's errors: whatever keeps the model from loading
        raise ValueError(f"--resume {path} cannot be loaded as an es model ({exc})") from None
    recorded, wanted = _recorded_features(model), features_spec(env_id, cfg)
    if (recorded is None) != (wanted is None) or (
        recorded is not None
        and wanted is not None
        and any(recorded[k] != wanted[k] for k in ("columns", "half", "centre"))
    ):
        was = None if recorded is None else recorded["names"] or recorded["columns"]
        raise ValueError(
            f"--resume {path} was trained with policy_kwargs.symlog={was}; the section's policy_kwargs."
            f"symlog={pk.get('symlog')} must read the same entries on the same scaling"
        )
    saved = mlp.from_policy(model)
    if saved.shape != opt.theta.shape:
        raise ValueError(
            f"--resume {path} has {saved.size} parameters and its state {state.name} {opt.theta.size}: "
            f"they are not of one run"
        )
    # The model and its state are two files, each written atomically, the model first: a run killed
    # between the two writes of best_model.zip leaves the new model beside the old state.
    if not np.array_equal(saved, opt.theta.astype(np.float32)):
        raise ValueError(
            f"--resume {path}: its state {state.name} holds other parameters than the model (a run "
            f"killed between the two saves?); resume from a checkpoint whose state matches"
        )
    if cfg["n_timesteps"] <= opt.timesteps:
        raise ValueError(
            f"--timesteps must exceed the {opt.timesteps} steps --resume {path} has done, "
            f"got --timesteps={cfg['n_timesteps']}"
        )


PROGRESS_COLUMNS = (
    "generation", "timesteps", "wall_s", "fitness_mean", "fitness_max", "centre_fitness", "eval_return",
)  # fmt: skip
PROGRESS_EVERY_S = 5.0
"""Wall seconds between rewrites of a running ES run's ``progress.csv`` (and at every checkpoint and at
the end): a run's progress can be followed while it trains, as SB3's ``progress.csv`` can, at a cost
of one atomic write per interval, not per generation (a generation of Accel-v0 takes ~0.2 s)."""


def train_es(
    env_id: str,
    cfg: dict[str, Any],
    run: Path,
    seed: int,
    resume: Path | None,
    eval_freq: int,
    eval_episodes: int,
    checkpoint_freq: int,
    progress_bar: bool,
    resolved: dict[str, Any],
) -> Path:
    """The ES run of :func:`agents.train.train` (module docstring); ``resolved`` is its ``config.yml``."""
    import gymnasium as gym

    import cvpst_gym  # noqa: F401
    from agents.train import _write_config

    s = settings(cfg)
    rate = learning_rate(s["learning_rate"])  # a number, or rl-zoo3's lin_<x> as a schedule
    pairs = int(s["pairs"])
    members = 2 * pairs + 1  # the last member is θ itself (its fitness is logged)
    features = features_spec(env_id, cfg)
    pop = Population(env_id, cfg["env_kwargs"], members, s, cfg.get("action_map"), features)
    eval_env = gym.make_vec(
        env_id, num_envs=eval_episodes, vectorization_mode="vector_entry_point", **cfg["eval_env_kwargs"]
    ).unwrapped
    n_in = input_size(pop.observation_space.shape[0], cfg)
    mlp = MLP((n_in, *s["policy_kwargs"]["net_arch"], int(pop.action_space.shape[0])))
    policy = make_policy(pop.observation_space, pop.action_space, s["policy_kwargs"]["net_arch"], features)
    if resume is not None:  # checked against net_arch by check_resume (agents.train.check_inputs)
        opt = Optimizer.load(es_state_path(resume))
    else:
        rng = np.random.default_rng(seed)
        opt = Optimizer.start(mlp.init(rng), rng)
    progress = run / "progress.csv"
    rows = [r for r in _read_progress(progress) if int(r[1]) <= opt.timesteps] if resume is not None else []
    total = cfg["n_timesteps"]
    bar = _bar(progress_bar, total, opt.timesteps)
    t0 = time.time() - (float(rows[-1][2]) if rows else 0.0)
    written = time.time()
    start, committed = opt, True
    try:
        while opt.timesteps < total:
            # A Ctrl-C before this generation is committed saves the state it started from (a
            # resumed run then draws the same noise and goes on to the same numbers).
            start, committed = copy.deepcopy(opt), False
            sigma = noise_scale(s["sigma"], s["sigma_final"], opt.timesteps / total)
            eps = opt.rng.standard_normal((pairs, mlp.size))
            seeds = [int(x) for x in opt.rng.integers(0, 2**31 - 1, size=max(int(s["episodes"]), 1))]
            thetas = np.concatenate([opt.theta + sigma * eps, opt.theta - sigma * eps, opt.theta[None]])
            fitness, steps = pop.returns(mlp, thetas, seeds)
            grad = es_gradient(fitness[:-1], eps, sigma) - float(s["weight_decay"]) * opt.theta
            with atomic.uninterrupted():  # the generation's update, evaluation, row and saves, whole
                opt.timesteps += steps
                remaining = max(1.0 - opt.timesteps / total, 0.0)
                opt.step(grad, rate(remaining) if callable(rate) else rate)
                eval_return = np.nan
                if opt.timesteps - opt.last_eval >= eval_freq or opt.timesteps >= total:
                    opt.last_eval = opt.timesteps
                    mlp.to_policy(opt.theta, policy)
                    eval_return = _evaluate(
                        policy, eval_env, env_id, cfg["env_kwargs"], seed + 10_000, cfg.get("action_map")
                    )
                    if eval_return > opt.best:
                        opt.best = eval_return
                        _save(policy, opt, run / "best_model.zip")
                rows.append(
                    (opt.generation, opt.timesteps, round(time.time() - t0, 2), float(fitness[:-1].mean()),
                     float(fitness[:-1].max()), float(fitness[-1]), float(eval_return))
                )  # fmt: skip
                checkpoint = opt.timesteps - opt.last_checkpoint >= checkpoint_freq
                if checkpoint:
                    opt.last_checkpoint = opt.timesteps
                    mlp.to_policy(opt.theta, policy)
                    _save(policy, opt, run / "checkpoints" / f"es_{opt.timesteps}_steps.zip")
                if checkpoint or time.time() - written >= PROGRESS_EVERY_S:
                    _write_progress(progress, rows)
                    written = time.time()
                committed = True
            if bar is not None:
                bar.update(steps)
    except KeyboardInterrupt:
        if not committed:
            opt = start
        mlp.to_policy(opt.theta, policy)
        saved = _save(policy, opt, run / "interrupted_model.zip")
        _write_progress(progress, rows)
        resolved.update(wall_time_s=round(time.time() - t0, 1), timesteps_done=opt.timesteps)
        _write_config(run, resolved)
        raise KeyboardInterrupt(
            f"saved {saved} at {opt.timesteps} steps (continue with --resume {saved})"
        ) from None
    finally:
        if bar is not None:
            bar.close()
        pop.close()
        eval_env.close()
    mlp.to_policy(opt.theta, policy)
    _save(policy, opt, run / "final_model.zip")
    if not (run / "best_model.zip").exists():
        _save(policy, opt, run / "best_model.zip")
    _write_progress(progress, rows)
    resolved.update(wall_time_s=round(time.time() - t0, 1), timesteps_done=opt.timesteps)
    _write_config(run, resolved)
    return run


def _evaluate(
    policy: Any,
    env: Any,
    env_id: str,
    train_kwargs: dict[str, Any],
    seed: int,
    action_map: dict[str, Any] | None = None,
) -> float:
    """Mean return of ``policy``'s deterministic action on ``env``'s episodes (as SB3's ``EvalCallback``).

    The policy sees the observation on its training env's scaling (:mod:`agents.obs_map`), as
    ``cvpst evaluate`` shows it; the action map (if any) acts on ``env``'s own observation, as
    :class:`agents.load.ModelAgent` composes it.
    """
    from agents.act import DeterministicActor
    from agents.obs_map import ObservationMap, training_params

    mapping = ObservationMap(env.params, training_params(env_id, train_kwargs))
    actor = DeterministicActor(policy)  # policy.predict(..., deterministic=True), bit for bit

    amap = _action_map(action_map, env)

    def act(obs: np.ndarray) -> np.ndarray:
        return amap(obs, actor(mapping(obs.astype(np.float32))))

    ret, _ = _rollout(env, act, [seed + i for i in range(env.num_envs)])  # as reset(seed=seed) seeds them
    return float(ret.mean())


def _save(policy: Any, opt: Optimizer, path: Path) -> Path:
    """The policy to ``path`` and the optimiser state beside it, atomically and together."""
    from agents.saving import save_atomically

    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic.uninterrupted():
        save_atomically(policy.save, path)
        opt.save(es_state_path(path))
    return path


def _write_progress(path: Path, rows: list[tuple[Any, ...]]) -> None:
    lines = [",".join(PROGRESS_COLUMNS)] + [",".join(str(x) for x in r) for r in rows]
    atomic.write_text(path, "\n".join(lines) + "\n")


def _read_progress(path: Path) -> list[tuple[Any, ...]]:
    """The rows of a run's ``progress.csv`` (none if it has none)."""
    if not path.is_file():
        return []
    lines = path.read_text(encoding="utf-8").splitlines()[1:]
    return [tuple(line.split(",")) for line in lines if line]


def _bar(enabled: bool, total: int, done: int) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=done, unit="step", file=sys.stderr)
