#!/usr/bin/env python3
"""MuJoCo's cost of one physics step of grasp's scene, for `deploy/bench.sh`.

Prints one JSON line on stdout, {"name": "mujoco_physics_step_us", ...} for
the torque-servo arm, {"name": "mujoco_velocity_arm_physics_step_us", ...}
for the velocity arm; everything else (the arm model, version, solver,
contacts, the held state's checks) goes to stderr. Run it with the pinned
MuJoCo (deploy/peer/mujoco.sh) after `actor bench --hold-state FILE.json`
with the same config:

  PYTHONPATH="$(deploy/peer/mujoco.sh)" python3 -S deploy/peer/mujoco_step.py \\
      --config assets/config/report.toml --hold-state FILE.json [--arm velocity]

The arm's six joints are driven as the config's `[physics] arm` has rapier
drive them (--arm overrides it; without either, torque_servo):
- torque_servo: position servos on the held angles, with gains from
  control.servo_stiffness_per_s2 and servo_damping_per_s and torques within
  the URDF's effort limits, as rapier's torque-bounded motors;
- velocity: velocity actuators (MJCF <velocity>: force = kv (command - q̇),
  no force limit) commanding the held state's joint speeds, held constant,
  with kv so stiff that the joints follow their commands and contacts
  barely push the arm back, as rapier's velocity-driven arm, which follows
  its commanded joint speeds exactly.

The scene is built from the project's own files, as rapier's is
(actor/src/scene/build.rs): the arm's and the end effector's URDF merged into
one robot (the end effector fused into the flange's body; the virtual tool
point dropped), the desk slab, the free cuboid, the frictions, gravity and
the step dt = physics.control_period_s / physics.substeps_per_control_step
from the TOML config. Contacts between arm links are off, as rapier's
DISABLE_SELF_CONTACTS has them. The state is the one `actor bench` measures
in: the cuboid held in the collar after the scripted turn, read from the
--hold-state file. Exit status 1 if the cuboid does not stay held (no number
is printed for a different scene), 2 on bad input (including an unknown
`[physics] arm`).
"""

import argparse
import json
import math
import os
import statistics
import sys
import tempfile
import time
import tomllib
import xml.etree.ElementTree as ET

import mujoco
import numpy as np

# Names in the URDF files (as actor/src/robot/description.rs has them).
BASE_LINK = "base_link"
FLANGE_LINK = "wrist_3_link"
END_EFFECTOR_LINK = "end_effector"
TOOL_POINT_LINK = "tool_point"
# The desk is a slab this thick under its top face (as in actor/src/scene/build.rs).
DESK_SLAB_M = 0.05
# Collision groups: arm links do not collide with each other (contype 2,
# conaffinity 0); the cuboid and the desk collide with everything.
ARM_CONTYPE, ARM_CONAFFINITY = 2, 0
WORLD_CONTYPE, WORLD_CONAFFINITY = 1, 3
# The arm models (the config's `[physics] arm`) and each one's JSON line name.
ARM_MODELS = {
    "torque_servo": "mujoco_physics_step_us",
    "velocity": "mujoco_velocity_arm_physics_step_us",
}
DEFAULT_ARM = "torque_servo"
# The velocity arm's gain, per joint: kv = VELOCITY_KV_STEPS * I / dt, I the
# joint's effective inertia (its diagonal of the joint-space inertia in the
# held pose, as set_servo_gains uses), so kv / I * dt = VELOCITY_KV_STEPS.
# implicitfast integrates the actuators' -kv q̇ implicitly, with M + dt kv in
# place of M: a joint's speed error shrinks by 1 / (1 + kv / I * dt) per step,
# stably for any kv (explicit Euler would need kv / I * dt < 2), and contact
# forces move the arm about kv / I * dt times less than they would a free
# one. What is left is the steady error load / kv: in the report config's
# held state the loads are gravity's 52, 35 and 2.8 N m on the shoulder,
# elbow and wrist 1, and the cuboid's 0.14 N m on wrist 3 through the collar
# (wrist 3's own inertia, 0.0007 kg m^2, is far below the held cuboid's, so
# it is the softest joint against it). 1e4 keeps every joint within 1e-4
# rad of its commanded angle at the end of a 0.75 s stretch (speed errors
# under 1e-4 rad/s, briefly 5e-4 on wrist 3 as contacts change), and the arm
# then stands in for rapier's exact one: the cuboid moves as with 1e5 or 1e6,
# to 0.1 mm of drift and 0.4 mm of height. 1e3 lets wrist 3 lag 1e-3 rad,
# more than its whole commanded motion (0.8 mrad). 1e2 to 1e6 all run stably
# and hold the cuboid (checked with --gain-scale).
VELOCITY_KV_STEPS = 1e4


