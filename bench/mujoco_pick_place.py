#!/usr/bin/env python3
"""MuJoCo reference for the grasper crate's scripted 15 s pick-and-place.

The task of `grasper::scripted::pick_and_place` as `snsgrasp bench grasper`
runs it (0.3 kg box, 3 N squeeze, the default scene), rebuilt in MuJoCo
(3.x/4.x, from PyPI). Every modelling choice and why it matches ours:

- Time: 240 Hz (`timestep` 1/240 s), 3,600 steps (15 s), the moves and their
  durations of `grasper::scripted::script` (each move lasts its largest axis
  distance over 0.1 m/s plus 0.25 s; a jaw move closure / 0.1 m/s + 0.5 s),
  switched on the same step counts as there.
- Solver: `implicitfast` integrator, elliptic friction cones, the Newton
  solver (MuJoCo's recommended settings for robotics), other options at
  MuJoCo's defaults.
- Box: 39 x 39 x 34.5 mm, 0.3 kg, a free body resting on the floor at (0, 0).
  Floor: a plane at z = 0 (ours is a 4 x 4 m slab; only its top face ever
  touches). Friction: every geom 0.5 (MuJoCo combines by the maximum, so
  jaw-box and box-floor friction are both 0.5, our `1.0 x 0.5` and
  `0.5 x 1.0`), condim 3 (sliding friction only, as Rapier's contacts).
- Gantry: three slide joints (x, y, z) carrying the grasper body, each driven
  by an `intvelocity` actuator: its activation (the set-point) moves at
  0.1 m/s toward the move's target and stops there (`actrange`), so the
  set-point is rate-limited per axis exactly like our kinematic gantry's
  position; a stiff servo (kp 2e4 N/m, critically damped, gravity
  compensated) follows it with under 2 mm of lag. Ours is a kinematic body
  (infinite mass); a stiff servo is how a MuJoCo user drives a gantry.
  The 30 N stall of our vertical axis never engages in this script (the
  pads never press the box onto the floor), so it is left out.
- Jaws: three bodies at 0, 120 and 240 degrees on radial slide joints
  (range 0 to 0.028 m of travel, the jaw face 0.0456 m - travel from the
  axis), box pads 17 (radial) x 35 x 33 mm, 0.05 kg each. Each jaw's
  `intvelocity` actuator is the soft pad, as in our scene: its set-point
  (our carrier) moves at 0.1 m/s toward the closure, the servo pulls the
  pad toward it with the secant stiffness of our soft-jaw law at the
  squeeze's compression (3 N / 2.9 mm, about 1.03 kN/m, the law's
  first-touch slope), critically damped, its force capped at 20 N
  (`forcerange`). Ours re-sets the stiffness every step along the law;
  here it is fixed at the value the squeeze reaches, so the squeeze is the
  same 3 N and no Python runs between steps. Contacts are stiff
  (`solref` 0.01 s, damping ratio 1; ours are 300 Hz), so the pad's
  compliance is the servo's, as in our scene. Jaws collide only with the
  box (contype/conaffinity), as ours do.
- Grasp point: the grasper axis aimed `grasp_offset_m` (4.8 mm) from the
  box centre toward jaw 0, and the closure = the contact closure (21.3 mm)
  + the pad compression at 3 N, both computed here from our formulas
  (`SceneParams::grasp_offset_m`, `contact_closure_m`,
  `soft_jaw_compression_m`).
- Stepping: one `mujoco.mj_step(model, data, nstep)` call per move (seven
  per trial): no Python work inside a move, the fastest way to drive MuJoCo
  from Python (its per-step cost is all C).
- `--sleep` sets MuJoCo's `mjENBL_SLEEP` (MuJoCo 3.3.3+: trees whose
  velocities stay under `sleep_tolerance` fall asleep and wake on contact).

A trial is placed when the box ends within 0.02 m (xy) of the target, on
the floor (centre within 2 mm of its rest height), at rest (speed under
1 mm/s) and released (no jaw contact). The script fails (exit 1) if any
trial does not place the box.

Prints one JSON object: seconds per trial (median of --trials runs, model
compile outside the timing, `mj_resetData` inside it), all per-trial
times, the final distance and whether every trial placed the box.
Usage: python3 bench/mujoco_pick_place.py [--trials 7] [--sleep]
"""
import argparse
import json
import math
import statistics
import sys
import time

import mujoco
import numpy as np

