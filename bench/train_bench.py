"""Training speed: `snsgrasp train` against the same SNS cell written plainly
in PyTorch (float64, one thread, autograd BPTT, Adam), and ncps' LTC of the
same size as a reference, on one teacher-student task.

The task: a random teacher of 64 neurons (~400 synapses, some with
conductances, 4 modulated neurons with alpha = +1/-1 and a 5-step delay),
4 piecewise-constant inputs, 64 sequences x 1000 steps, 8 target neurons.
The student has the teacher's mask with every synapse weight and bias
perturbed; both learners fit `synapse.*.w,neuron.*.bias` with Adam
(lr 0.01, batch 32) for the same epochs. Prints one JSON object.

    env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE /work/venv-bench/bin/python \
        bench/train_bench.py --snsgrasp target/release/snsgrasp --epochs 5
"""

import argparse
import ctypes
import csv
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

# glibc raises its mmap threshold after large frees, then keeps the freed
# (B, 64, 64) autograd buffers on the heap: RSS grows without bound over
# long BPTT runs. A fixed threshold (M_MMAP_THRESHOLD = -3) returns them.
ctypes.CDLL("libc.so.6").mallopt(-3, 128 * 1024)

import numpy as np  # noqa: E402
import torch  # noqa: E402

DT = 0.01
CKPT = 20  # LTC checkpoint segment (steps)


def make_teacher(rng, n=64, n_in=4, p=0.1):
    neurons = []
    for i in range(n):
        nr = dict(name=f"n{i}", tau=float(rng.uniform(0.02, 0.2)), bias=float(rng.uniform(0.0, 0.5)), init=0.0,
                  k=0.0, alpha=1)
        neurons.append(nr)
    mod = [3, 17, 33, 50]
    for j, i in enumerate(mod):
        neurons[i].update(k=float(rng.uniform(1, 3)), alpha=1 if j % 2 == 0 else -1)
    syn = []
    for to in range(n):
        for fr in range(n):
            if fr != to and rng.random() < p:
                v = float(rng.uniform(0.1, 0.5)) if rng.random() < 0.2 else 0.0
                syn.append((fr, to, float(rng.normal(0, 0.4)), v))
    mods = [(0, 3), (1, 17), (2, 33), (5, 50)]
    inputs = []
    for m in range(n_in):
        for to in rng.choice(n, 6, replace=False):
            inputs.append((m, int(to), float(rng.uniform(0.3, 1.0))))
    return dict(neurons=neurons, syn=syn, mods=mods, inputs=inputs, n_in=n_in)


def toml(net):
    out = [f"dt = {DT}", "", "[modulation]", "tau_m = 0.2", "delay = 0.05", "beta = 0.3", ""]
    for nr in net["neurons"]:
        out += ["[[neuron]]", f'name = "{nr["name"]}"', f'tau = {nr["tau"]!r}', f'bias = {nr["bias"]!r}']
        if nr["k"] > 0:
            out += [f'k = {nr["k"]!r}', f'alpha = {nr["alpha"]}']
        out.append("")
    for fr, to, w, v in net["syn"]:
        out += ["[[synapse]]", f'from = "n{fr}"', f'to = "n{to}"', f"w = {w!r}", f"v = {v!r}", ""]
    for fr, to in net["mods"]:
        out += ["[[modulatory]]", f'from = "n{fr}"', f'to = "n{to}"', ""]
    for m, to, g in net["inputs"]:
        out += ["[[input]]", f'name = "x{m}"', f'to = "n{to}"', f"gain = {g!r}", ""]
    return "\n".join(out)


