"""Spiking SNS-Toolbox networks (its tutorials 3, 5 and 9, a constant-input
neuron with threshold adaptation, a delayed spiking synapse) imported and
checked against SNS-Toolbox's own numpy simulation. Runs where sns-toolbox
is installed.

SNS-Toolbox steps the membrane, the threshold and the synaptic decay by
forward Euler, snsgrasp by backward Euler, in the same order within a step
(docs/model.md, "Spiking neurons and synapses"), so spike times agree to
O(dt): at dt = 0.01 ms (dt/tau = 2e-3) every spike of these networks falls
within a few steps of SNS-Toolbox's, the counts agree to one spike, and the
largest spike-time gap falls with dt.
"""

import numpy as np
import pytest

sns_toolbox = pytest.importorskip("sns_toolbox")

import snsgrasp  # noqa: E402
from snsgrasp.sns_toolbox import outputs  # noqa: E402

from sns_toolbox.connections import (  # noqa: E402
    ElectricalSynapse,
    NonSpikingSynapse,
    SpikingPatternConnection,
    SpikingSynapse,
)
from sns_toolbox.networks import Network  # noqa: E402
from sns_toolbox.neurons import NonSpikingNeuron, SpikingNeuron  # noqa: E402


def tutorial_3():
    """Tutorial 3: three spiking neurons with m = 0, < 0, > 0 and two
    populations of five joined by a spiking synapse, combined with
    add_network; voltage and spike outputs."""
    theta0 = 1.0
    m0 = SpikingNeuron(name="m = 0", threshold_time_constant=5.0, threshold_proportionality_constant=0.0,
                       threshold_initial_value=theta0)
    mneg = SpikingNeuron(name="m < 0", threshold_proportionality_constant=-1.0)
    mpos = SpikingNeuron(name="m > 0", threshold_proportionality_constant=1.0)
    syn = SpikingSynapse(time_constant=1.0)
    net = Network(name="Tutorial 3 Network Neurons")
    net.add_neuron(m0, name="m=0")
    net.add_neuron(mneg, name="m<0")
    net.add_neuron(mpos, name="m>0")
    for k, n in enumerate(["m=0", "m<0", "m>0"]):
        net.add_input(dest=n, name=f"I{k}")
    for k, n in enumerate(["m=0", "m<0", "m>0"]):
        net.add_output(n, name=f"O{2 * k}V")
        net.add_output(n, name=f"O{2 * k + 1}S", spiking=True)
    pop = Network(name="Tutorial 3 Network Populations")
    init = np.linspace(0.0, theta0, num=5)
    pop.add_population(m0, shape=[5], name="Source", initial_value=init)
    pop.add_population(m0, shape=[5], name="Destination", initial_value=init)
    pop.add_input(dest="Source", name="I3")
    pop.add_connection(syn, "Source", "Destination")
    pop.add_output("Source", name="O6S", spiking=True)
    pop.add_output("Source", name="O7V")
    pop.add_output("Destination", name="O8S", spiking=True)
    pop.add_output("Destination", name="O9V")
    comb = Network(name="Tutorial 3 Network Combined")
    comb.add_network(net)
    comb.add_network(pop)
    return comb


def tutorial_5():
    """Tutorial 5: one source, four targets through spiking synapses of
    transmission delays 0, 5, 10 and 20 steps."""
    neuron = SpikingNeuron()
    net = Network(name="Tutorial 5 Network")
    net.add_neuron(neuron, name="Source")
    for d in (0, 5, 10, 20):
        net.add_neuron(neuron, name=f"D{d}")
        net.add_connection(SpikingSynapse(transmission_delay=d), "Source", f"D{d}")
    net.add_output("Source", name="OSS", spiking=True)
    for d in (0, 5, 10, 20):
        net.add_output(f"D{d}", name=f"O{d}S", spiking=True)
    net.add_input("Source")
    return net


_NEW = dict(threshold_time_constant=5.0, threshold_initial_value=1.0, threshold_proportionality_constant=1.0,
            bias=20.0, threshold_leak_rate=2.0, threshold_floor=0.0, reset_potential=-0.1,
            threshold_increment=0.1)


def tutorial_9_neurons():
    """Tutorial 9, first network: the 1.4 neuron and one with the 1.5
    threshold leak, floor, reset potential and increment, bias-driven."""
    old = SpikingNeuron(threshold_time_constant=5.0, threshold_initial_value=1.0,
                        threshold_proportionality_constant=1.0, bias=20.0)
    new = SpikingNeuron(**_NEW)
    net = Network()
    net.add_neuron(old, "Old")
    net.add_neuron(new, "New")
    net.add_output("Old")
    net.add_output("New")
    net.add_output("Old", spiking=True)
    net.add_output("New", spiking=True)
    return net


