"""Krock in PyBullet: physics settings, measured body geometry and a walking controller.

The rest of the pipeline sees only `configure_physics` and `Krock` (reset at a pose,
hold, step, read pose), and sim.body's measurements of the body; joint names stay inside
this module.

Gait: a lateral-sequence walk (LH, LF, RH, RF a quarter cycle apart, duty factor 0.75)
at 0.8 Hz. Each foot follows a path in its girdle's frame (straight back in stance, a
lifted arc forward in swing) that closed-form inverse kinematics turns into pitch, yaw
and knee angles (the roll joint is redundant for a point foot and stays at 0). The two
spine joints run a yaw wave phased so that each girdle swings its stance shoulder back,
which lengthens the stride as in a salamander. Stride and spine amplitude ramp in over
the first stride, and a small heading correction lengthens one side's strides.
"""

from __future__ import annotations

import functools
import math
from importlib import resources
from pathlib import Path

import numpy as np

from krocktrav.errors import KrockError, MissingFileError

PHYSICS_DT = 1.0 / 150.0
CONTROL_EVERY = 3  # physics steps per controller update (50 Hz)
SOLVER_ITERATIONS = 10
# PyBullet applies the position gain per physics step: 0.12 at 1/150 s gives the servo
# stiffness the default 0.1 gave at 1/200 s (robot tests and calibration unchanged).
SERVO_KP = 0.12
# Only penetrating contacts become solver rows: a foot on a heightfield otherwise brings
# 1-2 zero-force points on neighbouring triangles (a third of the step's cost).
CONTACT_PROCESSING_THRESHOLD = 0.0

UPPER = 0.147
LOWER = 0.132
FOOT_R = 0.02
STRIDE_HZ = 0.8
DUTY = 0.75
LEGS = ("lf", "rf", "lh", "rh")
# Lateral-sequence walk: phase offset of each leg's stance start.
LEG_OFFSET = {"lh": 0.0, "lf": 0.25, "rh": 0.5, "rf": 0.75}
SIDE = {"lf": 1.0, "rf": -1.0, "lh": 1.0, "rh": -1.0}

# Body height configurations: foot depth below the hip (m), foot lateral offset from
# the hip (m), stride length in the girdle frame (m), swing lift (m), spine amplitude (rad).
GAITS: dict[str, dict[str, float]] = {
    "low": {"depth": 0.09, "lateral": 0.19, "stride": 0.18, "lift": 0.08, "spine": 0.42},
    "normal": {"depth": 0.17, "lateral": 0.15, "stride": 0.18, "lift": 0.08, "spine": 0.42},
    "high": {"depth": 0.20, "lateral": 0.11, "stride": 0.18, "lift": 0.08, "spine": 0.42},
}
SPINE_PHASE = 0.0  # extra phase (cycles) of the spine wave, tuned on flat ground
HEADING_GAIN = 1.0  # stride change per radian of heading error
HEADING_KI = 0.5  # stride change per radian-second of heading error
TURN_MAX = 0.3  # largest relative stride change for steering
HEADING_TAU = 0.3  # s, low-pass of the heading error
MAX_FORCE = 8.0  # N*m, servo torque
MAX_VELOCITY = 6.6  # rad/s, servo no-load speed

DEFAULT_URDF = "robots/krock/krock.urdf"
BODY_LINKS = ("front_girdle", "trunk", "hind_girdle")  # the head is a shape of the first


def resolve_urdf(urdf_path: str | Path) -> Path:
    """The URDF file: the path as given (relative to the working directory), else the
    package's copy of the project's robots/ folder (package data, so a wheel has it too)."""
    p = Path(urdf_path)
    if p.is_file():
        return p
    if not p.is_absolute():
        packaged = resources.files("krocktrav") / p.as_posix()
        if packaged.is_file():
            return Path(str(packaged))
    raise MissingFileError(
        f"robot.urdf: {urdf_path} does not exist (a relative path is looked up in the "
        "working directory, then in the package's robots/ folder)"
    )


def _resolve(urdf_path: str | Path) -> str:
    return str(resolve_urdf(urdf_path))