class Cell:
    """Eqs 1-11 with dense masked matrices; W and b are the learnables."""

    def __init__(self, net):
        n = len(net["neurons"])
        t = lambda a: torch.tensor(a, dtype=torch.float64)
        self.n = n
        W = np.zeros((n, n)); V = np.zeros((n, n)); Wm = np.zeros((n, n)); G = np.zeros((n, net["n_in"]))
        for fr, to, w, v in net["syn"]:
            W[to, fr] += w; V[to, fr] += v
        for fr, to in net["mods"]:
            Wm[to, fr] += 1.0
        for m, to, g in net["inputs"]:
            G[to, m] += g
        self.mask = t((W != 0).astype(float))
        self.W = t(W).requires_grad_(True)
        self.b = t([nr["bias"] for nr in net["neurons"]]).requires_grad_(True)
        self.V, self.Wm, self.G = t(V), t(Wm), t(G)
        self.tau = t([nr["tau"] for nr in net["neurons"]])
        self.k = t([nr["k"] for nr in net["neurons"]])
        self.alpha = t([float(nr["alpha"]) for nr in net["neurons"]])
        self.has_mod = t((Wm.sum(1) > 0).astype(float))
        self.tau_m, self.beta, self.d = 0.2, 0.3, 5

    def run(self, x):  # x: (T, B, n_in) -> y: (T, B, n)
        T, B, _ = x.shape
        h = torch.zeros(B, self.n, dtype=torch.float64)
        a = torch.zeros(B, self.n, dtype=torch.float64)
        y = torch.zeros(B, self.n, dtype=torch.float64)
        hist, ys = [], []
        W = self.W * self.mask
        for t in range(T):
            g = 1 + y @ self.V.T
            num = self.b + y @ W.T + x[t] @ self.G.T
            h = (self.tau * h + DT * num) / (self.tau + DT * g)
            yd = hist[t - self.d] if t - self.d >= 0 else torch.zeros_like(y)
            u = yd @ self.Wm.T
            c = self.beta + (1 - self.beta) * u
            a = (self.tau_m * a + DT * u) / (self.tau_m + DT * c)
            base = 1 + self.k * a
            f = torch.where(self.alpha > 0, base, 1 / base)
            f = torch.where(self.has_mod > 0, f, torch.ones_like(f))
            y = torch.clamp(h, 0, 1) * f
            hist.append(y)
            ys.append(y)
        return torch.stack(ys)


