#!/usr/bin/env python3
"""The SoMo finger on PyBullet, as an external plant speaking softpid's plant protocol.

softpid starts this script (``--plant exec:"python examples/plants/pybullet_finger.py"``) and
talks to it in newline-delimited JSON: softpid -> plant on stdin, plant -> softpid on stdout
(protocol version 1, docs/architecture.md, "plant protocol"):

    plant:   {"type":"hello",...}                       unprompted, first line
    softpid: {"type":"reset","rest":null | U}           -> {"type":"sample","k":0,"t":0.0,...}
    softpid: {"type":"step","k":K,"u":U}                -> {"type":"sample","k":K+1,...}
    softpid: {"type":"close","u":U}                     -> {"type":"bye"}, exit
    plant:   {"type":"error","message":...}             instead of a reply; then exit nonzero

The model is the peers' plain-PyBullet rebuild of the SoMo finger (adapted from the peers'
run_pybullet_finger.py, tests/data/reference/README.md): a static base box, N + 1 stacked box
links (a half-height link welded to the base, N - 1 full links, a half-height last link, every
link with the same mass), N revolute joints with a velocity motor of target 0 and bounded force
(dry friction), and every physics step the joint torques tau_i = -k (q_i - q0) + u from the
joint angles at the start of the step.  The output is the bending displacement Delta R in cm.
With the default finger and settings the samples equal the reference record
tests/data/reference/finger/prbs_seed1.csv (check_protocol.py --compare).

The finger is read from a softpid finger TOML (``--finger``, default
assets/fingers/somo-finger.toml beside this script's repository) and mapped to the reference
script's FINGER parameters (table below); ``--set key=value`` then overrides those parameters,
as the reference script's ``--set`` does; ``--set section.field=VALUE`` (a key with a dot)
overrides the TOML itself, as softpid's ``--set`` does, before the mapping: softpid's plant
cases (``simulate --qualify --cases``) append their finger overrides that way.

softpid may send ``"tip_force":[forward, up]`` with a step (the hello declares
``"tip_force":true``): the total tip force from that step on, applied at the end of the last
link every physics step like ``environment.tip_force`` (the qualification's contact).

    TOML field                      FINGER key            note
    world_scale                     world_scale
    links.count                     segments              (the reference's --segments)
    links.length                    actuator_length       = count * length
    links.thickness, links.width    thickness, width
    links.mass                      finger_mass           = count * mass (each link gets
                                                            finger_mass / segments)
    links.last_link                 last_link             "half" (SoMo) or "full"
    links.neutral_axis_offset       neutral_axis_offset   d of Delta R; None = thickness / 2
    joints.stiffness                stiffness             per joint, ref_segments = count
                                                            (k = stiffness * N / ref_segments)
    joints.neutral_angle            q0
    joints.friction                 limit_force           velocity-motor force bound
    joints.viscous_damping          viscous_damping       extra torque -c * qdot, from the
                                                            velocity at the start of the step
    joints.velocity_limit           max_joint_velocity    PyBullet maxJointVelocity (100)
    actuation.gain                  gain                  torque = gain * u at every joint
    actuation.u_min, u_max          u_min, u_max          saturation; both set: hello range
    actuation.lag                   lag                   exact first-order lag per physics
                                                            step, torque from its step mean
    actuation.delay                 delay                 input dead time, s: each physics
                                                            step applies the input commanded
                                                            delay s earlier (whole steps)
    environment.gravity             gravity               real m/s^2 = TOML value / X
    environment.orientation         orientation           name or degrees from horizontal
    environment.link_damping,       link_damping,         PyBullet's default multibody
      linear_damping,                 linear_damping,       damping (0.04, 0.04); off =
      angular_damping                 angular_damping       --no-default-damping
    environment.tip_force           tip_force             [forward, up], world frame, at the
                                                            end of the last link, every step
    tip.mass, tip.radius            tip_mass, tip_radius  sphere welded to the last link
    tip.inertia                     -                     only "pybullet" (what loadURDF
                                                            computes for the merged link)
    measurement.noise_std, seed     noise_std, noise_seed numpy default_rng(seed), reseeded at
                                                            every reset (not softpid's stream)

The mapping reproduces the reference records of all three fingers in assets/fingers/ to their
10 printed digits.  One rounding differs: the TOML's gravity 196.2 maps to 196.2 / 20 and back
to 196.2, while the reference's 9.81 * 20 is 196.20000000000002; the samples then differ from
the reference script's by at most 4e-15 cm.  ``--set gravity=9.81`` gives its samples bit for
bit.

The URDF-only parameters of the reference (base box, joint_limit, effort_limit, velocity_limit
of the URDF <limit>) have no TOML field and keep the reference's FINGER values.

Standard output carries protocol lines only.  PyBullet prints from C to file descriptor 1
("pybullet build time: ...", URDF merging notes), so before pybullet is imported the protocol
keeps a private duplicate of fd 1 and fd 1 itself is pointed at stderr: every other print, from
Python or C, lands on stderr, which softpid logs.
"""

