"""Import of SNS-Toolbox 1.5 networks of non-spiking and spiking neurons,
with their chemical, spiking and electrical synapses, gated ion channels,
populations, matrix and pattern connections.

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

Electrical synapses and gated channels map the same way (docs/model.md,
"Electrical synapses and gated channels"): an electrical conductance g
becomes g / G_m in our units (both neurons of a pair must share G_m and
their activation range L, R); a channel's G_ion becomes G_ion / G_m, its
reversal (E_ion - L) / R, a gate's slope S becomes S R and its E (E - L) / R,
tau_max goes from ms to s; gates of power 0 are left out (they are 1).

SNS-Toolbox integrates by forward Euler, this project by backward Euler
(stable at any dt): the two agree to O(dt) and converge as dt -> 0. The
slow gates too: SNS-Toolbox steps b += dt (b_inf - b) / tau_b, we step
b = (tau_b b + dt b_inf) / (tau_b + dt), both from the last membrane.
``forward_euler=True`` steps ours by forward Euler too (``integrator =
"forward_euler"``): with ``match_backend=True`` the two then agree to
rounding at any dt, for example at tutorial 8's dt = 1 ms, where the two
integrators' periods of its half-centre oscillator differ by 4 %.
SNS-Toolbox 1.5.2 starts a slow gate at 1 / (1 + k exp(S (U_0 - E))) (the
sign of its steady state flipped); the import sets that value as the gate's
``init``, so both start alike.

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

import json
from typing import Any, Dict, List

import numpy as np

from ._core import Network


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


def _kernel_1d(size: int, kernel: np.ndarray, fill: float) -> np.ndarray:
    """SNS-Toolbox's 1-D pattern expansion (networks.__kernel_connections_1d__),
    for a pattern whose kernel was stored unexpanded."""
    kernel = np.asarray(kernel, dtype=np.float64).ravel()
    if len(kernel) == 1:
        return np.zeros((size, size)) + kernel[0]
    pad = (len(kernel) - 1) // 2
    out = np.zeros((size, size)) + fill
    for row in range(size):
        padded = np.zeros(size + 2 * pad)
        padded[row : row + len(kernel)] = kernel
        out[row, :] = padded[pad:-pad]
    return out


def _neurons(network: Any, problems: List[str]) -> Dict[str, Any]:
    """Every neuron in SNS-Toolbox's order (populations, then members):
    names, membrane parameters, initial values, gated channels and, for a
    spiking neuron, its ``SpikingNeuron`` parameters (else None)."""
    nr: Dict[str, Any] = {
        "names": [], "pop": [], "cm": [], "gm": [], "er": [], "ib": [], "u0": [], "chan": [], "spike": []
    }
    taken: set = set()
    for pop in network.populations:
        ntype, label = pop["type"], pop["name"]
        params = ntype.params
        n = int(pop["number"])
        init = pop["initial_value"]
        init = np.broadcast_to(
            np.asarray(params["resting_potential"] if init is None else init, dtype=np.float64).ravel(), (n,)
        ) if n > 1 else [float(np.asarray(params["resting_potential"] if init is None else init).ravel()[0])]
        idx = []
        for k in range(n):
            idx.append(len(nr["names"]))
            nr["names"].append(_unique(label if n == 1 else f"{label}[{k}]", taken))
            nr["cm"].append(float(params["membrane_capacitance"]))
            nr["gm"].append(float(params["membrane_conductance"]))
            nr["er"].append(float(params["resting_potential"]))
            nr["ib"].append(float(params["bias"]))
            nr["u0"].append(float(init[k]))
            nr["chan"].append(_channels(params, label, problems) if params.get("gated") else [])
            nr["spike"].append(params if params.get("spiking") else None)
        nr["pop"].append(idx)
    nr["taken"] = taken
    return nr


def _channels(params: Dict[str, Any], label: str, problems: List[str]) -> List[Dict[str, Any]]:
    """The gated channels of a neuron type, in mV and ms (gates of power 0 left out)."""
    flat = lambda v: np.asarray(v.detach().cpu().numpy() if hasattr(v, "detach") else v, dtype=np.float64).ravel()
    g, e = flat(params["Gion"]), flat(params["Eion"])
    gates = {z: {k: flat(v) for k, v in params[f"params{z}"].items()} for z in "ABC"}
    out = []
    for j in range(len(g)):
        if g[j] == 0:
            continue
        ch: Dict[str, Any] = {"g": g[j], "e": e[j]}
        for z in "ABC":
            p = gates[z]
            if p["pow"][j] == 0:
                continue
            gate = {"k": p["k"][j], "slope": p["slope"][j], "e": p["reversal"][j], "pow": p["pow"][j]}
            if z != "A":
                gate["tau_max"] = p["TauMax"][j]
                if not gate["tau_max"] > 0:
                    problems.append(
                        f"population {label!r}: channel {j + 1} gate {z}: tau_max = {gate['tau_max']} "
                        "(SNS-Toolbox divides by it; it cannot simulate this gate)"
                    )
            if not gate["k"] > 0:
                problems.append(f"population {label!r}: channel {j + 1} gate {z}: k = {gate['k']} must be > 0")
            ch[z.lower()] = gate
        out.append(ch)
    return out


def _connections(network: Any, nr: Dict[str, Any], problems: List[str]) -> Dict[str, np.ndarray]:
    """The connection matrices ([post, pre]) as SNS-Toolbox's compiler builds
    them: chemical (individual, matrix, pattern), electrical and rectified;
    ``spiking``: the spiking synapses, in SNS-Toolbox's units."""
    nn = len(nr["names"])
    m = {
        "gmax": np.zeros((nn, nn)),
        "rev": np.zeros((nn, nn)),
        "lo": np.full((nn, nn), np.nan),
        "hi": np.full((nn, nn), np.nan),
        "elec": np.zeros((nn, nn)),
        "rect": np.zeros((nn, nn)),
        "spiking": [],
    }
    for c in network.connections:
        label, params = c["name"], c["params"]
        src, dst = nr["pop"][c["source"]], nr["pop"][c["destination"]]
        if params.get("spiking"):
            m["spiking"] += _spiking_connection(c, nr, problems)
            continue
        if params.get("electrical"):
            g = float(params["max_conductance"]) / len(src)
            for s_ in src:
                for d in dst:
                    if params.get("rectified"):
                        m["rect"][d, s_] = g
                    else:
                        m["elec"][d, s_] = m["elec"][s_, d] = g
            continue
        rows, cols = np.ix_(dst, src)
        shape = (len(dst), len(src))
        values = {k: params[k] for k in ("max_conductance", "reversal_potential", "e_lo", "e_hi")}
        if params.get("pattern") and np.asarray(values["max_conductance"]).shape != shape:
            rest = network.populations[c["source"]]["type"].params["resting_potential"]
            fills = {"max_conductance": 0.0, "reversal_potential": 0.0, "e_lo": rest, "e_hi": rest + 1.0}
            values = {k: _kernel_1d(len(src), v, fills[k]) for k, v in values.items()}
        if params.get("matrix"):
            g = _as_matrix(values["max_conductance"], *shape, "max_conductance", label)
        else:
            # An individual synapse between populations connects all to all,
            # its conductance shared among the presynaptic neurons.
            g = np.full(shape, float(values["max_conductance"]) / len(src))
        m["gmax"][rows, cols] = g
        m["rev"][rows, cols] = _as_matrix(values["reversal_potential"], *shape, "reversal_potential", label)
        m["lo"][rows, cols] = _as_matrix(values["e_lo"], *shape, "e_lo", label)
        m["hi"][rows, cols] = _as_matrix(values["e_hi"], *shape, "e_hi", label)
    return m


