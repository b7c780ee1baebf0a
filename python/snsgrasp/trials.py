"""Trials and experiments, as ``snsgrasp trial`` and ``snsgrasp experiment``."""

from __future__ import annotations

import csv
import json
import os
import tempfile
from dataclasses import dataclass, field
from typing import Any, Dict, List, Mapping, Optional, Sequence, Union

import numpy as np

from . import _core

PathLike = Union[str, "os.PathLike[str]"]
#: Parameter settings: ``{name: value}`` (a list of values: a sweep, in
#: ``experiment``'s ``params``), a sequence of ``"name=value"`` strings, or
#: one such string; every form gives the same result.
Settings = Union[None, str, Sequence[str], Mapping[str, Any]]


@dataclass
class Trial:
    """One trial: its summary (``summary.json``) and traces, one row per step."""

    summary: Dict[str, Any]
    #: ``trace.csv`` columns: numeric ones as float64 arrays, ``phase_name`` as a list.
    trace: Dict[str, Any]
    #: Network inputs per step, ``[steps, 12]``, columns ``input_names``.
    inputs: np.ndarray
    input_names: List[str]
    #: Every neuron's output y per step, ``[steps, neurons]``, columns ``neuron_names``.
    neurons: np.ndarray
    neuron_names: List[str] = field(default_factory=list)
    #: Each jaw's pad travel per step (m, 0 = open), ``[steps, 3]``.
    jaw_travel_m: Optional[np.ndarray] = None
    #: The box's orientation per step (x, y, z, w), ``[steps, 4]``.
    object_rotation: Optional[np.ndarray] = None
    #: The trial's scene parameters (``SceneParams``: geometry, target, ...).
    scene: Dict[str, Any] = field(default_factory=dict)

    def to_rerun(self, path: PathLike) -> None:
        """Writes the trial as a Rerun recording ``path`` (``.rrd``): the
        scene in 3D at its true poses, contact forces, the phase, every
        input and neuron, sensed against true (:mod:`snsgrasp.replay`;
        needs ``rerun-sdk``)."""
        from . import replay

        replay.trial_to_rerun(self, path)


def trial(
    controller: str,
    mass_kg: float,
    *,
    seed: int = 0,
    params: Settings = None,
    noise: float = 0.0,
    config: Optional[PathLike] = None,
    out: Optional[PathLike] = None,
) -> Trial:
    """One closed-loop pick-and-place trial (``snsgrasp trial``).

    ``controller``: position, velocity, modulated, stiffness, plastic or
    touch (docs/controller.md); ``params``: controller
    parameters (``--set NAME=VALUE``): ``{"k": 8}``, ``["k=8"]`` or
    ``"k=8"``; a bad name or value raises ``ValueError`` naming it; ``config``: a TOML file of them
    (``--config``); ``noise``: std of the sensed gripper position (m); ``out``:
    a folder to also write the CLI's files (trace.csv, inputs.csv,
    neurons.csv, summary.json, trial.png, trial.svg) into.
    """
    r = _core.trial(
        str(controller),
        float(mass_kg),
        seed=seed,
        noise_m=float(noise),
        config=os.fspath(config) if config is not None else None,
        params=params,
        out=os.fspath(out) if out is not None else None,
    )
    return Trial(
        summary=json.loads(r["summary"]),
        trace=r["trace"],
        inputs=r["inputs"],
        input_names=r["input_names"],
        neurons=r["neurons"],
        neuron_names=r["neuron_names"],
        jaw_travel_m=r["jaw_travel_m"],
        object_rotation=r["object_rotation"],
        scene=json.loads(r["scene"]),
    )


def _cell(text: str) -> Any:
    if text == "":
        return None
    if text in ("true", "false"):
        return text == "true"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def read_rows(path: PathLike) -> List[Dict[str, Any]]:
    """The rows of a ``trials.csv`` as dicts (numbers, booleans, None for empty cells)."""
    with open(path, newline="") as f:
        return [{k: _cell(v) for k, v in row.items()} for row in csv.DictReader(f)]


def experiment(
    out: Optional[PathLike] = None,
    *,
    config: Optional[PathLike] = None,
    controllers: Union[None, str, Sequence[str]] = None,
    reps: Optional[int] = None,
    objects: Optional[int] = None,
    seed: Optional[int] = None,
    noise: Optional[float] = None,
    threads: Optional[int] = None,
    params: Settings = None,
    scene: Settings = None,
    shard: Union[None, str, Sequence[int]] = None,
    networks: Optional[Mapping[str, PathLike]] = None,
) -> List[Dict[str, Any]]:
    """The Fig. 5 / Table 1 protocol (``snsgrasp experiment``); returns the
    rows of ``trials.csv`` (``pandas.DataFrame(rows)`` works).

    Options are the CLI's: ``params`` maps a controller parameter to a value
    (``--set NAME=VALUE``) or to a list of values (a sweep, ``--set
    NAME=V1,V2``); ``scene`` maps a scene parameter to a value
    (``--scene-set NAME=VALUE``); both also take a list of ``"name=value"``
    strings or one such string; ``shard`` is ``"i/n"`` or ``(i, n)``;
    ``networks`` maps a controller to a network file run in place of the
    built one (``--network VARIANT=FILE``). With ``out``, the
    CLI's files are written there (and an interrupted run resumes there);
    without, the run goes to a temporary folder that is removed.
    """
    if controllers is not None and not isinstance(controllers, str):
        names = list(controllers)
        if not names or not all(isinstance(c, str) for c in names):
            raise ValueError(f"controllers = {controllers!r}: name at least one controller, each a str")
        controllers = ",".join(names)
    if shard is not None and not isinstance(shard, str):
        try:
            i, n = shard
        except (TypeError, ValueError):
            raise ValueError(f"shard = {shard!r}: give \"I/N\" or (I, N)") from None
        shard = f"{i}/{n}"
    kwargs = dict(
        config=os.fspath(config) if config is not None else None,
        controllers=controllers,
        reps=reps,
        objects=objects,
        seed=seed,
        noise=noise,
        threads=threads,
        params=params,
        scene=scene,
        shard=shard,
        network=[f"{v}={os.fspath(p)}" for v, p in (networks or {}).items()],
    )
    if out is not None:
        _core.experiment(os.fspath(out), **kwargs)
        return read_rows(os.path.join(os.fspath(out), "trials.csv"))
    with tempfile.TemporaryDirectory(prefix="snsgrasp-experiment-") as tmp:
        _core.experiment(tmp, **kwargs)
        return read_rows(os.path.join(tmp, "trials.csv"))
