"""lfd-lab: a headless MuJoCo lab for learning from demonstration.

`lab.make("lab/CartPole-v0")` builds an environment; `lab.list_envs()` lists them. Importing
`lab` registers every env id with Gymnasium, so `gymnasium.make("lab/CartPole-v0")` works after
`import lab` (`gymnasium.register_envs(lab)` says so to a linter).
Subpackages: `lab.sim` (the only code that touches mujoco), `lab.envs` (the Gymnasium face),
`lab.domains` (one package per domain, and the suite), `lab.experts` (LQR), `lab.learners`,
`lab.data`, `lab.harness`.
"""

import os as _os
import platform as _platform
import sys as _sys
import warnings as _warnings

__version__ = "0.1.0"

# Same seed, same versions -> the same numbers across x86-64 CPUs (the aim). OpenBLAS and NumPy
# choose SIMD kernels by the CPU they load on, and kernels of different widths round
# differently: a chaotic learning run amplifies that (the golden swing-up and LQR curves moved
# on an AMD EPYC with AVX2 against the machine they were recorded on). Where the CPU has AVX2
# and FMA, both are pinned to their AVX2 kernels (forcing them elsewhere would crash on an
# illegal instruction). The variables act only if set before NumPy loads; when NumPy is already
# loaded they are left unset, so that worker processes compute like this one. Set them
# yourself to override. Numba (RFWR's compiled kernels) compiles for the CPU it runs on unless
# told a target: it is pinned to the same AVX2 generation, which also lets its on-disk cache
# serve any such machine. Not pinned: glibc's libm and MuJoCo's own code.
CPU_KERNELS = {"OPENBLAS_CORETYPE": "Haswell", "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR",
               "NUMBA_CPU_NAME": "haswell"}


def _has_avx2_fma() -> bool:
    try:
        with open("/proc/cpuinfo") as f:
            flags = next((line.split(":", 1)[1].split() for line in f if line.startswith("flags")), [])
    except OSError:  # not Linux: leave the kernels to the libraries
        return False
    return "avx2" in flags and "fma" in flags


if _platform.machine().lower() in ("x86_64", "amd64") and _has_avx2_fma():
    _unset = [k for k in CPU_KERNELS if k not in _os.environ]
    if _unset and "numpy" in _sys.modules:
        _warnings.warn(f"numpy was imported before lab, so {', '.join(_unset)} cannot pin its CPU kernels; "
                       "numbers may differ in the last bits from other machines (import lab first, or set them "
                       "in the environment)", RuntimeWarning, stacklevel=2)
    elif _unset:
        for _key in _unset:
            _os.environ[_key] = CPU_KERNELS[_key]


# Numba's on-disk cache (``cache=True``) checks only the source file of the function it
# loads, not the kernels that function calls from other modules: after an edit to
# lab/learners/rfwr/compiled.py a cached CTD agent step (lab/learners/ctd/compiled.py) would
# still run the old RFWR kernels. So the cache lives in a folder named by a hash of every
# module with compiled kernels (tests/test_packaging.py keeps this list complete); set
# NUMBA_CACHE_DIR yourself to override.
KERNEL_MODULES = ("learners/rfwr/compiled.py", "learners/ctd/compiled.py", "learners/policy_id/subspace.py", "sim/native.py",
                  "domains/arm_pole/servo.py")
# Plain Python functions the kernel modules compile by reference (lab.angles.wrap_float): hashed too.
KERNEL_SOURCES = ("angles.py",)


def _kernel_cache_dir() -> str:
    import hashlib

    digest = hashlib.sha256()
    here = _os.path.dirname(_os.path.abspath(__file__))
    for name in KERNEL_MODULES + KERNEL_SOURCES:
        with open(_os.path.join(here, name), "rb") as f:
            digest.update(f.read())
    base = _os.environ.get("XDG_CACHE_HOME") or _os.path.join(_os.path.expanduser("~"), ".cache")
    folder = _os.path.join(base, "lfd-lab", "numba", digest.hexdigest()[:16])
    try:
        _os.makedirs(folder, exist_ok=True)
        if not _os.access(folder, _os.W_OK | _os.X_OK):
            raise PermissionError(folder)
    except OSError:  # no writable home (a locked-down server or container): the temp folder
        import tempfile

        user = getattr(_os, "getuid", lambda: 0)()
        folder = _os.path.join(tempfile.gettempdir(), f"lfd-lab-numba-{user}", digest.hexdigest()[:16])
    return folder


if "NUMBA_CACHE_DIR" not in _os.environ:
    if "numba" in _sys.modules:
        _warnings.warn("numba was imported before lab, so its cache cannot be keyed by lab's kernel sources; "
                       "a cached kernel may run stale code after an edit (import lab first)", RuntimeWarning,
                       stacklevel=2)
    else:
        _os.environ["NUMBA_CACHE_DIR"] = _kernel_cache_dir()


# The env ids, registered with Gymnasium without importing the domains (1 s, and every
# domain's code would join every job's import closure and fingerprint). The table is data:
# tests/test_suite.py keeps it equal to what the suite registers, and the suite's own
# registration (lab.envs.registry) finds these specs identical and leaves them be.
ENV_IDS_FILE = _os.path.join(_os.path.dirname(_os.path.abspath(__file__)), "domains", "env_ids.json")


def _register_env_ids() -> None:
    import json

    import gymnasium

    with open(ENV_IDS_FILE) as f:
        table = json.load(f)
    for env_id, spec in table.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=spec["entry_point"],
                               max_episode_steps=spec["max_episode_steps"], disable_env_checker=True)


_register_env_ids()


def make(name: str, **config):
    """Build a task's environment by env id (see `lab.list_envs()`), domain name or
    ``domain/task``; `config` overrides its defaults."""
    from lab.domains import make as _make

    return _make(name, **config)


def list_envs() -> list[str]:
    """The env ids of every task of every domain, sorted."""
    from lab.domains import list_envs as _list_envs

    return _list_envs()


__all__ = ["__version__", "make", "list_envs"]
