"""The shipped learned policies, registered by name in the policy registry.

Every ``models/NAME.zip`` of this package with its ``models/NAME.json`` sidecar becomes
policy ``NAME`` (kind "learned", role from the sidecar), e.g. ``ppo-evader-corner``. The
``vistrack.policies`` entry point calls `register_shipped` when the registry first loads
its plug-ins; only the small JSON sidecars are read then, the model (and torch) is loaded
when a policy is built. `scripts/train_shipped.py` retrains every shipped model with
`vistrack train` from the specifications in `SHIPPED`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

from vistrack.policies.base import Policy
from vistrack.policies.registry import register

MODELS_DIR = Path(__file__).with_name("models")


@dataclass(frozen=True)
class ShippedSpec:
    """How one shipped model is trained: the arguments of `vistrack train`."""

    name: str
    role: str
    against: tuple[str, ...]
    map: str
    algo: str = "ppo"
    steps: int = 100_000
    seed: int = 0
    env: dict[str, Any] = field(default_factory=dict)
    hyper: dict[str, Any] = field(default_factory=dict)

    def argv(self, out: str | Path) -> list[str]:
        """Command-line arguments of `vistrack train` for this spec, writing into `out`."""
        args = ["--role", self.role, "--against", *self.against, "--map", self.map, "--algo", self.algo,
                "--steps", str(self.steps), "--seed", str(self.seed), "--out", str(out),
                "--name", self.name]
        for key, value in self.env.items():
            args += ["--env", f"{key}={json.dumps(value)}"]
        for key, value in self.hyper.items():
            args += ["--hyper", f"{key}={json.dumps(value)}"]
        return args


SHIPPED: tuple[ShippedSpec, ...] = ()


def shipped_models() -> list[tuple[Path, dict[str, Any]]]:
    """(model path, sidecar) of every shipped model, sorted by name."""
    found = []
    for meta_path in sorted(MODELS_DIR.glob("*.json")):
        model = meta_path.with_suffix(".zip")
        if model.is_file():
            found.append((model, json.loads(meta_path.read_text())))
    return found


def describe(meta: dict[str, Any]) -> str:
    """One line for `vistrack policies`: algorithm, opponents, map, steps and evaluation."""
    evaluation = meta.get("eval") or {}
    score = evaluation.get("win_rate")
    text = (f"{meta['algo'].upper()} {meta['role']} vs {'/'.join(meta.get('opponents', []))} "
            f"on {meta.get('map')}, {meta.get('steps')} steps")
    if score is not None:
        text += f", wins {100 * score:.0f}% of {evaluation.get('episodes')} eval episodes"
    return text


def _build(path: Path, agent: str, **kwargs: Any) -> Policy:
    from vistrack.baselines.adapters import load_policy

    return load_policy(path, agent, **kwargs)


def register_shipped() -> None:
    """The ``vistrack.policies`` entry point: register every shipped model by name."""
    for path, meta in shipped_models():
        register(path.stem, meta["role"], partial(_build, path), describe(meta), kind="learned")
