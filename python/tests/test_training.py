"""snsgrasp.gradient / snsgrasp.train against `snsgrasp gradient` / `train`."""

import json

import numpy as np
import pytest

import snsgrasp
from conftest import python_error

NET = """dt = 0.01
[[neuron]]
name = "a"
tau = 0.05
bias = 0.2
[[neuron]]
name = "b"
tau = 0.0
bias = 0.1
k = 2.0
alpha = -1
[[synapse]]
from = "a"
to = "b"
w = 0.5
v = 0.3
[[modulatory]]
from = "a"
to = "b"
[[input]]
name = "x"
to = "a"
gain = 0.5
"""

LEARN = "neuron.*.bias,synapse.a->b.w"


def arrays(sequences=6, steps=20):
    """Inputs [sequences, steps, 1] and the target of neuron b (some steps unscored)."""
    q, t = np.meshgrid(np.arange(sequences), np.arange(steps), indexing="ij")
    x = ((q * 7 + t * 3) % 11) / 11.0
    y = 0.3 + 0.01 * (t % 5)
    y[:, ::7] = np.nan
    return x[:, :, None], y


def write_csv(path, x, y):
    lines = ["sequence,x,y:b"]
    for s in range(x.shape[0]):
        for t in range(x.shape[1]):
            target = "" if np.isnan(y[s, t]) else repr(float(y[s, t]))
            lines.append(f"s{s},{float(x[s, t, 0])!r},{target}")
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture
def files(tmp_path):
    net = tmp_path / "net.toml"
    net.write_text(NET)
    x, y = arrays()
    data = write_csv(tmp_path / "data.csv", x, y)
    xv, yv = arrays(2, 15)
    val = write_csv(tmp_path / "val.csv", xv + 0.05, yv)
    return net, data, val, (x, y), (xv + 0.05, yv)


def test_gradient_equals_the_cli_bit_for_bit(files, cli):
    net, data, _, (x, y), _ = files
    code, out, err = cli("gradient", net, "--data", data, "--learn", LEARN)
    assert code == 0, err
    want = json.loads(out)
    got = snsgrasp.gradient(net, data, LEARN)
    assert got == want  # floats parsed from the same shortest digits: equal bits
    assert list(got["grad"]) == ["neuron.a.bias", "neuron.b.bias", "synapse.a->b.w"]
    assert all(g != 0.0 for g in got["grad"].values())
    # The same data as numpy arrays, and as a mapping of columns, give the same bits.
    assert snsgrasp.gradient(net, (x, {"b": y}), LEARN) == want
    cols = {
        "sequence": np.repeat([f"s{s}" for s in range(x.shape[0])], x.shape[1]),
        "x": x.reshape(-1),
        "y:b": y.reshape(-1),
    }
    net_obj = snsgrasp.Network.from_toml(net)
    assert snsgrasp.gradient(net_obj, cols, LEARN) == want


def test_short_train_gives_the_cli_network_bytes(files, cli, tmp_path):
    net, data, val, (x, y), (xv, yv) = files
    opts = dict(epochs=3, batch=2, lr=0.02, optimizer="nadam", lr_decay=0.9, clip_grad=0.5, seed=7)
    args = ["--epochs", "3", "--batch", "2", "--lr", "0.02", "--optimizer", "nadam",
            "--lr-decay", "0.9", "--clip-grad", "0.5", "--seed", "7"]
    code, _, err = cli("train", net, "--data", data, "--val", val, "--learn", LEARN,
                       *args, "--out", tmp_path / "cli")
    assert code == 0, err
    r = snsgrasp.train(net, data, LEARN, val=val, out=tmp_path / "py", **opts)
    want = (tmp_path / "cli" / "network.toml").read_bytes()
    assert (tmp_path / "py" / "network.toml").read_bytes() == want
    assert r.network.to_toml().encode() == want
    assert json.loads((tmp_path / "cli" / "report.json").read_text()) == r.report
    assert r.report["final_loss"] < r.report["initial_loss"]
    hist = (tmp_path / "cli" / "history.csv").read_text().splitlines()[1:]
    assert [int(l.split(",")[0]) for l in hist] == r.history["epoch"].tolist()
    assert [float(l.split(",")[1]) for l in hist] == r.history["loss"].tolist()
    assert [float(l.split(",")[2]) for l in hist] == r.history["val_loss"].tolist()
    assert [row["epoch"] for row in r.history_rows()] == [1, 2, 3]
    # numpy data, no files written: the same trained network.
    r2 = snsgrasp.train(snsgrasp.Network.from_toml(net), (x, {"b": y}), LEARN,
                        val=(xv, {"y:b": yv}), **opts)
    assert r2.network.to_toml().encode() == want
    # The trained network runs.
    assert r2.network.simulate(x[0]).shape == (x.shape[1], 2)


