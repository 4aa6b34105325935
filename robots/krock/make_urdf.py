"""Write krock.urdf from the reference robot's numbers (see README.md for the sources).

Run `python robots/krock/make_urdf.py` after changing a number here; the URDF is committed
so that nothing else needs this script. Inertias are computed from each link's shape and
mass, so geometry and dynamics cannot drift apart.
"""

from __future__ import annotations

from pathlib import Path

# Body chain along x (metres); the front girdle is the base and the pose reference point.
HEAD_TIP = 0.14  # head tip ahead of the front girdle
SPINE_FRONT = 0.05  # front girdle -> front spine joint
TRUNK = 0.246  # front spine joint -> hind spine joint
SPINE_HIND = 0.05  # hind spine joint -> hind girdle
HIP_Y = 0.0905  # hip off the midline
UPPER = 0.147  # yaw axis -> roll/knee (upper leg)
LOWER = 0.132  # knee -> foot centre (lower leg)
FOOT_R = 0.02

MASS = {
    "girdle": 0.634,
    "trunk": 0.909,
    "head": 0.2,
    "pitch": 0.14,  # shoulder servo block after the pitch joint
    "upper": 0.16,
    "roll": 0.14,  # elbow servo block after the roll joint
    "lower": 0.10,
}
FOOT_FRICTION = 0.5
# Dynamixel MX-106 class servo: ~8 N*m usable torque, ~6.6 rad/s no-load speed.
EFFORT = 8.0
VELOCITY = 6.6

GIRDLE_BOX = (0.09, 0.13, 0.06)
TRUNK_BOX = (0.20, 0.09, 0.055)
HEAD_BOX = (0.10, 0.08, 0.05)
SERVO_BOX = (0.045, 0.035, 0.035)

LEGS = {  # name: (girdle, side sign)
    "lf": ("front_girdle", 1.0),
    "rf": ("front_girdle", -1.0),
    "lh": ("hind_girdle", 1.0),
    "rh": ("hind_girdle", -1.0),
}


def box_inertia(m: float, size: tuple[float, float, float]) -> tuple[float, float, float]:
    x, y, z = size
    return (m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12)


def f(v: float) -> str:
    return f"{v:.6g}"


def vec(*v: float) -> str:
    return " ".join(f(x) for x in v)


def inertial(m: float, xyz: tuple[float, float, float], diag: tuple[float, float, float]) -> str:
    return (
        f'    <inertial><origin xyz="{vec(*xyz)}"/><mass value="{f(m)}"/>'
        f'<inertia ixx="{f(diag[0])}" iyy="{f(diag[1])}" izz="{f(diag[2])}" '
        'ixy="0" ixz="0" iyz="0"/></inertial>\n'
    )


def geom(kind: str, shape: str, xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0), mat: str = "") -> str:
    m = f'<material name="{mat}"/>' if (kind == "visual" and mat) else ""
    return (
        f'    <{kind}><origin xyz="{vec(*xyz)}" rpy="{vec(*rpy)}"/>'
        f"<geometry>{shape}</geometry>{m}</{kind}>\n"
    )


def box(size) -> str:
    return f'<box size="{vec(*size)}"/>'


def link(name: str, body: str, friction: float | None = None) -> str:
    c = ""
    if friction is not None:
        c = f'    <contact><lateral_friction value="{f(friction)}"/></contact>\n'
    return f'  <link name="{name}">\n{body}{c}  </link>\n'


def joint(name, kind, parent, child, xyz, axis=None, lower=0.0, upper=0.0) -> str:
    s = f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
    s += f'<origin xyz="{vec(*xyz)}"/>'
    if axis is not None:
        s += f'<axis xyz="{vec(*axis)}"/>'
        s += (
            f'<limit lower="{f(lower)}" upper="{f(upper)}" effort="{f(EFFORT)}" '
            f'velocity="{f(VELOCITY)}"/><dynamics damping="0.05" friction="0.0"/>'
        )
    return s + "</joint>\n"


