"""The lab's domains, one package each (dm_control style), and the suite that lists them.

A domain package ``lab/domains/<name>/`` holds the domain's physical constants
(``constants.py``), its named physics accessors (``physics.py``), its task(s) with their
configuration and observation channels (``tasks.py``), its analytic dynamics where one exists
(``dynamics.py``) and its experts (``experts.py``), and registers itself in the suite
(``__init__.py``). The MJCF lives in ``models/<name>/``. Importing this package registers
every domain, so ``gymnasium.make("lab.domains:lab/CartPole-v0")`` works for plain Gymnasium
users.
"""

from lab.domains import cartpole, pendulum  # noqa: F401  (each registers itself)
from lab.domains.suite import Domain, Expert, Task, domain, domains, list_envs, make, make_expert, register, task, tasks

__all__ = ["Domain", "Expert", "Task", "domain", "domains", "list_envs", "make", "make_expert", "register", "task",
           "tasks"]
