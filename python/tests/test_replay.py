"""Trials replayed in Rerun (snsgrasp.replay): the .rrd of a short trial read
back with the pinned rerun-sdk, its entities, its frames and its poses
checked against the trial's own files."""

import csv
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import snsgrasp
from snsgrasp import replay

try:
    import rerun
    import rerun.chunk
except ImportError:
    if os.environ.get("SNSGRASP_REQUIRE_CLI"):
        raise
    pytest.skip(f"rerun-sdk is not installed (pip install rerun-sdk=={replay.RERUN_VERSION})", allow_module_level=True)


def test_the_pinned_rerun_sdk_is_installed():
    assert rerun.__version__ == replay.RERUN_VERSION


def load(path):
    """The temporal columns of a recording, {entity: {column: list}}, and
    its static columns, {entity: {column names}}."""
    temporal, static = {}, {}
    reader = rerun.chunk.RrdReader(path)
    (store,) = reader.recordings()
    for c in reader.stream(store=store):
        if c.is_static:
            static.setdefault(c.entity_path, set()).update(c.to_record_batch().schema.names)
            continue
        rb = c.to_record_batch()
        cols = temporal.setdefault(c.entity_path, {})
        for name in rb.schema.names:
            cols.setdefault(name, []).extend(rb.column(name).to_pylist())
    for cols in temporal.values():  # rows in step order
        order = np.argsort(cols["step"], kind="stable")
        for name in cols:
            cols[name] = [cols[name][k] for k in order]
    return temporal, static


