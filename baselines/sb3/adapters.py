"""stable-baselines3 models as `Policy` objects, and their metadata sidecars.

A saved model is two files side by side: ``NAME.zip`` (the SB3 archive) and ``NAME.json``
(the sidecar written by `vistrack.baselines.sb3.train`): algorithm, role, map, opponents,
speeds, steps, seed, evaluation score, package version and the observation signature
(shape and layout of the observation the model was trained on). `load_policy` is the
loader behind the ``vistrack.policy_loaders`` entry point, so that a path ending in
``.zip`` works wherever a policy name does (`vistrack.policies.registry.make`, `play`,
the stress test, the tournament).

Two checks keep a model from being fed observations it was not trained on:

* at load time, the sidecar's observation signature is compared with the signature that
  the installed env gives for the same env arguments (an env whose observation layout
  changed since training is refused);
* at the first `SB3Policy.act`, the observation's shape is compared with the model's
  observation space (a model used in an env with other arguments, e.g. another ray count).

Both raise an `InputError` (a ValueError) that names the model and both layouts.

torch and SB3 are imported only when a model is actually loaded; reading sidecars (for the
registry listing) costs no torch import. Loading sets torch to one thread: a small MLP runs
fastest that way, and on a 2-core machine shared with env workers torch's default thread
pool stalls.
"""

from __future__ import annotations

import base64
import io
import json
import pickle
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from vistrack.baselines.sb3.wrappers import gain_action
from vistrack.envs.errors import InputError, read_json
from vistrack.envs.state import WorldState
from vistrack.policies.registry import role_of

SIDECAR_VERSION = 1
ALGOS = ("ppo", "sac")


def sidecar_path(model_path: str | Path) -> Path:
    """``dir/NAME.zip`` -> ``dir/NAME.json``."""
    p = Path(model_path)
    return p.with_suffix(".json") if p.suffix == ".zip" else p.with_name(p.name + ".json")


def write_sidecar(model_path: str | Path, meta: Mapping[str, Any]) -> Path:
    """Write `meta` (JSON-safe) as the sidecar of `model_path`; returns the sidecar path."""
    path = sidecar_path(model_path)
    data = {"sidecar_version": SIDECAR_VERSION, **meta}
    path.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    return path


def read_sidecar(model_path: str | Path) -> dict[str, Any]:
    """The sidecar of `model_path`.

    Raises:
        InputError: if the sidecar is missing, not JSON, or lacks a required key or has it of the
            wrong type.
    """
    path = sidecar_path(model_path)
    if not path.exists():
        raise InputError(f"model {str(model_path)!r} has no metadata sidecar {path.name!r} next to it "
                         "(models are saved with one by `vistrack train`)")
    meta = read_json(path, "model sidecar")
    where = f"model sidecar {str(path)!r}"
    if not isinstance(meta, dict):
        raise InputError(f"{where} is not a JSON object")
    missing = [k for k in ("algo", "role", "env_kwargs", "observation") if k not in meta]
    if missing:
        raise InputError(f"{where} lacks the keys {missing}")
    if meta["algo"] not in ALGOS:
        raise InputError(f"{where}: algo {meta['algo']!r} is not one of {ALGOS}")
    if meta["role"] not in ("pursuer", "evader"):
        raise InputError(f"{where}: role {meta['role']!r} is not 'pursuer' or 'evader'")
    obs = meta["observation"]
    if not isinstance(meta["env_kwargs"], dict) or not isinstance(obs, dict) or not isinstance(obs.get("shape"), list):
        raise InputError(f"{where}: env_kwargs and observation must be objects, observation.shape a list")
    return meta


