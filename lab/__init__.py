"""lfd-lab: a headless MuJoCo lab for learning from demonstration.

`lab.make("lab/CartPole-v0")` builds an environment; `lab.list_envs()` lists them.
Subpackages: `lab.sim` (the only code that touches mujoco), `lab.envs`, `lab.experts`,
`lab.learners`, `lab.data`, `lab.harness`.
"""

__version__ = "0.1.0"


def make(env_id: str, **config):
    """Build a registered environment (see `lab.list_envs()`); `config` overrides its defaults."""
    from lab.envs import make as _make

    return _make(env_id, **config)


def list_envs() -> list[str]:
    """The ids of every registered environment, sorted."""
    from lab.envs import list_envs as _list_envs

    return _list_envs()


__all__ = ["__version__", "make", "list_envs"]
