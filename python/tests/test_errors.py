"""A tired user's mistakes: every one is a Python exception naming what is
wrong (ValueError, TypeError, MemoryError, or an OSError for a file the
operating system refuses), never a Rust panic, a wrapped count or a guess."""

import errno

import numpy as np
import pytest

import snsgrasp
from snsgrasp import _core

NET = """dt = 0.01
[[neuron]]
name = "a"
tau = 0.05
bias = 0.2
[[neuron]]
name = "b"
tau = 0.0
bias = 0.1
[[synapse]]
from = "a"
to = "b"
w = 0.5
v = 0.3
[[input]]
name = "x"
to = "a"
gain = 0.5
"""

LEARN = "neuron.*.bias"


@pytest.fixture
def net_file(tmp_path):
    p = tmp_path / "net.toml"
    p.write_text(NET)
    return p


@pytest.fixture
def data_file(tmp_path):
    p = tmp_path / "data.csv"
    rows = ["sequence,x,y:b"] + [f"s0,{0.1 * t!r},{0.3!r}" for t in range(10)]
    p.write_text("\n".join(rows) + "\n")
    return p


# -- from_toml reads a path, from_toml_str reads text: no guessing ---------


def test_from_toml_reads_a_path_even_if_it_looks_like_toml(tmp_path):
    odd = tmp_path / "[cfg] a=b"
    odd.mkdir()
    path = odd / "net=1.toml"
    path.write_text(NET)
    net = snsgrasp.Network.from_toml(str(path))
    assert net.names == ["a", "b"]


def test_from_toml_refuses_text_and_points_to_from_toml_str():
    with pytest.raises(OSError, match="from_toml_str") as e:
        snsgrasp.Network.from_toml(NET)
    assert isinstance(e.value, ValueError)


def test_from_toml_str_reads_text_only(net_file):
    x = np.linspace(0.0, 1.0, 50)[:, None]
    from_text = snsgrasp.Network.from_toml_str(NET)
    assert np.array_equal(from_text.simulate(x), snsgrasp.Network.from_toml(net_file).simulate(x))
    assert snsgrasp.Network.from_toml_str(NET, dt=0.002).dt == 0.002
    with pytest.raises(ValueError, match="<toml text>"):
        snsgrasp.Network.from_toml_str(str(net_file))  # a path is not TOML
    with pytest.raises(TypeError):
        snsgrasp.Network.from_toml_str(net_file)  # nor is a PathLike


# -- counts and seeds: negative, too large, not integers --------------------


def _net():
    return snsgrasp.Network.from_toml_str(NET)


def _env_json():
    return "{}"


NEGATIVE = [
    ("steps", lambda: _net().simulate(steps=-1)),
    ("steps", lambda: _net().simulate(np.zeros((5, 1)), steps=-3)),
    ("neurons", lambda: snsgrasp.random_network(-5)),
    ("seed", lambda: snsgrasp.random_network(5, seed=-1)),
    ("seed", lambda: _core.Env(_env_json()).reset(-1)),
    ("seed", lambda: snsgrasp.trial("position", 0.5, seed=-1)),
    ("reps", lambda: snsgrasp.experiment(reps=-1)),
    ("objects", lambda: snsgrasp.experiment(objects=-2)),
    ("seed", lambda: snsgrasp.experiment(seed=-7)),
    ("threads", lambda: snsgrasp.experiment(threads=-1)),
    ("steps", lambda: _core.rust_step_seconds(_net(), [0.0], -10)),
    ("steps", lambda: _core.rust_env_step_seconds(_env_json(), [0.0, 0.0, 0.0, 0.0], -10)),
]


@pytest.mark.parametrize("name,call", NEGATIVE)
def test_negative_counts_are_value_errors_naming_them(name, call):
    with pytest.raises(ValueError, match=rf"^{name} = -\d+ must be >= 0$"):
        call()


@pytest.mark.parametrize("arg", ["epochs", "batch", "seed"])
def test_negative_training_counts_are_value_errors(net_file, data_file, arg):
    kw = dict(epochs=2, batch=1, lr=0.01)
    kw[arg] = -1
    with pytest.raises(ValueError, match=rf"^{arg} = -1 must be >= 0$"):
        snsgrasp.train(net_file, data_file, LEARN, **kw)


def test_too_large_counts_are_value_errors(net_file, data_file):
    with pytest.raises(ValueError, match=r"^reps = 1099511627776 is too large \(at most 4294967295\)$"):
        snsgrasp.experiment(reps=2**40)
    with pytest.raises(ValueError, match=r"^seed = 18446744073709551616 is too large"):
        snsgrasp.random_network(5, seed=2**64)
    with pytest.raises(ValueError, match=r"^epochs = 36893488147419103232 is too large"):
        snsgrasp.train(net_file, data_file, LEARN, epochs=2**65, batch=1, lr=0.01)
    # The largest seed is a seed.
    assert len(snsgrasp.random_network(5, seed=2**64 - 1)) == 5