DT = 1.0 / 240.0
STEPS = 3600
BOX = (0.039, 0.039, 0.0345)
MASS = 0.3
SQUEEZE_N = 3.0
PRESSURE_PSI = 2.5
GRASP_Z = -0.315
HOME_H = 0.5 * BOX[2] - GRASP_Z          # world z of the pad centres at gantry z = 0
PAD = (0.017, 0.035, 0.033)              # radial, tangential, vertical (m)
JAW_OPEN_R = 0.0456                      # jaw face radius at zero travel (m)
R_CENTRE = JAW_OPEN_R + 0.5 * PAD[0]     # pad centre radius at zero travel (m)
JAW_TRAVEL = 0.028
JAW_MASS = 0.05
TARGET = (0.15, 0.15)
V_MAX, JAW_V, JAW_F = 0.1, 0.1, 20.0
CARRY = 0.05
SETTLE = 0.25
ANGLES = [0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0]
GANTRY_KP = 2.0e4
GANTRY_MASS = 1.0
LAW_B = (0.0416, 0.1791, 0.8912, 5.4641, 1.0647, 0.5050)


def soft_jaw_compression_m(p, force_n):
    """Our `scene::soft_jaw_compression_m`: the soft-jaw law's inverse."""
    b = LAW_B
    gain = b[5] * p ** b[4] + b[0]
    qa, qb, qc = b[1] ** (2 * p), b[2] ** p, b[3]
    zero = -2 * qc / (qb + math.sqrt(max(qb * qb - 4 * qa * qc, 0.0)))
    c2 = qc - force_n / gain
    x = -2 * c2 / (qb + math.sqrt(max(qb * qb - 4 * qa * c2, 0.0)))
    return max((x - zero) / 1000.0, 0.0)


def support_m():
    hx, hy = 0.5 * BOX[0], 0.5 * BOX[1]
    return [hx * abs(math.cos(a)) + hy * abs(math.sin(a)) for a in ANGLES]


GRASP_OFFSET = (support_m()[1] - support_m()[0]) / 1.5
CLOSURE = JAW_OPEN_R - support_m()[0] - GRASP_OFFSET + soft_jaw_compression_m(
    PRESSURE_PSI, SQUEEZE_N)
PAD_K = SQUEEZE_N / soft_jaw_compression_m(PRESSURE_PSI, SQUEEZE_N)


def model_xml():
    kv_g = 2.0 * math.sqrt(GANTRY_KP * (GANTRY_MASS + 3 * JAW_MASS))
    kv_j = 2.0 * math.sqrt(PAD_K * JAW_MASS)
    jaws, acts = [], []
    for i, a in enumerate(ANGLES):
        c, s = math.cos(a), math.sin(a)
        jaws.append(f"""
        <body name="jaw{i}" pos="{R_CENTRE * c} {R_CENTRE * s} 0" gravcomp="1">
          <joint name="j{i}" type="slide" axis="{-c} {-s} 0" range="0 {JAW_TRAVEL}" limited="true"/>
          <geom type="box" size="{PAD[0] / 2} {PAD[1] / 2} {PAD[2] / 2}" euler="0 0 {a}"
                mass="{JAW_MASS}" contype="2" conaffinity="1"/>
        </body>""")
        acts.append(f'<intvelocity name="a{i}" joint="j{i}" kp="{PAD_K}" kv="{kv_j}" '
                    f'actrange="0 {JAW_TRAVEL}" forcerange="{-JAW_F} {JAW_F}"/>')
    for ax in "xyz":
        acts.append(f'<intvelocity name="g{ax}" joint="g{ax}" kp="{GANTRY_KP}" kv="{kv_g}" '
                    f'actrange="-1 1" forcerange="-1000 1000"/>')
    return f"""
<mujoco model="snsgrasp pick-and-place">
  <option timestep="{DT}" integrator="implicitfast" cone="elliptic" solver="Newton"
          gravity="0 0 -9.81"/>
  <default>
    <geom friction="0.5 0.005 0.0001" condim="3" solref="0.01 1"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.05" contype="1" conaffinity="1"/>
    <body name="box" pos="0 0 {BOX[2] / 2}">
      <freejoint/>
      <geom name="box" type="box" size="{BOX[0] / 2} {BOX[1] / 2} {BOX[2] / 2}" mass="{MASS}"
            contype="1" conaffinity="3"/>
    </body>
    <body name="cx" pos="0 0 {HOME_H}" gravcomp="1">
      <joint name="gx" type="slide" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="0.001" diaginertia="1e-6 1e-6 1e-6"/>
      <body name="cy" gravcomp="1">
        <joint name="gy" type="slide" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="0.001" diaginertia="1e-6 1e-6 1e-6"/>
        <body name="gantry" gravcomp="1">
          <joint name="gz" type="slide" axis="0 0 1"/>
          <inertial pos="0 0 0" mass="{GANTRY_MASS}" diaginertia="1e-3 1e-3 1e-3"/>
          {"".join(jaws)}
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    {chr(10).join(acts)}
  </actuator>
</mujoco>"""


