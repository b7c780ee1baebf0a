"""SNS-Toolbox networks imported and checked against SNS-Toolbox's own
simulation (numpy backend). Runs where sns-toolbox is installed.

SNS-Toolbox integrates by forward Euler, snsgrasp by backward Euler; with the
mapping exact, the two differ by O(dt). The stated bound: at dt = 0.01 ms
(tau = 5 ms, so dt/tau = 2e-3) the output voltages differ by at most 0.05 mV (measured: 0.031)
over a 60 ms run on a 20 mV scale, and halving dt halves the difference
(first order), which an inexact mapping would not do.

SNS-Toolbox 1.5.2's backends simulate tau = C_m/G_m**2 where the documented
model has C_m/G_m (see snsgrasp.sns_toolbox); the comparison with
membrane_conductance != 1 therefore uses match_backend=True, and a network
with G_m = 1 everywhere matches with the default mapping.
"""

import numpy as np
import pytest

sns_toolbox = pytest.importorskip("sns_toolbox")

import snsgrasp  # noqa: E402
from snsgrasp.sns_toolbox import voltages  # noqa: E402

from sns_toolbox.connections import (  # noqa: E402
    NonSpikingMatrixConnection,
    NonSpikingSynapse,
    NonSpikingTransmissionSynapse,
)
from sns_toolbox.networks import Network  # noqa: E402
from sns_toolbox.neurons import NonSpikingNeuron, SpikingNeuron  # noqa: E402


def example_network(g_slow=2.0):
    """Individual and matrix connections, a population, excitation,
    inhibition and shunting, a bias, a resting potential off zero, a set
    initial value, scalar and vector inputs, scalar and vector outputs."""
    fast = NonSpikingNeuron(membrane_capacitance=5.0, membrane_conductance=1.0)
    slow = NonSpikingNeuron(membrane_capacitance=20.0, membrane_conductance=g_slow, bias=4.0)
    offset = NonSpikingNeuron(membrane_capacitance=8.0, membrane_conductance=1.0, resting_potential=3.0)
    net = Network(name="example")
    net.add_neuron(fast, name="a")
    net.add_neuron(slow, name="b", initial_value=6.0)
    net.add_population(fast, shape=[3], name="pop")
    net.add_neuron(offset, name="c")
    net.add_connection(NonSpikingTransmissionSynapse(gain=0.8, R=20.0), "a", "b")
    net.add_connection(NonSpikingSynapse(max_conductance=0.5, reversal_potential=-40.0), "b", "a")
    net.add_connection(NonSpikingSynapse(max_conductance=1.5, reversal_potential=0.0), "a", "pop")
    g = np.array([[0.0, 0.4, 0.2], [0.3, 0.0, 0.1], [0.6, 0.2, 0.0]])
    e = np.array([[0.0, 60.0, -30.0], [50.0, 0.0, 80.0], [-20.0, 40.0, 0.0]])
    net.add_connection(
        NonSpikingMatrixConnection(g, e, np.zeros((3, 3)), np.full((3, 3), 20.0)), "pop", "pop"
    )
    net.add_connection(NonSpikingSynapse(max_conductance=0.7, reversal_potential=100.0), "pop", "c")
    net.add_input("a", name="Ia")
    net.add_input("pop", size=3, name="Ipop")
    net.add_output("b", name="Ob")
    net.add_output("pop", name="Opop")
    net.add_output("c", name="Oc")
    return net


def inputs(steps, dt_ms):
    t = np.arange(1, steps + 1)[:, None] * dt_ms
    return np.hstack(
        [
            15.0 * (np.sin(t / 7.0) > 0),
            8.0 + 6.0 * np.sin(t / np.array([3.0, 5.0, 11.0])),
        ]
    )


def run_both(net, dt_ms, t_ms, match_backend=True):
    steps = int(round(t_ms / dt_ms))
    x = inputs(steps, dt_ms)
    model = net.compile(dt=dt_ms, backend="numpy")
    theirs = np.array([np.array(model(x[k]), dtype=np.float64) for k in range(steps)])
    ours_net = snsgrasp.from_sns_toolbox(net, dt_ms=dt_ms, match_backend=match_backend)
    ours = voltages(ours_net, ours_net.simulate(x, record="h"))
    return ours, theirs, ours_net


def test_import_matches_sns_toolbox_within_the_integrator_difference():
    net = example_network()
    ours, theirs, imported = run_both(net, 0.01, 60.0)
    assert imported.names == ["a", "b", "pop[0]", "pop[1]", "pop[2]", "c"]
    assert imported.input_names == ["Ia", "Ipop[0]", "Ipop[1]", "Ipop[2]"]
    assert imported.sns_toolbox["output_names"] == ["Ob", "Opop[0]", "Opop[1]", "Opop[2]", "Oc"]
    assert theirs.shape == ours.shape
    assert np.ptp(theirs, axis=0).min() > 1.0  # every output moves by more than 1 mV
    d1 = np.abs(ours - theirs).max()
    assert d1 < 0.05, d1
    ours2, theirs2, _ = run_both(net, 0.005, 60.0)
    d2 = np.abs(ours2 - theirs2).max()
    assert 0.4 * d1 < d2 < 0.6 * d1, (d1, d2)


def test_documented_mapping_matches_where_membrane_conductance_is_one():
    net = example_network(g_slow=1.0)
    ours, theirs, imported = run_both(net, 0.01, 60.0, match_backend=False)
    assert np.abs(ours - theirs).max() < 0.05
    # tau = C_m / G_m, the documented equation
    assert "tau = 0.02" in imported.to_toml()


def test_unmappable_parts_are_refused_by_name():
    # Electrical synapses, gated neurons and patterns: test_sns_toolbox_gated.py.
    spiking = Network()
    spiking.add_neuron(SpikingNeuron(), name="spiker")
    assert "spike" in snsgrasp.from_sns_toolbox(spiking).to_toml()  # spiking neurons map (test_sns_toolbox_spiking.py)
    mixed = Network()
    for n in "pqr":
        mixed.add_neuron(NonSpikingNeuron(), name=n)
    mixed.add_connection(NonSpikingSynapse(e_hi=20.0), "p", "q")
    mixed.add_connection(NonSpikingSynapse(e_hi=10.0), "p", "r")
    with pytest.raises(ValueError, match="neuron 'p': its synapses use different e_lo/e_hi"):
        snsgrasp.from_sns_toolbox(mixed)
