"""snsgrasp from Python: Synthetic Nervous Systems with time-history-dependent
modulation, the soft grasper they control, trials and experiments, over the
same Rust core as the ``snsgrasp`` command line.

- :class:`Network` (``Network.from_toml`` for a file, ``Network.from_toml_str``
  for text, :class:`Builder`), ``net.simulate`` (read-only arrays),
  ``net.simulator()`` for closed loops in Python;
- :class:`GraspEnv`, the grasper as a Gymnasium environment (registered as
  ``snsgrasp/Grasp-v0``, :data:`ENV_ID`; present when Gymnasium is installed);
- :func:`trial` and :func:`experiment`, as ``snsgrasp trial`` / ``experiment``;
- :func:`tune`, as ``snsgrasp tune``, in-process or over any executor (a Dask cluster);
- :func:`gradient` and :func:`train`, as ``snsgrasp gradient`` / ``train``;
- :func:`from_sns_toolbox`, an SNS-Toolbox 1.5 network mapped exactly onto
  this model.

Every bad argument raises ``ValueError`` with the command line's message,
naming the argument as the Python signature spells it (``mass_kg``,
``params["k"]``, ``threads``); a
file the operating system refuses raises :class:`MissingFileError` (a
``FileNotFoundError``) or :class:`FileAccessError` (an ``OSError``), both also
``ValueError``. A count or seed that is not a non-negative integer is refused
naming it (``ValueError``; ``TypeError`` for a float or another type).
Parameter settings (``params`` of :func:`trial`, :func:`experiment` and
:func:`controller_network`, ``scene`` of :func:`experiment`) are a dict
``{"k": 8}``, a list of ``"name=value"`` strings or one such string, all
alike. A Rust panic (a bug) is a ``RuntimeError`` saying so, never a
``PanicException``.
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
from .calibration import calibrate
from .sns_toolbox import from_sns_toolbox
from .training import TrainResult, gradient, train
from .trials import Trial, experiment, trial
from .tuning import TuneResult, tune

#: The Gymnasium id of :class:`GraspEnv` (``gymnasium.make(snsgrasp.ENV_ID)``).
ENV_ID = "snsgrasp/Grasp-v0"

__all__ = [
    "Builder",
    "ENV_ID",
    "FileAccessError",
    "MissingFileError",
    "Network",
    "Simulator",
    "TrainResult",
    "Trial",
    "TuneResult",
    "__version__",
    "calibrate",
    "controller_network",
    "experiment",
    "from_sns_toolbox",
    "gradient",
    "random_network",
    "train",
    "trial",
    "tune",
]

try:
    import gymnasium as _gym
except ImportError:  # gymnasium is optional: without it there is no GraspEnv

    def __getattr__(name):
        if name == "GraspEnv":
            raise ImportError("snsgrasp.GraspEnv needs Gymnasium: pip install gymnasium")
        raise AttributeError(f"module 'snsgrasp' has no attribute {name!r}")

else:
    from .env import GraspEnv

    __all__.insert(__all__.index("MissingFileError"), "GraspEnv")
    if ENV_ID not in _gym.registry:
        _gym.register(id=ENV_ID, entry_point="snsgrasp.env:GraspEnv")
    del _gym
