"""snsgrasp from Python: Synthetic Nervous Systems with time-history-dependent
modulation, the soft grasper they control, trials and experiments, over the
same Rust core as the ``snsgrasp`` command line.

- :class:`Network` (``Network.from_toml`` for a file, ``Network.from_toml_str``
  for text, :class:`Builder`), ``net.simulate`` (read-only arrays),
  ``net.simulator()`` for closed loops in Python;
- :class:`GraspEnv`, the grasper as a Gymnasium environment (registered as
  ``snsgrasp/Grasp-v0`` when Gymnasium is installed);
- :func:`trial` and :func:`experiment`, as ``snsgrasp trial`` / ``experiment``;
- :func:`gradient` and :func:`train`, as ``snsgrasp gradient`` / ``train``;
- :func:`from_sns_toolbox`, an SNS-Toolbox 1.5 network mapped exactly onto
  this model.

Every bad argument raises ``ValueError`` with the command line's message; a
file the operating system refuses raises :class:`MissingFileError` (a
``FileNotFoundError``) or :class:`FileAccessError` (an ``OSError``), both also
``ValueError``. A count or seed that is not a non-negative integer is refused
naming it (``ValueError``; ``TypeError`` for a float or another type).
"""

from ._core import (
    Builder,
    FileAccessError,
    MissingFileError,
    Network,
    Simulator,
    __version__,
    controller_network,
    random_network,
)
from .sns_toolbox import from_sns_toolbox
from .training import TrainResult, gradient, train
from .trials import Trial, experiment, trial

__all__ = [
    "Builder",
    "FileAccessError",
    "GraspEnv",
    "MissingFileError",
    "Network",
    "Simulator",
    "TrainResult",
    "Trial",
    "__version__",
    "controller_network",
    "experiment",
    "from_sns_toolbox",
    "gradient",
    "random_network",
    "train",
    "trial",
]

ENV_ID = "snsgrasp/Grasp-v0"


def __getattr__(name):
    # GraspEnv needs gymnasium; import it only when asked for.
    if name == "GraspEnv":
        from .env import GraspEnv

        return GraspEnv
    raise AttributeError(f"module 'snsgrasp' has no attribute {name!r}")


try:
    import gymnasium as _gym
except ImportError:  # gymnasium is optional
    pass
else:
    if ENV_ID not in _gym.registry:
        _gym.register(id=ENV_ID, entry_point="snsgrasp.env:GraspEnv")
