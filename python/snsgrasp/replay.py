"""Trials replayed in 3D: a trial's data as a Rerun recording (``.rrd``).

One recording, two timelines that advance together: ``time`` (the trial's
or the rig's time, s) and ``step`` (the row of ``trace.csv`` or ``ticks.csv``,
1-based). Entities (see docs/python.md, "Replay in Rerun"):

- ``scene/gantry/rod``, ``scene/gantry/plate``, ``scene/jaw_I/pad``,
  ``scene/jaw_I/arm`` (I = 1..3), ``scene/box`` and ``scene/target``: 3D boxes
  (``Boxes3D``) at their true poses, the bodies of a trial's snapshots
  (:func:`snsgrasp.render.bodies`);
- ``scene/jaw_I/force``: each jaw's sensed contact force as an arrow
  (``Arrows3D``) pointing at the box and ending on the pad's back,
  ``FORCE_ARROW_M_PER_N`` metres per newton;
- ``phase``: the phase's name as text (``TextLog``) at each change, and
  ``phase/index`` its number as a scalar;
- ``network/inputs/NAME`` (the network's 12 inputs) and
  ``network/LAYER/NEURON`` (every neuron's output y, grouped by layer:
  ``sensory_1``, ``force``, ``sensory_2``, ``command``, ``interneuron_1``,
  ``interneuron_2``, ``motor``);
- ``sensed_vs_true/...``: the sensed against the true gripper position per
  axis, the sensed pad forces, the commanded closure against the jaws'
  travel.

A trial from :func:`snsgrasp.trial` carries the true jaw travel and box
orientation of every step. A ``trial --out`` folder's files do not: there
the jaws are drawn at the commanded closure (``closure_cmd_m``, clipped to
the jaw travel, which the pads reach unless the box stops them) and the box
upright; :func:`trial_folder_to_rerun` says so in the recording
(``notes``).

The writer needs ``rerun-sdk`` (``pip install rerun-sdk==`` :data:`RERUN_VERSION`);
the package itself does not.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import json
import math
import os
import sys
import tempfile
from typing import Any, Dict, List, Mapping, Optional, Sequence

import numpy as np

from . import render

#: The rerun-sdk this writer is tested with (``.ci/run`` installs it); a
#: viewer of the same version opens the files (``rerun FILE.rrd``).
RERUN_VERSION = "0.47.0"
#: Length of a contact force's arrow (m per N).
FORCE_ARROW_M_PER_N = 0.01
#: Layers of the controller's neurons, by name prefix (pnp::network).
LAYERS = (
    ("d_", "sensory_1"),
    ("force_", "force"),
    ("s", "sensory_2"),
    ("n", "command"),
    ("i", "interneuron_1"),
    ("c_", "interneuron_2"),
    ("jaw_int_", "interneuron_2"),
    ("motor_", "motor"),
)
#: The 3D view's camera and the point it looks at (m, x, y, height).
EYE_M = (0.22, -0.20, 0.16)
LOOK_AT_M = (0.05, 0.05, 0.03)
BODY_COLOURS = {"gantry": render.GANTRY, "pad": render.PAD, "box": render.BOX, "target": render.TARGET}


def _rerun():
    try:
        import rerun as rr
    except ImportError:
        raise ImportError(f"a Rerun replay needs rerun-sdk: pip install rerun-sdk=={RERUN_VERSION}") from None
    return rr


def layer_of(neuron: str) -> str:
    """The layer of a controller neuron, from its name (``other`` for a name of no layer)."""
    for prefix, layer in LAYERS:
        if neuron.startswith(prefix) and (len(prefix) > 1 or neuron[1:2].isdigit()):
            return layer
    return "other"


def _z_rotation(a: float) -> List[float]:
    """The quaternion (x, y, z, w) of a turn by ``a`` radians about z."""
    return [0.0, 0.0, math.sin(0.5 * a), math.cos(0.5 * a)]


def poses(scene: Mapping[str, Any], gantry: np.ndarray, jaws: np.ndarray, box: np.ndarray, rotation: np.ndarray):
    """Per body, its centres ``[steps, 3]``, half sizes ``[steps, 3]`` and
    rotations ``[steps, 4]`` (x, y, z, w): the bodies of
    :func:`snsgrasp.render.bodies`, whose axes are the pads' radial frames."""
    out: Dict[str, Dict[str, np.ndarray]] = {}
    n = len(gantry)
    for k in range(n):
        cuboids = render.bodies(scene, gantry[k], jaws[k], box[k], rotation[k])
        names = ["gantry/rod", "gantry/plate", "jaw_1/arm", "jaw_2/arm", "jaw_3/arm", "box", "jaw_1/pad", "jaw_2/pad", "jaw_3/pad"]
        for name, (centre, axes, _) in zip(names, cuboids):
            d = out.setdefault(name, {"centers": np.zeros((n, 3)), "half_sizes": np.zeros((n, 3)), "quaternions": np.zeros((n, 4))})
            d["centers"][k] = centre
            d["half_sizes"][k] = np.linalg.norm(axes, axis=1)
            if name == "box":
                d["quaternions"][k] = rotation[k]
            elif "/" in name and name.startswith("jaw_"):
                d["quaternions"][k] = _z_rotation(math.radians(120.0 * (int(name[4]) - 1)))
            else:
                d["quaternions"][k] = [0.0, 0.0, 0.0, 1.0]
    return out