def tutorial_9_synapses():
    """Tutorial 9, second network: a synapse without and one with a
    conductance increment (0.2 of g_max 1), voltage outputs of all three."""
    new = SpikingNeuron(**_NEW)
    net = Network()
    for n in ("Pre", "PostOld", "PostNew"):
        net.add_neuron(new, n)
    net.add_connection(SpikingSynapse(max_conductance=1.0, reversal_potential=194.0, time_constant=1.0,
                                      transmission_delay=0), "Pre", "PostOld")
    net.add_connection(SpikingSynapse(max_conductance=1.0, reversal_potential=194.0, time_constant=1.0,
                                      transmission_delay=0, conductance_increment=0.2), "Pre", "PostNew")
    for n in ("Pre", "PostOld", "PostNew"):
        net.add_output(n, name=f"{n}V")
        net.add_output(n, name=f"{n}S", spiking=True)
    return net


def run_both(net, dt_ms, t_ms, current):
    """Both simulations of `net` for t_ms with every input at `current`
    (nA): SNS-Toolbox's output vectors and ours, [steps, outputs]."""
    steps = int(round(t_ms / dt_ms))
    model = net.compile(dt=dt_ms, backend="numpy")
    nin = net.get_num_inputs_actual()
    x = np.full((steps, nin), float(current))
    theirs = np.array([np.array(model(x[k]) if nin else model(), dtype=np.float64) for k in range(steps)])
    ours_net = snsgrasp.from_sns_toolbox(net, dt_ms=dt_ms)
    rec = ours_net.simulate(x if nin else None, record=("h", "s"), steps=steps)
    return outputs(ours_net, rec["h"], rec["s"]), theirs, ours_net


def spike_gap(ours, theirs, dt_ms, columns):
    """The largest gap (ms) between the k-th spikes of the two, over the
    spiking `columns`; asserts the counts agree to one spike."""
    gap = 0.0
    for c in columns:
        a, b = np.flatnonzero(ours[:, c]), np.flatnonzero(theirs[:, c])
        assert abs(len(a) - len(b)) <= 1, (c, len(a), len(b))
        k = min(len(a), len(b))
        if k:
            gap = max(gap, float(np.abs(a[:k] - b[:k]).max()) * dt_ms)
    return gap


def spiking_columns(net):
    return [k for k, s in enumerate(net.sns_toolbox["output_spikes"]) if s]


@pytest.mark.parametrize(
    "build, current, spikes_at_least",
    [(tutorial_3, 20.0, 30), (tutorial_5, 20.0, 10), (tutorial_9_neurons, 0.0, 10),
     (tutorial_9_synapses, 0.0, 10)],
)
def test_spiking_tutorials_import_and_spike_with_sns_toolbox(build, current, spikes_at_least):
    net = build()
    ours, theirs, imported = run_both(net, 0.01, 10.0, current)
    assert ours.shape == theirs.shape
    cols = spiking_columns(imported)
    assert cols
    assert theirs[:, cols].sum(axis=0).max() >= spikes_at_least
    gap = spike_gap(ours, theirs, 0.01, cols)
    assert gap <= 0.05, gap  # at most 5 steps of 0.01 ms
    ours2, theirs2, _ = run_both(net, 0.005, 10.0, current)
    gap2 = spike_gap(ours2, theirs2, 0.005, cols)
    assert gap2 <= max(0.6 * gap, 0.005), (gap, gap2)


def test_tutorial_5_delays_shift_the_target_spikes_by_their_steps():
    net = tutorial_5()
    ours, theirs, _ = run_both(net, 0.01, 10.0, 20.0)
    np.testing.assert_array_equal(ours[:, 0], theirs[:, 0])  # the source, driven alike
    first = [int(np.flatnonzero(ours[:, c])[0]) for c in range(1, 5)]
    assert [f - first[0] for f in first] == [0, 5, 10, 20]
    theirs_first = [int(np.flatnonzero(theirs[:, c])[0]) for c in range(1, 5)]
    assert [f - theirs_first[0] for f in theirs_first] == [0, 5, 10, 20]
    assert abs(first[0] - theirs_first[0]) <= 3, (first, theirs_first)


def one_neuron(m):
    net = Network()
    net.add_neuron(SpikingNeuron(threshold_time_constant=5.0, threshold_initial_value=1.0,
                                 threshold_proportionality_constant=m), name="n")
    net.add_input("n")
    net.add_output("n", spiking=True)
    net.add_output("n")
    return net


