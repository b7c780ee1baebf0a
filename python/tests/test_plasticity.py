"""Plasticity from Python: load, step, read and write back what was learned."""

import pytest

import snsgrasp

# post's k is learned, raised by good's output (docs/model.md, Plasticity).
PLASTIC = """dt = 0.01

[[neuron]]
name = "pre"
tau = 0.0
bias = 1.0

[[neuron]]
name = "post"
tau = 0.1
k = 0.5

[[neuron]]
name = "good"
tau = 0.0
bias = 0.6

[[synapse]]
from = "pre"
to = "post"
w = 0.5

[[modulatory]]
from = "pre"
to = "post"

[[plasticity]]
param = "k"
neuron = "post"
pre = "pre"
up = "good"
eta = 2.0
tau_e = 0.3
lo = 0.0
hi = 10.0
"""


def test_simulator_learns_and_writes_back_bit_exactly():
    net = snsgrasp.Network.from_toml_str(PLASTIC)
    assert net.learned_names == ["post.k"]
    sim = net.simulator()
    assert sim.learned == [("post.k", 0.5)]
    for _ in range(50):
        sim.step([])
    (name, k), = sim.learned
    assert name == "post.k" and 0.5 < k <= 10.0
    again = snsgrasp.Network.from_toml_str(sim.learned_toml()).simulator()
    assert again.learned == sim.learned
    assert again.traces == sim.traces
    sim.reset(keep_learned=True)
    assert sim.learned[0][1] == k and sim.steps == 0
    sim.reset()
    assert sim.learned == [("post.k", 0.5)]


def test_bad_rules_and_values_raise_value_error():
    with pytest.raises(ValueError, match=r"plasticity #1 \(post.k\): eta = -2 is not allowed"):
        snsgrasp.Network.from_toml_str(PLASTIC.replace("eta = 2.0", "eta = -2.0"))
    sim = snsgrasp.Network.from_toml_str(PLASTIC).simulator()
    with pytest.raises(ValueError, match=r"outside \[lo, hi\] = \[0, 10\]"):
        sim.set_learned("post.k", 11.0)