def configure_physics(client) -> dict:
    """Set gravity, timestep and solver on a BulletClient; return the settings."""
    settings = {
        "gravity": [0.0, 0.0, -9.81],
        "timestep_s": PHYSICS_DT,
        "num_solver_iterations": SOLVER_ITERATIONS,
        "num_sub_steps": 0,
        "deterministic_overlapping_pairs": 1,
        "control_period_s": PHYSICS_DT * CONTROL_EVERY,
        "stride_hz": STRIDE_HZ,
        "servo_position_gain": SERVO_KP,
        "contact_processing_threshold_m": CONTACT_PROCESSING_THRESHOLD,
    }
    client.setGravity(*settings["gravity"])
    client.setPhysicsEngineParameter(
        fixedTimeStep=PHYSICS_DT,
        numSolverIterations=SOLVER_ITERATIONS,
        numSubSteps=0,
        deterministicOverlappingPairs=1,
    )
    return settings


def leg_ik(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Pitch, yaw, knee angles (rows) that put a left foot at (x, y, z) from its hip.

    Zero pose: upper leg along +y, lower leg straight down. foot = Rx(p) Rz(q) [(0, L1, 0)
    + Rx(k) (0, 0, -L2)]; right legs use mirrored axes, so the same angles mirror them.
    """
    d2 = x * x + y * y + z * z
    sk = np.clip((d2 - UPPER**2 - LOWER**2) / (2 * UPPER * LOWER), -1.0, 1.0)
    k = np.arcsin(sk)
    a = UPPER + LOWER * sk
    b = -LOWER * np.cos(k)
    q = np.arcsin(np.clip(-x / a, -1.0, 1.0))
    c = a * np.cos(q)
    p = np.arctan2(z, y) - np.arctan2(b, c)
    return np.stack([p, q, k])


def _rotate(q, v: np.ndarray) -> np.ndarray:
    """Rotate vector v by the unit quaternion q = (x, y, z, w)."""
    # v' = v + w t + u x t with t = 2 u x v, in plain floats: called at every logged pose.
    x, y, z, w = q
    vx, vy, vz = v
    tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
    return np.array(
        [
            vx + w * tx + y * tz - z * ty,
            vy + w * ty + z * tx - x * tz,
            vz + w * tz + x * ty - y * tx,
        ]
    )


def _clip(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


class Krock:
    """The Krock robot in one BulletClient with its gait controller."""

    def __init__(self, client, urdf_path: str | Path = DEFAULT_URDF, gait: str = "normal"):
        if gait not in GAITS:
            raise KrockError(f"gait must be one of {sorted(GAITS)}, got {gait!r}")
        self.client = client
        self.gait = gait
        self.params = dict(GAITS[gait])
        self.body = client.loadURDF(
            _resolve(urdf_path), [0, 0, 1], flags=client.URDF_USE_INERTIA_FROM_FILE
        )
        n = client.getNumJoints(self.body)
        info = [client.getJointInfo(self.body, j) for j in range(n)]
        idx = {i[1].decode(): i[0] for i in info}
        self.link_index = {i[12].decode(): i[0] for i in info}
        self.joint_names = [i[1].decode() for i in info if i[2] != client.JOINT_FIXED]
        self.joint_ids = [idx[nm] for nm in self.joint_names]
        col = {nm: k for k, nm in enumerate(self.joint_names)}
        # Column of each leg joint in the command vector, shape (3 angles, 4 legs).
        self._leg_cols = np.array(
            [[col[f"{leg}_{j}"] for leg in LEGS] for j in ("pitch", "yaw", "knee")]
        )
        self._spine_cols = (col["spine_front"], col["spine_hind"])
        self._hind = self.link_index["hind_girdle"]
        # Per leg: phase offset, side, and the command columns of pitch, yaw and knee.
        self._legs = [
            (LEG_OFFSET[leg], SIDE[leg], *(int(c) for c in self._leg_cols[:, i]))
            for i, leg in enumerate(LEGS)
        ]
        self._nj = len(self.joint_ids)
        for j in range(-1, n):
            client.changeDynamics(
                self.body,
                j,
                linearDamping=0.0,
                angularDamping=0.0,
                contactProcessingThreshold=CONTACT_PROCESSING_THRESHOLD,
            )
        # PyBullet's base position is that of its centre of mass; the pose reference is
        # the front girdle's frame origin, an offset away (the head shifts the COM).
        self._com_offset = np.array(client.getDynamicsInfo(self.body, -1)[3])
        self._com_l = tuple(float(v) for v in self._com_offset)
        # Raw pybullet calls with the client id: BulletClient's per-call wrapper costs
        # about as much as a controller update.
        import pybullet

        cid = client._client
        self._step_sim = functools.partial(pybullet.stepSimulation, physicsClientId=cid)
        self._motors = functools.partial(
            pybullet.setJointMotorControlArray,
            self.body,
            self.joint_ids,
            pybullet.POSITION_CONTROL,
            forces=[MAX_FORCE] * self._nj,
            positionGains=[SERVO_KP] * self._nj,
            velocityGains=[1.0] * self._nj,
            physicsClientId=cid,
        )
        self._joint_states = functools.partial(
            pybullet.getJointStates, self.body, self.joint_ids, physicsClientId=cid
        )
        self._euler = pybullet.getEulerFromQuaternion
        self._quat = pybullet.getQuaternionFromEuler
        self._base_state = functools.partial(
            pybullet.getBasePositionAndOrientation, self.body, physicsClientId=cid
        )
        self._link_pos = functools.partial(
            pybullet.getLinkState, self.body, self._hind, physicsClientId=cid
        )
        self.standing_height_m = float(self.params["depth"] + FOOT_R)
        self._stand = self._targets(0.0, 0.0, 0.0)
        self._q_cmd = list(self._stand)
        self._cache_at = -1  # physics step of the cached body state
        self._cache: tuple = ()
        self._walk_steps = 0
        self._steps = 0
        self._yaw0 = 0.0
        self._heading_err = 0.0
        self._heading_int = 0.0

    # -- controller: plain floats, called at 50 Hz (numpy on 4-element arrays cost
    # three times as much as the arithmetic) ---------------------------------------
    def _targets(self, t: float, amp: float, turn: float) -> list[float]:
        """Joint targets at gait time t with stride/spine amplitude `amp` in [0, 1]: the
        foot paths of the module docstring through the closed-form IK of `leg_ik`."""
        pr = self.params
        stride0, lift0 = pr["stride"] * amp, pr["lift"] * amp
        y, depth = pr["lateral"], pr["depth"]
        turn = _clip(turn, -TURN_MAX, TURN_MAX)
        q = [0.0] * self._nj
        cycles = STRIDE_HZ * t
        for off, side, cp, cq, ck in self._legs:
            s = (cycles - off) % 1.0
            # Heading correction: the side to turn away from takes longer strides.
            stride = stride0 * (1.0 + turn * side)
            if s < DUTY:  # stance: straight back
                x, z = (0.5 - s / DUTY) * stride, -depth
            else:  # swing: a lifted arc forward
                u = (s - DUTY) / (1.0 - DUTY)
                x = -0.5 * math.cos(math.pi * u) * stride
                z = -depth + lift0 * math.sin(math.pi * u)
            sk = _clip((x * x + y * y + z * z - UPPER**2 - LOWER**2) / (2 * UPPER * LOWER), -1, 1)
            k = math.asin(sk)
            a = UPPER + LOWER * sk
            qq = math.asin(_clip(-x / a, -1.0, 1.0))
            q[cp] = math.atan2(z, y) - math.atan2(-LOWER * math.cos(k), a * math.cos(qq))
            q[cq], q[ck] = qq, k
        # Spine: girdle yaw relative to the trunk peaks in speed mid-stance of its left leg.
        ph = 2 * math.pi * (cycles - DUTY / 2 + SPINE_PHASE)
        sa = pr["spine"] * amp
        q[self._spine_cols[0]] = -sa * math.sin(ph - 2 * math.pi * LEG_OFFSET["lf"])
        q[self._spine_cols[1]] = sa * math.sin(ph - 2 * math.pi * LEG_OFFSET["lh"])
        return q

    def _state(self) -> tuple:
        """(front girdle COM position, orientation, hind girdle position) of the current
        physics state, read once per state: pose and heading control share it."""
        if self._cache_at != self._steps:
            pos, orn = self._base_state()
            self._cache = (pos, orn, self._link_pos()[0])
            self._cache_at = self._steps
        return self._cache

    def _heading(self) -> float:
        """Yaw of the hind-to-front girdle line: the spine wave swings each girdle by tens
        of degrees, this line much less."""
        front, _, hind = self._state()
        return math.atan2(front[1] - hind[1], front[0] - hind[0])

    # -- interface ------------------------------------------------------------------
    def reset(self, x: float, y: float, yaw: float, z: float) -> None:
        c = self.client
        orn = c.getQuaternionFromEuler([0.0, 0.0, yaw])
        com = np.array([x, y, z]) + _rotate(orn, self._com_offset)
        c.resetBasePositionAndOrientation(self.body, com.tolist(), orn)
        c.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0])
        for j, q in zip(self.joint_ids, self._stand, strict=True):
            c.resetJointState(self.body, j, float(q), 0.0)
        self._q_cmd = list(self._stand)
        self._motors(targetPositions=self._q_cmd)
        self._cache_at = -1
        self._walk_steps = 0
        self._steps = 0
        self._yaw0 = float(yaw)
        self._heading_err = 0.0
        self._heading_int = 0.0

    def _advance(self, seconds: float, walk: bool) -> None:
        n = int(round(seconds / PHYSICS_DT))
        if n < 0 or abs(n * PHYSICS_DT - seconds) > 1e-9:
            raise KrockError(f"{seconds} s is not a multiple of the {PHYSICS_DT} s timestep")
        dtc = PHYSICS_DT * CONTROL_EVERY
        max_dq = MAX_VELOCITY * dtc
        i_max = TURN_MAX / HEADING_KI
        step_sim, motors, qc = self._step_sim, self._motors, self._q_cmd
        for _ in range(n):
            if self._steps % CONTROL_EVERY == 0:
                if walk:
                    t = self._walk_steps * PHYSICS_DT
                    err = (self._heading() - self._yaw0 + math.pi) % (2 * math.pi) - math.pi
                    # PI on heading: the gait's left/right asymmetry is a steady bias.
                    self._heading_err += (err - self._heading_err) * dtc / HEADING_TAU
                    self._heading_int = _clip(self._heading_int + err * dtc, -i_max, i_max)
                    turn = HEADING_GAIN * self._heading_err + HEADING_KI * self._heading_int
                    u = _clip(t * STRIDE_HZ, 0.0, 1.0)  # ramp-in over the first stride
                    target = self._targets(t + dtc, 0.5 - 0.5 * math.cos(math.pi * u), turn)
                else:
                    target = self._stand
                # PyBullet's array motor call ignores velocity limits: rate-limit the
                # targets to the servo's speed instead.
                for i in range(self._nj):
                    qc[i] += _clip(target[i] - qc[i], -max_dq, max_dq)
                motors(targetPositions=qc)
            step_sim()
            self._steps += 1
            if walk:
                self._walk_steps += 1

    def snapshot(self) -> tuple:
        """The whole state, the physics' and the controller's, for `restore` (free it with
        `forget`): a walk can branch here and come back."""
        return (
            self.client.saveState(),
            list(self._q_cmd),
            self._walk_steps,
            self._steps,
            self._yaw0,
            self._heading_err,
            self._heading_int,
        )

    def restore(self, snap: tuple) -> None:
        sid, q_cmd, self._walk_steps, self._steps, self._yaw0, err, integral = snap
        self._heading_err, self._heading_int = err, integral
        self.client.restoreState(sid)
        self._q_cmd[:] = q_cmd
        self._cache_at = -1

    def forget(self, snap: tuple) -> None:
        self.client.removeState(snap[0])

    def shift_gait(self, seconds: float) -> None:
        """Move the gait clock by `seconds` (rounded to the physics step; never before the
        walk's start): the legs then chase targets of another phase of the stride."""
        self._walk_steps = max(0, self._walk_steps + int(round(seconds / PHYSICS_DT)))

    def displace(self, dx: float, dy: float, dyaw: float) -> None:
        """Move the whole robot rigidly, joints and velocities kept: turned by dyaw about
        the vertical through its pose reference (the front girdle), then by (dx, dy)."""
        c = self.client
        ref, _, _ = self.pose_floats()
        com, orn = c.getBasePositionAndOrientation(self.body)
        lin, ang = c.getBaseVelocity(self.body)
        cs, sn = math.cos(dyaw), math.sin(dyaw)

        def turn(v):
            return (cs * v[0] - sn * v[1], sn * v[0] + cs * v[1], v[2])

        rx, ry, _ = turn((com[0] - ref[0], com[1] - ref[1], 0.0))
        new_com = (ref[0] + rx + dx, ref[1] + ry + dy, com[2])
        new_orn = c.multiplyTransforms(
            (0, 0, 0), c.getQuaternionFromEuler((0, 0, dyaw)), (0, 0, 0), orn
        )[1]
        c.resetBasePositionAndOrientation(self.body, new_com, new_orn)
        c.resetBaseVelocity(self.body, turn(lin), turn(ang))
        self._cache_at = -1

    def set_heading(self, yaw: float) -> None:
        """Change the heading the controller steers to while walking (path following).

        The PI state is kept: its integral holds the gait's steady left/right bias, which a
        new target does not change. The gait turns by lengthening one side's strides (at
        most TURN_MAX), so a large change is an arc, never a turn in place."""
        self._yaw0 = float(yaw)

    @property
    def heading_target(self) -> float:
        return self._yaw0

    @property
    def t(self) -> float:
        """Gait clock (s): simulated walking time since the last reset."""
        return self._walk_steps * PHYSICS_DT

    def hold(self, seconds: float) -> None:
        self._advance(seconds, walk=False)

    def step(self, seconds: float) -> None:
        self._advance(seconds, walk=True)

    def pose_floats(self) -> tuple[tuple, tuple, float]:
        """`pose()` as plain tuples, plus the tilt (rad): the angle between the front
        girdle's up axis and world z, which catches a fall in roll and in pitch alike."""
        pos, orn, hind = self._state()
        roll, pitch, _ = self._euler(orn)
        body = self._quat((roll, pitch, math.atan2(pos[1] - hind[1], pos[0] - hind[0])))
        x, y, z, w = orn
        vx, vy, vz = self._com_l
        tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
        ref = (
            pos[0] - (vx + w * tx + y * tz - z * ty),
            pos[1] - (vy + w * ty + z * tx - x * tz),
            pos[2] - (vz + w * tz + x * ty - y * tx),
        )
        return ref, body, tilt_float(x, y)

    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Front girdle position; orientation with the front girdle's roll and pitch and the
        yaw of the body axis (hind-to-front girdle line). The girdle's own yaw swings about
        +-17 deg with the spine wave, which would rotate patches and shrink advancement."""
        ref, body, _ = self.pose_floats()
        return np.array(ref), np.array(body)

    def joint_lists(self) -> tuple[list[float], list[float]]:
        """Joint positions (rad) and velocities (rad/s), in `joint_names` order."""
        st = self._joint_states()
        return [s[0] for s in st], [s[1] for s in st]

    def joint_state(self) -> tuple[list[str], np.ndarray, np.ndarray]:
        p, v = self.joint_lists()
        return list(self.joint_names), np.array(p), np.array(v)


# -- measurements used downstream (kept apart from the controller) -----------------------


def tilt(quat) -> np.ndarray:
    """Angle (rad) between the body's up axis and world z, for xyzw quaternions (..., 4).

    Pitch and roll alike fire it: an Euler-angle test misses a backward tip-over (pitch
    from arcsin stays within +-pi/2). Yaw does not enter: R[2, 2] = 1 - 2 (x^2 + y^2).
    The simulator's flip test (`tilt_float`, per step) and the probe's use the same formula.
    (Cleaning labels flips from the logged roll and pitch instead,
    `krocktrav.data.advancement.tilt`: equal in exact arithmetic, not to the last bit.)
    """
    q = np.asarray(quat, np.float64)
    x, y = q[..., 0], q[..., 1]
    return np.arccos(np.clip(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0))


def tilt_float(x: float, y: float) -> float:
    """`tilt` of one quaternion from its x and y, in plain floats for the simulation loop
    (no numpy call per step); the same operations, so the same bits."""
    return math.acos(_clip(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0))
