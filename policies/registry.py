"""Policies by name.

Every built-in policy registers a factory `factory(agent: str, **kwargs) -> Policy`
under a name and a role ("pursuer" or "evader"). This module knows nothing of learned
policies; layers above it extend the registry through two hooks:

* `add_provider(fn)`: ``fn()`` registers more names, called once at the first lookup (lazy,
  so that importing the provider stays cheap). ``import vistrack.baselines`` adds its shipped
  SB3 models this way.
* `register_loader(suffix, loader)`: a policy name that is a path ending in `suffix` (e.g.
  ``".zip"``) is built by ``loader(path, agent, **kwargs)``. ``import vistrack.baselines``
  registers the SB3 loader for ``*.zip``.

Other distributions may register through an entry point in the group ``vistrack.policies``
(a callable, called at the first lookup, that uses the two hooks). `make` raises a
ValueError that lists the valid names for an unknown one.
"""

from __future__ import annotations

import importlib.metadata
from collections.abc import Callable
from pathlib import Path
from typing import Any

from vistrack.envs.errors import InputError
from vistrack.policies.base import Policy, PolicyEntry

ROLES = ("pursuer", "evader")


_REGISTRY: dict[tuple[str, str], PolicyEntry] = {}
_PROVIDERS: list[Callable[[], None]] = []
_LOADERS: dict[str, Callable[..., Policy]] = {}
_PLUGINS_LOADED = False


def register(name: str, role: str, factory: Callable[..., Policy], description: str,
             kind: str = "scripted") -> None:
    """Register `factory` as policy `name` for `role` (re-registering replaces)."""
    if role not in ROLES:
        raise InputError(f"role must be one of {ROLES}, got {role!r}")
    _REGISTRY[(role, name)] = PolicyEntry(name, role, factory, description, kind)


def add_provider(provider: Callable[[], None]) -> None:
    """Have ``provider()`` register more policies at the first lookup (at once if that happened)."""
    if provider in _PROVIDERS:
        return
    _PROVIDERS.append(provider)
    if _PLUGINS_LOADED:
        provider()


def register_loader(suffix: str, loader: Callable[..., Policy]) -> None:
    """Build policy names that are paths ending in `suffix` with ``loader(path, agent, **kwargs)``."""
    if not suffix.startswith(".") or len(suffix) < 2:
        raise InputError(f"suffix must look like '.zip', got {suffix!r}")
    _LOADERS[suffix] = loader


def _load_plugins() -> None:
    global _PLUGINS_LOADED
    if _PLUGINS_LOADED:
        return
    _PLUGINS_LOADED = True
    from vistrack.policies.builtin import BUILTINS

    for entry in BUILTINS:
        _REGISTRY.setdefault((entry.role, entry.name), entry)

    for ep in importlib.metadata.entry_points(group="vistrack.policies"):
        ep.load()()
    for provider in _PROVIDERS:
        provider()


def entries(role: str | None = None) -> list[PolicyEntry]:
    """All registered policies (optionally of one role), sorted by role then name."""
    _load_plugins()
    if role is not None and role not in ROLES:
        raise InputError(f"role must be one of {ROLES}, got {role!r}")
    return sorted((e for e in _REGISTRY.values() if role is None or e.role == role),
                  key=lambda e: (e.role, e.name))


def names(role: str) -> list[str]:
    return [e.name for e in entries(role)]


def role_of(agent: str) -> str:
    role = agent.split("_", 1)[0]
    if role not in ROLES:
        raise InputError(f"agent id must look like 'pursuer_0' or 'evader_0', got {agent!r}")
    return role


def make(name: str, agent: str, **kwargs: Any) -> Policy:
    """Build policy `name` for `agent` ("pursuer_0", "evader_0", ...).

    `name` is a registered name or a path to a saved learned model.
    """
    _load_plugins()
    role = role_of(agent)
    entry = _REGISTRY.get((role, name))
    if entry is not None:
        return entry.factory(agent, **kwargs)
    suffix = Path(name).suffix
    if suffix in _LOADERS:
        if not Path(name).is_file():
            what = "is a directory, not a model file" if Path(name).is_dir() else "does not exist"
            raise InputError(f"policy model file {name!r} {what}")
        return _LOADERS[suffix](name, agent, **kwargs)
    if suffix == ".zip":
        raise InputError(f"policy {name!r} looks like a model file but no loader for '.zip' is "
                         "registered (import vistrack.baselines; it needs the 'rl' extra)")
    valid = ", ".join(names(role))
    raise InputError(f"unknown {role} policy {name!r}; valid {role} policies: {valid} "
                     "(or a path to a saved model .zip; learned policies: import vistrack.baselines)")
