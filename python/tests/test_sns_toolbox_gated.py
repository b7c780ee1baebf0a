"""SNS-Toolbox's tutorials 6, 7 and 8 (pattern connections and 2-D
populations, electrical synapses, gated ion channels) and subnetworks,
imported and checked against SNS-Toolbox's own numpy simulation, and
against the analytic steady states. Runs where sns-toolbox is installed.

SNS-Toolbox integrates membranes and gates by forward Euler, snsgrasp by
backward Euler: the outputs differ by O(dt), so each comparison also
checks that halving dt halves the difference (an inexact mapping would
not converge).
"""

import numpy as np
import pytest

sns_toolbox = pytest.importorskip("sns_toolbox")

import snsgrasp  # noqa: E402
from snsgrasp.sns_toolbox import voltages  # noqa: E402

from sns_toolbox.connections import (  # noqa: E402
    ElectricalSynapse,
    NonSpikingMatrixConnection,
    NonSpikingPatternConnection,
    NonSpikingSynapse,
    NonSpikingTransmissionSynapse,
    SpikingPatternConnection,
    SpikingSynapse,
)
from sns_toolbox.networks import Network  # noqa: E402
from sns_toolbox.neurons import (  # noqa: E402
    NonSpikingNeuron,
    NonSpikingNeuronWithGatedChannels,
    NonSpikingNeuronWithPersistentSodiumChannel,
    SpikingNeuron,
)


def run_both(net, dt_ms, x):
    model = net.compile(dt=dt_ms, backend="numpy")
    theirs = np.array([np.array(model(x[k]), dtype=np.float64) for k in range(len(x))])
    ours_net = snsgrasp.from_sns_toolbox(net, dt_ms=dt_ms)
    return voltages(ours_net, ours_net.simulate(x, record="h")), theirs, ours_net


def first_order(net, t_ms, inputs, dt_ms=0.02, bound=None):
    """max |ours - theirs| at dt and dt/2; asserts the gap halves."""
    d = []
    for dt in (dt_ms, dt_ms / 2):
        x = inputs(int(round(t_ms / dt)), dt)
        ours, theirs, _ = run_both(net, dt, x)
        assert ours.shape == theirs.shape
        d.append(np.abs(ours - theirs).max())
    assert 0.4 * d[0] < d[1] < 0.6 * d[0], d
    if bound is not None:
        assert d[0] < bound, d
    return d


# --- tutorial 7: electrical synapses ------------------------------------


def tutorial7():
    neuron = NonSpikingNeuron()
    chem = NonSpikingTransmissionSynapse(gain=1)
    electric = ElectricalSynapse(1)
    rectified = ElectricalSynapse(1, rect=True)
    net = Network("Tutorial 7 Network")
    for a, b, conn, driven in (("0", "1", chem, "0"), ("2", "3", electric, "2"), ("4", "5", rectified, "4"), ("6", "7", rectified, "7")):
        net.add_neuron(neuron, name=a)
        net.add_neuron(neuron, name=b)
        net.add_connection(conn, a, b)
        net.add_input(driven)
        net.add_output(a)
        net.add_output(b)
    return net


def constant(value, width):
    return lambda steps, dt: np.full((steps, width), value)


def test_tutorial7_electrical_synapses_match_sns_toolbox_and_their_steady_state():
    net = tutorial7()
    d = first_order(net, 20.0, constant(20.0, 4), bound=0.1)
    ours, theirs, imported = run_both(net, 0.02, constant(20.0, 4)(4000, 0.02))  # 80 ms, 16 tau
    assert imported.to_toml().count("[[electrical]]") == 3
    # Steady states (mV), I = 20 nA, G_m = g = 1: the driven neuron of an
    # electrical pair at I (1 + g) / (1 + 2 g), its partner at I g / (1 + 2 g);
    # the backward rectified synapse does not conduct.
    want = [20.0, 20.0, 40 / 3, 20 / 3, 40 / 3, 20 / 3, 0.0, 20.0]
    assert np.abs(ours[-1] - want).max() < 1e-5, ours[-1]  # e^-16 of the way left
    assert np.abs(theirs[-1] - want).max() < 1e-5, theirs[-1]
    assert d[0] > 1e-4  # the comparison sees the transient


