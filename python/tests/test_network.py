import csv

import numpy as np
import pytest

import snsgrasp
from conftest import python_error

# Conductances, a zero-tau neuron, delayed modulation with both alphas:
# every term of the step.
NET = """dt = 0.005

[modulation]
tau_m = 0.3
delay = 0.02
beta = 0.2

[[neuron]]
name = "pre"
tau = 0.05
bias = 0.1

[[neuron]]
name = "post"
tau = 0.08
init = 0.3
k = 3.0
alpha = 1

[[neuron]]
name = "fast"
tau = 0.0
k = 2.0
alpha = -1
beta = 0.0

[[synapse]]
from = "pre"
to = "post"
w = 1.5
v = 0.5

[[synapse]]
from = "post"
to = "fast"
w = -0.7

[[synapse]]
from = "fast"
to = "pre"
w = 0.4
v = 2.0

[[modulatory]]
from = "pre"
to = "post"

[[modulatory]]
from = "post"
to = "fast"
weight = 0.5

[[input]]
name = "u"
to = "pre"
gain = 1.2

[[input]]
name = "v"
to = "fast"
gain = 0.9
"""


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(c) for c in r] for r in rows[1:]])


@pytest.fixture
def files(tmp_path):
    net = tmp_path / "net.toml"
    net.write_text(NET)
    rng = np.random.default_rng(7)
    x = rng.uniform(-0.5, 1.5, size=(400, 2))
    inp = tmp_path / "in.csv"
    with open(inp, "w") as f:
        f.write("u,v\n")
        for r in x:
            f.write(f"{float(r[0])!r},{float(r[1])!r}\n")
    return net, inp, x


def test_simulate_equals_cli_bit_for_bit(cli, files, tmp_path):
    net_path, inp, x = files
    net = snsgrasp.Network.from_toml(net_path)
    got = net.simulate(x, record=("y", "h", "a"))
    for var in ("y", "h", "a"):
        out = tmp_path / f"{var}.csv"
        code, _, err = cli("simulate", net_path, "--input", inp, "--out", out, "--record", var)
        assert code == 0, err
        header, table = read_csv(out)
        assert header == ["step"] + net.names
        assert np.array_equal(table[:, 0], np.arange(1, 401))
        assert got[var].shape == (400, 3)
        # Shortest round-trip decimal in the CSV: equal floats are equal bits.
        assert np.array_equal(table[:, 1:], got[var]), var
    assert np.any(got["a"] > 0)


def test_dt_override_matches_cli(cli, files, tmp_path):
    net_path, inp, x = files
    out = tmp_path / "y.csv"
    code, _, err = cli("simulate", net_path, "--input", inp, "--out", out, "--dt", "0.002", "--steps", "50")
    assert code == 0, err
    _, table = read_csv(out)
    y = snsgrasp.Network.from_toml(str(net_path), dt=0.002).simulate(x, steps=50)
    assert np.array_equal(table[:, 1:], y)


def test_batch_and_simulator_equal_single_runs(files):
    net_path, _, x = files
    net = snsgrasp.Network.from_toml_str(net_path.read_text())
    xb = np.stack([x, x[::-1], np.zeros_like(x)])
    yb = net.simulate(xb)
    assert yb.shape == (3, 400, 3)
    for k in range(3):
        assert np.array_equal(yb[k], net.simulate(xb[k]))
    sim = net.simulator()
    ys = np.array([sim.step(r) for r in x[:100]])
    assert np.array_equal(ys, yb[0, :100])
    assert sim.steps == 100
    assert np.array_equal(sim.h, net.simulate(x[:100], record="h")[-1])
    sim.reset()
    assert sim.steps == 0
    assert np.array_equal(sim.step(list(x[0])), yb[0, 0])