def test_bad_training_input_raises_the_cli_message(files, cli, tmp_path):
    net, data, _, _, _ = files
    bad_col = tmp_path / "bad_col.csv"
    bad_col.write_text("sequence,x,y:zz\ns,0,0\n")
    bad_cell = tmp_path / "bad_cell.csv"
    bad_cell.write_text("sequence,x,y:b\ns,0,0\ns,oops,0\n")
    cases = [
        (data, "neuron.zz.*", {}),
        (bad_col, LEARN, {}),
        (bad_cell, LEARN, {}),
        (tmp_path / "missing.csv", LEARN, {}),
        (data, LEARN, {"lr": -0.1}),
        (data, LEARN, {"epochs": 0}),
        (data, LEARN, {"clip_grad": 0.0}),
    ]
    for d, learn, over in cases:
        opts = dict(epochs=2, batch=2, lr=0.01)
        opts.update(over)
        args = []
        for k, v in opts.items():
            args += [f"--{k.replace('_', '-')}", str(v)]
        code, _, err = cli("train", net, "--data", d, "--learn", learn, *args, "--out", tmp_path / "o")
        assert code == 2, err
        with pytest.raises(ValueError) as e:
            snsgrasp.train(net, d, learn, out=tmp_path / "p", **opts)
        assert str(e.value) == python_error(err)
        if not over:
            code, _, err = cli("gradient", net, "--data", d, "--learn", learn)
            with pytest.raises(ValueError) as e:
                snsgrasp.gradient(net, d, learn)
            assert str(e.value) == python_error(err)
    assert not (tmp_path / "o").exists() and not (tmp_path / "p").exists()
    # Arrays are refused by the same reader, naming the column.
    x, y = arrays(1, 3)
    with pytest.raises(ValueError, match=r'<data>.*column "y:zz" names no neuron'):
        snsgrasp.gradient(net, (x, {"zz": y}), LEARN)
    with pytest.raises(ValueError, match=r'<data>: line 3, column "x": "inf"'):
        snsgrasp.gradient(net, (np.array([[0.0], [np.inf], [0.0]]), {"b": y[0]}), LEARN)
    with pytest.raises(ValueError, match="optimizer"):
        snsgrasp.train(net, data, LEARN, epochs=1, batch=1, lr=0.1, optimizer="sgd")


def test_keep_best_gives_the_cli_network_and_marks_the_kept_epoch(files, cli, tmp_path):
    net, data, val, _, _ = files
    args = ["--epochs", "4", "--batch", "2", "--lr", "0.05", "--seed", "3", "--keep", "best"]
    code, _, err = cli("train", net, "--data", data, "--val", val, "--learn", LEARN,
                       *args, "--out", tmp_path / "cli")
    assert code == 0, err
    r = snsgrasp.train(net, data, LEARN, val=val, epochs=4, batch=2, lr=0.05, seed=3, keep="best")
    assert r.network.to_toml().encode() == (tmp_path / "cli" / "network.toml").read_bytes()
    # The kept epoch is the one of least validation loss, the earlier on a tie.
    val_loss = r.history["val_loss"].tolist()
    assert r.history["kept"].tolist() == [i == val_loss.index(min(val_loss)) for i in range(4)]
    assert r.report["kept_epoch"] == val_loss.index(min(val_loss)) + 1
    header = (tmp_path / "cli" / "history.csv").read_text().splitlines()[0].split(",")
    assert set(header) <= set(r.history)
    with pytest.raises(ValueError, match="keep"):
        snsgrasp.train(net, data, LEARN, val=val, epochs=1, batch=2, lr=0.05, keep="first")
