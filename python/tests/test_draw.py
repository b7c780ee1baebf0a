"""Network.draw: the layered diagram of a network, SVG or PNG; a format it
cannot write raises ValueError naming the file and writes nothing."""

import pytest

import snsgrasp

NET = """dt = 0.01
[[neuron]]
name = "a"
tau = 0.1
[[neuron]]
name = "b"
tau = 0.1
[[synapse]]
from = "a"
to = "b"
w = 1.0
[[input]]
name = "x"
to = "a"
"""


def test_draw_svg_and_png(tmp_path):
    net = snsgrasp.Network.from_toml_str(NET)
    net.draw(tmp_path / "net.svg", title="two neurons")
    text = (tmp_path / "net.svg").read_text()
    assert text.startswith("<svg") and "\nb\n</text>" in text and "two neurons" in text
    net.draw(str(tmp_path / "net.png"))
    assert (tmp_path / "net.png").read_bytes()[1:4] == b"PNG"


def test_draw_refuses_an_unknown_format(tmp_path):
    net = snsgrasp.Network.from_toml_str(NET)
    with pytest.raises(ValueError, match=r"net\.jpg.*\.svg or \.png"):
        net.draw(tmp_path / "net.jpg")
    assert not (tmp_path / "net.jpg").exists()
