"""Calibrating the scene from rig logs, as ``snsgrasp rig calibrate``."""

from __future__ import annotations

import json
import os
from typing import Any, Dict, Optional, Sequence, Union

from . import _core

PathLike = Union[str, "os.PathLike[str]"]


def _int(name: str, value: Any, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < least or value >= 2**64:
        raise ValueError(f"{name} = {value!r}: must be an integer >= {least}")
    return value


def calibrate(
    run_dirs: Sequence[PathLike],
    fit: Union[str, Sequence[str]],
    *,
    scene: str = "hardware",
    scene_config: Optional[PathLike] = None,
    seed: int = 1,
    budget: int = 300,
    out: Optional[PathLike] = None,
    executor: Any = None,
) -> Dict[str, Any]:
    """Fits the scene parameters ``fit`` (names, or one comma-separated
    string) to the logged ``rig run`` folders ``run_dirs`` by replaying
    their commands through the scene, as ``snsgrasp rig calibrate`` does
    (docs/rig.md, "Calibrating the scene from rig logs"); returns
    ``report.json`` as a dict. With ``out``, ``scene.toml``, ``report.json``
    and ``fit.png/.svg`` are written there (a new or empty folder).

    ``executor``, any :class:`concurrent.futures.Executor` (a process pool,
    ``distributed.Client(...).get_executor()``, ...), receives each
    generation's candidate evaluations, one picklable call
    ``_core.calibrate_eval(spec_json, candidate)`` each; the result is the
    same as in process. The run folders must be readable at the same
    paths by the executor's workers (they are made absolute here).
    """
    if isinstance(run_dirs, (str, bytes, os.PathLike)):
        raise ValueError(f"run_dirs = {run_dirs!r}: give a list of rig run folders")
    runs = [os.path.abspath(os.fspath(d)) for d in run_dirs]
    if isinstance(fit, str):
        names = [n.strip() for n in fit.split(",") if n.strip()]
    else:
        names = list(fit)
        if not all(isinstance(n, str) for n in names):
            raise ValueError(f"fit = {fit!r}: give parameter names (str)")
    if scene not in ("hardware", "sim"):
        raise ValueError(f"scene = {scene!r}: must be \"hardware\" or \"sim\"")
    spec = {
        "runs": runs,
        "fit": names,
        "scene": scene,
        "scene_config": os.path.abspath(os.fspath(scene_config)) if scene_config is not None else None,
        "seed": _int("seed", seed, 0),
        "budget": _int("budget", budget, 0),
    }
    spec_json = json.dumps(spec, sort_keys=True)
    evaluate = None
    if executor is not None:
        if not hasattr(executor, "map"):
            raise ValueError(f"executor = {executor!r}: give a concurrent.futures.Executor")

        def evaluate(candidates):
            return list(executor.map(_core.calibrate_eval, [spec_json] * len(candidates), candidates))

    text = _core.calibrate(spec_json, os.fspath(out) if out is not None else None, evaluate)
    return json.loads(text)