def _ranges(nr: Dict[str, Any], m: Dict[str, np.ndarray], R: float, problems: List[str]):
    """Per neuron the offset L and scale R of its h (module doc): its
    chemical synapses' e_lo and e_hi - e_lo, else its electrical partner's,
    else E_r and ``R``."""
    names, nn = nr["names"], len(nr["names"])
    offset = np.array(nr["er"], dtype=np.float64)
    scale = np.full(nn, float(R))
    fixed = np.zeros(nn, dtype=bool)
    for j in range(nn):
        used = m["gmax"][:, j] > 0
        if not used.any():
            continue
        lo, hi = np.unique(m["lo"][used, j]), np.unique(m["hi"][used, j])
        if len(lo) != 1 or len(hi) != 1:
            problems.append(
                f"neuron {names[j]!r}: its synapses use different e_lo/e_hi ({sorted(lo)} / {sorted(hi)}); "
                "one output per neuron needs one activation range"
            )
            continue
        if not hi[0] > lo[0]:
            problems.append(f"neuron {names[j]!r}: e_hi = {hi[0]} must be above e_lo = {lo[0]}")
            continue
        offset[j], scale[j], fixed[j] = lo[0], hi[0] - lo[0], True
    coupled = (m["elec"] + m["rect"] + m["rect"].T) > 0
    changed = True
    while changed:  # a neuron without chemical synapses takes its electrical partner's range
        changed = False
        for i, j in zip(*np.nonzero(coupled)):
            if fixed[j] and not fixed[i]:
                offset[i], scale[i], fixed[i], changed = offset[j], scale[j], True, True
    return offset, scale


