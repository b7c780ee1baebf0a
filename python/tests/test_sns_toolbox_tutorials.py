"""SNS-Toolbox's non-spiking tutorials (1: synapses, 2: networks, 4:
networks as building blocks) rebuilt, imported and checked against
SNS-Toolbox's own simulation (numpy backend). Runs where sns-toolbox is
installed.

Each network: transmission and modulation synapses (tutorial 1); addition
and subtraction, multiplication and division built from neurons and
synapses (tutorial 2); SNS-Toolbox's addition, multiplication, division,
differentiator and integrator subnetworks, alone and combined with
``add_network`` (tutorial 4). The import reproduces SNS-Toolbox's
forward-Euler step (``match_backend=True``) and we step backward Euler, so
the outputs differ by O(dt): at dt = 0.01 ms by at most 0.25 mV over 40 ms
on a 20 mV scale (measured 0.023-0.032 mV, and 0.21 mV for the
differentiator, whose 1 ms neurons see dt/tau = 0.01), and halving dt
halves the gap (measured 0.4999-0.5001 for every network), which an inexact
mapping would not do.
"""

import numpy as np
import pytest

sns_toolbox = pytest.importorskip("sns_toolbox")

import snsgrasp  # noqa: E402
from snsgrasp.sns_toolbox import voltages  # noqa: E402

from sns_toolbox.connections import (  # noqa: E402
    NonSpikingModulationSynapse,
    NonSpikingSynapse,
    NonSpikingTransmissionSynapse,
)
from sns_toolbox.networks import (  # noqa: E402
    AdditionNetwork,
    DifferentiatorNetwork,
    DivisionNetwork,
    IntegratorNetwork,
    MultiplicationNetwork,
    Network,
)
from sns_toolbox.neurons import NonSpikingNeuron  # noqa: E402


def observed(net, drive):
    """Inputs into the neurons named in ``drive``; every neuron an output."""
    for name in drive:
        net.add_input(name, name="I" + name)
    for k in range(len(net.populations)):
        net.add_output(k)
    return net


def tutorial_1_transmission():
    net = Network(name="transmission")
    neuron = NonSpikingNeuron()
    net.add_neuron(neuron, name="pre")
    net.add_neuron(neuron, name="post")
    net.add_connection(NonSpikingTransmissionSynapse(gain=1.0), "pre", "post")
    return observed(net, ["pre"])


def tutorial_1_modulation():
    net = Network(name="modulation")
    neuron = NonSpikingNeuron()
    net.add_neuron(neuron, name="source")
    net.add_neuron(neuron, name="modulator")
    net.add_neuron(neuron, name="target")
    net.add_connection(NonSpikingTransmissionSynapse(gain=1.0), "source", "target")
    net.add_connection(NonSpikingModulationSynapse(ratio=0.5), "modulator", "target")
    return observed(net, ["source", "modulator"])


def tutorial_2_arithmetic():
    """Addition, subtraction, multiplication and division from neurons and synapses."""
    net = Network(name="arithmetic")
    neuron = NonSpikingNeuron()
    for name in ["a", "b", "sum", "inter", "product", "quotient"]:
        net.add_neuron(neuron, name=name)
    net.add_connection(NonSpikingTransmissionSynapse(gain=1.0, reversal_potential=100.0), "a", "sum")
    net.add_connection(NonSpikingTransmissionSynapse(gain=-0.5, reversal_potential=-40.0), "b", "sum")
    net.add_connection(NonSpikingTransmissionSynapse(gain=1.0), "a", "product")
    shunt = NonSpikingSynapse(max_conductance=20.0, reversal_potential=-1.0)
    net.add_connection(shunt, "b", "inter")
    net.add_connection(shunt, "inter", "product")
    net.add_connection(NonSpikingTransmissionSynapse(gain=1.0), "a", "quotient")
    net.add_connection(NonSpikingModulationSynapse(ratio=0.3), "b", "quotient")
    return observed(net, ["a", "b"])


def tutorial_4_addition():
    return observed(AdditionNetwork([1.0, -0.5, 0.8]), ["AddSrc0", "AddSrc1", "AddSrc2"])


def tutorial_4_multiplication():
    return observed(MultiplicationNetwork(), ["Multiply0", "Multiply1"])


def tutorial_4_division():
    return observed(DivisionNetwork(gain=1.0, ratio=0.4), ["DivideTransmit", "DivideModulate"])


def tutorial_4_differentiator():
    return observed(DifferentiatorNetwork(slew_rate=2.0), ["Uin"])


def tutorial_4_integrator():
    return observed(IntegratorNetwork(integration_gain=0.1), ["Uint"])


def tutorial_4_combined():
    """The subnetworks joined with add_network: a sum differentiated and integrated."""
    net = Network(name="combined")
    net.add_network(AdditionNetwork([1.0, -1.0]))
    net.add_network(DifferentiatorNetwork(slew_rate=2.0))
    net.add_network(IntegratorNetwork(integration_gain=0.1))
    net.add_connection(NonSpikingTransmissionSynapse(gain=1.0), "AddSum", "Uin")
    net.add_connection(NonSpikingSynapse(max_conductance=0.5, reversal_potential=-40.0), "AddSum", "Uint")
    return observed(net, ["AddSrc0", "AddSrc1"])


NETWORKS = [
    tutorial_1_transmission,
    tutorial_1_modulation,
    tutorial_2_arithmetic,
    tutorial_4_addition,
    tutorial_4_multiplication,
    tutorial_4_division,
    tutorial_4_differentiator,
    tutorial_4_integrator,
    tutorial_4_combined,
]


def drive(steps, dt_ms, inputs):
    """Steps and ramps between 0 and 20 nA, one pattern per input."""
    t = np.arange(1, steps + 1)[:, None] * dt_ms
    k = np.arange(inputs)[None, :]
    return 10.0 + 10.0 * np.sign(np.sin(t / (4.0 + 3.0 * k))) * np.minimum(1.0, t / 5.0)


def run_both(build, dt_ms, t_ms=40.0):
    net = build()
    steps = int(round(t_ms / dt_ms))
    x = drive(steps, dt_ms, len(net.inputs))
    model = net.compile(dt=dt_ms, backend="numpy")
    theirs = np.array([np.array(model(x[k]), dtype=np.float64) for k in range(steps)])
    imported = snsgrasp.from_sns_toolbox(net, dt_ms=dt_ms, match_backend=True)
    ours = voltages(imported, imported.simulate(x, record="h"))
    return ours, theirs


@pytest.mark.parametrize("build", NETWORKS, ids=[b.__name__ for b in NETWORKS])
def test_tutorial_network_matches_sns_toolbox_to_first_order(build):
    ours, theirs = run_both(build, 0.01)
    assert ours.shape == theirs.shape
    assert np.ptp(theirs, axis=0).max() > 1.0  # the network responds
    d1 = np.abs(ours - theirs).max()
    assert 1e-4 < d1 < 0.25, d1
    ours2, theirs2 = run_both(build, 0.005)
    d2 = np.abs(ours2 - theirs2).max()
    assert 0.45 < d2 / d1 < 0.55, (d1, d2)