def test_recording_buffers_are_reused_only_once_freed():
    # 12,000 steps of 60 neurons: 5.8 MB per variable, above the reuse floor.
    net = snsgrasp.random_network(60, 0.1, 1)
    x = np.tile((np.arange(len(net.input_names)) % 5) * 0.2, (12_000, 1))
    first = net.simulate(x)
    want = first.copy()
    view = first[::2]  # a view keeps the buffer alive after `first` goes
    del first
    held = net.simulate(x, record=("y", "h"))  # must not get the viewed buffer
    assert held["y"].ctypes.data != view.ctypes.data
    assert np.array_equal(view, want[::2])
    freed = {held["y"].ctypes.data, held["h"].ctypes.data, view.ctypes.data}
    del held, view
    again = net.simulate(x)
    assert again.ctypes.data in freed  # a freed buffer is reused ...
    assert np.array_equal(again, want)  # ... and holds only the new run
    assert again.flags.c_contiguous and not again.flags.writeable


def test_builder_mirrors_the_file_and_round_trips(files):
    net_path, _, x = files
    b = (
        snsgrasp.Builder(dt=0.005)
        .modulation(tau_m=0.3, delay=0.02, beta=0.2)
        .add_neuron("pre", 0.05, bias=0.1)
        .add_neuron("post", 0.08, init=0.3, k=3.0, alpha=1)
        .add_neuron("fast", 0.0, k=2.0, alpha=-1, beta=0.0)
        .add_synapse("pre", "post", w=1.5, v=0.5)
        .add_synapse("post", "fast", w=-0.7)
        .add_synapse("fast", "pre", w=0.4, v=2.0)
        .add_modulatory("pre", "post")
        .add_modulatory("post", "fast", weight=0.5)
        .add_input("u", "pre", 1.2)
        .add_input("v", "fast", 0.9)
    )
    built = b.build()
    ref = snsgrasp.Network.from_toml(net_path)
    assert built.names == ["pre", "post", "fast"] and built.input_names == ["u", "v"]
    assert np.array_equal(built.simulate(x), ref.simulate(x))
    again = snsgrasp.Network.from_toml_str(built.to_toml())
    assert again.dt == 0.005
    assert np.array_equal(again.simulate(x, record="a"), ref.simulate(x, record="a"))


@pytest.mark.parametrize(
    "text",
    [
        NET.replace("tau = 0.08", "tau = -0.08"),
        NET.replace('to = "fast"\nw = -0.7', 'to = "nobody"\nw = -0.7'),
        NET.replace("beta = 0.2", "beta = 1.5"),
        NET.replace("dt = 0.005", ""),
        NET.replace('name = "fast"', 'name = "pre"'),
        NET.replace("k = 3.0", "k = -3.0"),
        NET.replace("tau_m = 0.3", "tau_m = [0.3"),
        "",
    ],
)
def test_bad_network_files_raise_the_cli_message(cli, tmp_path, text):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code, _, err = cli("simulate", path, "--steps", "3", "--out", tmp_path / "o.csv")
    assert code == 2
    with pytest.raises(ValueError) as e:
        snsgrasp.Network.from_toml(path)
    assert str(e.value) == python_error(err)


def test_bad_arguments_raise_value_errors(files):
    net = snsgrasp.Network.from_toml(files[0])
    with pytest.raises(ValueError, match="3 columns but the network has 2 inputs"):
        net.simulate(np.zeros((5, 3)))
    with pytest.raises(ValueError, match="record"):
        net.simulate(np.zeros((5, 2)), record="z")
    with pytest.raises(ValueError, match="not a finite number"):
        net.simulate(np.full((5, 2), np.nan))
    with pytest.raises(ValueError, match="more steps"):
        net.simulate(np.zeros((5, 2)), steps=6)
    with pytest.raises(ValueError, match="1 values but the network has 2 inputs"):
        net.simulator().step([1.0])
    with pytest.raises(ValueError, match="dt = 0 s is not allowed"):
        snsgrasp.Network.from_toml(files[0], dt=0.0)
    with pytest.raises(ValueError, match="names no neuron"):
        snsgrasp.Builder(dt=0.01).add_neuron("a", 0.1).add_synapse("a", "b", w=1.0).build()
    with pytest.raises(ValueError, match="No such file|cannot find|os error"):
        snsgrasp.Network.from_toml("/nonexistent/net.toml")