# --- tutorial 8: gated ion channels --------------------------------------


def zinf(u, k, s, e):
    return 1 / (1 + k * np.exp(s * (e - u)))


CM, GM, R, S, KM, KH, TAU_H = 5.0, 1.0, 20.0, 0.05, 1.0, 0.5, 300.0
DEL_ENA, DEL_EM, DEL_EH = 110.0, 20.0, 0.0
GNA = GM * R / (zinf(R, KM, S, DEL_EM) * zinf(R, KH, -S, DEL_EH) * (DEL_ENA - R))


def gated_neuron():
    one = lambda v: np.array([v])
    return NonSpikingNeuronWithGatedChannels(
        membrane_capacitance=CM, membrane_conductance=GM, g_ion=one(GNA), e_ion=one(DEL_ENA),
        pow_a=one(1), k_a=one(KM), slope_a=one(S), e_a=one(DEL_EM),
        pow_b=one(1), k_b=one(KH), slope_b=one(-S), e_b=one(DEL_EH), tau_max_b=one(TAU_H),
        pow_c=one(0), k_c=one(1), slope_c=one(0), e_c=one(0), tau_max_c=one(1),
    )


def sodium_neuron():
    one = lambda v: np.array([v])
    return NonSpikingNeuronWithPersistentSodiumChannel(
        membrane_capacitance=CM, membrane_conductance=GM, g_ion=one(GNA), e_ion=one(DEL_ENA),
        k_m=one(KM), slope_m=one(S), e_m=one(DEL_EM),
        k_h=one(KH), slope_h=one(-S), e_h=one(DEL_EH), tau_max_h=one(TAU_H),
    )


def pulse(steps, dt):
    """Tutorial 8's perturbation: 1 nA for the first ms (after one step)."""
    x = np.zeros((steps, 1))
    x[1 : 1 + max(1, int(round(1.0 / dt))), 0] = 1.0
    return x


def test_tutorial8_gated_neuron_matches_sns_toolbox_and_rests_where_currents_balance():
    net = Network()
    net.add_neuron(gated_neuron(), name="HC")
    net.add_input(0)
    net.add_output(0)
    imported = snsgrasp.from_sns_toolbox(net, dt_ms=0.5)
    text = imported.to_toml()
    assert "[[neuron.channel]]" in text and "tau_max = 0.3" in text and "pow" not in text
    first_order(net, 400.0, pulse, dt_ms=0.5)
    ours, theirs, _ = run_both(net, 0.5, pulse(6000, 0.5))  # 3 s, 10 tau_max
    # At rest: -G_m U + G_Na m_inf(U) h_inf(U) (E_Na - U) = 0; the channel
    # was designed to hold the neuron at U = R.
    u = ours[-1, 0]
    assert abs(u - R) < 1e-3, u
    assert abs(theirs[-1, 0] - R) < 1e-3
    # The activation curve: h_inf of the rest, in our units and SNS-Toolbox's.
    i = -GM * u + GNA * zinf(u, KM, S, DEL_EM) * zinf(u, KH, -S, DEL_EH) * (DEL_ENA - u)
    assert abs(i) < 1e-3, i


def cpg(delta):
    """Tutorial 8's half-centre oscillator: two persistent-sodium neurons
    inhibiting each other, the synapse designed for equilibrium delta."""
    m, h = zinf(delta, KM, S, DEL_EM), zinf(delta, KH, -S, DEL_EH)
    e_syn = -100.0 - R
    g_syn = (-delta - delta * GNA * m * h + GNA * m * h * DEL_ENA) / (delta - e_syn)
    syn = NonSpikingSynapse(max_conductance=g_syn, reversal_potential=e_syn)
    net = Network()
    net.add_neuron(sodium_neuron(), name="HC0")
    net.add_input("HC0")
    net.add_output("HC0")
    net.add_neuron(sodium_neuron(), name="HC1")
    net.add_output("HC1")
    net.add_connection(syn, "HC0", "HC1")
    net.add_connection(syn, "HC1", "HC0")
    return net


def period(u, dt):
    """Mean time between upward crossings of the middle of the swing."""
    x = u - 0.5 * (u.min() + u.max())
    up = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    assert len(up) >= 4, len(up)
    return np.diff(up).mean() * dt


