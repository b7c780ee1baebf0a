"""Tuning controller parameters, as ``snsgrasp tune``, in this process or
over any :class:`concurrent.futures.Executor` (a process pool, a Dask or Ray
cluster): ``docs/python.md`` ("Tuning on a cluster") and ``docs/tuning.md``."""

from __future__ import annotations

import inspect
import json
import os
from dataclasses import dataclass, field
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

from . import _core
from .trials import PathLike, Settings

#: Search ranges: ``{name: (lower, upper)}`` or ``"name=lo:hi"`` strings.
Ranges = Union[None, str, Sequence[str], Mapping[str, Tuple[float, float]]]


@dataclass
class TuneResult:
    """What a tuning run found (the contents of ``report.json``,
    ``evals.csv`` and ``params.toml``)."""

    #: The best candidate's fitted parameters ``{name: value}``.
    best_params: Dict[str, float]
    #: The best candidate's objective (maximised).
    objective: float
    #: ``report.json``'s ``best``: generation, index, params, objective,
    #: success_rate, mean_max_force_n, mean_attempts, trials, failed_runs.
    best: Dict[str, Any]
    #: The rows of ``evals.csv`` in order, one dict per evaluation
    #: (``pandas.DataFrame(result.evals)`` works).
    evals: List[Dict[str, Any]]
    #: ``report.json`` (its ``wall_s`` and ``trials_per_s`` are this call's).
    report: Dict[str, Any] = field(repr=False)
    #: The text of ``params.toml`` (a ``--config`` file of trial,
    #: experiment and rig run).
    params_toml: str = field(repr=False, default="")


def _evaluate(spec: str, candidate: List[float]) -> Dict[str, Any]:
    """One evaluation (``_core.tune_eval``), a module-level function so
    every executor can pickle it by name."""
    return _core.tune_eval(spec, candidate)


def _joined(name: str, value: Union[None, str, Sequence[Any]]) -> Optional[str]:
    """A str, or a sequence joined by ``,`` (each item a str or a number)."""
    if value is None or isinstance(value, str):
        return value
    try:
        items = list(value)
    except TypeError:
        raise ValueError(f"{name} = {value!r}: give a str or a list") from None
    if not items:
        raise ValueError(f"{name} = {value!r}: give at least one item")
    for item in items:
        if isinstance(item, bool) or not isinstance(item, (str, int, float)):
            raise ValueError(f"{name} = {value!r}: item {item!r} is not a name or a number")
    return ",".join(repr(float(i)) if isinstance(i, float) else str(i) for i in items)


def _ranges(ranges: Ranges) -> List[str]:
    if ranges is None:
        return []
    if isinstance(ranges, str):
        return [ranges]
    if hasattr(ranges, "items"):
        out = []
        for name, bounds in ranges.items():
            try:
                lo, hi = bounds
                out.append(f"{name}={float(lo)!r}:{float(hi)!r}")
            except (TypeError, ValueError):
                raise ValueError(f"ranges[{name!r}] = {bounds!r}: give (lower, upper)") from None
        return out
    items = list(ranges)
    for i, item in enumerate(items):
        if not isinstance(item, str):
            raise ValueError(f"ranges[{i}] = {item!r} is not a \"name=lo:hi\" string")
    return items


def tune_spec(
    controller: str,
    fit: Union[str, Sequence[str]],
    *,
    path: Optional[str] = None,
    scene: Optional[str] = None,
    scene_config: Optional[PathLike] = None,
    scene_set: Settings = None,
    config: Optional[PathLike] = None,
    params: Settings = None,
    masses_g: Union[None, str, Sequence[float]] = None,
    trials_per_eval: int = 10,
    objective: str = "default",
    seed: int = 1,
    budget: Optional[int] = None,
    popsize: Optional[int] = None,
    sigma0: float = 0.3,
    max_time: Optional[float] = None,
    sns_dt: Optional[str] = None,
    ranges: Ranges = None,
) -> str:
    """The checked spec of a tuning run as TOML text (see :func:`tune`): every
    file is read and every value checked here, so the spec can be sent to
    machines that have none of the files."""
    return _core.tune_spec(
        controller,
        _joined("fit", fit),
        path=path,
        scene=scene,
        scene_config=os.fspath(scene_config) if scene_config is not None else None,
        scene_set=scene_set,
        config=os.fspath(config) if config is not None else None,
        params=params,
        masses_g=_joined("masses_g", masses_g),
        trials_per_eval=trials_per_eval,
        objective=objective,
        seed=seed,
        budget=budget,
        popsize=popsize,
        sigma0=sigma0,
        max_time=max_time,
        sns_dt=sns_dt,
        ranges=_ranges(ranges),
    )


