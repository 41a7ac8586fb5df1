"""Registers ``rfp_sim/Disturbance-v0`` with gymnasium without importing gymnasium.

``import rfp_sim`` must stay cheap (the command line starts with it) while
``gymnasium.make("rfp_sim/Disturbance-v0")`` must work after it. Importing gymnasium costs
about as much as the whole command-line start-up, so :func:`register_when_gymnasium_loads`
registers at once if gymnasium is already imported, and otherwise puts a one-shot finder on
``sys.meta_path`` that registers right after gymnasium's own module has run (a post-import
hook). The registration names the entry point as a string, so the environment module (MuJoCo,
the controllers) loads only when an environment is made.

``max_episode_steps`` is :data:`MAX_EPISODE_STEPS`, the length of a default episode (the
default plan's 1 s in 10 ms steps), so ``gymnasium.make`` adds the usual ``TimeLimit`` and
``env.spec.max_episode_steps`` tells the horizon. The environment truncates at its plan's end
by itself (``env.unwrapped.horizon_steps``); with a longer plan or a shorter ``action_period_s``
pass ``max_episode_steps=`` that number to ``gymnasium.make`` (or ``-1`` for no ``TimeLimit``),
else the ``TimeLimit`` truncates the episode first.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from types import ModuleType
from typing import Any

ENV_ID = "rfp_sim/Disturbance-v0"
ENTRY_POINT = "rfp_sim.env:DisturbanceEnv"
#: ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``: the batched core.
VECTOR_ENTRY_POINT = "rfp_sim.env.vector_env:DisturbanceVectorEnv"
#: Environment steps of a default episode: the default plan's duration over action_period_s.
MAX_EPISODE_STEPS = 100


def register(gymnasium: ModuleType) -> None:
    """Register the environment with an imported ``gymnasium`` (idempotent)."""
    if ENV_ID not in gymnasium.envs.registry:
        gymnasium.register(id=ENV_ID, entry_point=ENTRY_POINT,
                           vector_entry_point=VECTOR_ENTRY_POINT,
                           max_episode_steps=MAX_EPISODE_STEPS)


class _Loader:
    """Runs gymnasium's own loader, then registers (duck-typed: ``importlib.abc`` would pull in
    ``importlib.resources`` at start-up)."""

    def __init__(self, inner: Any) -> None:
        self._inner = inner

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType | None:
        return self._inner.create_module(spec)

    def exec_module(self, module: ModuleType) -> None:
        self._inner.exec_module(module)
        register(module)

    def __getattr__(self, name: str) -> object:  # resources, is_package, ...: gymnasium's own
        return getattr(self._inner, name)


class _Finder:
    """Finds ``gymnasium`` once, through the other finders, and wraps its loader."""

    def find_spec(self, fullname: str, path: object = None,
                  target: ModuleType | None = None) -> importlib.machinery.ModuleSpec | None:
        if fullname != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(fullname)
        if spec is not None and spec.loader is not None:
            spec.loader = _Loader(spec.loader)  # type: ignore[assignment]
        return spec


def register_when_gymnasium_loads() -> None:
    """Register now if gymnasium is imported, else as soon as it is."""
    gymnasium = sys.modules.get("gymnasium")
    if gymnasium is not None and hasattr(gymnasium, "register"):
        register(gymnasium)
    elif not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.insert(0, _Finder())