def test_constant_input_adaptation_matches_sns_toolbox_to_first_order():
    # m = 1: the threshold follows the membrane and the intervals lengthen.
    net = one_neuron(1.0)
    gaps = []
    for dt in (0.01, 0.005, 0.0025):
        ours, theirs, _ = run_both(net, dt, 20.0, 10.0)
        a, b = np.flatnonzero(ours[:, 0]), np.flatnonzero(theirs[:, 0])
        assert len(a) == len(b) > 20
        isi = np.diff(a)
        assert isi[0] < isi[-1]  # adaptation
        gaps.append(np.abs(a - b).max() * dt)
    assert gaps[2] < gaps[0] * 0.5, gaps


def test_delayed_spiking_synapse_conductance_matches_sns_toolbox_to_first_order():
    # A non-spiking neuron through a spiking synapse of delay 7 steps and
    # increment 0.3 of g_max 0.5: its voltage against SNS-Toolbox's.
    def build():
        net = Network()
        net.add_neuron(SpikingNeuron(), name="pre")
        net.add_neuron(NonSpikingNeuron(membrane_capacitance=5.0), name="post")
        net.add_connection(SpikingSynapse(max_conductance=0.5, reversal_potential=40.0, time_constant=2.0,
                                          transmission_delay=7, conductance_increment=0.3), "pre", "post")
        net.add_input("pre")
        net.add_output("post")
        net.add_output("pre", spiking=True)
        return net

    diffs = []
    for dt in (0.01, 0.005):
        net = build()
        ours, theirs, _ = run_both(net, dt, 10.0, 20.0)
        assert np.ptp(theirs[:, 0]) > 5.0  # the conductance moves post by mV
        diffs.append(np.abs(ours[:, 0] - theirs[:, 0]).max())
    assert diffs[0] < 0.5, diffs
    assert diffs[1] < 0.7 * diffs[0], diffs


def test_unmappable_spiking_parts_are_named_at_once():
    # m != 0 with e_lo away from rest, a spiking synapse from a non-spiking
    # neuron and a spiking pattern connection: one error names all three.
    net = Network()
    net.add_neuron(SpikingNeuron(threshold_proportionality_constant=1.0), name="adapt")
    net.add_neuron(NonSpikingNeuron(), name="quiet")
    net.add_population(SpikingNeuron(), [3], name="row")
    net.add_connection(NonSpikingSynapse(e_lo=5.0, e_hi=25.0), "adapt", "quiet", name="graded")
    net.add_connection(SpikingSynapse(), "quiet", "adapt", name="from quiet")
    k = np.ones(3)
    pattern = SpikingPatternConnection(k, k, k, k * 0)
    pattern.params["conductanceIncrement"] = k  # SNS-Toolbox 1.5.2's add_connection reads this key
    net.add_connection(pattern, "row", "row", name="pattern")
    with pytest.raises(ValueError) as e:
        snsgrasp.from_sns_toolbox(net)
    msg = str(e.value)
    assert "neuron 'adapt': a spiking neuron with threshold_proportionality_constant = 1.0" in msg, msg
    assert "connection 'from quiet': its presynaptic neurons ['quiet'] do not spike" in msg, msg
    assert "connection 'pattern': spiking pattern connections cannot be mapped" in msg, msg
    assert msg.count(";") == 2, msg


def test_spiking_with_forward_euler_or_electrical_synapses_is_refused_with_the_reason():
    # The engine steps the two in different kernels (docs/model.md).
    net = tutorial_5()
    with pytest.raises(ValueError, match=r"spiking neurons or synapses \(neuron 'Source'\) together with "
                                         r"forward_euler=True: the engine steps the two in different kernels"):
        snsgrasp.from_sns_toolbox(net, forward_euler=True)
    net.add_neuron(NonSpikingNeuron(), name="a")
    net.add_neuron(NonSpikingNeuron(), name="b")
    net.add_connection(ElectricalSynapse(1.0), "a", "b")
    with pytest.raises(ValueError, match="together with electrical synapse 'a' - 'b'"):
        snsgrasp.from_sns_toolbox(net)


def test_imported_spiking_file_carries_delays_increments_and_thresholds_in_our_units():
    net = tutorial_9_synapses()
    text = snsgrasp.from_sns_toolbox(net, dt_ms=0.01).to_toml()
    # Pre's outgoing synapses are spiking only: L = E_r = 0, R = 20 mV.
    assert text.count("[[spiking_synapse]]") == 2, text
    assert "e = 9.7" in text and "tau_s = 0.001" in text, text
    assert "increment = 0.2" in text, text
    net5 = snsgrasp.from_sns_toolbox(tutorial_5()).to_toml()
    assert [f"delay = {d}" in net5 for d in (5, 10, 20)] == [True] * 3, net5