def live_env_kwargs(kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """JSON-safe env arguments (as in a sidecar) -> `TrackingEnv` arguments.

    A map stored as its JSON object (a model trained on a map file) becomes a `TrackingMap`.
    """
    out = dict(kwargs)
    if isinstance(out.get("map"), Mapping):
        from vistrack.envs.maps import map_from_dict

        out["map"] = map_from_dict(out["map"], source="model sidecar map")
    return out


def observation_signature(env_kwargs: Mapping[str, Any], agent: str) -> dict[str, Any]:
    """Shape, layout and env version of `agent`'s observation in a `TrackingEnv(**env_kwargs)`.

    The layout names the observation's fields and sizes, so that two layouts of equal size
    still differ: the env's own ``observation_layout(agent)`` (built by its `Observer` from the
    offsets it fills the observation with). The env's
    metadata name (``tracking_v0``) carries the version, bumped when observations change.
    """
    from vistrack.envs.tracking import TrackingEnv

    env = TrackingEnv(**live_env_kwargs(env_kwargs))
    try:
        space = env.observation_space(agent)
        layout = [[name, int(size)] for name, size in env.observation_layout(agent)]
        name = str(env.metadata.get("name", type(env).__name__))
    finally:
        env.close()
    return {"shape": [int(n) for n in space.shape], "layout": layout, "env": name}


def check_signature(model_path: str | Path, trained: Mapping[str, Any], current: Mapping[str, Any]) -> None:
    """Raise an `InputError` if the trained and current observation signatures differ."""
    keys = ("shape", "layout", "env")
    if all(_norm(trained.get(k)) == _norm(current.get(k)) for k in keys):
        return
    raise InputError(
        f"model {str(model_path)!r} was trained on observations {_describe(trained)}, but this env "
        f"gives {_describe(current)}: the observation layout changed; retrain the model "
        "(`vistrack train ...`) or use the env version it was trained for")


def _norm(v: Any) -> Any:
    return json.loads(json.dumps(v))


def _describe(sig: Mapping[str, Any]) -> str:
    text = f"{sig.get('env')} shape {tuple(sig.get('shape') or ())}"
    layout = sig.get("layout")
    if layout:
        text += " (" + ", ".join(f"{name}:{size}" for name, size in layout) + ")"
    return text


class SB3Policy:
    """Any SB3 model as a `Policy`: deterministic `predict` on the agent's own observation.

    The world state is ignored (a learned policy is unprivileged). Actions are float32,
    clipped to [-1, 1]^2 (SAC squashes already; PPO's Gaussian mean may overshoot).

    Args:
        model: a stable-baselines3 `BaseAlgorithm` (PPO, SAC, ...).
        agent: the agent id it controls, e.g. "evader_0".
        deterministic: use the mean action (True for evaluation).
        name: how error messages name the model (its path, by default "model").
        meta: the sidecar, if the model came from a file.
        action_repeat: decide every `action_repeat` calls and repeat the action in between, as
            the model was trained (`vistrack.baselines.sb3.wrappers.ActionRepeat`).
        action_gain: multiply the model's action by it, back into the unit disc
            (`vistrack.baselines.sb3.wrappers.ActionGain`).
        residual: (base policy name, scale): the model outputs a bounded correction of the base's
            action, which acts at every step (`vistrack.baselines.sb3.residual`); None: the
            model's action is played.
    """

    def __init__(self, model: Any, agent: str, *, deterministic: bool = True, name: str = "model",
                 meta: Mapping[str, Any] | None = None, action_repeat: int = 1, action_gain: float = 1.0,
                 residual: tuple[str, float] | None = None) -> None:
        role_of(agent)  # validates the agent id
        if isinstance(action_repeat, bool) or not isinstance(action_repeat, int) or action_repeat < 1:
            raise InputError(f"action_repeat must be an int >= 1, got {action_repeat!r}")
        self.action_repeat = action_repeat
        self.action_gain = float(action_gain)
        self._held: np.ndarray | None = None
        self._count = 0
        self.model = model
        self.agent = agent
        self.deterministic = deterministic
        self.name = name
        self.meta = dict(meta) if meta is not None else None
        self._state: Any = None
        self._episode_start = np.ones((1,), dtype=bool)
        self.residual = residual
        self._base: Any = None
        if residual is not None:
            from vistrack.policies.registry import make

            self._base = make(residual[0], agent)

    def reset(self, seed: int | None = None) -> None:
        self._state = None
        self._episode_start = np.ones((1,), dtype=bool)
        self._held, self._count = None, 0
        if self._base is not None:
            self._base.reset(seed)

    def act(self, obs: np.ndarray, state: WorldState | None = None) -> np.ndarray:
        """The model's action (held for `action_repeat` calls); a residual model's correction
        added to its base's action of this step."""
        action = self._model_act(obs)
        if self._base is None:
            return action
        from vistrack.baselines.sb3.residual import combine

        assert self.residual is not None
        if state is None:
            raise InputError(f"{self.name} is a residual model on {self.residual[0]!r}: it needs the world state "
                             "(its base acts on it), got state=None")
        return combine(np.asarray(self._base.act(obs, state), dtype=np.float32), action, self.residual[1])

    def _model_act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        expected = tuple(self.model.observation_space.shape)
        if obs.shape != expected:
            layout = "" if self.meta is None else " " + _describe(self.meta["observation"])
            raise InputError(
                f"{self.name} expects observations of shape {expected}{layout}, but {self.agent} "
                f"gets shape {obs.shape}: it was trained for another observation layout "
                "(other env arguments or env version)")
        if self._held is not None and self._count % self.action_repeat != 0:
            self._count += 1
            return self._held.copy()
        exact = self.exact_actor()
        if exact is not None:
            action = exact(obs[None])[0]
        else:
            action, self._state = self.model.predict(obs, state=self._state, episode_start=self._episode_start,
                                                     deterministic=self.deterministic)
        self._episode_start = np.zeros((1,), dtype=bool)
        self._held = gain_action(np.clip(np.asarray(action, dtype=np.float32).reshape(2), -1.0, 1.0),
                                 self.action_gain)
        self._count = 1
        return self._held.copy()

    def exact_actor(self) -> Any:
        """The batch-size-independent kernel of this model's deterministic actor
        (`vistrack.baselines.sb3.exact_forward`; None where unsupported: `predict` is used).
        The scalar and the batched form both act through it, so their actions are equal bit for bit."""
        if not hasattr(self, "_exact"):
            from vistrack.baselines.sb3.exact_forward import compile_actor

            self._exact = compile_actor(self.model, self.deterministic)
        return self._exact

    def batch_form(self) -> Any:
        """This policy for B worlds at once (`vistrack.policies.make_batch` asks for it): one
        forward pass of the network per step (`vistrack.baselines.sb3.batch_policy`)."""
        from vistrack.baselines.sb3.batch_policy import batch_form

        return batch_form(self)


def algo_class(algo: str) -> Any:
    """The SB3 class for "ppo" or "sac" (imports SB3)."""
    if algo not in ALGOS:
        raise InputError(f"algo must be one of {ALGOS}, got {algo!r}")
    import stable_baselines3 as sb3

    return {"ppo": sb3.PPO, "sac": sb3.SAC}[algo]


def use_one_torch_thread() -> None:
    """Pin torch to one intra-op and one inter-op thread (idempotent)."""
    import torch

    if torch.get_num_threads() != 1:
        torch.set_num_threads(1)
    try:
        torch.set_num_interop_threads(1)
    except RuntimeError:  # only settable before the first parallel op; already 1 or in use
        pass


def load_model(path: str | Path, *, check_env: bool = True) -> tuple[Any, dict[str, Any]]:
    """Load a saved model and its sidecar, refusing one trained for another observation layout.

    Args:
        path: the model's ``.zip``.
        check_env: compare the sidecar's observation signature with the installed env's.

    Returns:
        (model, sidecar).

    Raises:
        InputError: missing file or sidecar, a file that is not a saved model (e.g. truncated),
            or an observation layout mismatch.
    """
    path = Path(path)
    if not path.is_file():
        what = "is a directory, not a model file" if path.is_dir() else "does not exist"
        raise InputError(f"model file {str(path)!r} {what}")
    meta = read_sidecar(path)
    if check_env:
        current = observation_signature(meta["env_kwargs"], meta.get("agent", f"{meta['role']}_0"))
        check_signature(path, meta["observation"], current)
    check_model_file(path)
    use_one_torch_thread()
    try:
        model = algo_class(meta["algo"]).load(str(path), device="cpu", custom_objects=legacy_objects(path))
    except (ValueError, KeyError, RuntimeError, EOFError, AssertionError, pickle.UnpicklingError,
            zipfile.BadZipFile) as exc:  # a damaged archive: SB3 and torch fail in their own ways
        raise InputError(f"model file {str(path)!r} cannot be loaded as a {meta['algo'].upper()} model "
                         f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else '-'}); "
                         "it is damaged or not saved by `vistrack train`") from exc
    if list(model.observation_space.shape) != list(meta["observation"]["shape"]):
        raise InputError(f"model {str(path)!r}: its observation space {model.observation_space.shape} "
                         f"disagrees with its sidecar {meta['observation']['shape']}")
    return model, meta


