"""Import of SNS-Toolbox 1.5 networks of non-spiking neurons.

SNS-Toolbox steps, per neuron i (membrane potential U_i, absolute, mV)::

    C_m dU_i/dt = -G_m (U_i - E_r) + I_b + sum_j G_ij(U_j) (E_ij - U_i) + I_app,i
    G_ij(U_j)   = G_max,ij * clip((U_j - E_lo,ij) / (E_hi,ij - E_lo,ij), 0, 1)

Give each neuron j a normalized membrane h_j = (U_j - L_j) / R_j, where L_j
and R_j are the E_lo and E_hi - E_lo of every synapse leaving j (neurons
without outgoing synapses take L = E_r and the network's R). Then
y_j = clip(h_j, 0, 1) is exactly the synaptic activation, and dividing the
equation of neuron i by G_m R_i gives::

    (C_m/G_m) dh_i/dt = -h_i + b_i + sum_j W_ij y_j + G_i x - (sum_j V_ij y_j) h_i

with tau = C_m/G_m, b = (I_b + G_m (E_r - L_i)) / (G_m R_i),
V_ij = G_max,ij / G_m, W_ij = G_max,ij (E_ij - L_i) / (G_m R_i),
G_i = 1 / (G_m R_i) and h_0 = (U_0 - L_i) / R_i: this project's Eqs 1-5
(no modulation). With L = E_r = 0 these are the familiar h = U/R,
b = I_b/(G_m R), V = G_max/G_m, W = G_max dE/(G_m R).

SNS-Toolbox integrates by forward Euler, this project by backward Euler
(stable at any dt): the two agree to O(dt) and converge as dt -> 0.

A quirk of SNS-Toolbox 1.5.2's backends (numpy, torch, sparse, iterative):
they step ``U += dt/(C_m/G_m) * (-G_m (U - E_r) + I)``, which is the
documented equation only when G_m = 1 (the default, and what its design
helpers use); otherwise the simulated time constant is C_m/G_m**2. The
default mapping follows the documented equation (tau = C_m/G_m); with
``match_backend=True`` it uses tau = C_m/G_m**2 and so reproduces what
SNS-Toolbox's backends compute. Everything else is the same either way.

Spiking neurons and synapses (SNS-Toolbox 1.5's ``SpikingNeuron``,
``SpikingSynapse``, ``SpikingMatrixConnection``) map onto the engine's
``spike`` tables and ``[[spiking_synapse]]`` entries (docs/model.md,
"Spiking neurons and synapses") in the same units: a threshold, reset,
floor or increment in mV maps like U, a conductance g (uS) of the current
g (E - U_i) becomes g / G_m,i with the reversal (E - L_i) / R_i, times in ms
become s, delays stay in steps. SNS-Toolbox steps theta and the synaptic
decay by forward Euler (``g *= 1 - dt/tau_s``), the engine by backward
Euler (``g *= tau_s/(tau_s + dt)``), in the same order within a step (the
threshold from the last membrane, the decayed conductance in the membrane
step, then spikes, resets and the conductance jumps): spike times agree to
O(dt). Two quirks of SNS-Toolbox 1.5.2 that this import does not copy: a
``SpikingMatrixConnection`` has no ``conductance_increment`` key (its
compiler then fails; here the increment is max_conductance, the documented
default), and in a network with any delay its compiler reads a matrix
connection's delays as 1 step (here each synapse keeps its own).
"""

from __future__ import annotations

from typing import Any, Dict, List

import numpy as np

from ._core import Builder, Network


def _unique(name: str, taken: set) -> str:
    base, k = name, 2
    while name in taken:
        name = f"{base}#{k}"
        k += 1
    taken.add(name)
    return name


def _as_matrix(value: Any, rows: int, cols: int, what: str, label: str) -> np.ndarray:
    a = np.asarray(value.detach().cpu().numpy() if hasattr(value, "detach") else value, dtype=np.float64)
    if a.ndim == 0:
        return np.full((rows, cols), float(a))
    if a.shape != (rows, cols):
        raise ValueError(f"connection {label!r}: {what} has shape {a.shape}, expected ({rows}, {cols})")
    return a


