"""A non-editable install from a built wheel finds every built-in plugin through its entry point.

This guards the packaging of the top-level ``plugins/`` directory (shipped as
``fmkernel_plugins``): a plain ``pip install`` must yield a working kernel.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
import venv
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_wheel_installs_non_editable_with_every_builtin_plugin(tmp_path):
    dist = tmp_path / "dist"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q",
         "-w", str(dist), str(REPO)],
        check=True, capture_output=True, text=True,
    )
    (wheel,) = dist.glob("fmkernel-*.whl")

    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    py = env_dir / "bin" / "python"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "FMKERNEL_LOAD_PLUGINS")}
    res = subprocess.run([str(py), "-m", "pip", "install", "-q", str(wheel)],
                         capture_output=True, text=True, env=env)
    assert res.returncode == 0, res.stderr[-3000:]

    # Run from a directory outside the repository so nothing is imported from the work tree.
    code = (
        "import json, importlib.metadata as md, fmkernel, fmkernel_plugins;"
        "eps = {e.name: e.value for e in md.entry_points(group='fmkernel')};"
        "print(json.dumps({'fmkernel': fmkernel.__file__, 'plugins': fmkernel_plugins.__file__,"
        " 'eps': eps}))"
    )
    out = subprocess.run([str(py), "-c", code], cwd=tmp_path, capture_output=True, text=True,
                         env=env, check=True)
    info = json.loads(out.stdout)
    site = str(env_dir)
    assert info["fmkernel"].startswith(site), "fmkernel imported from outside the fresh venv"
    assert info["plugins"].startswith(site), "fmkernel_plugins imported from outside the venv"

    declared = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["entry-points"][
        "fmkernel"]
    assert info["eps"] == declared

    cli = env_dir / "bin" / "fmkernel"
    res = subprocess.run([str(cli), "plugins", "--json"], cwd=tmp_path, capture_output=True,
                         text=True, env=env)
    assert res.returncode == 0, res.stderr
    report = json.loads(res.stdout)  # stdout is clean JSON (no solver banner)
    assert {p["name"] for p in report} == set(declared)
    backends = {b["name"]: b for p in report for b in p["lp_backends"]}
    for name in ("highs", "cdd", "cdd-gmp"):
        assert backends[name]["available"], backends.get(name)
    assert backends["cdd-gmp"]["exact"] and not backends["highs"]["exact"]