def _electrical(nr, m, offset, scale, problems: List[str]) -> List[Dict[str, Any]]:
    """Our [[electrical]] entries: one per pair of a plain synapse, one per
    (pre, post) of a rectified one; the pair must share G_m, L and R."""
    names, gm, out = nr["names"], nr["gm"], []
    pairs = [(i, j, m["elec"][i, j], False) for i in range(len(names)) for j in range(i + 1, len(names))]
    pairs += [(s_, d, m["rect"][d, s_], True) for d in range(len(names)) for s_ in range(len(names)) if s_ != d]
    for a, b, g, rect in pairs:
        if not g > 0:
            continue
        if gm[a] != gm[b] or offset[a] != offset[b] or scale[a] != scale[b]:
            problems.append(
                f"electrical synapse {names[a]!r} - {names[b]!r}: its neurons differ in membrane_conductance "
                f"({gm[a]} / {gm[b]}) or activation range (e_lo {offset[a]} / {offset[b]}, "
                f"e_hi - e_lo {scale[a]} / {scale[b]}); one coupling g (h_a - h_b) needs them equal"
            )
            continue
        out.append({"from": names[a], "to": names[b], "g": g / gm[a], "rectified": rect})
    return out


def _spiking_connection(c: Dict[str, Any], nr: Dict[str, Any], problems: List[str]) -> List[Dict[str, Any]]:
    """A ``SpikingSynapse`` or ``SpikingMatrixConnection`` as spiking
    synapses (uS, mV, ms, delays in steps), one per nonzero conductance. An
    individual synapse between populations connects all to all with
    max_conductance / (presynaptic size), its increment kept, as
    SNS-Toolbox compiles it."""
    label, params = c["name"], c["params"]
    src, dst = nr["pop"][c["source"]], nr["pop"][c["destination"]]
    if params.get("pattern"):
        problems.append(
            f"connection {label!r}: spiking pattern connections cannot be mapped (use a spiking matrix connection)"
        )
        return []
    quiet = [nr["names"][j] for j in src if nr["spike"][j] is None]
    if quiet:
        problems.append(f"connection {label!r}: its presynaptic neurons {quiet} do not spike")
        return []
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
    out = []
    for a, i in enumerate(dst):
        for k, j in enumerate(src):
            if not g[a, k] > 0:
                continue
            d = float(delay[a, k])
            if d != int(d):
                problems.append(f"connection {label!r}: transmission delay {d} is not a whole number of steps")
                return []
            out.append(
                {"pre": j, "post": i, "g": g[a, k], "e": rev[a, k], "tau": tau[a, k], "delay": int(d), "inc": inc[a, k]}
            )
    return out


def _spikes(nr: Dict[str, Any], offset: np.ndarray, scale: np.ndarray, problems: List[str]) -> List[Any]:
    """Per neuron its ``spike`` table (None if it does not spike) in its
    units h = (U - offset) / scale: theta and the reset, floor and increment
    map like U; m drives theta by m (U - E_r) / scale, which is m h only
    with offset = E_r (a neuron whose outgoing non-spiking synapses start
    elsewhere and m != 0 is refused)."""
    out: List[Any] = []
    for i, params in enumerate(nr["spike"]):
        if params is None:
            out.append(None)
            continue
        L, r, m = offset[i], scale[i], float(params["threshold_proportionality_constant"])
        if m != 0.0 and L != nr["er"][i]:
            problems.append(
                f"neuron {nr['names'][i]!r}: a spiking neuron with threshold_proportionality_constant = {m} "
                f"needs its outgoing non-spiking synapses' e_lo ({L}) at its resting potential ({nr['er'][i]})"
            )
        out.append(
            {
                "theta0": (float(params["threshold_initial_value"]) - L) / r,
                "tau_theta": float(params["threshold_time_constant"]) / 1000.0,  # ms -> s
                "m": m,
                "reset": (float(params["reset_potential"]) - L) / r,
                "leak": float(params["threshold_leak_rate"]),
                "increment": float(params["threshold_increment"]) / r,
                "floor": (float(params["threshold_floor"]) - L) / r,
            }
        )
    return out


