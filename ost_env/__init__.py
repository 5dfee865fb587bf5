"""ost_env: the Object-Sorting Task world as a PettingZoo parallel environment.

``from ost_env import ost_v0``; ``ost_v0.parallel_env(**config)``. Importing the package also
registers ``ost/object_sorting-v0`` for ``pettingzoo.make("parallel", ...)`` where the installed
PettingZoo has a registry, and ``ost/ObjectSortingModule-v0`` (one robot learns one module, see
``ost_env.single_learner``) for ``gymnasium.make``.
"""

from ost_env import ost_v0
from ost_env.config import OSTConfig
from ost_env.env import OSTParallelEnv
from ost_env.world.generator import ObjectSpec

ENV_ID = "ost/object_sorting-v0"
SINGLE_LEARNER_ID = "ost/ObjectSortingModule-v0"


def _register() -> None:
    try:
        from pettingzoo import register
    except ImportError:  # a PettingZoo without a registry: direct imports still work
        return
    register("parallel", ENV_ID, entry_point="ost_env.ost_v0:parallel_env")
    register("aec", ENV_ID, entry_point="ost_env.ost_v0:env")


def _register_gymnasium() -> None:
    import gymnasium

    # a string entry point: the module is imported only when the env is made
    gymnasium.register(
        SINGLE_LEARNER_ID, entry_point="ost_env.single_learner:ObjectSortingModuleEnv"
    )


_register()
_register_gymnasium()

__all__ = ["ENV_ID", "SINGLE_LEARNER_ID", "OSTConfig", "OSTParallelEnv", "ObjectSpec", "ost_v0"]