import os
import sys

# The protocol channel: a private copy of the original stdout.  fd 1 (C and Python prints)
# goes to stderr from here on.  This must happen before pybullet is imported.
PROTO_FD = os.dup(1)
os.dup2(2, 1)
sys.stdout = sys.stderr
PROTO = os.fdopen(PROTO_FD, "w", encoding="utf-8", newline="\n", buffering=1)

import argparse  # noqa: E402
import collections  # noqa: E402
import contextlib  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import pathlib  # noqa: E402
import tempfile  # noqa: E402
import tomllib  # noqa: E402

import numpy as np  # noqa: E402
import pybullet as p  # noqa: E402

PROTOCOL = 1
REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
DEFAULT_FINGER = REPO_ROOT / "assets" / "fingers" / "somo-finger.toml"
DEFAULT_RANGE = (0.0, 40.0)  # hello input range when the TOML sets no actuation range

# ------------------------------------------------------------------------------------------
# finger parameters, in SoMo's simulation units (world scale X = 20: 1 sim length unit = 5 cm,
# torques and stiffnesses x X^2 = 400, masses unscaled).  The first block is the reference
# script's FINGER dict, unchanged (the anchor finger); the second block holds the fields of the
# softpid finger TOML the reference has no key for, at values that leave the reference model
# untouched.  main() overwrites both from the TOML, then applies --set.
# ------------------------------------------------------------------------------------------
FINGER = dict(
    world_scale=20.0,          # X, used to convert Delta R to cm and to scale gravity
    actuator_length=2.0,       # sim units (0.10 m); link height h = actuator_length / N
    width=0.46,                # sim units (2.3 cm), box extent along the joint axis (local x)
    thickness=0.34,            # sim units (1.7 cm), box extent in the bending plane (local y)
    finger_mass=0.0294,        # kg; EVERY one of the N+1 links gets finger_mass / N (SoMo
                               # gives the two half-height end links the full link mass)
    tip_mass=0.0,              # kg, sphere welded to the end of the last link (0: no tip)
    tip_radius=0.15,           # sim units
    base_size=(0.64, 0.64, 0.20),  # sim units, static base box (SoMo example base)
    base_mass=0.6,             # kg (irrelevant: static base)
    base_inertia=(1.0, 1.0, 1.0),
    stiffness=168.8,           # sim units per joint at N = ref_segments (SoMo calibration of
    ref_segments=10,           #   K_g = 6.12 N/m, N = 10, X = 20); k_N = stiffness*N/ref_segments
    q0=0.0,                    # rad, joint neutral position
    limit_force=0.4,           # sim torque units, SoMo joint_control_limit_force
    gravity=9.81,              # m/s^2 (real); simulation gravity = gravity * X along -z
    orientation="horizontal",  # horizontal: finger along +y, bends up (+z) against gravity
    joint_limit=3.141592,      # rad, URDF revolute limits [-lim, lim] (as in SoMo's files)
    effort_limit=100.0,        # URDF <limit effort>
    velocity_limit=3.0,        # URDF <limit velocity>
    # -- softpid finger TOML fields without a key in the reference script --
    segments=10,               # N (the reference's --segments)
    last_link="half",          # "half": SoMo's half-height last box; "full": a full box
    neutral_axis_offset=None,  # d of Delta R, sim units; None: thickness / 2
    viscous_damping=0.0,       # joint viscous damping, sim torque units per rad/s
    max_joint_velocity=100.0,  # rad/s, PyBullet's joint velocity clamp (its default)
    gain=1.0,                  # actuation torque per unit input
    u_min=None,                # input saturation (None: none)
    u_max=None,
    lag=0.0,                   # s, first-order pressure lag (0: none)
    delay=0.0,                 # s, input dead time (0: none)
    link_damping=True,         # PyBullet's default multibody damping on/off
    linear_damping=0.04,       # PyBullet's defaults
    angular_damping=0.04,
    tip_force=(0.0, 0.0),      # sim force units, [forward, up] in the world frame
    noise_std=0.0,             # cm, additive Gaussian noise on Delta R
    noise_seed=0,
)

# keys whose value may be one number or a list of one number per joint
PER_JOINT = ("stiffness", "q0", "limit_force", "viscous_damping")