def check_model_file(path: Path) -> None:
    """An `InputError` naming `path` unless it is an intact zip archive with SB3's "data" entry."""
    if not zipfile.is_zipfile(path):
        raise InputError(f"model file {str(path)!r} is not a saved model: not a zip archive (a truncated "
                         "or damaged file, or not saved by `vistrack train`)")
    try:
        with zipfile.ZipFile(path) as archive:
            if "data" not in archive.namelist():
                raise InputError(f"model file {str(path)!r} is not a saved model: no 'data' entry in the archive "
                                 "(a truncated or damaged file, or not saved by `vistrack train`)")
            bad = archive.testzip()
    except zipfile.BadZipFile as exc:
        raise InputError(f"model file {str(path)!r} is a damaged zip archive: {exc}") from None
    if bad is not None:
        raise InputError(f"model file {str(path)!r} is damaged: entry {bad!r} fails its checksum")


LEGACY_MODULES = {"vistrack.baselines.features": "vistrack.baselines.sb3.features"}
"""Modules of models saved before the sub-package layout, and where their classes live now."""


class _RenamingUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str) -> Any:
        return super().find_class(LEGACY_MODULES.get(module, module), name)


def legacy_objects(path: str | Path) -> dict[str, Any]:
    """The pickled entries of a saved model that name a module in `LEGACY_MODULES`, unpickled
    with the new module names (SB3's ``custom_objects``: it then skips deserialising them)."""
    with zipfile.ZipFile(path) as archive:
        data = json.loads(archive.read("data"))
    out: dict[str, Any] = {}
    for key, item in data.items():
        if isinstance(item, dict) and ":serialized:" in item:
            blob = base64.b64decode(item[":serialized:"])
            if any(old.encode() in blob for old in LEGACY_MODULES):
                out[key] = _RenamingUnpickler(io.BytesIO(blob)).load()
    return out


def load_policy(path: str | Path, agent: str, **kwargs: Any) -> SB3Policy:
    """The ``vistrack.policy_loaders`` entry point: a saved model as a Policy for `agent`.

    Args:
        path: the model's ``.zip`` (with its ``.json`` sidecar next to it).
        agent: agent id, whose role must be the model's role.
        **kwargs: `deterministic` (default True).

    Raises:
        InputError: see `load_model`, or a role mismatch, or an unknown keyword.
    """
    deterministic = bool(kwargs.pop("deterministic", True))
    if kwargs:
        raise InputError(f"unknown keyword(s) for a learned policy: {sorted(kwargs)}")
    meta = read_sidecar(path)
    if role_of(agent) != meta["role"]:
        raise InputError(f"model {str(path)!r} is a policy for the {meta['role']} role and cannot control {agent!r}")
    model, meta = load_model(path)
    from vistrack.baselines.sb3.residual import residual_of

    return SB3Policy(model, agent, deterministic=deterministic, name=f"model {str(path)!r}", meta=meta,
                     action_repeat=int(meta.get("action_repeat", 1)),
                     action_gain=float(meta.get("action_gain", 1.0)), residual=residual_of(meta))