def log(*args):
    print("mujoco_step:", *args, file=sys.stderr, flush=True)


def fail(message, status=1):
    log("error:", message)
    sys.exit(status)


def rpy_quat_wxyz(rpy):
    """A URDF rpy (R = Rz(yaw) Ry(pitch) Rx(roll)) as a quaternion (w, x, y, z)."""
    q = np.zeros(4)
    mujoco.mju_euler2Quat(q, np.asarray(rpy, dtype=float), "XYZ")
    return q


def origin_of(joint):
    """The origin of a URDF joint element: (xyz, quaternion wxyz)."""
    o = joint.find("origin")
    xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
    rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
    return np.array(xyz), rpy_quat_wxyz(rpy)


def merge_urdf(arm_path, end_effector_path):
    """The arm's URDF with the end effector attached at its flange, as
    grasp_actor::robot::attach_end_effector does, the tool point dropped (a
    virtual frame; rapier's scene drops it too). Returns the merged XML, the
    tool point in the end effector's frame (m), and the end effector's pose
    in the flange frame (xyz, quaternion)."""
    arm = ET.parse(arm_path).getroot()
    ee = ET.parse(end_effector_path).getroot()
    tool_point = np.zeros(3)
    flange_to_ee = (np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
    for link in ee.findall("link"):
        name = link.get("name")
        if name == FLANGE_LINK:
            if len(link):
                fail(f"{end_effector_path}: the mounting link `{FLANGE_LINK}` must be bare", 2)
        elif name != TOOL_POINT_LINK:
            arm.append(link)
    for joint in ee.findall("joint"):
        if joint.get("type") != "fixed":
            fail(f"{end_effector_path}: joint `{joint.get('name')}` is not fixed", 2)
        child = joint.find("child").get("link")
        parent = joint.find("parent").get("link")
        if child == TOOL_POINT_LINK:
            if parent != END_EFFECTOR_LINK:
                fail(f"{end_effector_path}: `{TOOL_POINT_LINK}` must be fixed to `{END_EFFECTOR_LINK}`", 2)
            tool_point = origin_of(joint)[0]
            continue
        if child == END_EFFECTOR_LINK:
            if parent != FLANGE_LINK:
                fail(f"{end_effector_path}: `{END_EFFECTOR_LINK}` must be fixed to `{FLANGE_LINK}`", 2)
            flange_to_ee = origin_of(joint)
        arm.append(joint)
    # MuJoCo's URDF reader: no visuals; fixed links fused into their parent's
    # body (rapier merges the end effector into the flange's body the same way).
    extension = ET.SubElement(arm, "mujoco")
    ET.SubElement(extension, "compiler", discardvisual="true", fusestatic="true", balanceinertia="false")
    return ET.tostring(arm, encoding="unicode"), tool_point, flange_to_ee


def arm_joints(arm_path):
    """The arm's revolute joints, base to wrist, with their effort limits (N·m)."""
    joints = []
    for joint in ET.parse(arm_path).getroot().findall("joint"):
        if joint.get("type") in ("revolute", "continuous"):
            joints.append((joint.get("name"), float(joint.find("limit").get("effort"))))
    if len(joints) != 6:
        fail(f"{arm_path}: expected 6 revolute joints, found {len(joints)}", 2)
    return joints


def build(config, config_dir, integrator, arm):
    """The compiled model, with the names the measurement needs; `arm` is
    one of ARM_MODELS."""
    scene, physics, control = config["scene"], config["physics"], config["control"]
    arm_path = os.path.join(config_dir, scene["robot_urdf"])
    ee_path = os.path.join(config_dir, scene["end_effector_urdf"])
    urdf, tool_point, flange_to_ee = merge_urdf(arm_path, ee_path)
    joints = arm_joints(arm_path)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "robot.urdf")
        with open(path, "w") as f:
            f.write(urdf)
        spec = mujoco.MjSpec.from_file(path)

    # Frictions: rapier takes the smaller coefficient of a pair, MuJoCo the
    # larger (same priority). Every shape but the cuboid gets its pair's
    # value, min(its own, the cuboid's), and the cuboid the smallest of those,
    # so that each pair gets exactly rapier's value.
    pair_ee = min(scene["end_effector_friction"], scene["cuboid_friction"])
    pair_desk = min(scene["desk_friction"], scene["cuboid_friction"])
    for body in spec.bodies:
        for geom in body.geoms:
            geom.contype, geom.conaffinity = ARM_CONTYPE, ARM_CONAFFINITY
            geom.friction[0] = pair_ee  # every arm collider has end_effector_friction in rapier

    base = spec.body(BASE_LINK)
    base.pos = scene["robot_base_position_m"]
    base.quat = [math.cos(0.5 * scene["robot_base_yaw_rad"]), 0.0, 0.0, math.sin(0.5 * scene["robot_base_yaw_rad"])]

    sx, sy = scene["desk_size_xy_m"]
    cx, cy = scene["desk_centre_xy_m"]
    desk = spec.worldbody.add_geom(
        name="desk",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.5 * sx, 0.5 * sy, 0.5 * DESK_SLAB_M],
        pos=[cx, cy, scene["desk_top_height_m"] - 0.5 * DESK_SLAB_M],
    )
    desk.contype, desk.conaffinity = WORLD_CONTYPE, WORLD_CONAFFINITY
    desk.friction[0] = pair_desk

    cuboid = spec.worldbody.add_body(name="cuboid")
    cuboid.add_freejoint(name="cuboid")
    geom = cuboid.add_geom(
        name="cuboid",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.5 * e for e in scene["cuboid_size_m"]],
        mass=scene["cuboid_mass_kg"],  # a uniform box's inertia, as rapier's collider mass gives
    )
    geom.contype, geom.conaffinity = WORLD_CONTYPE, WORLD_CONAFFINITY
    geom.friction[0] = min(pair_ee, pair_desk)

    spec.option.timestep = physics["control_period_s"] / physics["substeps_per_control_step"]
    spec.option.gravity = [0.0, 0.0, -scene["gravity_m_s2"]]
    # The servos' damping (below) is far too stiff for explicit Euler at this
    # dt (kv/I * dt = 2.5 for the torque servos, VELOCITY_KV_STEPS for the
    # velocity arm): "implicitfast" integrates actuator damping implicitly,
    # as rapier's solver treats its motor constraints. The
    # constraint solver stays MuJoCo's default (Newton, its iterations and
    # tolerance) unless --solver says otherwise.
    spec.option.integrator = integrator

    # Placeholder actuators; their gains are set from the held pose's joint
    # inertias below, once the model exists (set_servo_gains,
    # set_velocity_gains). Both are MuJoCo's affine actuators,
    # force = gain * ctrl + bias: position servos (ctrl: the reference angle)
    # within the URDF's efforts, or velocity actuators (ctrl: the commanded
    # joint speed) with no force limit, as rapier's velocity arm has none.
    for name, effort in joints:
        act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        if arm == "torque_servo":
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.forcerange = [-effort, effort]
        else:
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
    model = spec.compile()
    return model, [name for name, _ in joints], tool_point, flange_to_ee


