"""Type stubs of the extension module snsgrasp._core (crates/py)."""

from os import PathLike
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, PathLike[str]]
#: Parameter settings: {name: value} (a list of values: a sweep, where taken),
#: a sequence of "name=value" strings, or one such string.
_Settings = Union[Mapping[str, Union[float, Sequence[float]]], Sequence[str], str, None]

class MissingFileError(FileNotFoundError, ValueError):
    """A file that does not exist; ``errno`` is set, ``str()`` is the command line's message."""

class FileAccessError(OSError, ValueError):
    """A file the operating system refused to read or write; ``errno`` is set."""

class Network:
    """A compiled network for one time step, with its description."""

    sns_toolbox: Dict[str, Any]  # set by from_sns_toolbox
    @staticmethod
    def from_toml(path: _Path, dt: Optional[float] = None) -> Network:
        """The network file at ``path``; ``dt`` overrides the file's."""
    @staticmethod
    def from_toml_str(text: str, dt: Optional[float] = None) -> Network:
        """A network from TOML text (what ``to_toml`` writes); ``dt`` overrides the text's."""
    @property
    def names(self) -> List[str]: ...
    @property
    def input_names(self) -> List[str]: ...
    @property
    def dt(self) -> float: ...
    def __len__(self) -> int: ...
    def to_toml(self) -> str: ...
    def draw(self, path: _Path, title: str = "") -> None:
        """Draws the network as a layered diagram (Fig. 3 for a controller network), SVG or PNG by ``path``'s extension."""
    @overload
    def simulate(
        self, inputs: Optional[npt.ArrayLike] = None, record: str = "y", steps: Optional[int] = None
    ) -> npt.NDArray[np.float64]:
        """Read-only arrays over the recording's memory (``.copy()`` for a writeable one)."""
    @overload
    def simulate(
        self, inputs: Optional[npt.ArrayLike], record: Sequence[str], steps: Optional[int] = None
    ) -> Dict[str, npt.NDArray[np.float64]]: ...
    def simulator(self) -> Simulator: ...
    @property
    def learned_names(self) -> List[str]:
        """The names of the values the network's [[plasticity]] rules learn, in file order."""

class Simulator:
    """One state of a network, stepped one time step per call."""

    def step(self, x: npt.ArrayLike) -> npt.NDArray[np.float64]: ...
    def reset(self, keep_learned: bool = False) -> None:
        """Back to the initial state; ``keep_learned`` carries the learned values and traces."""
    @property
    def learned(self) -> List[Tuple[str, float]]:
        """The learned values of the state, ``(name, value)`` in rule order."""
    @property
    def traces(self) -> List[Tuple[str, float]]:
        """The eligibility traces of the rules, ``(name, e)``."""
    def set_learned(self, name: str, value: float) -> None: ...
    def learned_toml(self) -> str:
        """The network file with the learned values as start values."""
    @property
    def y(self) -> npt.NDArray[np.float64]: ...
    @property
    def h(self) -> npt.NDArray[np.float64]: ...
    @property
    def a(self) -> npt.NDArray[np.float64]: ...
    @property
    def steps(self) -> int: ...

class Builder:
    """A network description under construction; build() validates and compiles it."""

    def __init__(self, dt: Optional[float] = None) -> None: ...
    def modulation(
        self, tau_m: Optional[float] = None, delay: Optional[float] = None, beta: Optional[float] = None
    ) -> Builder: ...
    def add_neuron(
        self,
        name: str,
        tau: float,
        bias: float = 0.0,
        init: float = 0.0,
        k: float = 0.0,
        alpha: int = 1,
        tau_m: Optional[float] = None,
        delay: Optional[float] = None,
        beta: Optional[float] = None,
    ) -> Builder: ...
    def add_synapse(self, from_: str, to: str, w: float = 0.0, v: float = 0.0) -> Builder: ...
    def add_modulatory(self, from_: str, to: str, weight: float = 1.0) -> Builder: ...
    def add_input(self, name: str, to: str, gain: float = 1.0) -> Builder: ...
    def spike(
        self,
        name: str,
        theta0: float,
        tau_theta: float,
        m: float = 0.0,
        reset: float = 0.0,
        leak: float = 1.0,
        increment: float = 0.0,
        floor: Optional[float] = None,
    ) -> Builder: ...
    def add_spiking_synapse(
        self,
        from_: str,
        to: str,
        g_max: float,
        e: float,
        tau_s: float,
        delay: int = 0,
        increment: Optional[float] = None,
    ) -> Builder: ...
    def to_toml(self) -> str: ...
    def build(self, dt: Optional[float] = None) -> Network: ...