def test_counts_must_be_integers_not_floats_or_bools(net_file, data_file):
    with pytest.raises(TypeError, match=r"^epochs = 2.5 must be an integer, not float$"):
        snsgrasp.train(net_file, data_file, LEARN, epochs=2.5, batch=1, lr=0.01)
    with pytest.raises(TypeError, match=r"^steps = 3.0 must be an integer, not float$"):
        _net().simulate(steps=3.0)
    with pytest.raises(TypeError, match=r"^seed = True must be an integer, not bool$"):
        snsgrasp.random_network(5, seed=True)
    with pytest.raises(TypeError, match=r"^reps = '3' must be an integer, not str$"):
        snsgrasp.experiment(reps="3")


def test_numpy_integers_are_counts(net_file, data_file):
    assert _net().simulate(steps=np.int64(4)).shape == (4, 2)
    assert len(snsgrasp.random_network(np.uint16(7), seed=np.int32(3))) == 7
    r = snsgrasp.train(net_file, data_file, LEARN, epochs=np.int64(2), batch=np.int8(1), lr=0.01)
    assert len(r.history["epoch"]) == 2


def test_a_recording_too_large_for_memory_is_a_memory_error():
    net = snsgrasp.random_network(60, 0.1, 1)
    with pytest.raises(MemoryError, match=r"steps = 1125899906842624, batch = 1"):
        net.simulate(steps=2**50)  # 8 PB: more than any address space
    with pytest.raises(MemoryError, match="more than 2\\^64"):
        net.simulate(steps=2**62)  # the value count itself overflows
    assert net.simulate(steps=3).shape == (3, 60)  # and the module still works


# -- recordings are read-only views of Rust memory --------------------------


def test_recordings_are_read_only():
    net = _net()
    x = np.linspace(0.0, 1.0, 20)[:, None]
    y = net.simulate(x)
    rec = net.simulate(np.stack([x, x]), record=("y", "h", "a"))
    for a in [y, *rec.values()]:
        assert not a.flags.writeable
        assert not a.flags.owndata
        with pytest.raises(ValueError, match="read-only"):
            a[0] = 1.0
        with pytest.raises(ValueError, match="read-only"):
            a += 1.0
        with pytest.raises(ValueError):
            a.setflags(write=True)  # Python cannot make Rust's memory writeable
        view = a[::2]
        assert not view.flags.writeable
        with pytest.raises(ValueError):
            view.setflags(write=True)
    mine = y.copy()
    mine[:] = -1.0  # a copy is the caller's to change
    assert np.array_equal(y, net.simulate(x))


# -- missing and unreadable files are OSErrors (and ValueErrors) ------------


def _missing(call, path):
    with pytest.raises(FileNotFoundError) as e:
        call()
    assert isinstance(e.value, snsgrasp.MissingFileError)
    assert isinstance(e.value, ValueError)
    assert e.value.errno == errno.ENOENT
    assert str(path) in str(e.value)
    return e.value


def test_missing_files_are_file_not_found_errors(tmp_path, net_file, data_file):
    gone = tmp_path / "gone.toml"
    gone_csv = tmp_path / "gone.csv"
    _missing(lambda: snsgrasp.Network.from_toml(gone), gone)
    _missing(lambda: snsgrasp.controller_network("position", config=gone), gone)
    _missing(lambda: snsgrasp.trial("position", 0.5, config=gone), gone)
    _missing(lambda: snsgrasp.experiment(config=gone), gone)
    _missing(lambda: snsgrasp.gradient(gone, data_file, LEARN), gone)
    _missing(lambda: snsgrasp.gradient(net_file, gone_csv, LEARN), gone_csv)
    _missing(lambda: snsgrasp.train(gone, data_file, LEARN, epochs=1, batch=1, lr=0.01), gone)
    _missing(
        lambda: snsgrasp.train(net_file, data_file, LEARN, epochs=1, batch=1, lr=0.01, val=gone_csv),
        gone_csv,
    )


def test_a_directory_as_a_file_is_a_file_access_error(tmp_path):
    with pytest.raises(OSError) as e:
        snsgrasp.Network.from_toml(tmp_path)
    assert isinstance(e.value, snsgrasp.FileAccessError)
    assert isinstance(e.value, ValueError)
    assert not isinstance(e.value, FileNotFoundError)
    assert e.value.errno == errno.EISDIR
    assert str(tmp_path) in str(e.value)


def test_bad_values_are_still_plain_value_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(NET.replace("tau = 0.05", "tau = -0.05"))
    with pytest.raises(ValueError) as e:
        snsgrasp.Network.from_toml(bad)
    assert not isinstance(e.value, OSError)
