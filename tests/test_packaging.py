"""The wheel carries the MJCF models, so an installed (non-editable) lab finds them."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(out), str(ROOT)],
        check=True,
    )
    (built,) = out.glob("lfd_lab-*.whl")
    return built


def test_wheel_ships_models_and_console_script(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    for model in (ROOT / "models").rglob("*.xml"):
        assert f"lab/models/{model.relative_to(ROOT / 'models')}" in names
    assert "lab/sim/simulation.py" in names
    entry_points = next(n for n in names if n.endswith("entry_points.txt"))
    assert "lab = lab.cli:main" in zipfile.ZipFile(wheel).read(entry_points).decode()


def test_installed_wheel_loads_models_outside_the_repository(wheel, tmp_path):
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target), str(wheel)], check=True)
    probe = (
        "import lab, lab.sim; "
        "assert lab.__file__.startswith(%r), lab.__file__; "
        "print(lab.sim.models_dir()); "
        "env = lab.make('cartpole'); env.reset(seed=0); env.step([0.0])"
    ) % str(target)
    out = subprocess.run(
        [sys.executable, "-c", probe], cwd=tmp_path, env={"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin"},
        capture_output=True, text=True, check=True,
    ).stdout
    assert out.strip() == str(target / "lab" / "models")


def test_numba_cache_is_keyed_by_every_module_with_compiled_kernels():
    """lab.KERNEL_MODULES names the numba cache's folder (numba itself does not notice an edit
    to a kernel that a cached kernel calls from another module): it must list every such module."""
    import os

    import lab

    lab_dir = ROOT / "lab"
    import re

    compiles = re.compile(r"@(njit|cfunc)\b|\bnjit\(")
    with_kernels = sorted(str(p.relative_to(lab_dir)) for p in lab_dir.rglob("*.py")
                          if compiles.search(p.read_text(encoding="utf-8")))
    assert with_kernels == sorted(lab.KERNEL_MODULES)
    # Plain functions a kernel module compiles by reference (``njit(...)(wrap_float)``) are
    # kernels too: their modules are in the hash (KERNEL_SOURCES).
    by_reference = set()
    for module in lab.KERNEL_MODULES:
        text = (lab_dir / module).read_text(encoding="utf-8")
        for name in re.findall(r"njit\([^)]*\)\((\w+)\)", text):
            source = re.search(rf"^from lab\.([\w.]+) import .*\b{name}\b", text, re.M)
            assert source, f"{module} compiles {name}, imported from outside lab or not at all"
            by_reference.add(source.group(1).replace(".", "/") + ".py")
    assert by_reference == set(lab.KERNEL_SOURCES)
    if "NUMBA_CACHE_DIR" in os.environ and os.environ["NUMBA_CACHE_DIR"].startswith(lab._kernel_cache_dir()[:-17]):
        assert os.environ["NUMBA_CACHE_DIR"] == lab._kernel_cache_dir()


def test_numba_cache_falls_back_to_the_temp_folder_without_a_writable_home(tmp_path, monkeypatch):
    """With no writable cache home (a read-only home on a server), the kernels' cache goes to
    the temp folder instead of failing on the first compiled call."""
    import os
    import tempfile

    import lab

    blocker = tmp_path / "not-a-folder"
    blocker.write_text("a file where the cache home should be")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    folder = lab._kernel_cache_dir()
    assert folder.startswith(tempfile.gettempdir())
    assert len(os.path.basename(folder)) == 16  # still named by the kernels' hash
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    assert lab._kernel_cache_dir().startswith(str(tmp_path / "cache"))