class Env:
    """The grasper scene (Rapier); GraspEnv wraps it."""

    def __init__(self, params_json: str) -> None: ...
    @staticmethod
    def observation_names() -> List[str]: ...
    def params_json(self) -> str: ...
    def reset(self, seed: int) -> Tuple[npt.NDArray[np.float64], Dict[str, bool]]: ...
    def step(
        self, x: float, y: float, z: float, closure: float
    ) -> Tuple[npt.NDArray[np.float64], Dict[str, bool]]: ...

def trial(
    controller: str,
    mass_kg: float,
    seed: int = 0,
    noise_m: float = 0.0,
    config: Optional[_Path] = None,
    params: _Settings = None,
    out: Optional[_Path] = None,
) -> Dict[str, Any]: ...
def experiment(
    out: _Path,
    config: Optional[_Path] = None,
    controllers: Optional[str] = None,
    reps: Optional[int] = None,
    objects: Optional[int] = None,
    seed: Optional[int] = None,
    noise: Optional[float] = None,
    threads: Optional[int] = None,
    params: _Settings = None,
    scene: _Settings = None,
    shard: Optional[str] = None,
    network: Sequence[str] = ...,
) -> Tuple[List[Tuple[str, int, int]], int, int]: ...
def calibrate(
    spec_json: str,
    out: Optional[str] = None,
    evaluate: Optional[Callable[[List[List[float]]], List[float]]] = None,
) -> str: ...
def calibrate_eval(spec_json: str, candidate: Sequence[float]) -> float: ...
def tune_spec(
    controller: str,
    fit: str,
    *,
    path: Optional[str] = None,
    scene: Optional[str] = None,
    scene_config: Optional[_Path] = None,
    scene_set: _Settings = None,
    config: Optional[_Path] = None,
    params: _Settings = None,
    masses_g: Optional[str] = None,
    trials_per_eval: Optional[int] = None,
    objective: Optional[str] = None,
    seed: Optional[int] = None,
    budget: Optional[int] = None,
    popsize: Optional[int] = None,
    sigma0: Optional[float] = None,
    max_time: Optional[float] = None,
    sns_dt: Optional[str] = None,
    ranges: Sequence[str] = ...,
) -> str: ...
def tune_eval(spec: str, candidate: Sequence[float]) -> Dict[str, Any]: ...

class TuneSession:
    def __init__(self, spec: str, out: Optional[_Path] = None) -> None: ...
    def finished(self) -> bool: ...
    def pending(self) -> List[Tuple[int, List[float]]]: ...
    def put(self, index: int, result: Mapping[str, Any]) -> None: ...
    def evaluate_pending(self, threads: Optional[int] = None) -> None: ...
    def finish(self) -> str: ...

def gradient(
    net: Union[Network, _Path], data: _Path, learn: str, data_text: Optional[str] = None
) -> str: ...
def train(
    net: Union[Network, _Path],
    data: _Path,
    learn: str,
    epochs: int,
    batch: int,
    lr: float,
    optimizer: str = "adam",
    lr_decay: float = 1.0,
    clip_grad: Optional[float] = None,
    seed: int = 0,
    val: Optional[_Path] = None,
    out: Optional[_Path] = None,
    data_text: Optional[str] = None,
    val_text: Optional[str] = None,
    keep: str = "last",
) -> Tuple[Network, str, Dict[str, npt.NDArray[Any]]]: ...
def controller_network(
    controller: str, config: Optional[_Path] = None, params: _Settings = None, *, set: _Settings = None
) -> Network:
    """The exact controller network a trial runs; ``set`` is ``params`` under the CLI's name."""

def random_network(neurons: int, density: float = 0.1, seed: int = 1) -> Network: ...
def success_rule() -> List[Tuple[str, float]]: ...
def rust_step_seconds(net: Network, x: Sequence[float], steps: int) -> float: ...
def rust_env_step_seconds(params_json: str, command: Sequence[float], steps: int) -> float: ...
def _panic_for_test(message: str) -> None: ...
def _python_terms(message: str) -> str: ...
