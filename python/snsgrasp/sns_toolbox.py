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

    Supported: non-spiking neurons and populations, non-spiking chemical
    synapses (individual and matrix connections), inputs and voltage outputs.
    Refused, by name: spiking or gated neurons, electrical synapses, spiking
    synapses, pattern connections, spiking outputs, and presynaptic neurons
    whose outgoing synapses disagree on E_lo / E_hi (one output per neuron).

    The result carries ``net.sns_toolbox``: ``offset_mv`` and ``scale_mv`` per
    neuron (U = offset + scale * h), ``outputs`` (neuron indices of
    SNS-Toolbox's output vector, in order) and ``output_names``.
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
    for p, pop in enumerate(network.populations):
        ntype = pop["type"]
        label = pop["name"]
        params = ntype.params
        if params.get("spiking"):
            raise ValueError(f"population {label!r}: spiking neurons cannot be mapped (non-spiking only)")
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
            raise ValueError(f"connection {label!r}: spiking synapses cannot be mapped")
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
    for i in range(nn):
        for j in range(nn):
            if gmax[i, j] > 0:
                g = gmax[i, j] / gm[i]
                b.add_synapse(names[j], names[i], w=g * (rev[i, j] - offset[i]) / scale[i], v=g)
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
    for out in network.outputs:
        if out.get("spiking"):
            raise ValueError(f"output {out['name']!r}: spiking outputs cannot be mapped")
        members = pop_index[out["source"]]
        for k, i in enumerate(members):
            outputs.append(i)
            output_names.append(out["name"] if len(members) == 1 else f"{out['name']}[{k}]")
    net = b.build()
    if list(net.input_names) != input_names:
        raise ValueError("inputs without a destination neuron cannot be mapped")
    net.sns_toolbox = {
        "offset_mv": offset,
        "scale_mv": scale,
        "outputs": outputs,
        "output_names": output_names,
    }
    return net


def voltages(net: Network, h: np.ndarray) -> np.ndarray:
    """SNS-Toolbox's output vector (mV) from recorded membranes ``h``
    (``[..., neurons]``) of a network made by :func:`from_sns_toolbox`."""
    m: Dict[str, Any] = net.sns_toolbox
    u = m["offset_mv"] + m["scale_mv"] * np.asarray(h)
    return u[..., m["outputs"]]
