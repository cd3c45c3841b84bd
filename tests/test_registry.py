"""Plugin manager, registry and the hook meta-tests (every hook tested and documented)."""

from __future__ import annotations

import inspect
import re
from pathlib import Path

import pytest

from fmkernel import hookspecs
from fmkernel.errors import BackendUnavailableError, InputError
from fmkernel.hookspecs import hookimpl
from fmkernel.registry import make_plugin_manager, reset_registry

REPO = Path(__file__).resolve().parent.parent
HOOKS = sorted(n for n, f in vars(hookspecs).items()
               if n.startswith("fmkernel_") and callable(f))
BUILTIN_ENTRY_POINTS = ("lp_highs", "lp_cdd", "certifier_flint", "contacts_builtin")


class _Backend:
    name = "toy-backend"
    exact = False

    def available(self):
        return (False, "toy backend is never available (fix: none, it is a test)")

    def solve(self, problem):  # pragma: no cover - never reached
        raise AssertionError


class _Certifier:
    name = "toy-certifier"

    def certify(self, problem, backend=None):  # pragma: no cover - not called here
        raise AssertionError


class _ContactType:
    name = "toy_contact"


class ToyPlugin:
    """One hand-registered plugin implementing every hook."""

    @hookimpl
    def fmkernel_register_lp_backends(self, register):
        register(_Backend())

    @hookimpl
    def fmkernel_register_certifiers(self, register):
        register(_Certifier())

    @hookimpl
    def fmkernel_register_contact_types(self, register):
        register(_ContactType())


def test_hooks_exist():
    assert HOOKS == ["fmkernel_register_certifiers", "fmkernel_register_contact_types",
                     "fmkernel_register_lp_backends"]


@pytest.mark.parametrize("hook", HOOKS)
def test_every_hook_has_a_documented_signature(hook):
    fn = getattr(hookspecs, hook)
    sig = inspect.signature(fn)
    doc = inspect.getdoc(fn) or ""
    assert "Parameters" in doc, f"{hook} docstring lacks a Parameters section"
    for param in sig.parameters:
        assert re.search(rf"^{param} :", doc, re.M), f"{hook}: parameter {param} undocumented"
    guide = (REPO / "docs" / "plugins.md").read_text()
    assert f"{hook}({', '.join(sig.parameters)})" in guide, f"{hook} missing from docs/plugins.md"


@pytest.mark.parametrize("hook", HOOKS)
def test_every_hook_is_exercised_by_a_test(hook):
    """Some test besides this meta-test file implements the hook with a real plugin object."""
    users = [p.name for p in (REPO / "tests").rglob("*.py")
             if p.name != "test_registry.py" and hook in p.read_text()]
    assert users, f"no test outside the meta-tests uses {hook}"


def test_every_hook_reaches_the_registry(fresh_registry):
    reg = reset_registry(plugins=[ToyPlugin()], load_entry_points=False)
    assert set(reg.lp_backends) == {"toy-backend"}
    assert set(reg.certifiers) == {"toy-certifier"}
    assert set(reg.contact_types) == {"toy_contact"}
    (info,) = reg.plugins
    assert info.provides == {"lp_backends": ["toy-backend"], "certifiers": ["toy-certifier"],
                             "contact_types": ["toy_contact"]}


def test_unavailable_backend_is_a_clear_error(fresh_registry):
    reg = reset_registry(plugins=[ToyPlugin()], load_entry_points=False)
    with pytest.raises(BackendUnavailableError, match="not available here"):
        reg.lp_backend("toy-backend")
    with pytest.raises(BackendUnavailableError, match="unknown LP backend 'nope'"):
        reg.lp_backend("nope")
    with pytest.raises(InputError, match="unknown contact type"):
        reg.contact_type("nope")


def test_duplicate_names_are_rejected(fresh_registry):
    class Twin(ToyPlugin):
        pass

    with pytest.raises(InputError, match="both register"):
        reset_registry(plugins=[ToyPlugin(), Twin()], load_entry_points=False)


def test_unknown_hook_is_caught_by_check_pending():
    from pluggy import PluginValidationError

    class Typo:
        @hookimpl
        def fmkernel_register_lp_backend(self, register):  # missing "s"
            pass

    with pytest.raises(PluginValidationError):
        make_plugin_manager(load_entry_points=False, extra=[Typo()])


def test_builtins_load_through_entry_points(monkeypatch):
    monkeypatch.delenv("FMKERNEL_LOAD_PLUGINS", raising=False)
    pm = make_plugin_manager()
    names = {pm.get_name(p) for p in pm.get_plugins()}
    assert set(BUILTIN_ENTRY_POINTS) <= names


def test_env_var_disables_or_selects_autoload(monkeypatch):
    monkeypatch.setenv("FMKERNEL_LOAD_PLUGINS", "")
    assert make_plugin_manager().get_plugins() == set()
    monkeypatch.setenv("FMKERNEL_LOAD_PLUGINS", "lp_cdd")
    pm = make_plugin_manager()
    assert {pm.get_name(p) for p in pm.get_plugins()} == {"lp_cdd"}
    monkeypatch.setenv("FMKERNEL_LOAD_PLUGINS", "lp_cdd,no_such_plugin")
    with pytest.raises(InputError, match="not installed: no_such_plugin"):
        make_plugin_manager()


def test_cli_reports_an_unknown_plugin_name(fresh_registry, monkeypatch):
    from click.testing import CliRunner

    from fmkernel.cli import main

    monkeypatch.setenv("FMKERNEL_LOAD_PLUGINS", "no_such_plugin")
    reset = fresh_registry
    reset._REGISTRY = None
    res = CliRunner().invoke(main, ["plugins"])
    assert res.exit_code == 2
    assert "FMKERNEL_LOAD_PLUGINS" in res.output and "Traceback" not in res.output