def _spiking_synapses(nr, m, offset, scale) -> List[Dict[str, Any]]:
    """Our [[spiking_synapse]] entries: the conductance g (uS) of
    g (E - U_i) and its increment become g / G_m,i, the reversal
    (E - offset_i) / scale_i, the time constant ms -> s; the delay stays
    in steps."""
    names, gm = nr["names"], nr["gm"]
    return [
        {
            "from": names[s["pre"]],
            "to": names[s["post"]],
            "g_max": s["g"] / gm[s["post"]],
            "e": (s["e"] - offset[s["post"]]) / scale[s["post"]],
            "tau_s": s["tau"] / 1000.0,  # ms -> s
            "delay": s["delay"],
            "increment": s["inc"] / gm[s["post"]],
        }
        for s in m["spiking"]
    ]


def _spiking_mix(nr, m, forward: bool) -> List[str]:
    """The engine steps spiking parts and gated channels, electrical
    synapses or forward Euler in different kernels and refuses a network
    with both when compiled (docs/model.md): that problem, named."""
    spiking = [n for n, s in zip(nr["names"], nr["spike"]) if s is not None]
    if not spiking and not m["spiking"]:
        return []
    other = [f"gated neuron {n!r}" for n, ch in zip(nr["names"], nr["chan"]) if ch]
    pairs = list(zip(*np.nonzero(np.triu(m["elec"], 1) > 0))) + [(j, i) for i, j in zip(*np.nonzero(m["rect"] > 0))]
    other += [f"electrical synapse {nr['names'][a]!r} - {nr['names'][b]!r}" for a, b in pairs]
    other += ["forward_euler=True"] if forward else []
    if not other:
        return []
    first = f"neuron {spiking[0]!r}" if spiking else "a spiking synapse"
    shown = ", ".join(other[:3]) + (f" and {len(other) - 3} more" if len(other) > 3 else "")
    return [
        f"spiking neurons or synapses ({first}) together with {shown}: the engine steps the two in "
        "different kernels and cannot compile both in one network (docs/model.md)"
    ]


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, int):
        return str(v)
    return repr(float(v))


def _toml_table(d: Dict[str, Any]) -> str:
    return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in d.items()) + " }"


def _gate_toml(gate: Dict[str, float], L: float, r: float, u0: float, slow: bool) -> Dict[str, float]:
    t = {"k": gate["k"], "slope": gate["slope"] * r, "e": (gate["e"] - L) / r, "pow": gate["pow"]}
    if slow:
        t["tau_max"] = gate["tau_max"] / 1000.0  # ms -> s
        # SNS-Toolbox 1.5.2's start value (the sign of its steady state flipped).
        t["init"] = 1.0 / (1.0 + gate["k"] * np.exp(gate["slope"] * (u0 - gate["e"])))
    return t


def _network_toml(nr, m, offset, scale, parts, inputs, dt_s: float, match_backend: bool, forward: bool) -> str:
    """The network file; ``parts``: the ``spike`` tables, ``[[electrical]]``
    and ``[[spiking_synapse]]`` entries."""
    names, nn = nr["names"], len(nr["names"])
    lines = [f"dt = {dt_s!r}"] + (['integrator = "forward_euler"'] if forward else []) + [""]
    for i in range(nn):
        g, r, L = nr["gm"][i], scale[i], offset[i]
        tau = (nr["cm"][i] / g / g if match_backend else nr["cm"][i] / g) / 1000.0  # ms -> s
        lines += ["[[neuron]]", f"name = {_toml_value(names[i])}", f"tau = {_toml_value(tau)}"]
        lines += [f"bias = {_toml_value((nr['ib'][i] + g * (nr['er'][i] - L)) / (g * r))}"]
        lines += [f"init = {_toml_value((nr['u0'][i] - L) / r)}"]
        lines += [f"spike = {_toml_table(parts['spike'][i])}"] if parts["spike"][i] else []
        lines += [""]
        for ch in nr["chan"][i]:
            lines += ["[[neuron.channel]]", f"g = {_toml_value(ch['g'] / g)}", f"e = {_toml_value((ch['e'] - L) / r)}"]
            for z in "abc":
                if z in ch:
                    lines.append(f"{z} = {_toml_table(_gate_toml(ch[z], L, r, nr['u0'][i], z != 'a'))}")
            lines.append("")
    for i in range(nn):
        for j in range(nn):
            if m["gmax"][i, j] > 0:
                v = m["gmax"][i, j] / nr["gm"][i]
                w = v * (m["rev"][i, j] - offset[i]) / scale[i]
                lines += ["[[synapse]]", f"from = {_toml_value(names[j])}", f"to = {_toml_value(names[i])}"]
                lines += [f"w = {_toml_value(w)}", f"v = {_toml_value(v)}", ""]
    for key in ("electrical", "spiking_synapse"):
        for e in parts[key]:
            lines += [f"[[{key}]]"] + [f"{k} = {_toml_value(v)}" for k, v in e.items()] + [""]
    for name, i in inputs:
        lines += ["[[input]]", f"name = {_toml_value(name)}", f"to = {_toml_value(names[i])}"]
        lines += [f"gain = {_toml_value(1.0 / (nr['gm'][i] * scale[i]))}", ""]
    return "\n".join(lines)