def joint_inertias(model, data, dofs):
    """Each joint's diagonal entry of the joint-space inertia matrix in the
    current pose (kg m^2): the effective inertia both actuator kinds scale
    their gains by."""
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    return [float(full[d, d]) for d in dofs]


def set_servo_gains(model, data, dofs, stiffness_per_s2, damping_per_s):
    """MuJoCo position servos that act roughly as rapier's acceleration-based
    motors: force = I_eff (stiffness (q_ref - q) - damping q̇), with I_eff
    each joint's diagonal of the joint-space inertia in the held pose. The
    gains do not change the step's cost much (it is dominated by the arm's
    dynamics and the contacts; checked with --gain-scale 0.1)."""
    inertias = joint_inertias(model, data, dofs)
    for i, inertia in enumerate(inertias):
        kp, kv = stiffness_per_s2 * inertia, damping_per_s * inertia
        model.actuator_gainprm[i, 0] = kp
        model.actuator_biasprm[i, :3] = [0.0, -kp, -kv]
    return [round(inertia, 4) for inertia in inertias]


def set_velocity_gains(model, data, dofs, kv_steps):
    """MuJoCo velocity actuators (MJCF <velocity>: gain kv, bias -kv q̇, so
    force = kv (ctrl - q̇), ctrl the commanded joint speed), with
    kv = kv_steps * I_eff / dt, I_eff as in set_servo_gains. Returns the
    inertias and the gains."""
    inertias = joint_inertias(model, data, dofs)
    gains = []
    for i, inertia in enumerate(inertias):
        kv = kv_steps * inertia / model.opt.timestep
        model.actuator_gainprm[i, 0] = kv
        model.actuator_biasprm[i, :3] = [0.0, 0.0, -kv]
        gains.append(float(kv))
    return [round(inertia, 4) for inertia in inertias], gains


