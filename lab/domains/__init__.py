"""The lab's domains, one package each (dm_control style), and the suite that lists them.

A domain package ``lab/domains/<name>/`` holds the domain's physical constants
(``constants.py``), its named physics accessors (``physics.py``), its task(s) with their
configuration and observation channels (``tasks.py``), its analytic dynamics where one exists
(``dynamics.py``) and its experts (``experts.py``), and registers itself in the suite
(``__init__.py``). The MJCF lives in ``models/<name>/``. Importing this package registers
every domain, so ``gymnasium.make("lab.domains:lab/CartPole-v0")`` works for plain Gymnasium
users.

The domain packages are found, not listed: every subpackage of this folder is imported, in
name order. Adding a domain is adding its folder; no shared file changes, so the records of
the other domains' experiments stay fresh (``lab.harness.fingerprint`` follows a domain into
a job's code when the job names it).
"""

import importlib as _importlib
import pkgutil as _pkgutil

from lab.domains.suite import Domain, Expert, SuiteTask, domain, domains, list_envs, make, make_expert, register, task, tasks

for _package in sorted(info.name for info in _pkgutil.iter_modules(__path__) if info.ispkg):
    _importlib.import_module(f"{__name__}.{_package}")  # each registers itself

__all__ = ["Domain", "Expert", "SuiteTask", "domain", "domains", "list_envs", "make", "make_expert", "register", "task",
           "tasks"]
