from ._core import Builder as Builder
from ._core import FileAccessError as FileAccessError
from ._core import MissingFileError as MissingFileError
from ._core import Network as Network
from ._core import Simulator as Simulator
from ._core import __version__ as __version__
from ._core import controller_network as controller_network
from ._core import random_network as random_network
from .env import GraspEnv as GraspEnv
from .calibration import calibrate as calibrate
from .sns_toolbox import from_sns_toolbox as from_sns_toolbox
from .training import TrainResult as TrainResult
from .training import gradient as gradient
from .training import train as train
from .trials import Trial as Trial
from .trials import experiment as experiment
from .trials import trial as trial
from .tuning import TuneResult as TuneResult
from .tuning import tune as tune

ENV_ID: str

__all__ = [
    "Builder",
    "ENV_ID",
    "FileAccessError",
    "GraspEnv",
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
