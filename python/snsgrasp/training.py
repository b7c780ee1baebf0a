"""Training, as ``snsgrasp gradient`` and ``snsgrasp train``: the same
library calls (``lab::fit``), with the data as a CSV file or as numpy arrays.

Arrays are turned into the CSV text the command line would read (numbers in
shortest round-trip form, so no bit is lost) and parsed by the same reader,
so they are validated, and refused, exactly as a file would be; messages
name them ``<data>`` (``<val>``), and line ``k`` is row ``k - 2`` of the
columns.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import Any, Dict, Mapping, Optional, Tuple, Union

import numpy as np

from . import _core

PathLike = Union[str, "os.PathLike[str]"]
#: A CSV path; a mapping of CSV columns (``sequence``, the input names,
#: ``y:NEURON``; a dict of 1-D arrays or a pandas DataFrame); or
#: ``(inputs, targets)``: inputs ``[steps, n_inputs]`` or ``[sequences, steps,
#: n_inputs]`` in ``net.input_names`` order, targets a mapping of neuron name
#: to ``[steps]`` or ``[sequences, steps]`` (NaN: no target at that step).
Data = Union[PathLike, Mapping[str, Any], Tuple[Any, Mapping[str, Any]]]


def _num(v: float, target: bool) -> str:
    v = float(v)
    if target and v != v:
        return ""  # an empty target cell: not scored
    return repr(v)


def _columns_csv(cols: Mapping[str, Any]) -> str:
    names = [str(k) for k in cols.keys()]
    arrays = [np.asarray(cols[k]) for k in cols.keys()]
    for n, a in zip(names, arrays):
        if a.ndim != 1:
            raise ValueError(f"data column {n!r} must be 1-D, got shape {a.shape}")
        if len(a) != len(arrays[0]):
            raise ValueError(
                f"data column {n!r} has {len(a)} rows but {names[0]!r} has {len(arrays[0])}"
            )
    text_cols = []
    for n, a in zip(names, arrays):
        if n == "sequence":
            text_cols.append([str(v) for v in a.tolist()])
        else:
            target = n.startswith("y:")
            text_cols.append([_num(v, target) for v in a.tolist()])
    lines = [",".join(names)]
    lines.extend(",".join(row) for row in zip(*text_cols))
    return "\n".join(lines) + "\n"


def _arrays_columns(inputs: Any, targets: Mapping[str, Any], input_names) -> Dict[str, Any]:
    x = np.asarray(inputs, dtype=np.float64)
    if x.ndim == 2:
        x = x[None]
    if x.ndim != 3:
        raise ValueError(
            f"inputs must be [steps, inputs] or [sequences, steps, inputs], got shape {np.shape(inputs)}"
        )
    b, t, w = x.shape
    if w != len(input_names):
        raise ValueError(
            f"inputs have {w} columns but the network has {len(input_names)} inputs ({', '.join(input_names)})"
        )
    cols: Dict[str, Any] = {"sequence": np.repeat(np.arange(b), t)}
    for m, name in enumerate(input_names):
        cols[name] = x[:, :, m].reshape(-1)
    for name, y in targets.items():
        y = np.asarray(y, dtype=np.float64)
        if y.ndim == 1:
            y = y[None]
        if y.shape != (b, t):
            raise ValueError(f"target {name!r} has shape {np.shape(y)}, the inputs {(b, t)} steps")
        key = name if str(name).startswith("y:") else f"y:{name}"
        cols[key] = y.reshape(-1)
    return cols


def _input_names(net: Any) -> Optional[list]:
    if isinstance(net, _core.Network):
        return net.input_names
    try:
        return _core.Network.from_toml(os.fspath(net)).input_names
    except ValueError:
        return None  # the training loader reports the file as the CLI does


def _data_arg(data: Data, net: Any, label: str) -> Tuple[str, Optional[str]]:
    """(path, None) for a file; (label, CSV text) for arrays."""
    if isinstance(data, (str, os.PathLike)):
        return os.fspath(data), None
    if isinstance(data, tuple) and len(data) == 2:
        names = _input_names(net)
        if names is None:
            return label, ""
        return label, _columns_csv(_arrays_columns(data[0], data[1], names))
    if hasattr(data, "items") or hasattr(data, "keys"):
        return label, _columns_csv(data)
    raise ValueError(
        f"{label}: data must be a CSV path, a mapping of columns or (inputs, targets), not {type(data).__name__}"
    )


def _net_arg(net: Any) -> Any:
    return net if isinstance(net, _core.Network) else os.fspath(net)


def gradient(net: Union[PathLike, "_core.Network"], data: Data, learn: str) -> Dict[str, Any]:
    """``snsgrasp gradient NET --data D --learn IDS``: the mean squared error
    of ``net`` on ``data`` and its gradient, ``{"loss": L, "grad": {id: g}}``
    (ids in the order ``learn`` selects them; the CLI's JSON, parsed)."""
    path, text = _data_arg(data, net, "<data>")
    return json.loads(_core.gradient(_net_arg(net), path, str(learn), data_text=text))


@dataclass
class TrainResult:
    """A training run: the trained network, ``report.json`` and the history."""

    network: "_core.Network"
    #: ``report.json``: the request, initial/final losses, each parameter before and after.
    report: Dict[str, Any]
    #: One entry per epoch, as ``history.csv`` (docs/training.md): ``epoch``,
    #: ``loss``, ``val_loss`` (NaN without validation data), ``batch_loss``,
    #: ``seconds``, ``lr``, ``kept`` (True on the epoch whose parameters
    #: ``network`` holds) (``pandas.DataFrame(history)`` works).
    history: Dict[str, np.ndarray]

    def history_rows(self) -> list:
        """The history as one dict per epoch (``history.csv``'s rows, plus ``lr``)."""
        keys = list(self.history)
        return [
            {k: self.history[k][i].item() for k in keys} for i in range(len(self.history["epoch"]))
        ]


def train(
    net: Union[PathLike, "_core.Network"],
    data: Data,
    learn: str,
    *,
    epochs: int,
    batch: int,
    lr: float,
    optimizer: str = "adam",
    lr_decay: float = 1.0,
    clip_grad: Optional[float] = None,
    seed: int = 0,
    val: Optional[Data] = None,
    out: Optional[PathLike] = None,
    keep: str = "last",
) -> TrainResult:
    """``snsgrasp train NET --data D --learn IDS --epochs E --batch B --lr LR
    [--optimizer adam|nadam] [--lr-decay] [--clip-grad] [--seed] [--val V]
    [--out DIR] [--keep last|best]``: BPTT with Adam/NAdam. ``keep="best"``
    returns the epoch with the lowest validation loss (needs ``val``). With ``out``, writes the CLI's files
    there (network.toml, history.csv, report.json, loss.png, loss.svg); the
    same inputs and seed give the same bytes (but ``history.csv``'s seconds)."""
    path, text = _data_arg(data, net, "<data>")
    vpath, vtext = _data_arg(val, net, "<val>") if val is not None else (None, None)
    trained, report, history = _core.train(
        _net_arg(net),
        path,
        str(learn),
        epochs,
        batch,
        float(lr),
        optimizer=str(optimizer),
        lr_decay=float(lr_decay),
        clip_grad=None if clip_grad is None else float(clip_grad),
        seed=seed,
        val=vpath,
        out=os.fspath(out) if out is not None else None,
        data_text=text,
        val_text=vtext,
        keep=str(keep),
    )
    return TrainResult(network=trained, report=json.loads(report), history=history)