def script():
    """The moves of `grasper::scripted::script`: (gantry target, closure, duration s)."""
    def travel(a, b):
        return max(abs(x - y) for x, y in zip(a, b)) / V_MAX + SETTLE
    jaw_t = CLOSURE / JAW_V + 0.5
    grasp = (-GRASP_OFFSET, 0.0, GRASP_Z)
    above_obj = (grasp[0], 0.0, GRASP_Z + CARRY)
    release = (TARGET[0] - GRASP_OFFSET, TARGET[1], GRASP_Z)
    above_tgt = (release[0], release[1], GRASP_Z + CARRY)
    return [(grasp, 0.0, travel((0, 0, 0), grasp)), (grasp, CLOSURE, jaw_t),
            (above_obj, CLOSURE, travel(grasp, above_obj)),
            (above_tgt, CLOSURE, travel(above_obj, above_tgt)),
            (release, CLOSURE, travel(above_tgt, release)),
            (release, 0.0, jaw_t), (above_tgt, 0.0, float("inf"))]


def step_counts(moves):
    """Steps each move runs, as `pick_and_place` switches moves (time after k steps = k dt)."""
    counts = [0] * len(moves)
    index, start = 0, 0.0
    for k in range(STEPS):
        t = k * DT
        while index + 1 < len(moves) and t - start >= moves[index][2]:
            start += moves[index][2]
            index += 1
        counts[index] += 1
    return counts


def set_move(m, d, move, prev):
    """Set-points rate-limited to the move's targets: +-speed toward them, clamped there."""
    (g, c, _), (g0, c0) = move, prev
    for k in range(3):
        lo, hi = min(g0[k], g[k]), max(g0[k], g[k])
        m.actuator_actrange[3 + k] = (lo, hi)
        d.ctrl[3 + k] = math.copysign(V_MAX, g[k] - g0[k]) if g[k] != g0[k] else 0.0
    for j in range(3):
        m.actuator_actrange[j] = (min(c0, c), max(c0, c))
        d.ctrl[j] = math.copysign(JAW_V, c - c0) if c != c0 else 0.0


def trial(m, d, moves, counts):
    mujoco.mj_resetData(m, d)
    prev = ((0.0, 0.0, 0.0), 0.0)
    for move, n in zip(moves, counts):
        set_move(m, d, move, prev)
        mujoco.mj_step(m, d, nstep=n)
        prev = (move[0], move[1])
    box = m.body("box").id
    pos = d.xpos[box]
    speed = float(np.linalg.norm(d.qvel[:3]))
    jaw_bodies = {m.body(f"jaw{i}").id for i in range(3)}
    touching = any(m.geom_bodyid[d.contact[i].geom1] in jaw_bodies
                   or m.geom_bodyid[d.contact[i].geom2] in jaw_bodies for i in range(d.ncon))
    dist = math.hypot(pos[0] - TARGET[0], pos[1] - TARGET[1])
    placed = (dist < 0.02 and abs(pos[2] - 0.5 * BOX[2]) < 0.002 and speed < 1e-3
              and not touching)
    return dist, float(pos[2]), speed, placed


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=7, help="timed trials (median reported)")
    ap.add_argument("--sleep", action="store_true", help="enable MuJoCo's sleeping (mjENBL_SLEEP)")
    args = ap.parse_args()
    m = mujoco.MjModel.from_xml_string(model_xml())
    if args.sleep:
        if not hasattr(mujoco.mjtEnableBit, "mjENBL_SLEEP"):
            sys.exit(f"mujoco {mujoco.__version__} has no mjENBL_SLEEP (sleeping is 3.3.3+)")
        m.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_SLEEP
    d = mujoco.MjData(m)
    moves, counts = script(), step_counts(script())
    trial(m, d, moves, counts)  # warm-up, as `snsgrasp bench grasper`
    times, results = [], []
    for _ in range(args.trials):
        t0 = time.perf_counter()
        results.append(trial(m, d, moves, counts))
        times.append(time.perf_counter() - t0)
    med = statistics.median(times)
    dist, z, speed, _ = results[-1]
    all_placed = all(r[3] for r in results)
    print(json.dumps({
        "engine": "mujoco " + mujoco.__version__,
        "sleep": args.sleep,
        "seconds_per_trial": med,
        "seconds_per_step": med / STEPS,
        "trials": args.trials,
        "steps": STEPS,
        "all_seconds": times,
        "final_distance_m": dist,
        "final_box_z_m": z,
        "final_box_speed_m_s": speed,
        "all_placed": all_placed,
    }))
    if not all_placed:
        sys.exit(1)


if __name__ == "__main__":
    main()