def read_trace(folder):
    with open(Path(folder) / "trace.csv", newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    d = tmp_path_factory.mktemp("replay")
    t = snsgrasp.trial("modulated", 0.1, out=d / "trial")
    t.to_rerun(d / "trial.rrd")
    replay.trial_folder_to_rerun(d / "trial", d / "folder.rrd")
    return t, d, load(d / "trial.rrd"), load(d / "folder.rrd")


def expected_entities(t):
    scene = ["/scene/gantry/rod", "/scene/gantry/plate", "/scene/box"]
    scene += [f"/scene/jaw_{i}/{part}" for i in (1, 2, 3) for part in ("pad", "arm", "force")]
    net = [f"/network/inputs/{n}" for n in t.input_names]
    net += [f"/network/{replay.layer_of(n)}/{rerun.escape_entity_path_part(n)}" for n in t.neuron_names]
    truth = [f"/sensed_vs_true/gantry_{a}/{k}" for a in "xyz" for k in ("true", "sensed")]
    truth += [f"/sensed_vs_true/pad_force_{i}/sensed" for i in (1, 2, 3)]
    return scene + net + truth + ["/phase", "/phase/index"]


def test_every_entity_is_recorded(recorded):
    t, _, (temporal, static), (ftemporal, fstatic) = recorded
    for name in expected_entities(t):
        assert name in temporal, name
        assert name in ftemporal, name
    assert "/scene/target" in static and "/scene/target" in fstatic
    assert "/notes" in fstatic and "/notes" not in static
    # a static pose would hide every logged one: only colours and the like are static
    for name in expected_entities(t):
        moving = {c for c in static.get(name, ()) if c.split(":")[-1] in ("centers", "half_sizes", "quaternions", "vectors", "origins", "scalars")}
        assert not moving, (name, moving)
    layers = {replay.layer_of(n) for n in t.neuron_names}
    assert layers == {"sensory_1", "force", "sensory_2", "command", "interneuron_1", "interneuron_2", "motor"}
    assert "/network/sensory_1/d_go_x" in temporal


def test_one_frame_per_step_on_both_timelines(recorded):
    t, d, (temporal, _), (ftemporal, _) = recorded
    rows = read_trace(d / "trial")
    assert len(rows) == len(t.trace["time_s"]) > 100
    for rec in (temporal, ftemporal):
        box = rec["/scene/box"]
        assert box["step"] == list(range(1, len(rows) + 1))
        ns = [int(x.total_seconds() * 1e9) if hasattr(x, "total_seconds") else int(x) for x in box["time"]]
        want = [round(float(r["time_s"]) * 1e9) for r in rows]
        assert max(abs(a - b) for a, b in zip(ns, want)) <= 1000
        neuron = rec["/network/command/n3_lift"]
        assert neuron["step"] == box["step"]
    # the phase as text at each change: one entry per change of phase_name
    changes = sum(1 for k, r in enumerate(rows) if k == 0 or r["phase_name"] != rows[k - 1]["phase_name"])
    phase = temporal["/phase"]
    assert len(phase["step"]) == changes
    assert phase["TextLog:text"][0] == [rows[0]["phase_name"]]


def test_the_poses_at_the_first_lift_match_trace_csv(recorded):
    t, d, (temporal, _), (ftemporal, _) = recorded
    rows = read_trace(d / "trial")
    k = next(i for i, r in enumerate(rows) if r["phase_name"] == "n3_lift")
    r = rows[k]
    g = np.array([float(r[f"gantry_true_{a}_m"]) for a in "xyz"])
    o = np.array([float(r[f"object_{a}_m"]) for a in "xyz"])
    p = t.scene
    for rec in (temporal, ftemporal):
        np.testing.assert_allclose(rec["/scene/box"]["Boxes3D:centers"][k][0], o, atol=1e-6)
        np.testing.assert_allclose(rec["/scene/gantry/rod"]["Boxes3D:centers"][k][0][:2], g[:2], atol=1e-6)
        np.testing.assert_allclose(rec["/scene/box"]["Boxes3D:half_sizes"][k][0], 0.5 * np.array(p["object_size_m"]), rtol=1e-6)
    # the Trial's recording: the true jaw travel and box orientation
    np.testing.assert_allclose(temporal["/scene/box"]["Boxes3D:quaternions"][k][0], t.object_rotation[k], atol=1e-6)
    travel = t.jaw_travel_m[k]
    assert 0.0 < travel[0] <= p["jaw_travel_m"], "the jaws are closed on the box at the lift"
    pad = np.array(temporal["/scene/jaw_1/pad"]["Boxes3D:centers"][k][0])
    home = 0.5 * p["object_size_m"][2] - p["grasp_z_m"]
    want = [g[0] + p["jaw_open_radius_m"] + 0.5 * p["pad_size_m"][2] - travel[0], g[1], home + g[2]]
    np.testing.assert_allclose(pad, want, atol=1e-6)
    # jaw 2 at 120 degrees: its pad's rotation is a turn of 120 degrees about z
    q = temporal["/scene/jaw_2/pad"]["Boxes3D:quaternions"][k][0]
    np.testing.assert_allclose(q, [0, 0, np.sin(np.radians(60)), np.cos(np.radians(60))], atol=1e-6)
    # the contact force arrow: the sensed force, pointing at the box
    f = float(r["force_1_n"])
    assert f > 0.5
    arrow = temporal["/scene/jaw_1/force"]["Arrows3D:vectors"][k][0]
    np.testing.assert_allclose(arrow, [-replay.FORCE_ARROW_M_PER_N * f, 0, 0], rtol=1e-5, atol=1e-9)
    tip = np.array(temporal["/scene/jaw_1/force"]["Arrows3D:origins"][k][0]) + arrow
    np.testing.assert_allclose(tip, pad + [0.5 * p["pad_size_m"][2], 0, 0], atol=1e-6)  # on the pad's back


def test_neurons_and_sensed_against_true_match_the_files(recorded):
    t, d, (temporal, _), _ = recorded
    j = t.neuron_names.index("n3_lift")
    got = np.array(temporal["/network/command/n3_lift"]["Scalars:scalars"])[:, 0]
    np.testing.assert_allclose(got, t.neurons[:, j], rtol=1e-12)
    got = np.array(temporal["/sensed_vs_true/gantry_z/sensed"]["Scalars:scalars"])[:, 0]
    np.testing.assert_allclose(got, t.trace["gantry_sensed_z_m"], rtol=1e-12)


def test_bad_input_is_refused_and_leaves_no_file(tmp_path, recorded):
    _, d, _, _ = recorded
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="not a trial folder"):
        replay.trial_folder_to_rerun(tmp_path / "empty", tmp_path / "x.rrd")
    with pytest.raises(ValueError, match="does not exist"):
        replay.trial_folder_to_rerun(d / "trial", tmp_path / "no" / "x.rrd")
    with pytest.raises(ValueError, match=r"\.rrd"):
        replay.trial_folder_to_rerun(d / "trial", tmp_path / "x.txt")
    bad = tmp_path / "bad"
    bad.mkdir()
    for f in ("manifest.json", "inputs.csv", "neurons.csv"):
        (bad / f).write_bytes((d / "trial" / f).read_bytes())
    text = (d / "trial" / "trace.csv").read_text().splitlines()
    cells = text[5].split(",")
    cells[0] = "soon"
    (bad / "trace.csv").write_text("\n".join(text[:5] + [",".join(cells)] + text[6:]) + "\n")
    with pytest.raises(ValueError, match=r"trace.csv: row 6, time_s = 'soon' is not a number"):
        replay.trial_folder_to_rerun(bad, tmp_path / "x.rrd")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad", "empty"]


