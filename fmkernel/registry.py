"""The plugin manager and the registry of what plugins provide.

Plugins are loaded from the ``fmkernel`` entry-point group (built-ins included).  The
environment variable ``FMKERNEL_LOAD_PLUGINS`` controls autoloading:

* unset: load every entry point;
* empty string: load none (tests register plugins by hand);
* comma-separated names: load only those entry points.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from importlib import metadata
from types import ModuleType
from typing import Any

import pluggy

from . import hookspecs
from .errors import BackendUnavailableError, InputError

__all__ = ["ENTRY_POINT_GROUP", "PluginInfo", "Registry", "get_registry", "make_plugin_manager",
           "reset_registry"]

ENTRY_POINT_GROUP = "fmkernel"
ENV_LOAD = "FMKERNEL_LOAD_PLUGINS"


def make_plugin_manager(
    load_entry_points: bool | None = None, extra: Iterable[object] = ()
) -> pluggy.PluginManager:
    """A validated plugin manager.

    Parameters
    ----------
    load_entry_points : bool, optional
        Load the ``fmkernel`` entry points; default: as ``FMKERNEL_LOAD_PLUGINS`` says.
    extra : iterable of modules or objects
        Plugins to register by hand (tests, embedding applications).
    """
    pm = pluggy.PluginManager(hookspecs.PROJECT_NAME)
    pm.add_hookspecs(hookspecs)
    env = os.environ.get(ENV_LOAD)
    if load_entry_points is None:
        load_entry_points = env != ""
    if load_entry_points:
        if env:
            wanted = {n.strip() for n in env.split(",") if n.strip()}
            eps = {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}
            missing = sorted(wanted - set(eps))
            if missing:
                raise InputError(
                    f"{ENV_LOAD} names plugins that are not installed: {', '.join(missing)}",
                    field=ENV_LOAD,
                    fix=f"use names among: {', '.join(sorted(eps)) or 'none'}, "
                        "or unset the variable to load every plugin")
            for name in sorted(wanted):
                if pm.get_plugin(name) is None:
                    pm.register(eps[name].load(), name=name)
        else:
            pm.load_setuptools_entrypoints(ENTRY_POINT_GROUP)
    for obj in extra:
        pm.register(obj)
    pm.check_pending()
    return pm


@dataclass(frozen=True)
class PluginInfo:
    """One loaded plugin: its name, distribution and version, and what it registered."""

    name: str
    distribution: str | None
    version: str | None
    provides: dict[str, list[str]] = field(default_factory=dict)


class Registry:
    """Everything the loaded plugins registered, by kind and name."""

    def __init__(self, pm: pluggy.PluginManager) -> None:
        self.pm = pm
        self.lp_backends: dict[str, Any] = {}
        self.certifiers: dict[str, Any] = {}
        self.contact_types: dict[str, Any] = {}
        self._owner: dict[tuple[str, str], str] = {}
        dists = {p: d for p, d in pm.list_plugin_distinfo()}
        self.plugins: list[PluginInfo] = []
        hooks = {
            "lp_backends": ("fmkernel_register_lp_backends", self.lp_backends),
            "certifiers": ("fmkernel_register_certifiers", self.certifiers),
            "contact_types": ("fmkernel_register_contact_types", self.contact_types),
        }
        for plugin in pm.get_plugins():
            pname = pm.get_name(plugin) or repr(plugin)
            provides: dict[str, list[str]] = {}
            for kind, (hook_name, table) in hooks.items():
                impl = getattr(plugin, hook_name, None)
                if impl is None:
                    continue
                got: list[Any] = []
                impl(register=got.append)
                for obj in got:
                    name = getattr(obj, "name", None)
                    if not isinstance(name, str) or not name:
                        raise InputError(f"plugin {pname} registered a {kind[:-1]} without a name",
                                         fix="give it a 'name' attribute")
                    if name in table:
                        raise InputError(
                            f"plugins {self._owner[(kind, name)]} and {pname} both register "
                            f"the {kind[:-1].replace('_', ' ')} {name!r}",
                            fix=f"uninstall one, or run with {ENV_LOAD}=<names>")
                    table[name] = obj
                    self._owner[(kind, name)] = pname
                    provides.setdefault(kind, []).append(name)
            dist = dists.get(plugin)
            self.plugins.append(PluginInfo(
                name=pname,
                distribution=None if dist is None else dist.project_name,
                version=None if dist is None else dist.version,
                provides=provides,
            ))

    def owner(self, kind: str, name: str) -> str:
        return self._owner[(kind, name)]

    def lp_backend(self, name: str) -> Any:
        """The named LP backend, checked to be available here."""
        be = self.lp_backends.get(name)
        if be is None:
            known = ", ".join(sorted(self.lp_backends)) or "none"
            raise BackendUnavailableError(
                f"unknown LP backend {name!r}", field="backend",
                fix=f"use one of: {known} (see 'fmkernel plugins')")
        ok, why = be.available()
        if not ok:
            raise BackendUnavailableError(f"LP backend {name!r} is not available here: {why}",
                                          field="backend")
        return be

    def certifier(self, name: str = "flint") -> Any:
        cert = self.certifiers.get(name)
        if cert is None:
            raise BackendUnavailableError(
                f"no certifier {name!r} is registered", field="certify",
                fix="install fmkernel with its built-in plugins (pip install fmkernel)")
        return cert

    def contact_type(self, name: str) -> Any:
        ct = self.contact_types.get(name)
        if ct is None:
            known = ", ".join(sorted(self.contact_types)) or "none"
            raise InputError(f"unknown contact type {name!r}", fix=f"use one of: {known}")
        return ct


_REGISTRY: Registry | None = None


def get_registry() -> Registry:
    """The process-wide registry (built on first use)."""
    global _REGISTRY
    if _REGISTRY is None:
        _REGISTRY = Registry(make_plugin_manager())
    return _REGISTRY


def reset_registry(plugins: Iterable[ModuleType | object] | None = None,
                   load_entry_points: bool | None = None) -> Registry:
    """Rebuild the process-wide registry (tests): optionally with hand-registered plugins."""
    global _REGISTRY
    _REGISTRY = Registry(make_plugin_manager(load_entry_points, plugins or ()))
    return _REGISTRY