BASE_ORN_EULER = {
    "horizontal": (-math.pi / 2, 0.0, 0.0),  # local z -> world +y, local -y -> world +z
    "up": (0.0, 0.0, 0.0),                    # SoMo default: finger points up (+z)
    "down": (math.pi, 0.0, 0.0),              # finger hangs down (-z)
}


class PlantError(Exception):
    """A fault reported to softpid as {"type":"error"} before exiting nonzero."""


# ------------------------------------------------------------------------------------------
# the finger TOML -> FINGER
# ------------------------------------------------------------------------------------------
TOML_KEYS = {
    "": {"name", "description", "world_scale", "links", "joints", "actuation", "environment",
         "tip", "measurement"},
    "links": {"count", "length", "thickness", "width", "mass", "last_link",
              "neutral_axis_offset"},
    "joints": {"stiffness", "neutral_angle", "friction", "viscous_damping", "velocity_limit"},
    "actuation": {"gain", "u_min", "u_max", "lag", "delay"},
    "environment": {"gravity", "orientation", "link_damping", "linear_damping",
                    "angular_damping", "tip_force"},
    "tip": {"mass", "radius", "inertia"},
    "measurement": {"noise_std", "noise_seed"},
}


def toml_value(key, text):
    """The TOML value of a `--set section.field=VALUE` (softpid's own `--set` syntax: a TOML
    value, e.g. 0.01 or [0.2, 0.2]; a bare word is a string)."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        if text and all(c.isalnum() or c in "-_" for c in text):
            return text
        raise PlantError(f"--set {key}: `{text}` is not a TOML value") from None


def set_toml_field(t, kv):
    """One `--set section.field=VALUE` on the parsed TOML `t` (the keys of softpid's finger
    TOML, as softpid's plant cases send them: `joints.friction=[0.2, 0.2]`)."""
    key, val = kv.split("=", 1)
    key, val = key.strip(), val.strip()
    table, _, field = key.rpartition(".")
    if table not in TOML_KEYS or field not in TOML_KEYS[table] or field in TOML_KEYS[""]:
        raise PlantError(f"--set {key}: unknown finger field")
    sub = t.setdefault(table, {})
    if not isinstance(sub, dict):
        raise PlantError(f"--set {key}: `{table}` must be a table")
    sub[field] = toml_value(key, val)


def finger_from_toml(path, toml_sets=()):
    """(name, FINGER dict) of a softpid finger TOML (see the module docstring's table), with
    the `section.field=VALUE` overrides `toml_sets` applied to the TOML first."""
    try:
        with open(path, "rb") as fh:
            t = tomllib.load(fh)
    except OSError as e:
        raise PlantError(f"{path}: cannot read the finger definition: {e.strerror}") from e
    except tomllib.TOMLDecodeError as e:
        raise PlantError(f"{path}: {e}") from e
    for kv in toml_sets:
        set_toml_field(t, kv)
    for table, keys in TOML_KEYS.items():
        sub = t.get(table, {}) if table else t
        if not isinstance(sub, dict):
            raise PlantError(f"{path}: `{table}` must be a table")
        unknown = sorted(set(sub) - keys - (set(TOML_KEYS) if not table else set()))
        if unknown:
            raise PlantError(f"{path}: unknown field `{(table + '.') if table else ''}"
                             f"{unknown[0]}`")
    try:
        links, joints = t["links"], t["joints"]
        act = t.get("actuation", {})
        env = t["environment"]
        tip = t.get("tip", {})
        meas = t.get("measurement", {})
        n = int(links["count"])
        X = float(t.get("world_scale", 20.0))
        f = dict(FINGER)
        f.update(
            world_scale=X,
            segments=n,
            actuator_length=n * float(links["length"]),
            thickness=float(links["thickness"]),
            width=float(links["width"]),
            finger_mass=n * float(links["mass"]),
            last_link=links.get("last_link", "half"),
            neutral_axis_offset=links.get("neutral_axis_offset"),
            stiffness=joints["stiffness"],
            ref_segments=n,
            q0=joints.get("neutral_angle", 0.0),
            limit_force=joints.get("friction", 0.0),
            viscous_damping=joints.get("viscous_damping", 0.0),
            max_joint_velocity=float(joints.get("velocity_limit", 100.0)),
            gain=float(act.get("gain", 1.0)),
            u_min=act.get("u_min"),
            u_max=act.get("u_max"),
            lag=float(act.get("lag", 0.0)),
            delay=float(act.get("delay", 0.0)),
            gravity=float(env["gravity"]) / X,
            orientation=env.get("orientation", "horizontal"),
            link_damping=bool(env.get("link_damping", True)),
            linear_damping=float(env.get("linear_damping", 0.04)),
            angular_damping=float(env.get("angular_damping", 0.04)),
            tip_force=tuple(float(x) for x in env.get("tip_force", (0.0, 0.0))),
            tip_mass=float(tip.get("mass", 0.0)),
            tip_radius=float(tip.get("radius", 0.15)),
            noise_std=float(meas.get("noise_std", 0.0)),
            noise_seed=int(meas.get("noise_seed", 0)),
        )
    except KeyError as e:
        raise PlantError(f"{path}: missing field `{e.args[0]}`") from e
    except (TypeError, ValueError) as e:
        raise PlantError(f"{path}: {e}") from e
    if tip.get("inertia", "pybullet") != "pybullet":
        raise PlantError(f"{path}: `tip.inertia` = {tip['inertia']!r}: PyBullet computes the "
                         "merged link's inertia itself; only \"pybullet\" can be simulated")
    return str(t.get("name", pathlib.Path(path).stem)), f


def apply_override(f, kv):
    """One --set key=value on the FINGER dict (numbers, tuples as a,b,c, per-joint lists)."""
    if "=" not in kv:
        raise PlantError(f"--set {kv}: expected key=value")
    key, val = kv.split("=", 1)
    key, val = key.strip(), val.strip()
    if key not in f:
        raise PlantError(f"--set {key}: unknown finger parameter (one of {', '.join(f)})")
    cur = f[key]
    try:
        if key in PER_JOINT and "," in val:
            f[key] = [float(x) for x in val.split(",")]
        elif isinstance(cur, bool):
            if val.lower() not in ("true", "false", "1", "0"):
                raise ValueError(f"expected true or false, found {val!r}")
            f[key] = val.lower() in ("true", "1")
        elif isinstance(cur, tuple):
            f[key] = tuple(float(x) for x in val.split(","))
        elif key == "orientation":
            f[key] = val if val in BASE_ORN_EULER else float(val)
        elif cur is None or key in ("u_min", "u_max"):
            f[key] = None if val.lower() in ("none", "null", "") else float(val)
        elif isinstance(cur, list):
            f[key] = float(val)
        else:
            f[key] = type(cur)(val)
    except ValueError as e:
        raise PlantError(f"--set {key}: {e}") from e


# ------------------------------------------------------------------------------------------
# model (the reference script's, extended by the TOML fields above)
# ------------------------------------------------------------------------------------------
def per_joint(f, key, n):
    v = f[key]
    if isinstance(v, (list, tuple)):
        if len(v) != n:
            raise PlantError(f"`{key}`: {len(v)} values for {n} joints")
        return [float(x) for x in v]
    return [float(v)] * n


def base_euler(orientation):
    """Base orientation: the reference's named ones, or degrees from the horizontal."""
    if isinstance(orientation, str):
        if orientation not in BASE_ORN_EULER:
            raise PlantError(f"`orientation`: expected \"horizontal\", \"up\", \"down\" or an "
                             f"angle in degrees, found {orientation!r}")
        return BASE_ORN_EULER[orientation]
    return (-math.pi / 2 + math.radians(float(orientation)), 0.0, 0.0)


def derived(f):
    """Per-link simulation quantities (the reference's derived(), plus the TOML fields)."""
    n = int(f["segments"])
    if n < 1:
        raise PlantError("`segments` must be at least 1")
    if f["last_link"] not in ("half", "full"):
        raise PlantError(f"`last_link`: expected \"half\" or \"full\", found {f['last_link']!r}")
    X = f["world_scale"]
    h = f["actuator_length"] / n                 # full link height = segment length l
    w, t = f["width"], f["thickness"]
    m = f["finger_mass"] / n
    # box inertia written into the URDF; loadURDF without URDF_USE_INERTIA_FROM_FILE (as in
    # SoMo) ignores it and uses the collision box's
    ixx = m * (t * t + h * h) / 12.0
    iyy = m * (w * w + h * h) / 12.0
    izz = m * (w * w + t * t) / 12.0
    r = f["tip_radius"]
    itip = 0.4 * f["tip_mass"] * r * r
    k = [s * n / f["ref_segments"] for s in per_joint(f, "stiffness", n)]
    d = f["neutral_axis_offset"]
    return dict(X=X, n=n, h=h, w=w, t=t, m=m, inertia=(ixx, iyy, izz), r=r, itip=itip,
                base=tuple(f["base_size"]), base_mass=f["base_mass"],
                base_inertia=tuple(f["base_inertia"]), k=k, q0=per_joint(f, "q0", n),
                limit_force=per_joint(f, "limit_force", n),
                viscous=per_joint(f, "viscous_damping", n),
                l=h, d=t / 2.0 if d is None else float(d), g=f["gravity"] * X,
                last_h=h / 2.0 if f["last_link"] == "half" else h,
                euler=base_euler(f["orientation"]))


@contextlib.contextmanager
def quiet_fd1():
    """Silence fd 1 (now stderr) around loadURDF: PyBullet prints a line per merged link."""
    saved = os.dup(1)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(null)


def _v(*xs):
    return " ".join(repr(float(x)) for x in xs)


def make_urdf(f, D):
    """URDF text of the planar chain (the reference's make_urdf, with the last-link option)."""
    n, h, w, t, m = D["n"], D["h"], D["w"], D["t"], D["m"]
    bx, by, bz = D["base"]
    lim, eff, vel = f["joint_limit"], f["effort_limit"], f["velocity_limit"]
    out = ['<?xml version="1.0" encoding="utf-8"?>', '<robot name="finger">']

    def link(name, geom, z_center, mass, inertia, rgba):
        ia, ib_, ic = inertia
        out.append(f'  <link name="{name}">')
        for tag in ("visual", "collision"):
            out.append(f"    <{tag}>")
            out.append(f'      <origin xyz="{_v(0, 0, z_center)}" rpy="0 0 0"/>')
            out.append(f"      <geometry>{geom}</geometry>")
            if tag == "visual":
                out.append(f'      <material name="m_{name}"><color rgba="{rgba}"/></material>')
            out.append(f"    </{tag}>")
        out.append("    <inertial>")
        out.append(f'      <origin xyz="{_v(0, 0, z_center)}" rpy="0 0 0"/>')
        out.append(f'      <mass value="{_v(mass)}"/>')
        out.append(f'      <inertia ixx="{_v(ia)}" ixy="0" ixz="0" iyy="{_v(ib_)}" iyz="0" '
                   f'izz="{_v(ic)}"/>')
        out.append("    </inertial>")
        out.append("  </link>")

    def joint(name, kind, parent, child, z):
        out.append(f'  <joint name="{name}" type="{kind}">')
        out.append(f'    <parent link="{parent}"/>')
        out.append(f'    <child link="{child}"/>')
        out.append(f'    <origin xyz="{_v(0, 0, z)}" rpy="0 0 0"/>')
        if kind == "revolute":
            out.append('    <axis xyz="1 0 0"/>')
            out.append(f'    <limit lower="{_v(-lim)}" upper="{_v(lim)}" effort="{_v(eff)}" '
                       f'velocity="{_v(vel)}"/>')
        out.append("  </joint>")

    link("base", f'<box size="{_v(bx, by, bz)}"/>', bz / 2.0, D["base_mass"],
         D["base_inertia"], "0.1 0.8 0.1 1")
    parent, parent_h = "base", bz
    for i in range(n + 1):
        hi = h / 2.0 if i == 0 else D["last_h"] if i == n else h
        name = f"seg{i}"
        link(name, f'<box size="{_v(w, t, hi)}"/>', hi / 2.0, m, D["inertia"],
             "0.54 0.41 0.69 1")
        joint(f"{parent}_to_{name}", "fixed" if i == 0 else "revolute", parent, name, parent_h)
        parent, parent_h = name, hi
    if f["tip_mass"] > 0:
        r = D["r"]
        link("tip", f'<sphere radius="{_v(r)}"/>', 0.0, f["tip_mass"], (D["itip"],) * 3,
             "0.8 0.8 0.8 1")
        joint(f"{parent}_to_tip", "fixed", parent, "tip", parent_h)
    out.append("</robot>")
    return "\n".join(out) + "\n"


def delta_r_cm(q, D):
    """Bending displacement Delta R in cm (real) from joint angles q (rad): the thesis formula,
    s_i = theta_i d if |theta_i| < 1e-6 else theta_i (l / tan(theta_i / 2) + d) - 2 l."""
    q = np.asarray(q, dtype=float)
    l, d = D["l"], D["d"]
    small = np.abs(q) < 1e-6
    qs = np.where(small, 1.0, q)
    s = np.where(small, q * d, qs * (l / np.tan(qs / 2.0) + d) - 2.0 * l)
    return float(s.sum()) / D["X"] * 100.0


class Finger:
    """One PyBullet client holding the finger, straight and at rest at t = 0."""

    def __init__(self, f, dt):
        self.f, self.dt = f, dt
        self.D = D = derived(f)
        self.n = D["n"]
        self.cid = c = p.connect(p.DIRECT)
        p.resetSimulation(physicsClientId=c)
        p.setGravity(0, 0, -D["g"], physicsClientId=c)
        p.setRealTimeSimulation(0, physicsClientId=c)
        p.setTimeStep(dt, physicsClientId=c)
        fd, urdf = tempfile.mkstemp(suffix=".urdf", prefix="finger_")
        try:
            with os.fdopen(fd, "w") as fh:
                fh.write(make_urdf(f, D))
            orn = p.getQuaternionFromEuler(D["euler"])
            with quiet_fd1():
                self.body = p.loadURDF(urdf, [0, 0, 0], orn, useFixedBase=1,
                                       flags=(p.URDF_MAINTAIN_LINK_ORDER
                                              | p.URDF_MERGE_FIXED_LINKS),
                                       physicsClientId=c)
        finally:
            os.remove(urdf)
        self.joints = [j for j in range(p.getNumJoints(self.body, physicsClientId=c))
                       if p.getJointInfo(self.body, j, physicsClientId=c)[2] != p.JOINT_FIXED]
        if len(self.joints) != self.n:
            raise PlantError(f"PyBullet built {len(self.joints)} joints for {self.n} segments")
        if not (f["link_damping"] and f["linear_damping"] == 0.04
                and f["angular_damping"] == 0.04):   # else PyBullet's defaults stand
            on = 1.0 if f["link_damping"] else 0.0
            p.changeDynamics(self.body, -1, linearDamping=on * f["linear_damping"],
                             angularDamping=on * f["angular_damping"], physicsClientId=c)
        if f["max_joint_velocity"] != 100.0:          # PyBullet's default clamp
            for j in self.joints:
                p.changeDynamics(self.body, j, maxJointVelocity=f["max_joint_velocity"],
                                 physicsClientId=c)
        for j, lf in zip(self.joints, D["limit_force"]):
            # SoMo: "disable" velocity motors with a small force limit (dry friction)
            p.setJointMotorControl2(self.body, j, p.VELOCITY_CONTROL, force=lf,
                                    physicsClientId=c)
        self.negk = [-k for k in D["k"]]
        self.q0 = D["q0"]
        self.negc = [-c_ for c_ in D["viscous"]]
        self.gain = float(f["gain"])
        self.u_lo = -math.inf if f["u_min"] is None else float(f["u_min"])
        self.u_hi = math.inf if f["u_max"] is None else float(f["u_max"])
        self.lag = float(f["lag"])
        self.pressure = 0.0                 # the lagged input (starts vented)
        # the dead time in whole physics steps: the inputs commanded but not yet applied
        self.delay_steps = int(round(float(f.get("delay", 0.0)) / dt))
        self.pending = collections.deque([0.0] * self.delay_steps)
        self.tip_force = tuple(float(x) for x in f["tip_force"])
        # the reference's exact torque expression applies when nothing else is switched on
        self.simple = (len(set(self.negk)) == 1 and len(set(self.q0)) == 1
                       and not any(self.negc) and self.gain == 1.0 and self.lag == 0.0
                       and self.delay_steps == 0 and self.tip_force == (0.0, 0.0))
        self.rng = np.random.default_rng(int(f["noise_seed"]))
        self.noise_std = float(f["noise_std"])

    def set_tip_force(self, force):
        """The total tip force [forward, up] from now on (a contact, sent by softpid)."""
        self.tip_force = (float(force[0]), float(force[1]))
        if self.tip_force != (0.0, 0.0):
            self.simple = False

    def q(self):
        return [s[0] for s in p.getJointStates(self.body, self.joints, physicsClientId=self.cid)]

    def measure(self):
        """(Delta R in cm with the optional noise, joint angles in rad)."""
        q = self.q()
        y = delta_r_cm(q, self.D)
        if self.noise_std > 0.0:
            y += float(self.rng.normal(0.0, self.noise_std))
        return y, q

    def hold(self, u, steps):
        """Hold the input u for `steps` physics steps, the joint torques recomputed from the
        joint state at the start of every step (batched getJointStates /
        setJointMotorControlArray, the reference's fastest API pattern)."""
        u = min(max(float(u), self.u_lo), self.u_hi)
        b, c, joints = self.body, self.cid, self.joints
        get_states, set_array = p.getJointStates, p.setJointMotorControlArray
        step, torque = p.stepSimulation, p.TORQUE_CONTROL
        if self.simple:
            negk, q0 = self.negk[0], self.q0[0]
            for _ in range(steps):
                states = get_states(b, joints, physicsClientId=c)
                forces = [negk * (s[0] - q0) + u for s in states]
                set_array(b, joints, torque, forces=forces, physicsClientId=c)
                step(physicsClientId=c)
            return
        dt, lag = self.dt, self.lag
        e = math.exp(-dt / lag) if lag > 0.0 else 0.0
        commanded = u
        for _ in range(steps):
            if self.delay_steps:    # the input commanded delay_steps physics steps ago
                self.pending.append(commanded)
                u = self.pending.popleft()
            if lag > 0.0:   # exact first-order lag over the step; the torque uses its mean
                mean = u + (self.pressure - u) * lag / dt * (1.0 - e)
                self.pressure = u + (self.pressure - u) * e
            else:
                mean = self.pressure = u
            tau = self.gain * mean
            states = get_states(b, joints, physicsClientId=c)
            forces = [nk * (s[0] - q0) + nc * s[1] + tau
                      for s, nk, q0, nc in zip(states, self.negk, self.q0, self.negc)]
            set_array(b, joints, torque, forces=forces, physicsClientId=c)
            if self.tip_force != (0.0, 0.0):
                self._push_tip()
            step(physicsClientId=c)

    def _push_tip(self):
        """The constant tip force [forward, up] = world (+y, +z), at the end of the last link
        (external forces are cleared by every stepSimulation, so this runs every step)."""
        last = self.joints[-1]
        st = p.getLinkState(self.body, last, computeForwardKinematics=1,
                            physicsClientId=self.cid)
        pos, orn = st[4], st[5]           # the URDF link frame, at joint N
        end, _ = p.multiplyTransforms(pos, orn, (0.0, 0.0, self.D["last_h"]), (0, 0, 0, 1))
        fwd, up = self.tip_force
        p.applyExternalForce(self.body, last, (0.0, fwd, up), end, p.WORLD_FRAME,
                             physicsClientId=self.cid)

    def close(self):
        p.disconnect(self.cid)


# ------------------------------------------------------------------------------------------
# protocol
# ------------------------------------------------------------------------------------------
def send(obj):
    """One protocol line on the private stdout (floats by repr: they round-trip exactly)."""
    PROTO.write(json.dumps(obj, allow_nan=False, ensure_ascii=False, separators=(",", ":"))
                + "\n")
    PROTO.flush()


def _no_constant(name):
    raise ValueError(f"{name} is not JSON")


def parse(line):
    try:
        msg = json.loads(line, parse_constant=_no_constant)
    except ValueError as e:
        raise PlantError(f"malformed line from softpid ({e}): {line.strip()[:80]!r}") from e
    if not isinstance(msg, dict):
        raise PlantError(f"expected a JSON object from softpid, found {line.strip()[:80]!r}")
    return msg


def number(msg, key, allow_null=False):
    if key not in msg:
        raise PlantError(f"`{msg.get('type')}` message without `{key}`")
    v = msg[key]
    if v is None and allow_null:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise PlantError(f"`{msg.get('type')}`: `{key}` must be a finite number, found {v!r}")
    return float(v)


class Session:
    """The protocol state: the finger, the sample index k and the sample time."""

    def __init__(self, f, a):
        self.f, self.dt, self.ts = f, a.dt, a.ts
        self.per_sample = steps_of(a.ts, a.dt, "--ts")
        self.settle_steps = steps_of(a.settle, a.dt, "--settle", allow_zero=True)
        self.finger = Finger(f, a.dt)   # the initial state, also before any reset
        self.k = 0

    def sample(self, k):
        y, q = self.finger.measure()
        if not (math.isfinite(y) and all(math.isfinite(x) for x in q)):
            raise PlantError(f"the simulation diverged (non-finite joint angles) at sample {k}")
        send({"type": "sample", "k": k, "t": k * self.ts, "y": y, "channels": q})

    def reset(self, rest):
        self.finger.close()
        self.finger = Finger(self.f, self.dt)       # straight, at rest, t = 0
        if rest is not None:                        # warm-up: held at the rest input
            self.finger.hold(rest, self.settle_steps)
            # the dead time's pipe holds the rest input: a reset is at rest there
            self.finger.pending = collections.deque([float(rest)] * self.finger.delay_steps)
        self.k = 0
        self.sample(0)

    def step(self, k, u):
        if k != self.k:
            raise PlantError(f"step k = {k}, but the plant is at sample {self.k}")
        self.finger.hold(u, self.per_sample)
        self.k = k + 1
        self.sample(self.k)


def steps_of(seconds, dt, what, allow_zero=False):
    n = round(seconds / dt)
    if not (math.isfinite(seconds) and seconds >= 0.0) or (n == 0 and not allow_zero) \
            or abs(n * dt - seconds) > 1e-9 * max(seconds, dt):
        raise PlantError(f"{what} {seconds!r} is not a whole number of --dt {dt!r} steps")
    return n


def hello(name, f, a, n):
    # The finger definition's [actuation] range (docs/architecture.md §3.12), unless --range
    # gives another; 0-40 when neither does.
    lo, hi = DEFAULT_RANGE
    if f["u_min"] is not None and f["u_max"] is not None:
        lo, hi = float(f["u_min"]), float(f["u_max"])
    if a.range is not None:
        lo, hi = a.range
    D = derived(f)
    return {
        "type": "hello", "protocol": PROTOCOL, "name": name, "ts": a.ts,
        "input": {"min": lo, "max": hi, "rate": None, "safe": None,
                  "unit": "input units (joint torque gain * u, sim units)"},
        "output": {"unit": "cm",
                   "calibration": f"ΔR by the thesis formula, l = {D['l']!r}, d = {D['d']!r} "
                                  f"(sim units), X = {D['X']!r}; PyBullet {n} segments, "
                                  f"dt = {a.dt!r} s"},
        "channels": [f"q{i + 1}" for i in range(n)],
        "reproducible": True,
        "tip_force": True,
    }


def serve(session):
    """Answer softpid until close or end of file; returns the exit status."""
    for line in sys.stdin:
        msg = parse(line)
        kind = msg.get("type")
        if kind == "reset":
            session.reset(number(msg, "rest", allow_null=True))
        elif kind == "step":
            k = msg.get("k")
            if isinstance(k, bool) or not isinstance(k, int) or k < 0:
                raise PlantError(f"`step`: `k` must be a sample index, found {k!r}")
            if msg.get("tip_force") is not None:
                force = msg["tip_force"]
                if not (isinstance(force, list) and len(force) == 2
                        and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                and math.isfinite(x) for x in force)):
                    raise PlantError(f"`step`: `tip_force` must be [forward, up], found {force!r}")
                session.finger.set_tip_force(force)
            session.step(k, number(msg, "u"))
        elif kind == "close":
            # a simulator has nothing to bring to safety: the input is checked, not simulated
            if "u" in msg:
                number(msg, "u")
            send({"type": "bye"})
            return 0
        else:
            raise PlantError(f"unknown message type {kind!r} from softpid")
    return 0   # end of file: softpid is gone


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 epilog="protocol lines go to stdout, everything else to "
                                        "stderr (including this help)")
    ap.add_argument("--finger", default=str(DEFAULT_FINGER),
                    help="softpid finger TOML (default: assets/fingers/somo-finger.toml)")
    ap.add_argument("--ts", type=float, default=0.01, help="sample time, s (default 0.01)")
    ap.add_argument("--dt", type=float, default=1e-4,
                    help="physics step, s (default 1e-4; 1e-3 is unstable for N >= 10)")
    ap.add_argument("--settle", type=float, default=3.0,
                    help="seconds held at the rest input for a reset with a rest value, from "
                         "the straight finger (default 3.0)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a field of the finger TOML as softpid's --set does, e.g. "
                         "--set joints.friction=0.2 or --set 'tip.mass=0.01' (a TOML value; "
                         "softpid's plant cases send these), or a FINGER parameter after the "
                         "mapping, e.g. --set gravity=0 (tuples and per-joint lists as a,b,c); "
                         "repeatable")
    ap.add_argument("--range", metavar="LO,HI", default=None,
                    help="declared input range, instead of the TOML's actuation range "
                         "(default 0,40; PyBullet itself does not saturate, softpid clamps to "
                         "the declared range)")
    a = ap.parse_args(argv)
    session = None
    try:
        if a.range is not None:
            try:
                lo, hi = (float(x) for x in a.range.split(","))
            except ValueError:
                raise PlantError(f"--range {a.range}: expected LO,HI, e.g. 0,60") from None
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise PlantError(f"--range {a.range}: expected finite LO < HI")
            a.range = (lo, hi)
        for kv in a.set:
            if "=" not in kv:
                raise PlantError(f"--set {kv}: expected key=value")
        toml_sets = [kv for kv in a.set if "." in kv.split("=", 1)[0]]
        name, f = finger_from_toml(a.finger, toml_sets)
        for kv in a.set:
            if kv not in toml_sets:
                apply_override(f, kv)
        n = derived(f)["n"]
        if not (a.ts > 0 and a.dt > 0):
            raise PlantError("--ts and --dt must be positive")
        session = Session(f, a)
        send(hello(f"pybullet-{name}", f, a, n))
        return serve(session)
    except PlantError as e:
        print(f"pybullet_finger: {e}", file=sys.stderr)
        try:
            send({"type": "error", "message": str(e)})
        except OSError:
            pass
        return 2
    except BrokenPipeError:
        return 3   # softpid closed our stdout
    except Exception as e:  # noqa: BLE001 - report any fault to softpid, then fail
        print(f"pybullet_finger: {type(e).__name__}: {e}", file=sys.stderr)
        try:
            send({"type": "error", "message": f"pybullet plant: {type(e).__name__}: {e}"})
        except OSError:
            pass
        return 1
    finally:
        if session is not None:
            try:
                session.finger.close()
            except p.error:
                pass


if __name__ == "__main__":
    sys.exit(main())