def from_sns_toolbox(
    network: Any, dt_ms: float = 0.01, R: float = 20.0, match_backend: bool = False
) -> Network:
    """Maps an SNS-Toolbox 1.5 ``Network`` exactly onto this model (see the
    module doc for the derivation) and compiles it at ``dt_ms`` (ms, the
    number SNS-Toolbox's ``compile(dt=...)`` takes; the network's own ``dt``
    and ``tau`` are in s, as everywhere in this project). ``R`` (mV) scales
    neurons that have no outgoing synapse. ``match_backend``: use SNS-Toolbox
    1.5.2's simulated time constant C_m/G_m**2 instead of the documented
    C_m/G_m (they differ only where G_m != 1; see the module doc).

    Supported: non-spiking and spiking neurons and populations (spiking:
    docs/model.md "Spiking neurons and synapses"), non-spiking chemical
    synapses (individual and matrix connections), spiking synapses
    (individual and matrix, with transmission delays and conductance
    increments), inputs, voltage and spiking outputs. Refused, by name:
    gated neurons, electrical synapses, pattern connections, and
    presynaptic neurons whose outgoing synapses disagree on E_lo / E_hi
    (one output per neuron).

    The result carries ``net.sns_toolbox``: ``offset_mv`` and ``scale_mv`` per
    neuron (U = offset + scale * h), ``outputs`` (neuron indices of
    SNS-Toolbox's output vector, in order), ``output_names`` and
    ``output_spikes`` (True for a spiking output); :func:`outputs` puts the
    vector together from a recording.
    """
    if not R > 0:
        raise ValueError(f"R = {R} must be > 0 mV")
    if not dt_ms > 0:
        raise ValueError(f"dt_ms = {dt_ms} must be > 0 ms")
    # Neurons, in SNS-Toolbox's order (populations in order, then members).
    names: List[str] = []
    pop_index: List[List[int]] = []
    taken: set = set()
    cm, gm, er, ib, u0 = [], [], [], [], []
    spiking: Dict[int, Dict[str, Any]] = {}  # neuron index -> SpikingNeuron params
    spiking_conns: List[Dict[str, Any]] = []
    for p, pop in enumerate(network.populations):
        ntype = pop["type"]
        label = pop["name"]
        params = ntype.params
        if params.get("gated"):
            raise ValueError(f"population {label!r}: neurons with gated ion channels cannot be mapped")
        n = int(pop["number"])
        init = np.broadcast_to(np.asarray(pop["initial_value"], dtype=np.float64).ravel(), (n,)) if n > 1 else [float(np.asarray(pop["initial_value"]).ravel()[0])]
        idx = []
        for k in range(n):
            idx.append(len(names))
            names.append(_unique(label if n == 1 else f"{label}[{k}]", taken))
            cm.append(float(params["membrane_capacitance"]))
            gm.append(float(params["membrane_conductance"]))
            er.append(float(params["resting_potential"]))
            ib.append(float(params["bias"]))
            u0.append(float(init[k]))
            if params.get("spiking"):
                spiking[len(names) - 1] = params
        pop_index.append(idx)
    nn = len(names)
    gmax = np.zeros((nn, nn))
    rev = np.zeros((nn, nn))
    lo = np.full((nn, nn), np.nan)
    hi = np.full((nn, nn), np.nan)
    for c in network.connections:
        label = c["name"]
        params = c["params"]
        if params.get("electrical"):
            raise ValueError(f"connection {label!r}: electrical synapses cannot be mapped")
        if params.get("spiking"):
            if params.get("pattern"):
                raise ValueError(f"connection {label!r}: spiking pattern connections are not supported (use a spiking matrix connection)")
            spiking_conns.append(c)
            continue
        if params.get("pattern"):
            raise ValueError(f"connection {label!r}: pattern connections are not supported (use a matrix connection)")
        src, dst = pop_index[c["source"]], pop_index[c["destination"]]
        rows, cols = np.ix_(dst, src)
        if params.get("matrix"):
            g = _as_matrix(params["max_conductance"], len(dst), len(src), "max_conductance", label)
        else:
            # An individual synapse between populations connects all to all,
            # its conductance shared among the presynaptic neurons.
            g = np.full((len(dst), len(src)), float(params["max_conductance"]) / len(src))
        gmax[rows, cols] = g
        rev[rows, cols] = _as_matrix(params["reversal_potential"], len(dst), len(src), "reversal_potential", label)
        lo[rows, cols] = _as_matrix(params["e_lo"], len(dst), len(src), "e_lo", label)
        hi[rows, cols] = _as_matrix(params["e_hi"], len(dst), len(src), "e_hi", label)
    # Per presynaptic neuron j: the activation range of its synapses.
    offset = np.array(er, dtype=np.float64)
    scale = np.full(nn, float(R))
    for j in range(nn):
        used = gmax[:, j] > 0
        if not used.any():
            continue
        l, h = np.unique(lo[used, j]), np.unique(hi[used, j])
        if len(l) != 1 or len(h) != 1:
            raise ValueError(
                f"neuron {names[j]!r}: its synapses use different e_lo/e_hi ({sorted(l)} / {sorted(h)}); "
                "one output per neuron needs one activation range"
            )
        if not h[0] > l[0]:
            raise ValueError(f"neuron {names[j]!r}: e_hi = {h[0]} must be above e_lo = {l[0]}")
        offset[j], scale[j] = l[0], h[0] - l[0]
    b = Builder(dt=float(dt_ms) / 1000.0)
    for i in range(nn):
        if not gm[i] > 0:
            raise ValueError(f"neuron {names[i]!r}: membrane_conductance = {gm[i]} must be > 0")
        g, r, l = gm[i], scale[i], offset[i]
        b.add_neuron(
            names[i],
            tau=(cm[i] / g / g if match_backend else cm[i] / g) / 1000.0,  # ms -> s
            bias=(ib[i] + g * (er[i] - l)) / (g * r),
            init=(u0[i] - l) / r,
        )
        if i in spiking:
            _add_spike(b, names[i], spiking[i], l, r, er[i])
    for i in range(nn):
        for j in range(nn):
            if gmax[i, j] > 0:
                g = gmax[i, j] / gm[i]
                b.add_synapse(names[j], names[i], w=g * (rev[i, j] - offset[i]) / scale[i], v=g)
    for c in spiking_conns:
        _add_spiking_connection(b, c, pop_index, names, gm, offset, scale, spiking)
    input_names: List[str] = []
    for inp in network.inputs:
        dst = pop_index[inp["destination"]]
        size = int(inp["size"])
        if size == 1:
            name = _unique(inp["name"], taken)
            input_names.append(name)
            for i in dst:
                b.add_input(name, names[i], gain=1.0 / (gm[i] * scale[i]))
        else:
            for k, i in enumerate(dst):
                name = _unique(f"{inp['name']}[{k}]", taken)
                input_names.append(name)
                b.add_input(name, names[i], gain=1.0 / (gm[i] * scale[i]))
    outputs: List[int] = []
    output_names: List[str] = []
    output_spikes: List[bool] = []
    for out in network.outputs:
        members = pop_index[out["source"]]
        for k, i in enumerate(members):
            outputs.append(i)
            output_names.append(out["name"] if len(members) == 1 else f"{out['name']}[{k}]")
            output_spikes.append(bool(out.get("spiking")))
    net = b.build()
    if list(net.input_names) != input_names:
        raise ValueError("inputs without a destination neuron cannot be mapped")
    net.sns_toolbox = {
        "offset_mv": offset,
        "scale_mv": scale,
        "outputs": outputs,
        "output_names": output_names,
        "output_spikes": output_spikes,
    }
    return net