def task(seed, seqs, steps):
    """The teacher, the perturbed student, inputs x (T, S, n_in), the target
    neurons and the teacher's outputs on them (T, S, targets)."""
    rng = np.random.default_rng(seed)
    teacher = make_teacher(rng)
    student = json.loads(json.dumps(teacher))
    student["syn"] = [(fr, to, w + float(rng.uniform(-0.1, 0.1)), v) for fr, to, w, v in teacher["syn"]]
    for nr in student["neurons"]:
        nr["bias"] += float(rng.uniform(-0.1, 0.1))
    x = np.repeat(rng.uniform(0, 1, (steps // 50, seqs, teacher["n_in"])), 50, axis=0)
    targets = list(range(0, 64, 8))
    with torch.no_grad():
        yt = Cell(teacher).run(torch.tensor(x)).numpy()[:, :, targets]
    return dict(teacher=teacher, student=student, x=x, targets=targets, yt=yt)


def write_task(tmp, tk):
    """teacher.toml, student.toml and data.csv (the training data) in tmp."""
    x, yt, targets, n_in = tk["x"], tk["yt"], tk["targets"], tk["teacher"]["n_in"]
    open(os.path.join(tmp, "teacher.toml"), "w").write(toml(tk["teacher"]))
    open(os.path.join(tmp, "student.toml"), "w").write(toml(tk["student"]))
    with open(os.path.join(tmp, "data.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["sequence"] + [f"x{m}" for m in range(n_in)] + [f"y:n{i}" for i in targets])
        for s in range(x.shape[1]):
            for t in range(x.shape[0]):
                w.writerow([s] + [repr(float(v)) for v in x[t, s]] + [repr(float(v)) for v in yt[t, s]])


def engine_parity(exe, tmp, tk):
    """Max |torch teacher - `snsgrasp simulate`| on the targets of sequence 0."""
    x, n_in = tk["x"], tk["teacher"]["n_in"]
    with open(os.path.join(tmp, "in0.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow([f"x{m}" for m in range(n_in)])
        for t in range(x.shape[0]):
            w.writerow([repr(float(v)) for v in x[t, 0]])
    subprocess.run([exe, "simulate", os.path.join(tmp, "teacher.toml"), "--input",
                    os.path.join(tmp, "in0.csv"), "--out", os.path.join(tmp, "sim0.csv")], check=True,
                   stderr=subprocess.DEVNULL)
    sim = np.loadtxt(os.path.join(tmp, "sim0.csv"), delimiter=",", skiprows=1)[:, 1:]
    return float(np.abs(sim[:, tk["targets"]] - tk["yt"][:, 0, :]).max())


def train_snsgrasp(exe, tmp, epochs, batch, lr, seed):
    """`snsgrasp train` of the student on data.csv: seconds and loss per epoch (the
    mean of the mini-batch losses, `batch_loss`, as the PyTorch loop here reports)."""
    out = os.path.join(tmp, "out")
    subprocess.run([exe, "train", os.path.join(tmp, "student.toml"), "--data",
                    os.path.join(tmp, "data.csv"), "--learn", "synapse.*.w,neuron.*.bias", "--epochs",
                    str(epochs), "--batch", str(batch), "--lr", str(lr), "--seed", str(seed), "--out", out],
                   check=True, stderr=subprocess.DEVNULL)
    hist = list(csv.DictReader(open(os.path.join(out, "history.csv"))))
    return [float(r["seconds"]) for r in hist], [float(r["batch_loss"]) for r in hist]


def task_args():
    """The options of the task and of `snsgrasp train` (train_jax.py shares them)."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--snsgrasp", required=True)
    ap.add_argument("--epochs", type=int, default=5)
    ap.add_argument("--seqs", type=int, default=64)
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--lr", type=float, default=0.01)
    ap.add_argument("--seed", type=int, default=1)
    return ap


def main():
    ap = task_args()
    ap.add_argument("--skip-ncps", action="store_true")
    ap.add_argument("--ncps-epochs", type=int, default=2, help="epochs of the LTC reference (at most --epochs)")
    a = ap.parse_args()
    torch.set_num_threads(1)
    tk = task(a.seed, a.seqs, a.steps)
    teacher, student, x, targets, yt = (tk[k] for k in ("teacher", "student", "x", "targets", "yt"))
    n_in, T, S = teacher["n_in"], a.steps, a.seqs
    tmp = tempfile.mkdtemp()
    write_task(tmp, tk)
    # Sanity: the torch cell is the engine's (teacher outputs vs `snsgrasp simulate`).
    parity = engine_parity(a.snsgrasp, tmp, tk)

    # PyTorch: autograd BPTT, Adam, the same batches sizes (own shuffle).
    cell = Cell(student)
    opt = torch.optim.Adam([cell.W, cell.b], lr=a.lr)
    X, Y = torch.tensor(x), torch.tensor(yt)
    torch_sec, torch_loss = [], []
    perm_rng = np.random.default_rng(a.seed)
    for e in range(a.epochs):
        t0 = time.perf_counter()
        losses = []
        for idx in np.array_split(perm_rng.permutation(S), S // a.batch):
            opt.zero_grad()
            loss = ((cell.run(X[:, idx])[:, :, targets] - Y[:, idx]) ** 2).mean()
            loss.backward()
            opt.step()
            losses.append(loss.item())
        torch_sec.append(time.perf_counter() - t0)
        torch_loss.append(float(np.mean(losses)))

    sns_sec, sns_loss = train_snsgrasp(a.snsgrasp, tmp, a.epochs, a.batch, a.lr, a.seed)

    ltc_sec, ltc_loss = None, None
    if not a.skip_ncps:
        from ncps.torch import LTC
        from torch.utils.checkpoint import checkpoint

        ltc = LTC(n_in, 64, batch_first=False).double()
        head = torch.nn.Linear(64, len(targets)).double()
        opt2 = torch.optim.Adam(list(ltc.parameters()) + list(head.parameters()), lr=a.lr)

        def segment(h, xs):
            outs = []
            for t in range(xs.shape[0]):
                out, h = ltc.rnn_cell(xs[t], h, 1.0)
                outs.append(out)
            return torch.stack(outs), h

        def run_ltc(xb):
            # One LTC step keeps ~32 MB for backward at batch 32 (6 ODE unfolds
            # of (B, 64, 64) tensors): plain BPTT over 1000 steps needs ~32 GB.
            # Exact BPTT with checkpointed segments of CKPT steps bounds it.
            h = torch.zeros(xb.shape[1], 64, dtype=torch.float64)
            outs = []
            for s0 in range(0, xb.shape[0], CKPT):
                o, h = checkpoint(segment, h, xb[s0:s0 + CKPT], use_reentrant=False)
                outs.append(o)
            return torch.cat(outs)

        ltc_sec, ltc_loss = [], []
        for e in range(min(a.epochs, a.ncps_epochs)):
            t0 = time.perf_counter()
            losses = []
            for idx in np.array_split(perm_rng.permutation(S), S // a.batch):
                opt2.zero_grad()
                loss = ((head(run_ltc(X[:, idx])) - Y[:, idx]) ** 2).mean()
                loss.backward()
                opt2.step()
                losses.append(loss.item())
            ltc_sec.append(time.perf_counter() - t0)
            ltc_loss.append(float(np.mean(losses)))

    med = lambda v: float(np.median(v)) if v else None
    print(json.dumps(dict(
        neurons=64, synapses=len(teacher["syn"]), modulated=4, sequences=S, steps=T, batch=a.batch,
        epochs=a.epochs, torch_vs_engine_max_abs_diff=parity,
        torch_s_per_epoch=med(torch_sec), snsgrasp_s_per_epoch=med(sns_sec),
        speedup=med(torch_sec) / med(sns_sec), torch_loss=torch_loss, snsgrasp_loss=sns_loss,
        ncps_ltc_s_per_epoch=med(ltc_sec), ncps_ltc_loss=ltc_loss,
        peak_rss_mb_python=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        peak_rss_mb_children=resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024,
    )))


if __name__ == "__main__":
    sys.exit(main())
