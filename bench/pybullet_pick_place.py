#!/usr/bin/env python3
"""PyBullet reference for the grasper crate's scripted 15 s pick-and-place.

Same task as `grasper::scripted::pick_and_place` (crates/grasper): a 39 x 39 x
34.5 mm, 0.3 kg box on a floor; a Cartesian gantry (x, y, z prismatic joints,
0.1 m/s) carrying three radial prismatic jaws at 0/120/240 degrees (pads 35 x
33 x 17 mm, jaw face 0.0456 - q m from the axis, 20 N, 0.1 m/s); 240 Hz; reach,
close, lift 0.05 m, carry to (0.15, 0.15), lower, open, retreat; 3600 steps.
Plain PyBullet box primitives; soft pads through contactStiffness/Damping.

Prints one JSON object: seconds per trial (median of --trials runs, scene
build included), steps, and the final box distance from the target.
Usage: python3 bench/pybullet_pick_place.py [--trials 7]
"""
import argparse
import json
import math
import statistics
import time

import pybullet as p

DT = 1.0 / 240.0
STEPS = 3600
BOX = (0.039, 0.039, 0.0345)
MASS = 0.3
GRASP_Z = -0.315
HOME_H = 0.5 * BOX[2] - GRASP_Z          # world z of the pad centres at gantry z = 0
PAD = (0.017, 0.035, 0.033)              # radial, tangential, vertical (m)
R_CENTRE = 0.0456 + 0.5 * PAD[0]         # pad centre radius at zero travel (m)
TARGET = (0.15, 0.15)
V_MAX, JAW_V, JAW_F = 0.1, 0.1, 20.0
CLOSURE = 0.0243                         # contact closure 0.02134 m + 2.9 mm pad compression (3 N)
CARRY = 0.05
ANGLES = [0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0]


def build():
    p.resetSimulation()
    p.setGravity(0, 0, -9.81)
    p.setTimeStep(DT)
    floor = p.createCollisionShape(p.GEOM_BOX, halfExtents=[2, 2, 0.05])
    p.createMultiBody(0, floor, basePosition=[0, 0, -0.05])
    box_shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.5 * s for s in BOX])
    box = p.createMultiBody(MASS, box_shape, basePosition=[0, 0, 0.5 * BOX[2]])
    p.changeDynamics(box, -1, lateralFriction=0.5)

    none = -1
    masses, shapes, poss, orns, parents, types, axes = [], [], [], [], [], [], []
    for axis, parent in (([1, 0, 0], 0), ([0, 1, 0], 1), ([0, 0, 1], 2)):
        masses.append(1.0); shapes.append(none); poss.append([0, 0, 0])
        orns.append([0, 0, 0, 1]); parents.append(parent)
        types.append(p.JOINT_PRISMATIC); axes.append(axis)
    for a in ANGLES:
        r = [math.cos(a), math.sin(a), 0.0]
        shape = p.createCollisionShape(
            p.GEOM_BOX, halfExtents=[0.5 * s for s in PAD],
            collisionFrameOrientation=p.getQuaternionFromEuler([0, 0, a]))
        masses.append(0.05); shapes.append(shape)
        poss.append([R_CENTRE * r[0], R_CENTRE * r[1], 0.0]); orns.append([0, 0, 0, 1])
        parents.append(3); types.append(p.JOINT_PRISMATIC); axes.append([-r[0], -r[1], 0.0])
    n = len(masses)
    robot = p.createMultiBody(
        0, -1, basePosition=[0, 0, HOME_H],
        linkMasses=masses, linkCollisionShapeIndices=shapes,
        linkVisualShapeIndices=[-1] * n, linkPositions=poss, linkOrientations=orns,
        linkInertialFramePositions=[[0, 0, 0]] * n,
        linkInertialFrameOrientations=[[0, 0, 0, 1]] * n,
        linkParentIndices=parents, linkJointTypes=types, linkJointAxis=axes)
    for j in range(3, 6):
        p.changeDynamics(robot, j, lateralFriction=1.0, contactStiffness=1000.0, contactDamping=20.0)
    for j in range(n):
        p.setJointMotorControl2(robot, j, p.VELOCITY_CONTROL, force=0)
    return robot, box


def script():
    def travel(a, b):
        return max(abs(x - y) for x, y in zip(a, b)) / V_MAX + 0.25
    jaw_t = CLOSURE / JAW_V + 0.5
    grasp = (0.0, 0.0, GRASP_Z)
    above_obj = (0.0, 0.0, GRASP_Z + CARRY)
    release = (TARGET[0], TARGET[1], GRASP_Z)
    above_tgt = (TARGET[0], TARGET[1], GRASP_Z + CARRY)
    return [(grasp, 0.0, travel((0, 0, 0), grasp)), (grasp, CLOSURE, jaw_t),
            (above_obj, CLOSURE, travel(grasp, above_obj)),
            (above_tgt, CLOSURE, travel(above_obj, above_tgt)),
            (release, CLOSURE, travel(above_tgt, release)),
            (release, 0.0, jaw_t), (above_tgt, 0.0, float("inf"))]


def trial():
    robot, box = build()
    moves = script()
    index, start = 0, 0.0
    for k in range(STEPS):
        t = k * DT
        while index + 1 < len(moves) and t - start >= moves[index][2]:
            start += moves[index][2]
            index += 1
        g, c, _ = moves[index]
        for j in range(3):
            p.setJointMotorControl2(robot, j, p.POSITION_CONTROL, targetPosition=g[j],
                                    maxVelocity=V_MAX, force=1000.0)
        for j in range(3, 6):
            p.setJointMotorControl2(robot, j, p.POSITION_CONTROL, targetPosition=c,
                                    maxVelocity=JAW_V, force=JAW_F)
        p.stepSimulation()
    pos, _ = p.getBasePositionAndOrientation(box)
    return math.hypot(pos[0] - TARGET[0], pos[1] - TARGET[1]), pos[2]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=7)
    args = ap.parse_args()
    p.connect(p.DIRECT)
    times, result = [], None
    for _ in range(args.trials):
        t0 = time.perf_counter()
        result = trial()
        times.append(time.perf_counter() - t0)
    med = statistics.median(times)
    print(json.dumps({
        "engine": "pybullet " + str(p.getAPIVersion()),
        "seconds_per_trial": med,
        "seconds_per_step": med / STEPS,
        "real_time_factor": STEPS * DT / med,
        "trials": args.trials,
        "steps": STEPS,
        "all_seconds": times,
        "final_distance_m": result[0],
        "final_box_z_m": result[1],
    }))


if __name__ == "__main__":
    main()