def quat_to_mat(q):
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, np.asarray(q, dtype=float))
    return m.reshape(3, 3)


def cuboid_lowest_z(model, data, body):
    """The lowest of the cuboid's eight corners (m)."""
    half = model.geom_size[model.body_geomadr[body]]
    r = data.xmat[body].reshape(3, 3)
    corners = [r @ (half * np.array([sx, sy, sz])) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    return data.xpos[body][2] + min(c[2] for c in corners)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="assets/config/report.toml", help="the TOML config (as actor bench's)")
    parser.add_argument("--arm", choices=list(ARM_MODELS),
                        help="the arm's joint drive: torque_servo (position servos within the URDF's efforts; JSON "
                             "line mujoco_physics_step_us) or velocity (stiff velocity actuators following the held "
                             "joint speeds; mujoco_velocity_arm_physics_step_us) (default: the config's "
                             f"[physics] arm, else {DEFAULT_ARM})")
    parser.add_argument("--hold-state", required=True, help="the file `actor bench --hold-state` wrote")
    parser.add_argument("--seconds", type=float, default=5.0, help="seconds spent measuring, each way (default 5)")
    parser.add_argument("--warmup-s", type=float, default=0.25, help="simulated seconds before measuring (default 0.25)")
    parser.add_argument("--window-s", type=float, default=0.5,
                        help="simulated seconds of each measuring window, started from the warmed-up state (default 0.5)")
    parser.add_argument("--solver", choices=["newton", "cg", "pgs"], help="constraint solver (default: MuJoCo's, Newton)")
    parser.add_argument("--iterations", type=int, help="solver iterations (default: MuJoCo's)")
    parser.add_argument("--integrator", default="implicitfast", choices=["euler", "implicitfast", "implicit", "rk4"])
    parser.add_argument("--gain-scale", type=float, default=1.0,
                        help="multiplies the servo gains, or the velocity actuators' kv (to check their effect)")
    parser.add_argument("--max-drift-m", type=float, default=0.03, help="largest cuboid drift accepted (m)")
    args = parser.parse_args()

    try:
        with open(args.config, "rb") as f:
            config = tomllib.load(f)
        with open(args.hold_state) as f:
            held = json.load(f)
    except (OSError, ValueError) as e:
        fail(str(e), 2)
    if not held.get("held"):
        fail(f"{args.hold_state}: actor bench did not lift the cuboid (held: false); no comparison for that state")
    arm = args.arm
    if arm is None:
        arm = config.get("physics", {}).get("arm", DEFAULT_ARM)
        if arm not in ARM_MODELS:
            fail(f"{args.config}: [physics] arm = {arm!r} is none of {', '.join(ARM_MODELS)}", 2)
        arm_source = "the config's [physics] arm" if "arm" in config.get("physics", {}) else "the default"
    else:
        arm_source = "--arm"

    integrators = {
        "euler": mujoco.mjtIntegrator.mjINT_EULER,
        "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
        "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
        "rk4": mujoco.mjtIntegrator.mjINT_RK4,
    }
    model, joint_names, tool_point, flange_to_ee = build(
        config, os.path.dirname(os.path.abspath(args.config)), integrators[args.integrator], arm
    )
    if args.solver:
        model.opt.solver = {"newton": mujoco.mjtSolver.mjSOL_NEWTON, "cg": mujoco.mjtSolver.mjSOL_CG,
                            "pgs": mujoco.mjtSolver.mjSOL_PGS}[args.solver]
    if args.iterations:
        model.opt.iterations = args.iterations
    dt = model.opt.timestep
    if abs(dt - held["dt_s"]) > 1e-12:
        fail(f"the config's step {dt} s is not the held state's {held['dt_s']} s: run both with the same config", 2)
    data = mujoco.MjData(model)

    # The held state: joint angles and speeds, the cuboid's pose and velocity.
    dofs = [model.jnt_dofadr[model.joint(n).id] for n in joint_names]
    for n, q, qd, dof in zip(joint_names, held["joint_angles_rad"], held["joint_velocities_rad_s"], dofs):
        data.qpos[model.jnt_qposadr[model.joint(n).id]] = q
        data.qvel[dof] = qd
    cuboid_body = model.body("cuboid").id
    free = model.joint("cuboid")
    c = held["cuboid"]
    qa, va = model.jnt_qposadr[free.id], model.jnt_dofadr[free.id]
    data.qpos[qa:qa + 3] = c["pose"]["position_m"]
    data.qpos[qa + 3:qa + 7] = c["pose"]["quaternion_wxyz"]
    # A free joint's velocity: linear in the world frame, angular in the body's frame.
    data.qvel[va:va + 3] = c["linear_velocity_m_s"]
    data.qvel[va + 3:va + 6] = quat_to_mat(c["pose"]["quaternion_wxyz"]).T @ np.array(c["angular_velocity_rad_s"])
    mujoco.mj_forward(model, data)

    # The same kinematics: the end effector where rapier had it.
    flange = model.body(FLANGE_LINK).id
    ee_pos = data.xpos[flange] + data.xmat[flange].reshape(3, 3) @ flange_to_ee[0]
    ee_quat = np.zeros(4)
    mujoco.mju_mulQuat(ee_quat, data.xquat[flange], flange_to_ee[1])
    want = held["end_effector"]["pose"]
    pos_err = float(np.linalg.norm(ee_pos - np.array(want["position_m"])))
    angle_err = 2.0 * math.degrees(math.acos(min(1.0, abs(float(np.dot(ee_quat, want["quaternion_wxyz"]))))))
    log(f"end effector vs the held state: {pos_err * 1e3:.3f} mm, {angle_err:.3f} deg")
    if pos_err > 1e-3 or angle_err > 0.1:
        fail("MuJoCo's arm does not put the end effector where rapier's did: not the same robot or base pose")

    control = config["control"]
    if arm == "torque_servo":
        inertias = set_servo_gains(
            model, data, dofs, args.gain_scale * control["servo_stiffness_per_s2"],
            args.gain_scale * control["servo_damping_per_s"]
        )
        data.ctrl[:] = held["joint_angles_rad"]
        log(f"arm model: torque_servo (from {arm_source}): position servos on the held angles, torques within the "
            f"URDF's efforts")
        log(f"servo joint inertias (kg m^2): {inertias}; gain scale {args.gain_scale}")
    else:
        inertias, gains = set_velocity_gains(model, data, dofs, args.gain_scale * VELOCITY_KV_STEPS)
        # The commands: the held state's joint speeds, constant, as rapier's
        # arm has them while actor bench measures.
        data.ctrl[:] = held["joint_velocities_rad_s"]
        log(f"arm model: velocity (from {arm_source}): velocity actuators on the held joint speeds, no force limit")
        log(f"velocity actuator joint inertias (kg m^2): {inertias}; kv (N m s/rad): "
            f"{[float(f'{g:.4g}') for g in gains]} (kv / I * dt = {args.gain_scale * VELOCITY_KV_STEPS:g}); "
            f"gain scale {args.gain_scale}")
    arm_qpos = [model.jnt_qposadr[model.joint(n).id] for n in joint_names]

    def tool():
        r = data.xmat[flange].reshape(3, 3)
        ee_r = quat_to_mat(ee_quat_now())
        return data.xpos[flange] + r @ flange_to_ee[0] + ee_r @ tool_point

    def ee_quat_now():
        q = np.zeros(4)
        mujoco.mju_mulQuat(q, data.xquat[flange], flange_to_ee[1])
        return q

    start = np.array(c["pose"]["position_m"])
    desk_top = config["scene"]["desk_top_height_m"]
    max_distance = config["reward"]["on_end_effector_max_distance_m"]

    def check(when):
        drift = float(np.linalg.norm(data.xpos[cuboid_body] - start))
        lowest = cuboid_lowest_z(model, data, cuboid_body)
        distance = float(np.linalg.norm(data.xpos[cuboid_body] - tool()))
        log(f"{when}: cuboid drift {drift * 1e3:.1f} mm, lowest corner {(lowest - desk_top) * 1e3:.1f} mm above the "
            f"desk, {distance * 1e3:.1f} mm from the tool point, {data.ncon} contacts")
        if drift > args.max_drift_m or lowest <= desk_top or distance > max_distance:
            fail(f"{when}: the cuboid is no longer held in the collar (drift {drift:.3f} m, lowest corner "
                 f"{lowest - desk_top:+.4f} m over the desk, {distance:.3f} m from the tool point): "
                 "not the benchmark's scene, no number reported")

    def tracking(when, elapsed_s):
        """How closely the velocity arm follows its commands: joint speeds
        against the commanded ones, and angles against the held ones moved
        at the commanded speeds for elapsed_s."""
        if arm != "velocity":
            return
        speed_err = data.qvel[dofs] - data.ctrl
        angle_err = data.qpos[arm_qpos] - (np.array(held["joint_angles_rad"]) + data.ctrl * elapsed_s)
        log(f"{when}: velocity arm tracking, base to wrist: joint speed errors (rad/s) "
            f"[{', '.join(f'{e:.1e}' for e in speed_err)}], joint angle errors (rad) "
            f"[{', '.join(f'{e:.1e}' for e in angle_err)}]")

    log(f"MuJoCo {mujoco.__version__}; solver {mujoco.mjtSolver(model.opt.solver).name}, iterations "
        f"{model.opt.iterations}, tolerance {model.opt.tolerance:g}, ls_iterations {model.opt.ls_iterations}, "
        f"cone {mujoco.mjtCone(model.opt.cone).name}, integrator {mujoco.mjtIntegrator(model.opt.integrator).name}; "
        f"dt {dt:.6f} s; nq {model.nq}, nv {model.nv}, ngeom {model.ngeom}, nbody {model.nbody}")
    check("held state")
    warmup_steps = max(1, round(args.warmup_s / dt))
    mujoco.mj_step(model, data, nstep=warmup_steps)
    check(f"after {args.warmup_s} s of warm-up")
    tracking(f"after {args.warmup_s} s of warm-up", warmup_steps * dt)

    # MuJoCo's cuboid slides along the collar faster than rapier's (rapier's
    # moves about 3 cm/s held still; MuJoCo's soft, default contacts let it
    # slip out within a few seconds), so steps are measured in windows of
    # --window-s simulated seconds, each started again from the state after
    # the warm-up and checked at its end: every measured step has the cuboid
    # held in the collar.
    snapshot = mujoco.MjData(model)
    mujoco.mj_copyData(snapshot, model, data)
    window = max(100, round(args.window_s / dt))

    def measure(steps_per_call):
        """Medians of mj_step per step over --seconds, steps_per_call steps per call."""
        times, iterations, windows = [], [], 0
        end = time.perf_counter() + args.seconds
        while time.perf_counter() < end:
            mujoco.mj_copyData(data, model, snapshot)
            for _ in range(window // steps_per_call):
                t = time.perf_counter_ns()
                mujoco.mj_step(model, data, nstep=steps_per_call)
                times.append((time.perf_counter_ns() - t) / steps_per_call)
                iterations.append(int(data.solver_niter[0]))
            windows += 1
            check_quietly(f"window {windows} of calls of {steps_per_call} step(s)")
        check(f"after the last window of calls of {steps_per_call} step(s)")
        tracking(f"after the last window of calls of {steps_per_call} step(s)",
                 (warmup_steps + window // steps_per_call * steps_per_call) * dt)
        return statistics.median(times) / 1e3, len(times), windows, iterations

    def check_quietly(when):
        drift = float(np.linalg.norm(data.xpos[cuboid_body] - start))
        if drift > args.max_drift_m or cuboid_lowest_z(model, data, cuboid_body) <= desk_top:
            check(when)

    # Single steps, each timed, as actor bench times rapier's.
    single_us, n_single, w_single, iterations = measure(1)
    # Calls of 100 steps: the step without the Python binding's per-call cost.
    per_call = 100
    batch_us, n_batch, w_batch, _ = measure(per_call)

    log(f"solver iterations per step: median {statistics.median(iterations)}, max {max(iterations)}")
    log(f"mj_step: {single_us:.2f} us per single call (median of {n_single}, {w_single} windows of {window} steps), "
        f"{batch_us:.2f} us per step in calls of {per_call} (median of {n_batch} calls, {w_batch} windows); "
        f"Python's per-call cost {single_us - batch_us:.2f} us")
    # The value is the batched step: MuJoCo's own cost, without the Python
    # binding's per-call overhead, which rapier's number (a Rust call) has not.
    print(json.dumps({"name": ARM_MODELS[arm], "value": round(batch_us, 3), "unit": "us"}), flush=True)


if __name__ == "__main__":
    main()