def build() -> str:
    out = ['<?xml version="1.0"?>\n<robot name="krock">\n']
    for name, rgba in [
        ("body", "0.15 0.45 0.25 1"),
        ("leg", "0.85 0.85 0.8 1"),
        ("servo", "0.1 0.1 0.1 1"),
        ("head", "0.1 0.3 0.15 1"),
    ]:
        out.append(f'  <material name="{name}"><color rgba="{rgba}"/></material>\n')

    g = MASS["girdle"]
    hm = MASS["head"]
    hx = HEAD_TIP - HEAD_BOX[0] / 2
    # The head is a second shape of the front girdle link rather than a link on a fixed
    # joint: one link fewer for the solver. Inertia: both boxes about their common COM.
    com = hm * hx / (g + hm)
    gi = box_inertia(g, GIRDLE_BOX)
    hi = box_inertia(hm, HEAD_BOX)
    dg, dh = com, hx - com
    front_i = (
        gi[0] + hi[0],
        gi[1] + hi[1] + g * dg * dg + hm * dh * dh,
        gi[2] + hi[2] + g * dg * dg + hm * dh * dh,
    )
    out.append(
        link(
            "front_girdle",
            inertial(g + hm, (com, 0, 0), front_i)
            + geom("visual", box(GIRDLE_BOX), mat="body")
            + geom("collision", box(GIRDLE_BOX))
            + geom("visual", box(HEAD_BOX), (hx, 0, 0), mat="head")
            + geom("collision", box(HEAD_BOX), (hx, 0, 0)),
        )
    )
    out.append(
        link(
            "hind_girdle",
            inertial(g, (0, 0, 0), gi)
            + geom("visual", box(GIRDLE_BOX), mat="body")
            + geom("collision", box(GIRDLE_BOX)),
        )
    )
    t = MASS["trunk"]
    tc = (-TRUNK / 2, 0, 0)
    out.append(
        link(
            "trunk",
            inertial(t, tc, box_inertia(t, TRUNK_BOX))
            + geom("visual", box(TRUNK_BOX), tc, mat="body")
            + geom("collision", box(TRUNK_BOX), tc),
        )
    )
    out.append(
        joint(
            "spine_front",
            "revolute",
            "front_girdle",
            "trunk",
            (-SPINE_FRONT, 0, 0),
            (0, 0, 1),
            -0.8,
            0.8,
        )
    )
    out.append(
        joint(
            "spine_hind",
            "revolute",
            "trunk",
            "hind_girdle",
            (-TRUNK - SPINE_HIND, 0, 0),
            (0, 0, 1),
            -0.8,
            0.8,
        )
    )

    for leg, (gname, s) in LEGS.items():
        # Axes of the right legs are mirrored so that equal angles give mirrored poses.
        ax_x = (s, 0, 0)
        ax_z = (0, 0, s)
        sb = MASS["pitch"]
        out.append(
            link(
                f"{leg}_shoulder",
                inertial(sb, (0, 0, 0), box_inertia(sb, SERVO_BOX))
                + geom("visual", box(SERVO_BOX), mat="servo"),
            )
        )
        out.append(
            joint(
                f"{leg}_pitch",
                "revolute",
                gname,
                f"{leg}_shoulder",
                (0, s * HIP_Y, 0),
                ax_x,
                -1.3,
                1.3,
            )
        )
        m = MASS["upper"]
        r = 0.018
        ic = (0, s * UPPER / 2, 0)
        ia = m * r * r / 2
        ip = m * (3 * r * r + UPPER * UPPER) / 12
        out.append(
            link(
                f"{leg}_upper",
                inertial(m, ic, (ip, ia, ip))
                + geom(
                    "visual",
                    f'<cylinder radius="{f(r)}" length="{f(UPPER)}"/>',
                    ic,
                    (1.5708, 0, 0),
                    mat="leg",
                )
                + geom(
                    "collision",
                    f'<capsule radius="{f(r)}" length="{f(UPPER - 2 * r - 0.03)}"/>',
                    ic,
                    (1.5708, 0, 0),
                ),
            )
        )
        out.append(
            joint(
                f"{leg}_yaw",
                "revolute",
                f"{leg}_shoulder",
                f"{leg}_upper",
                (0, 0, 0),
                ax_z,
                -1.4,
                1.4,
            )
        )
        m = MASS["roll"]
        out.append(
            link(
                f"{leg}_elbow",
                inertial(m, (0, 0, 0), box_inertia(m, SERVO_BOX))
                + geom("visual", box(SERVO_BOX), mat="servo"),
            )
        )
        # Roll turns about the upper leg's own axis (y for both sides: mirrored rule).
        out.append(
            joint(
                f"{leg}_roll",
                "revolute",
                f"{leg}_upper",
                f"{leg}_elbow",
                (0, s * UPPER, 0),
                (0, 1, 0),
                -1.0,
                1.0,
            )
        )
        m = MASS["lower"]
        r = 0.014
        lc = (0, 0, -LOWER / 2)
        ia = m * r * r / 2
        ip = m * (3 * r * r + LOWER * LOWER) / 12
        out.append(
            link(
                f"{leg}_lower",
                inertial(m, lc, (ip, ip, ia))
                + geom("visual", f'<cylinder radius="{f(r)}" length="{f(LOWER)}"/>', lc, mat="leg")
                + geom("visual", f'<sphere radius="{f(FOOT_R)}"/>', (0, 0, -LOWER), mat="servo")
                + geom(
                    "collision",
                    f'<capsule radius="{f(r)}" length="{f(LOWER - 2 * r - 0.04)}"/>',
                    (0, 0, -LOWER / 2 + 0.01),
                )
                + geom("collision", f'<sphere radius="{f(FOOT_R)}"/>', (0, 0, -LOWER)),
                friction=FOOT_FRICTION,
            )
        )
        out.append(
            joint(
                f"{leg}_knee",
                "revolute",
                f"{leg}_elbow",
                f"{leg}_lower",
                (0, 0, 0),
                ax_x,
                -1.3,
                1.5,
            )
        )
    out.append("</robot>\n")
    return "".join(out)


if __name__ == "__main__":
    p = Path(__file__).with_name("krock.urdf")
    p.write_text(build())
    print(f"wrote {p}")