def test_tutorial8_half_centre_oscillates_with_sns_toolbox_period():
    # At the tutorial's dt = 1 ms (dt/tau = 0.2) the two integrators'
    # periods differ by 4 % (1131.5 vs 1091.5 ms; 1.8 % at 0.5 ms: O(dt));
    # stepped by forward Euler like SNS-Toolbox, the import reproduces it.
    dt, net = 1.0, cpg(0.1)
    x = pulse(9000, dt)
    model = net.compile(dt=dt, backend="numpy")
    theirs = np.array([np.array(model(x[k]), dtype=np.float64) for k in range(len(x))])
    imported = snsgrasp.from_sns_toolbox(net, dt_ms=dt, forward_euler=True, match_backend=True)
    assert 'integrator = "forward_euler"' in imported.to_toml()
    ours = voltages(imported, imported.simulate(x, record="h"))
    late = slice(3000, None)
    p_ours, p_theirs = period(ours[late, 0], dt), period(theirs[late, 0], dt)
    assert abs(p_ours / p_theirs - 1) < 0.01, (p_ours, p_theirs)
    assert 1000 < p_theirs < 1200
    assert np.abs(ours - theirs).max() < 1e-6
    assert np.ptp(ours[late, 0]) > 30  # a full swing, in antiphase
    assert np.corrcoef(ours[late, 0], ours[late, 1])[0, 1] < -0.5


# --- tutorial 6: pattern connections, 2-D populations ----------------------


def tutorial6(shape=(6, 5)):
    net = Network(name="Visual Network")
    neuron = NonSpikingNeuron()
    net.add_population(neuron, list(shape), name="Retina")
    net.add_input("Retina", size=shape[0] * shape[1], name="Image")
    net.add_output("Retina", name="Retina Output")
    net.add_population(neuron, list(shape), name="Lamina")
    e_ex, e_in, k_ex, k_in = 160.0, -80.0, 1.0, -1.0 / 9.0
    g_ex, g_in = k_ex * R / (e_ex - k_ex * R), k_in * R / (e_in - k_in * R)
    g = np.full((3, 3), g_in)
    g[1, 1] = g_ex
    e = np.full((3, 3), e_in)
    e[1, 1] = e_ex
    conn = NonSpikingPatternConnection(g, e, np.zeros((3, 3)), np.zeros((3, 3)) + R)
    net.add_connection(conn, "Retina", "Lamina", name="HPF")
    net.add_output("Lamina", name="Lamina Output")
    return net


def image(steps, dt, n=30):
    img = np.random.default_rng(6).integers(0, 256, n) * R / 255.0
    return np.tile(img, (steps, 1))


def test_tutorial6_pattern_connection_on_2d_populations_matches_sns_toolbox():
    net = tutorial6()
    first_order(net, 15.0, image, dt_ms=0.05, bound=0.2)
    imported = snsgrasp.from_sns_toolbox(net, dt_ms=0.05)
    assert imported.names[0] == "Retina[0]" and imported.names[-1] == "Lamina[29]"
    # a 3x3 kernel clipped at the borders of 6x5: 4 corners x 4 + edges x 6 + inner x 9
    assert imported.to_toml().count("[[synapse]]") == 4 * 4 + 6 * (2 * 4 + 2 * 3) + 9 * 12


def test_a_1d_pattern_is_the_matrix_sns_toolbox_tiles():
    kernel = np.array([0.1, 0.5, 0.2])
    rev, lo, hi = kernel * 0 + 40.0, kernel * 0, kernel * 0 + 20.0
    pattern = Network()
    pattern.add_population(NonSpikingNeuron(), shape=[4], name="p")
    pattern.add_population(NonSpikingNeuron(), shape=[4], name="q")
    conn = NonSpikingPatternConnection(kernel, rev, lo, hi)
    # (SNS-Toolbox 1.5.2 cannot add a 1-D pattern itself; this is the entry add_connection stores.)
    pattern.connections.append({"name": "kernel", "source": 0, "destination": 1, "params": conn.params})
    g = np.array([[0.5, 0.2, 0, 0], [0.1, 0.5, 0.2, 0], [0, 0.1, 0.5, 0.2], [0, 0, 0.1, 0.5]])
    matrix = Network()
    matrix.add_population(NonSpikingNeuron(), shape=[4], name="p")
    matrix.add_population(NonSpikingNeuron(), shape=[4], name="q")
    matrix.add_connection(NonSpikingMatrixConnection(g, g * 0 + 40.0, g * 0, g * 0 + 20.0), "p", "q")
    a = snsgrasp.from_sns_toolbox(pattern).to_toml()
    b = snsgrasp.from_sns_toolbox(matrix).to_toml()
    assert a == b and a.count("[[synapse]]") == 10