def _inputs(network: Any, nr: Dict[str, Any]):
    """(input name, destination neuron) pairs and the distinct names, in order."""
    pairs, names = [], []
    for inp in network.inputs:
        dst = nr["pop"][inp["destination"]]
        if int(inp["size"]) == 1:
            name = _unique(inp["name"], nr["taken"])
            names.append(name)
            pairs += [(name, i) for i in dst]
        else:
            for k, i in enumerate(dst):
                name = _unique(f"{inp['name']}[{k}]", nr["taken"])
                names.append(name)
                pairs.append((name, i))
    return pairs, names


def from_sns_toolbox(
    network: Any,
    dt_ms: float = 0.01,
    R: float = 20.0,
    match_backend: bool = False,
    forward_euler: bool = False,
) -> Network:
    """Maps an SNS-Toolbox 1.5 ``Network`` exactly onto this model (see the
    module doc for the derivation) and compiles it at ``dt_ms`` (ms, the
    number SNS-Toolbox's ``compile(dt=...)`` takes; the network's own ``dt``
    and ``tau`` are in s, as everywhere in this project). ``R`` (mV) scales
    neurons that have no outgoing synapse. ``match_backend``: use SNS-Toolbox
    1.5.2's simulated time constant C_m/G_m**2 instead of the documented
    C_m/G_m (they differ only where G_m != 1; see the module doc).
    ``forward_euler``: step as SNS-Toolbox does (``integrator =
    "forward_euler"``, docs/model.md): with ``match_backend`` too, the
    result reproduces its numpy backend to rounding at any dt it is stable
    at, instead of to O(dt).

    Supported: non-spiking neurons (also with gated ion channels, such as
    persistent sodium) and spiking neurons (``SpikingNeuron``, with 1.5's
    threshold leak, increment, floor and reset potential), populations of
    any shape (a 2-D population's neurons in SNS-Toolbox's flat order,
    ``name[k]``), non-spiking chemical synapses (individual, matrix and
    pattern connections), spiking synapses (individual and matrix, with
    transmission delays and conductance increments), electrical and
    rectified electrical synapses, subnetworks (``add_network``), inputs,
    voltage and spiking outputs. Everything that cannot be mapped is named
    at once in one ``ValueError``: presynaptic neurons whose synapses
    disagree on E_lo / E_hi (one output per neuron), e_hi <= e_lo
    (SNS-Toolbox's 0/0), electrical synapses between neurons of different
    G_m or activation range, slow gates with tau_max <= 0, spiking pattern
    connections, spiking synapses from non-spiking neurons or with a delay
    that is not a whole number of steps, a spiking neuron with m != 0 whose
    outgoing non-spiking synapses' e_lo is away from its resting potential
    (its threshold would need an offset), and spiking parts in one network
    with gated channels, electrical synapses or ``forward_euler`` (the
    engine steps them in different kernels and refuses the mix).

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
    problems: List[str] = []
    nr = _neurons(network, problems)
    for i, g in enumerate(nr["gm"]):
        if not g > 0:
            problems.append(f"neuron {nr['names'][i]!r}: membrane_conductance = {g} must be > 0")
    m = _connections(network, nr, problems)
    offset, scale = _ranges(nr, m, R, problems)
    parts = {
        "electrical": _electrical(nr, m, offset, scale, problems),
        "spike": _spikes(nr, offset, scale, problems),
        "spiking_synapse": _spiking_synapses(nr, m, offset, scale),
    }
    problems += _spiking_mix(nr, m, forward_euler)
    pairs, input_names = _inputs(network, nr)
    outputs: List[int] = []
    output_names: List[str] = []
    output_spikes: List[bool] = []
    for out in network.outputs:
        members = nr["pop"][out["source"]]
        for k, i in enumerate(members):
            outputs.append(i)
            output_names.append(out["name"] if len(members) == 1 else f"{out['name']}[{k}]")
            output_spikes.append(bool(out.get("spiking")))
    if problems:
        raise ValueError("this SNS-Toolbox network cannot be mapped: " + "; ".join(problems))
    text = _network_toml(nr, m, offset, scale, parts, pairs, float(dt_ms) / 1000.0, match_backend, forward_euler)
    net = Network.from_toml_str(text)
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