class _Writer:
    """Columns of one recording, sent on the ``time`` and ``step`` timelines."""

    def __init__(self, rr, rec, time_s: np.ndarray):
        self.rr, self.rec = rr, rec
        self.time_s = np.asarray(time_s, dtype=float)
        self.steps = np.arange(1, len(time_s) + 1)

    def _index(self, rows=None):
        t, s = (self.time_s, self.steps) if rows is None else (self.time_s[rows], self.steps[rows])
        return [self.rr.TimeColumn("time", duration=t), self.rr.TimeColumn("step", sequence=s)]

    def scalar(self, path: str, values, label: Optional[str] = None) -> None:
        rr = self.rr
        if label is not None:
            rr.log(path, rr.SeriesLines(names=label), static=True, recording=self.rec)
        v = np.asarray(values, dtype=float)
        rr.send_columns(path, indexes=self._index(), columns=rr.Scalars.columns(scalars=v), recording=self.rec)

    def boxes(self, path: str, body: Dict[str, np.ndarray], colour) -> None:
        rr = self.rr
        # static: only what does not move (a static pose would hide every logged one)
        rr.log(path, rr.Boxes3D.from_fields(colors=[colour], fill_mode="solid"), static=True, recording=self.rec)
        cols = rr.Boxes3D.columns(centers=body["centers"], half_sizes=body["half_sizes"], quaternions=body["quaternions"])
        rr.send_columns(path, indexes=self._index(), columns=cols, recording=self.rec)

    def arrows(self, path: str, origins: np.ndarray, vectors: np.ndarray) -> None:
        rr = self.rr
        rr.log(path, rr.Arrows3D.from_fields(colors=[(0xCC, 0x22, 0x22)], radii=[0.0015]), static=True, recording=self.rec)
        cols = rr.Arrows3D.columns(origins=origins, vectors=vectors)
        rr.send_columns(path, indexes=self._index(), columns=cols, recording=self.rec)

    def phases(self, names: Sequence[str]) -> None:
        rr = self.rr
        changes = [k for k in range(len(names)) if k == 0 or names[k] != names[k - 1]]
        cols = rr.TextLog.columns(text=[str(names[k]) for k in changes], level=["INFO"] * len(changes))
        rr.send_columns("phase", indexes=self._index(np.array(changes, dtype=int)), columns=cols, recording=self.rec)


