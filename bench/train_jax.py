"""Training speed: `snsgrasp train` against the same SNS cell in JAX (float64,
CPU, `jax.jit` of one Adam step whose loss runs the cell with `jax.lax.scan`,
BPTT by `jax.value_and_grad`), on train_bench.py's teacher-student task
(imported: the same teacher, data, student perturbation; Adam lr 0.01,
batch 32, the same epochs, train_bench's batch shuffle).

Checks first: the JAX cell's forward output against train_bench's torch cell
(all 64 neurons of the teacher, the first --batch sequences) and the gradient
of the student's loss on one batch against torch autograd. Compile time (the
jitted step's lowering and compilation) is reported apart from the epochs.
Prints one JSON object.

    env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE prlimit --as=16000000000 -- \
        /work/venv-peers/bin/python bench/train_jax.py --snsgrasp target/release/snsgrasp --epochs 5

--threads 1 (the default) sets XLA_FLAGS to one thread; --threads 0 leaves
XLA its default thread pool.
"""

import os
import sys

import train_bench as tb  # torch and numpy; jax comes after XLA_FLAGS

ap = tb.task_args()
ap.add_argument("--threads", type=int, default=1, choices=[0, 1])
ap.add_argument("--unroll", type=int, default=1, help="steps per iteration of jax.lax.scan's loop")
A = ap.parse_args()
if A.threads == 1:  # must precede importing jax
    os.environ["XLA_FLAGS"] = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"

import json  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

jax.config.update("jax_enable_x64", True)


def constants(cell):
    """The fixed arrays of a train_bench.Cell as JAX arrays."""
    j = lambda t: jnp.asarray(t.detach().numpy())
    return dict(mask=j(cell.mask), V=j(cell.V), Wm=j(cell.Wm), G=j(cell.G), tau=j(cell.tau), k=j(cell.k),
                alpha=j(cell.alpha), has_mod=j(cell.has_mod), tau_m=cell.tau_m, beta=cell.beta, d=cell.d)


def run(p, c, x):
    """train_bench.Cell.run: x (T, B, n_in) -> y (T, B, n); p = {W, b}."""
    B, n = x.shape[1], c["tau"].shape[0]
    W = p["W"] * c["mask"]

    def step(carry, xt):
        h, a, y, hist = carry  # hist[0] = y of d steps ago
        g = 1 + y @ c["V"].T
        num = p["b"] + y @ W.T + xt @ c["G"].T
        h = (c["tau"] * h + tb.DT * num) / (c["tau"] + tb.DT * g)
        u = hist[0] @ c["Wm"].T
        cc = c["beta"] + (1 - c["beta"]) * u
        a = (c["tau_m"] * a + tb.DT * u) / (c["tau_m"] + tb.DT * cc)
        base = 1 + c["k"] * a
        f = jnp.where(c["has_mod"] > 0, jnp.where(c["alpha"] > 0, base, 1 / base), 1.0)
        y = jnp.clip(h, 0, 1) * f
        return (h, a, y, jnp.concatenate([hist[1:], y[None]])), y

    z = jnp.zeros((B, n))
    _, ys = jax.lax.scan(step, (z, z, z, jnp.zeros((c["d"], B, n))), x, unroll=A.unroll)
    return ys


def main():
    a = A
    torch.set_num_threads(1)
    tk = tb.task(a.seed, a.seqs, a.steps)
    x, yt, targets, S = tk["x"], tk["yt"], tk["targets"], a.seqs
    tmp = tempfile.mkdtemp()
    tb.write_task(tmp, tk)
    teacher, student = tb.Cell(tk["teacher"]), tb.Cell(tk["student"])
    c = constants(student)
    tgt = jnp.asarray(targets)

    def loss_fn(p, xb, yb):
        return jnp.mean((run(p, c, xb)[:, :, tgt] - yb) ** 2)

    # Checks against the torch cell: forward (teacher, all neurons) and gradient (student, one batch).
    xb = x[:, : a.batch]
    with torch.no_grad():
        y_torch = teacher.run(torch.tensor(xb)).numpy()
    p_teacher = dict(W=jnp.asarray(teacher.W.detach().numpy()), b=jnp.asarray(teacher.b.detach().numpy()))
    forward_diff = float(np.abs(np.asarray(jax.jit(lambda p, x: run(p, c, x))(p_teacher, xb)) - y_torch).max())
    loss_t = ((student.run(torch.tensor(xb))[:, :, targets] - torch.tensor(yt[:, : a.batch])) ** 2).mean()
    loss_t.backward()
    p = dict(W=jnp.asarray(student.W.detach().numpy()), b=jnp.asarray(student.b.detach().numpy()))
    loss_j, grad_j = jax.value_and_grad(loss_fn)(p, xb, yt[:, : a.batch])
    grad_rel = max(float(np.abs(np.asarray(grad_j[k]) - g.grad.numpy()).max() / np.abs(g.grad.numpy()).max())
                   for k, g in (("W", student.W), ("b", student.b)))

    def train_step(p, m, v, t, xb, yb):  # torch.optim.Adam's defaults: betas (0.9, 0.999), eps 1e-8
        loss, g = jax.value_and_grad(loss_fn)(p, xb, yb)
        m = jax.tree.map(lambda m, g: 0.9 * m + 0.1 * g, m, g)
        v = jax.tree.map(lambda v, g: 0.999 * v + 0.001 * g * g, v, g)
        upd = lambda p, m, v: p - a.lr / (1 - 0.9 ** t) * m / (jnp.sqrt(v) / jnp.sqrt(1 - 0.999 ** t) + 1e-8)
        return jax.tree.map(upd, p, m, v), m, v, loss

    m = jax.tree.map(jnp.zeros_like, p)
    v = jax.tree.map(jnp.zeros_like, p)
    t0 = time.perf_counter()
    step = jax.jit(train_step).lower(p, m, v, 1.0, xb, yt[:, : a.batch]).compile()
    compile_s = time.perf_counter() - t0
    jax_sec, jax_loss, t = [], [], 0
    perm_rng = np.random.default_rng(a.seed)
    for e in range(a.epochs):
        t0 = time.perf_counter()
        losses = []
        for idx in np.array_split(perm_rng.permutation(S), S // a.batch):
            t += 1
            p, m, v, loss = step(p, m, v, float(t), x[:, idx], yt[:, idx])
            losses.append(float(loss))
        jax_sec.append(time.perf_counter() - t0)
        jax_loss.append(float(np.mean(losses)))

    sns_sec, sns_loss = tb.train_snsgrasp(a.snsgrasp, tmp, a.epochs, a.batch, a.lr, a.seed)
    med = lambda v: float(np.median(v))
    print(json.dumps(dict(
        jax=jax.__version__, xla_threads="1" if a.threads == 1 else "default", unroll=a.unroll, sequences=S,
        steps=a.steps, batch=a.batch, epochs=a.epochs, jax_vs_torch_forward_max_abs_diff=forward_diff,
        jax_vs_torch_loss_diff=abs(float(loss_j) - loss_t.item()), jax_vs_torch_grad_max_rel_diff=grad_rel,
        jax_compile_s=compile_s, jax_s_per_epoch=med(jax_sec), snsgrasp_s_per_epoch=med(sns_sec),
        speedup=med(jax_sec) / med(sns_sec), jax_s=jax_sec, snsgrasp_s=sns_sec, jax_loss=jax_loss,
        snsgrasp_loss=sns_loss,
    )))


if __name__ == "__main__":
    sys.exit(main())