def tune(
    controller: str,
    fit: Union[str, Sequence[str]],
    *,
    budget: int,
    out: Optional[PathLike] = None,
    executor: Any = None,
    threads: Optional[int] = None,
    **options: Any,
) -> TuneResult:
    """CMA-ES over controller parameters, as ``snsgrasp tune`` (``docs/tuning.md``).

    The options are the CLI's, those of :func:`tune_spec`: ``fit`` a list of
    names or ``"k,tau_grasp"``; ``params`` the starting controller parameters
    (``--set``, as in :func:`trial`), ``scene_set`` scene parameter settings
    (``--scene-set``), both a dict ``{name: value}``, a list of
    ``"name=value"`` strings or one such string; ``scene`` is ``"sim"`` or
    ``"hardware"`` (``--scene``); ``scene_config`` a scene file
    (``--scene-config``); ``masses_g`` a list of grams; ``ranges``
    ``{name: (lower, upper)}`` (``--range``).

    Without ``executor`` the evaluations run in this process, in parallel on
    ``threads`` threads. With one (any :class:`concurrent.futures.Executor`:
    a ``ProcessPoolExecutor``, Dask's ``Client.get_executor()``, ...) each
    generation's candidates are submitted to it as ``_evaluate(spec,
    candidate)`` and their results told back in candidate order, so the
    result is the same bit for bit wherever they ran. With ``out`` the
    CLI's files are written there, each finished evaluation journaled at
    once, and an interrupted run resumes there (with or without executor).
    """
    unknown = [k for k in options if k not in _SPEC_OPTIONS]
    if unknown:
        raise TypeError(f"tune() got an unexpected keyword argument {unknown[0]!r}")
    spec = tune_spec(controller, fit, budget=budget, **options)
    if executor is not None and not callable(getattr(executor, "submit", None)):
        raise ValueError(f"executor = {executor!r}: give a concurrent.futures.Executor (with submit)")
    session = _core.TuneSession(spec, os.fspath(out) if out is not None else None)
    while not session.finished():
        if executor is None:
            session.evaluate_pending(threads)
            continue
        pending = session.pending()
        futures = [executor.submit(_evaluate, spec, list(c)) for _, c in pending]
        for (index, _), future in zip(pending, futures):
            session.put(index, future.result())
    return _result(json.loads(session.finish()))


#: The options :func:`tune` passes on to :func:`tune_spec`.
_SPEC_OPTIONS = {
    n: p for n, p in inspect.signature(tune_spec).parameters.items() if p.kind is p.KEYWORD_ONLY
}


def _tune_signature() -> inspect.Signature:
    """:func:`tune`'s own parameters with :func:`tune_spec`'s options, so
    that ``help(tune)`` and ``inspect.signature(tune)`` name them all."""
    own = inspect.signature(tune).parameters
    spec = [p for n, p in _SPEC_OPTIONS.items() if n not in own]
    first = [own["controller"], own["fit"], own["budget"]]
    rest = [p for n, p in own.items() if n not in ("controller", "fit", "budget", "options")]
    return inspect.signature(tune).replace(parameters=first + spec + rest)


tune.__signature__ = _tune_signature()  # type: ignore[attr-defined]


def _result(done: Dict[str, Any]) -> TuneResult:
    report = done["report"]
    best = report.get("best") or {}
    return TuneResult(
        best_params=dict(best.get("params", {})),
        objective=best.get("objective", float("nan")),
        best=best,
        evals=done["evals"],
        report=report,
        params_toml=done.get("params_toml") or "",
    )