# --- subnetworks and refusals ----------------------------------------------


def test_subnetworks_added_with_add_network_match_sns_toolbox():
    sub = Network(name="pair")
    sub.add_neuron(gated_neuron(), name="g")
    sub.add_neuron(NonSpikingNeuron(membrane_capacitance=3.0), name="f")
    sub.add_connection(ElectricalSynapse(0.5), "g", "f")
    sub.add_connection(ElectricalSynapse(0.8, rect=True), "f", "g")
    sub.add_input("f")
    sub.add_output("g")
    sub.add_output("f")
    net = Network(name="two pairs")
    net.add_network(sub, suffix="_a")
    net.add_network(sub, suffix="_b")
    net.add_connection(NonSpikingSynapse(max_conductance=0.3, reversal_potential=-40.0), "g_a", "g_b")
    ramp = lambda steps, dt: np.column_stack(
        [10 + 10 * np.sin(np.arange(steps) * dt / 9), 25 * (np.arange(steps) * dt > 10)]
    )
    first_order(net, 40.0, ramp, dt_ms=0.02, bound=0.2)
    names = snsgrasp.from_sns_toolbox(net).names
    assert names == ["g_a", "f_a", "g_b", "f_b"]


def test_tutorial_6_5s_zero_ranges_and_every_other_unmappable_item_are_named_at_once():
    # Tutorial 6.5's matrices have e_lo = e_hi = 0: SNS-Toolbox itself
    # divides 0 by 0 there (NaN), so the import refuses each such neuron.
    net = Network()
    net.add_population(NonSpikingNeuron(), np.array([5]))
    net.add_population(NonSpikingNeuron(), np.array([3]))
    g01, g10 = np.random.default_rng(1).random((3, 5)), np.random.default_rng(2).random((5, 3))
    net.add_connection(NonSpikingMatrixConnection(g01, g01 * 0, g01 * 0, g01 * 0), 0, 1)
    net.add_connection(NonSpikingMatrixConnection(g10, g10 * 0, g10 * 0, g10 * 0), 1, 0)
    # Spiking parts map (test_sns_toolbox_spiking.py), but not a spiking
    # pattern connection, nor spiking parts next to a gated neuron.
    net.add_population(SpikingNeuron(), np.array([3]), name="spikers")
    net.add_connection(SpikingSynapse(), "spikers", 0, name="spikes")
    k = np.ones(3)
    pattern = SpikingPatternConnection(k, k, k, k * 0)
    pattern.params["conductanceIncrement"] = k  # SNS-Toolbox 1.5.2's add_connection reads this key
    net.add_connection(pattern, "spikers", "spikers", name="spike pattern")
    net.add_neuron(sodium_neuron(), name="gated")
    with pytest.raises(ValueError) as e:
        snsgrasp.from_sns_toolbox(net)
    msg = str(e.value)
    for k in range(5):
        assert f"neuron 'Neuron[{k}]': e_hi = 0.0 must be above e_lo = 0.0" in msg, msg
    assert "connection 'spike pattern': spiking pattern connections cannot be mapped" in msg
    assert "spiking neurons or synapses (neuron 'spikers[0]') together with gated neuron 'gated'" in msg
    assert msg.count(";") == 5 + 3 + 2 - 1, msg


def test_electrical_synapses_between_neurons_of_different_membranes_are_refused():
    net = Network()
    net.add_neuron(NonSpikingNeuron(membrane_conductance=1.0), name="p")
    net.add_neuron(NonSpikingNeuron(membrane_conductance=2.0), name="q")
    net.add_connection(ElectricalSynapse(1.0), "p", "q", name="gap")
    with pytest.raises(ValueError, match="electrical synapse 'p' - 'q': its neurons differ in membrane_conductance"):
        snsgrasp.from_sns_toolbox(net)