def _add_spike(b: Builder, name: str, params: Dict[str, Any], offset: float, scale: float, rest: float) -> None:
    """The ``spike`` table of an SNS-Toolbox ``SpikingNeuron`` (mV, ms) in
    the neuron's units h = (U - offset) / scale: theta and the reset, floor
    and increment map like U; m drives theta by m (U - E_r) / scale, which
    is m h only with offset = E_r (a neuron whose outgoing non-spiking
    synapses start elsewhere and m != 0 is refused)."""
    m = float(params["threshold_proportionality_constant"])
    if m != 0.0 and offset != rest:
        raise ValueError(
            f"neuron {name!r}: a spiking neuron with threshold_proportionality_constant = {m} "
            f"needs its outgoing non-spiking synapses' e_lo ({offset}) at its resting potential ({rest})"
        )
    b.spike(
        name,
        theta0=(float(params["threshold_initial_value"]) - offset) / scale,
        tau_theta=float(params["threshold_time_constant"]) / 1000.0,  # ms -> s
        m=m,
        reset=(float(params["reset_potential"]) - offset) / scale,
        leak=float(params["threshold_leak_rate"]),
        increment=float(params["threshold_increment"]) / scale,
        floor=(float(params["threshold_floor"]) - offset) / scale,
    )


def _add_spiking_connection(
    b: Builder,
    c: Dict[str, Any],
    pop_index: List[List[int]],
    names: List[str],
    gm: List[float],
    offset: np.ndarray,
    scale: np.ndarray,
    spiking: Dict[int, Dict[str, Any]],
) -> None:
    """A ``SpikingSynapse`` or ``SpikingMatrixConnection`` as spiking
    synapses: the conductance g (uS) of g (E - U_i) becomes g / G_m,i, the
    reversal (E - offset_i) / scale_i, the time constant ms -> s; the delay
    stays in steps. An individual synapse between populations connects all
    to all with max_conductance / (presynaptic size), its increment kept,
    as SNS-Toolbox compiles it."""
    label, params = c["name"], c["params"]
    src, dst = pop_index[c["source"]], pop_index[c["destination"]]
    for j in src:
        if j not in spiking:
            raise ValueError(f"connection {label!r}: its presynaptic neuron {names[j]!r} does not spike")
    shape = (len(dst), len(src))
    if params.get("matrix"):
        g = _as_matrix(params["max_conductance"], *shape, "max_conductance", label)
        inc = _as_matrix(params.get("conductance_increment", g), *shape, "conductance_increment", label)
        tau = _as_matrix(params["synapticTimeConstant"], *shape, "time_constant", label)
        delay = _as_matrix(params["transmissionDelay"], *shape, "transmission_delay", label)
    else:
        g = np.full(shape, float(params["max_conductance"]) / len(src))
        inc = np.full(shape, float(params["conductance_increment"]))
        tau = np.full(shape, float(params["synapticTimeConstant"]))
        delay = np.full(shape, float(params.get("synapticTransmissionDelay", params["transmissionDelay"])))
    rev = _as_matrix(params["reversal_potential"], *shape, "reversal_potential", label)
    for a, i in enumerate(dst):
        for k, j in enumerate(src):
            if not g[a, k] > 0:
                continue
            d = float(delay[a, k])
            if d != int(d):
                raise ValueError(f"connection {label!r}: transmission delay {d} is not a whole number of steps")
            b.add_spiking_synapse(
                names[j],
                names[i],
                g_max=g[a, k] / gm[i],
                e=(rev[a, k] - offset[i]) / scale[i],
                tau_s=tau[a, k] / 1000.0,  # ms -> s
                delay=int(d),
                increment=inc[a, k] / gm[i],
            )


def outputs(net: Network, h: np.ndarray, s: np.ndarray) -> np.ndarray:
    """SNS-Toolbox's output vector from recorded membranes ``h`` and spikes
    ``s`` (``[..., neurons]``, ``simulate(record=("h", "s"))``) of a network
    made by :func:`from_sns_toolbox`: voltages (mV) for its voltage outputs,
    1/0 for its spiking outputs."""
    m: Dict[str, Any] = net.sns_toolbox
    v = voltages(net, h)
    spikes = np.asarray(s)[..., m["outputs"]]
    return np.where(np.asarray(m["output_spikes"], dtype=bool), spikes, v)


def voltages(net: Network, h: np.ndarray) -> np.ndarray:
    """SNS-Toolbox's output vector (mV) from recorded membranes ``h``
    (``[..., neurons]``) of a network made by :func:`from_sns_toolbox`."""
    m: Dict[str, Any] = net.sns_toolbox
    u = m["offset_mv"] + m["scale_mv"] * np.asarray(h)
    return u[..., m["outputs"]]