def test_the_command_line_writes_and_refuses(tmp_path, recorded):
    _, d, _, _ = recorded
    run = lambda *a: subprocess.run([sys.executable, "-m", "snsgrasp.replay", *map(str, a)], capture_output=True, text=True)
    p = run(d / "trial", "--out", tmp_path / "cli.rrd")
    assert p.returncode == 0, p.stderr
    assert "/scene/box" in load(tmp_path / "cli.rrd")[0]
    p = run(tmp_path, "--out", tmp_path / "x.rrd")
    assert p.returncode == 2
    assert p.stderr.startswith("error: ") and "not a trial folder" in p.stderr


def free_udp_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_rig_run_is_replayed_on_rig_time(tmp_path, cli):
    exe = os.environ.get("SNSGRASP_BIN") or str(Path(__file__).resolve().parents[2] / "target" / "release" / "snsgrasp")
    port = free_udp_port()
    lock = ["--clock", "lockstep", "--time-scale", "50"]
    rig = subprocess.Popen([exe, "rig", "virtual", "--listen", f"udp:127.0.0.1:{port}", "--log", tmp_path / "rig", *lock])
    try:
        time.sleep(0.3)
        code, _, err = cli("rig", "run", "--rig", f"udp:127.0.0.1:{port}", "--set", "max_time_s=3", "--out", tmp_path / "host", *lock)
        assert code == 0, err
    finally:
        rig.terminate()
        rig.wait()
    replay.rig_folder_to_rerun(tmp_path / "host", tmp_path / "rig.rrd")
    temporal, _ = load(tmp_path / "rig.rrd")
    with open(tmp_path / "host" / "ticks.csv", newline="") as f:
        ticks = list(csv.DictReader(line for line in f if not line.startswith("#")))
    sensed = temporal["/scene/gantry/sensed"]
    assert sensed["step"] == list(range(1, len(ticks) + 1))
    k = len(ticks) // 2
    want = [float(ticks[k][f"gantry_{a}_mm"]) / 1000 for a in "xyz"]
    np.testing.assert_allclose(sensed["Points3D:positions"][k][0], want, atol=1e-6)
    for name in ("/rig/force_1", "/rig/cmd_closure_mm", "/phase", "/scene/gantry/commanded"):
        assert name in temporal, name
    with pytest.raises(ValueError, match="not a rig run folder"):
        replay.rig_folder_to_rerun(tmp_path / "rig", tmp_path / "x.rrd")


def test_the_rust_cli_refuses_rerun_naming_the_python_command(tmp_path, cli):
    code, _, err = cli("trial", "--controller", "modulated", "--mass", "0.1", "--out", tmp_path / "t", "--rerun", tmp_path / "t.rrd")
    assert code == 2
    assert f"python -m snsgrasp.replay {tmp_path / 't'} --out {tmp_path / 't.rrd'}" in err
    assert not (tmp_path / "t").exists()
    code, _, err = cli("rig", "replay", tmp_path, "--rerun", tmp_path / "r.rrd")
    assert code == 2 and "python -m snsgrasp.replay" in err