def trial_blueprint(rr, layers: Sequence[str]):
    """The replay's default layout: the scene in 3D beside the phase, the
    sensed against the true quantities, and one tab per network layer."""
    import rerun.blueprint as rrb

    net = [rrb.TimeSeriesView(origin=f"network/{layer}", name=layer) for layer in ["inputs", *layers]]
    truth = [rrb.TimeSeriesView(origin=f"sensed_vs_true/{q}", name=q) for q in ("gantry_z", "pad_force_1", "jaw_1")]
    # the camera on the workspace (the box's start and the target), not on the whole rod
    eye = rrb.EyeControls3D(position=EYE_M, look_target=LOOK_AT_M, eye_up=[0.0, 0.0, 1.0])
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(rrb.Spatial3DView(origin="scene", name="scene", eye_controls=eye), rrb.TextLogView(origin="phase", name="phase"), row_shares=[4, 1]),
            rrb.Vertical(rrb.Tabs(*truth), rrb.Tabs(*net)),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline="time", state="collapsed"),
        collapse_panels=True,
    )


@contextlib.contextmanager
def _recording(path, app: str, blueprint=None):
    """A recording stream writing to a temporary file beside ``path``,
    renamed to ``path`` when the body finishes (removed if it fails): no
    half-written ``.rrd``. An unwritable ``path`` is refused with ValueError."""
    rr = _rerun()
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    if not path.endswith(".rrd"):
        raise ValueError(f"{path}: a Rerun recording is a .rrd file")
    if not os.path.isdir(folder):
        raise ValueError(f"{path}: the folder {folder} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=".replay-", suffix=".rrd", dir=folder)
    except OSError as e:
        raise ValueError(f"{path}: cannot write in {folder} ({e.strerror})") from None
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    rec = rr.RecordingStream(app, make_default=False)
    try:
        rec.save(tmp, default_blueprint=blueprint)
        yield rr, rec
        rec.flush()
        rec.disconnect()
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def write_trial(
    path,
    scene: Mapping[str, Any],
    trace: Mapping[str, Any],
    inputs: np.ndarray,
    input_names: Sequence[str],
    neurons: np.ndarray,
    neuron_names: Sequence[str],
    jaw_travel_m: Optional[np.ndarray] = None,
    object_rotation: Optional[np.ndarray] = None,
    target_radius_m: float = 0.02,
    notes: Sequence[str] = (),
) -> None:
    """Writes a trial's recording to ``path`` (``.rrd``). Without
    ``jaw_travel_m`` the jaws are drawn at the commanded closure; without
    ``object_rotation`` the box is upright."""
    t = np.asarray(trace["time_s"], dtype=float)
    n = len(t)
    if n == 0:
        raise ValueError(f"{os.fspath(path)}: the trial has no steps to replay")
    gantry = np.stack([np.asarray(trace[f"gantry_true_{a}_m"], dtype=float) for a in "xyz"], axis=1)
    box = np.stack([np.asarray(trace[f"object_{a}_m"], dtype=float) for a in "xyz"], axis=1)
    if jaw_travel_m is None:
        closure = np.clip(np.asarray(trace["closure_cmd_m"], dtype=float), 0.0, scene["jaw_travel_m"])
        jaw_travel_m = np.repeat(closure[:, None], 3, axis=1)
    if object_rotation is None:
        object_rotation = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    layers = list(dict.fromkeys(layer_of(name) for name in neuron_names))
    with _recording(path, "snsgrasp_trial", trial_blueprint(_rerun(), layers)) as (rr, rec):
        w = _Writer(rr, rec, t)
        rr.log("scene", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True, recording=rec)
        if notes:
            rr.log("notes", rr.TextDocument("\n".join(notes)), static=True, recording=rec)
        jaws, rot = np.asarray(jaw_travel_m, float), np.asarray(object_rotation, float)
        _scene(rr, rec, w, scene, gantry, jaws, box, rot, trace, target_radius_m)
        w.phases(list(trace["phase_name"]))
        w.scalar("phase/index", trace["phase"])
        _network(w, inputs, input_names, neurons, neuron_names)
        _sensed_vs_true(w, trace, jaws)


def _scene(rr, rec, w: _Writer, scene, gantry, jaws, box, rotation, trace, target_radius_m) -> None:
    """The bodies, the target and the contact forces."""
    for name, body in poses(scene, gantry, jaws, box, rotation).items():
        kind = "box" if name == "box" else "pad" if name.endswith("pad") else "gantry"
        w.boxes(f"scene/{name}", body, BODY_COLOURS[kind])
    tx, ty = scene["target_m"]
    rr.log(
        "scene/target",
        rr.Boxes3D(centers=[[tx, ty, -0.0005]], half_sizes=[[target_radius_m, target_radius_m, 0.0005]], colors=[render.TARGET]),
        static=True,
        recording=rec,
    )
    home = 0.5 * scene["object_size_m"][2] - scene["grasp_z_m"]
    for i in range(3):
        a = math.radians(120.0 * i)
        radial = np.array([math.cos(a), math.sin(a), 0.0])
        # the arrow ends on the pad's back, pointing in: inside the box it would be hidden
        force = np.asarray(trace[f"force_{i + 1}_n"], dtype=float)
        back = scene["jaw_open_radius_m"] + scene["pad_size_m"][2] - jaws[:, i] + FORCE_ARROW_M_PER_N * force
        origins = gantry * [1, 1, 0] + back[:, None] * radial + np.outer(home + gantry[:, 2], [0, 0, 1])
        w.arrows(f"scene/jaw_{i + 1}/force", origins, -FORCE_ARROW_M_PER_N * force[:, None] * radial)


def _part(rr, name: str) -> str:
    return rr.escape_entity_path_part(name)


def _network(w: _Writer, inputs, input_names, neurons, neuron_names) -> None:
    """The network's inputs and every neuron's output, grouped by layer."""
    inputs, neurons = np.asarray(inputs, dtype=float), np.asarray(neurons, dtype=float)
    for j, name in enumerate(input_names):
        w.scalar(f"network/inputs/{_part(w.rr, name)}", inputs[:, j], name)
    for j, name in enumerate(neuron_names):
        w.scalar(f"network/{layer_of(name)}/{_part(w.rr, name)}", neurons[:, j], name)


def _sensed_vs_true(w: _Writer, trace, jaw_travel_m) -> None:
    """The controller's senses beside the truth, as far as the trace has them."""
    for a in "xyz":
        w.scalar(f"sensed_vs_true/gantry_{a}/true", trace[f"gantry_true_{a}_m"], f"true {a} (m)")
        w.scalar(f"sensed_vs_true/gantry_{a}/sensed", trace[f"gantry_sensed_{a}_m"], f"sensed {a} (m)")
    for i in range(3):
        w.scalar(f"sensed_vs_true/pad_force_{i + 1}/sensed", trace[f"force_{i + 1}_n"], f"sensed pad force {i + 1} (N)")
        w.scalar(f"sensed_vs_true/jaw_{i + 1}/travel", np.asarray(jaw_travel_m)[:, i], f"jaw {i + 1} travel (m)")
        w.scalar(f"sensed_vs_true/jaw_{i + 1}/commanded", trace["closure_cmd_m"], "commanded closure (m)")
    for i in range(3):
        key = f"mod_a_{i + 1}"
        if key in trace:
            w.scalar(f"sensed_vs_true/modulation/{key}", trace[key], key)


def _read_csv(path: str) -> Dict[str, List[str]]:
    """The columns of a CSV file (text cells), its ``#`` comment lines skipped."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(line for line in f if not line.startswith("#")))
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except OSError as e:
        raise ValueError(f"{path}: cannot be read ({e.strerror})") from None
    if not rows:
        raise ValueError(f"{path}: empty, no header")
    header, body = rows[0], rows[1:]
    for k, r in enumerate(body):
        if len(r) != len(header):
            raise ValueError(f"{path}: row {k + 2} has {len(r)} cells, the header {len(header)}")
    return {h: [r[j] for r in body] for j, h in enumerate(header)}


def _numbers(path: str, cols: Dict[str, List[str]], names: Sequence[str]) -> np.ndarray:
    """The named columns as floats ``[rows, len(names)]``, a missing column or
    a cell that is not a number refused naming it."""
    out = np.zeros((len(next(iter(cols.values()))), len(names)))
    for j, name in enumerate(names):
        if name not in cols:
            raise ValueError(f"{path}: no column {name!r}")
        for k, cell in enumerate(cols[name]):
            try:
                out[k, j] = float(cell)
            except ValueError:
                raise ValueError(f"{path}: row {k + 2}, {name} = {cell!r} is not a number") from None
    return out


TRACE_NUMBERS = (
    ["time_s", "phase", "force_1_n", "force_2_n", "force_3_n", "closure_cmd_m"]
    + [f"gantry_{k}_{a}_m" for k in ("true", "sensed") for a in "xyz"]
    + [f"object_{a}_m" for a in "xyz"]
)


def _success_radius() -> float:
    from . import _core

    return float(dict(_core.success_rule())["success_radius_m"])


def read_trial_folder(folder) -> Dict[str, Any]:
    """What :func:`write_trial` takes, read from a ``snsgrasp trial --out`` folder
    (trace.csv, inputs.csv, neurons.csv, manifest.json); ValueError naming
    the file for a folder that is not a trial's."""
    folder = os.fspath(folder)
    if not os.path.isdir(folder):
        raise ValueError(f"{folder}: not a folder")
    manifest = os.path.join(folder, "manifest.json")
    try:
        with open(manifest) as f:
            scene = json.load(f)["scene"]
    except FileNotFoundError:
        raise ValueError(f"{folder}: not a trial folder (no manifest.json; `snsgrasp trial --out DIR` writes one)") from None
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ValueError(f"{manifest}: not a trial's manifest ({e})") from None
    tpath = os.path.join(folder, "trace.csv")
    tcols = _read_csv(tpath)
    nums = _numbers(tpath, tcols, TRACE_NUMBERS)
    trace: Dict[str, Any] = {name: nums[:, j] for j, name in enumerate(TRACE_NUMBERS)}
    if "phase_name" not in tcols:
        raise ValueError(f"{tpath}: no column 'phase_name'")
    trace["phase_name"] = tcols["phase_name"]
    for key in ("mod_a_1", "mod_a_2", "mod_a_3"):
        if key in tcols:
            trace[key] = _numbers(tpath, tcols, [key])[:, 0]
    result = {"scene": scene, "trace": trace}
    for name in ("inputs", "neurons"):
        path = os.path.join(folder, f"{name}.csv")
        cols = _read_csv(path)
        names = [h for h in cols if h != "step"]
        values = _numbers(path, cols, names)
        if len(values) != len(trace["time_s"]):
            raise ValueError(f"{path}: {len(values)} rows, trace.csv has {len(trace['time_s'])}")
        result[name], result[f"{name[:-1]}_names"] = values, names
    return result


def trial_folder_to_rerun(folder, out) -> None:
    """The ``.rrd`` of a ``snsgrasp trial --out`` folder. The folder's files
    hold no jaw travel nor box orientation: the jaws are drawn at the
    commanded closure and the box upright (the recording's ``notes`` say so);
    ``snsgrasp.trial(...).to_rerun(path)`` draws the true ones."""
    d = read_trial_folder(folder)
    notes = [
        f"Replay of the trial folder {os.fspath(folder)}.",
        "Jaws drawn at the commanded closure (trace.csv has no jaw travel); box drawn upright (no orientation in trace.csv).",
    ]
    write_trial(
        out,
        d["scene"],
        d["trace"],
        d["inputs"],
        d["input_names"],
        d["neurons"],
        d["neuron_names"],
        target_radius_m=_success_radius(),
        notes=notes,
    )


def trial_to_rerun(trial, out) -> None:
    """The ``.rrd`` of a :class:`snsgrasp.Trial` (true jaw travel and box orientation)."""
    write_trial(
        out,
        trial.scene,
        trial.trace,
        trial.inputs,
        trial.input_names,
        trial.neurons,
        trial.neuron_names,
        jaw_travel_m=trial.jaw_travel_m,
        object_rotation=trial.object_rotation,
        target_radius_m=_success_radius(),
    )


RIG_NUMBERS = ["rig_time_s", "gantry_x_mm", "gantry_y_mm", "gantry_z_mm", "cmd_x_mm", "cmd_y_mm", "cmd_z_mm", "force_1", "force_2", "force_3", "phase"]


def rig_folder_to_rerun(folder, out) -> None:
    """The ``.rrd`` of a ``snsgrasp rig run --out`` folder's ``ticks.csv``, on
    rig time: the sensed gantry and its commanded position as points in 3D
    (``scene/gantry/sensed``, ``scene/gantry/commanded``), the box where the
    rig reports it (``scene/box``, when it does), the phase as text and every
    numeric column of ticks.csv as a time series (``rig/COLUMN``)."""
    folder = os.fspath(folder)
    path = os.path.join(folder, "ticks.csv")
    if not os.path.isdir(folder):
        raise ValueError(f"{folder}: not a folder")
    if not os.path.exists(path):
        raise ValueError(f"{folder}: not a rig run folder (no ticks.csv; `snsgrasp rig run --out DIR` writes one)")
    cols = _read_csv(path)
    nums = _numbers(path, cols, RIG_NUMBERS)
    if len(nums) == 0:
        raise ValueError(f"{path}: no ticks to replay")
    with _recording(out, "snsgrasp_rig") as (rr, rec):
        _rig(rr, rec, path, cols, nums)


def _rig(rr, rec, path: str, cols: Dict[str, List[str]], nums: np.ndarray) -> None:
    """The entities of a rig run's recording."""
    w = _Writer(rr, rec, nums[:, 0])
    rr.log("scene", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True, recording=rec)
    for name, first in (("sensed", 1), ("commanded", 4)):
        pts = nums[:, first : first + 3] / 1000.0
        rr.send_columns(f"scene/gantry/{name}", indexes=w._index(), columns=rr.Points3D.columns(positions=pts), recording=rec)
    if all(f"object_{a}_mm" in cols for a in "xyz"):
        pts = _numbers(path, cols, [f"object_{a}_mm" for a in "xyz"]) / 1000.0
        rr.send_columns("scene/box", indexes=w._index(), columns=rr.Points3D.columns(positions=pts), recording=rec)
    w.phases([str(int(p)) for p in nums[:, -1]])
    for name, cells in cols.items():
        try:
            values = np.array([float(c) for c in cells])
        except ValueError:
            continue
        w.scalar(f"rig/{_part(rr, name)}", values, name)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m snsgrasp.replay DIR --out FILE.rrd``: a ``trial --out`` or
    ``rig run --out`` folder as a Rerun recording; exit 2 on bad input."""
    ap = argparse.ArgumentParser(prog="python -m snsgrasp.replay", description=main.__doc__)
    ap.add_argument("folder", help="a `snsgrasp trial --out` or `snsgrasp rig run --out` folder")
    ap.add_argument("--out", required=True, help="the .rrd file to write")
    a = ap.parse_args(argv)
    try:
        if os.path.exists(os.path.join(a.folder, "ticks.csv")):
            rig_folder_to_rerun(a.folder, a.out)
        else:
            trial_folder_to_rerun(a.folder, a.out)
    except (ValueError, ImportError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {a.out} (open it with: rerun {a.out}, rerun-sdk {RERUN_VERSION})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
