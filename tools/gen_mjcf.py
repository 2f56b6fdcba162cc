#!/usr/bin/env python3
"""Writes the MJCF test models of models/mjcf/ (dimensions in metres, angles in degrees
unless a model says otherwise). Run from the repository root: python3 tools/gen_mjcf.py"""
import math
import os

OUT = "models/mjcf"


def f(*v):
    return " ".join(f"{x:.15g}" for x in v)


def unit(v):
    n = math.sqrt(sum(x * x for x in v))
    return [x / n for x in v]


def rz(deg, v):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]


def write(name, text):
    with open(os.path.join(OUT, name), "w") as fh:
        fh.write(text)


# Four-bar (polycentric) knee: thigh welded to the world, crossed front and rear links,
# the shank on the front link, the rear link pinned to the shank by a connect.
write("knee_leg.xml", f"""<!-- Four-bar (polycentric) knee leg in the x-z plane: the thigh (welded to the world), a
     front and a rear link hinged on it (crossed), the shank hinged on the front link and
     pinned to the rear link by a connect (ball) equality; the foot is welded to the shank.
     mobility: 1. The same mechanism as urdf/knee_leg.urdf. -->
<mujoco model="knee_leg">
  <compiler angle="degree"/>
  <option><flag contact="disable" gravity="disable"/></option>
  <default><joint type="hinge" axis="0 1 0"/><geom type="capsule" size="0.01"/></default>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1" pos="0 0 -1"/>
    <body name="thigh">
      <geom fromto="0 0 0 0 0 -0.4"/>
      <body name="front_link" pos="0.02 0 -0.4">
        <joint name="front_hinge"/>
        <geom fromto="0 0 0 -0.03 0 -0.06"/>
        <body name="shank" pos="-0.03 0 -0.06">
          <joint name="shank_hinge"/>
          <geom fromto="0 0 0 0.025 0 -0.4"/>
          <body name="foot" pos="0.025 0 -0.42"><geom fromto="-0.03 0 0 0.1 0 0"/></body>
        </body>
      </body>
      <body name="rear_link" pos="-0.03 0 -0.43">
        <joint name="rear_hinge"/>
        <geom fromto="0 0 0 0.065 0 -0.05"/>
      </body>
    </body>
  </worldbody>
  <equality><connect name="knee_pin" body1="shank" body2="rear_link" anchor="0.045 0 -0.02"/></equality>
</mujoco>
""")

# Parallel gripper: two parallelogram four-bar fingers, the right drive mirroring the left
# one through a joint equality.
fingers = ""
for side, s in (("left", -1.0), ("right", 1.0)):
    a = (s * 0.02, 0.0, 0.0)
    b = (s * 0.035, 0.0, 0.005)
    l = (s * 0.01, 0.0, 0.06)
    fingers += f"""
    <body name="{side}_proximal" pos="{f(*a)}">
      <joint name="{side}_drive"/>
      <geom fromto="0 0 0 {f(*l)}"/>
      <body name="{side}_tip" pos="{f(*l)}">
        <joint name="{side}_tip_hinge"/>
        <geom fromto="0 0 0 0 0 0.04"/>
        <site name="{side}_tip_pin" pos="{f(b[0] - a[0], 0, b[2] - a[2])}"/>
      </body>
    </body>
    <body name="{side}_parallel" pos="{f(*b)}">
      <joint name="{side}_parallel_hinge"/>
      <geom fromto="0 0 0 {f(*l)}"/>
      <site name="{side}_parallel_pin" pos="{f(*l)}"/>
    </body>"""
write("parallel_gripper.xml", f"""<!-- Parallel gripper: each finger is a parallelogram four-bar (proximal and parallel links
     hinged on the palm, the fingertip hinged on the proximal link and pinned to the
     parallel one by a connect (by bodies on the left, by sites on the right); the right drive is coupled to the left one by a joint
     equality (right = -left). mobility: 1. -->
<mujoco model="parallel_gripper">
  <compiler angle="radian"/>
  <option><flag contact="disable" gravity="disable"/></option>
  <default><joint axis="0 1 0"/><geom type="capsule" size="0.004"/></default>
  <worldbody>
    <geom name="palm" type="box" size="0.05 0.01 0.005" pos="0 0 -0.006"/>{fingers}
  </worldbody>
  <equality>
    <connect name="left_pin" body1="left_tip" body2="left_parallel" anchor="-0.015 0 0.005"/>
    <connect name="right_pin" site1="right_tip_pin" site2="right_parallel_pin"/>
    <joint name="mirror" joint1="right_drive" joint2="left_drive" polycoef="0 -1 0 0 0"/>
  </equality>
</mujoco>
""")

# Delta robot: three arms on base hinges, each with two U-S rods (a universal joint as two
# hinges in one body; the ball is a connect to the platform, which has a free joint).
R, LA, LR, RP, D = 0.2, 0.2, 0.5, 0.05, 0.03
dx = RP - R - LA
h = math.sqrt(LR * LR - dx * dx)
u = [dx / LR, 0.0, -h / LR]
ax2 = [-u[2], 0.0, u[0]]
arms = ""
for i, phi in enumerate((0, 120, 240)):
    base = rz(phi, [R, 0.0, 0.0])
    rods = ""
    for k, side in ((D, "a"), (-D, "b")):
        rods += f"""
        <body name="rod{i + 1}{side}" pos="{f(LA, k, 0)}">
          <joint name="rod{i + 1}{side}_swing" axis="0 1 0"/>
          <joint name="rod{i + 1}{side}_tilt" axis="{f(*ax2)}"/>
          <geom fromto="0 0 0 {f(dx, 0, -h)}"/>
        </body>"""
    arms += f"""
    <body name="arm{i + 1}" pos="{f(*base)}" euler="0 0 {phi}">
      <joint name="arm{i + 1}_hinge" axis="0 1 0"/>
      <geom fromto="0 0 0 {f(LA, 0, 0)}"/>{rods}
    </body>"""
conns = ""
for i in range(3):
    for side in "ab":
        conns += f'\n    <connect name="ball{i + 1}{side}" body1="rod{i + 1}{side}" body2="platform" anchor="{f(dx, 0, -h)}"/>'
write("delta.xml", f"""<!-- Delta robot: three arms on base hinges, each carrying a parallelogram of two rods;
     a rod hangs from its arm by a universal joint (two hinges in one body) and holds the
     platform (a free body) by a connect (ball). base radius {R}, arm {LA}, rods {LR},
     platform radius {RP}, rod spacing {2 * D}. mobility: 3 (the platform translates). -->
<mujoco model="delta">
  <compiler angle="degree"/>
  <option><flag contact="disable" gravity="disable"/></option>
  <default><geom type="capsule" size="0.005"/></default>
  <worldbody>
    <geom name="base" type="cylinder" size="0.22 0.005" pos="0 0 0.01"/>{arms}
    <body name="platform" pos="0 0 {f(-h)}">
      <freejoint name="platform_free"/>
      <geom type="cylinder" size="{RP} 0.005"/>
    </body>
  </worldbody>
  <equality>{conns}
  </equality>
</mujoco>
""")

# RSSR: urdf/rssr.urdf's crank-rocker, with a ball joint at the crank tip and a connect at
# the rocker tip.
write("rssr.xml", """<!-- Spatial RSSR crank-rocker (urdf/rssr.urdf): crank 0.08 about z, rocker 0.2 about x
     through (0.3, 0.2, 0.15), the coupler on a ball joint at the crank tip and pinned to
     the rocker tip by a connect. mobility: 2 (the crank and the coupler's idle spin). -->
<mujoco model="rssr">
  <compiler angle="radian"/>
  <option><flag contact="disable" gravity="disable"/></option>
  <default><geom type="capsule" size="0.005"/></default>
  <worldbody>
    <geom name="ground" type="sphere" size="0.01"/>
    <body name="crank">
      <joint name="crank_joint" type="hinge" axis="0 0 1"/>
      <geom fromto="0 0 0 0.08 0 0"/>
      <body name="coupler" pos="0.08 0 0">
        <joint name="crank_ball" type="ball"/>
        <geom fromto="0 0 0 0.22 0.373205080756888 0.05"/>
      </body>
    </body>
    <body name="rocker" pos="0.3 0.2 0.15">
      <joint name="rocker_joint" type="hinge" axis="1 0 0"/>
      <geom fromto="0 0 0 0 0.173205080756888 -0.1"/>
    </body>
  </worldbody>
  <equality>
    <connect name="rocker_ball" body1="coupler" body2="rocker" anchor="0.22 0.373205080756888 0.05"/>
  </equality>
</mujoco>
""")

# 3-RRR spherical parallel manipulator: every axis through the centre C; legs 2 and 3 end
# in a pin (a hinge) welded to the platform.
C = (0.0, 0.0, 0.3)
U = unit([math.sin(math.radians(50)), 0.0, -math.cos(math.radians(50))])
V = unit([0.3, 0.8, 0.5])
W = unit([-0.2, 0.6, 0.9])
legs = ""
for i in range(3):
    ui, vi, wi = rz(120 * i, U), rz(120 * i, V), rz(120 * i, W)
    last = (f"""<body name="platform">
            <joint name="leg1_top" axis="{f(*wi)}"/>
            <geom type="sphere" size="0.02" pos="0 0 0.05"/>
            <site name="platform_pin3"/>
          </body>""" if i == 0 else f"""<body name="pin{i + 1}">
            <joint name="leg{i + 1}_top" axis="{f(*wi)}"/>
            <inertial pos="0 0 0" mass="0.001" diaginertia="1e-7 1e-7 1e-7"/>
            <site name="pin{i + 1}_site"/>
          </body>""")
    legs += f"""
    <body name="proximal{i + 1}" pos="{f(*C)}">
      <joint name="leg{i + 1}_base" axis="{f(*ui)}"/>
      <geom fromto="{f(*[0.1 * x for x in ui])} {f(*[0.1 * x for x in vi])}"/>
      <body name="distal{i + 1}">
        <joint name="leg{i + 1}_middle" axis="{f(*vi)}"/>
        <geom fromto="{f(*[0.1 * x for x in vi])} {f(*[0.1 * x for x in wi])}"/>
          {last}
      </body>
    </body>"""
write("spherical_3rrr.xml", f"""<!-- 3-RRR spherical parallel manipulator: three legs of two links, all nine hinge axes
     through the centre (0, 0, 0.3); leg 1 carries the platform, legs 2 and 3 end in a pin
     hinged on the distal link and welded to the platform (a revolute closure; leg 3's weld
     by sites). mobility: 3
     (the platform turns about the centre). -->
<mujoco model="spherical_3rrr">
  <compiler angle="radian"/>
  <option><flag contact="disable" gravity="disable"/></option>
  <default><joint type="hinge"/><geom type="capsule" size="0.004"/></default>
  <worldbody>
    <geom name="base" type="cylinder" size="0.1 0.005"/>{legs}
  </worldbody>
  <equality>
    <weld name="leg2_pin" body1="pin2" body2="platform"/>
    <weld name="leg3_pin" site1="pin3_site" site2="platform_pin3"/>
  </equality>
</mujoco>
""")

# Stewart platform (hexapod): six legs from base anchors B_i (radius RB, pairs 2*DB apart
# in angle about 0, 120, 240 deg) to platform anchors P_i (radius RPL at height H, pairs
# about 60, 180, 300 deg). Each leg is a lower body on the base (a universal joint: two
# hinges perpendicular to the leg, or a ball for the S-P-S variant), an upper body sliding
# along the leg (the actuator), and a connect (ball) to the platform, a free body.
RB, DB, RPL, DP, H = 0.5, 15.0, 0.3, 10.0, 0.8


def stewart(name, lower, comment, mobility):
    legs, conns = "", ""
    for i in range(6):
        k, sign = divmod(i, 2)
        sign = 1 if sign else -1
        b = rz(120 * k + sign * DB, [RB, 0.0, 0.0])
        # platform anchor: the neighbour pair about 60 deg, so that the legs incline
        p = rz(120 * k + 60 * sign + (-sign) * DP, [RPL, 0.0, 0.0])
        p = [p[0], p[1], H]
        d = [p[j] - b[j] for j in range(3)]
        length = math.sqrt(sum(x * x for x in d))
        u = unit(d)
        a1 = unit([-u[1], u[0], 0.0])  # z x u: horizontal, perpendicular to the leg
        a2 = [u[1] * a1[2] - u[2] * a1[1], u[2] * a1[0] - u[0] * a1[2], u[0] * a1[1] - u[1] * a1[0]]
        if lower == "u":
            joints = (f'<joint name="leg{i + 1}_swing" axis="{f(*a1)}"/>\n'
                      f'      <joint name="leg{i + 1}_tilt" axis="{f(*a2)}"/>')
        else:
            joints = f'<joint name="leg{i + 1}_ball" type="ball"/>'
        half = [0.5 * length * x for x in u]
        top = [length * x for x in u]
        legs += f"""
    <body name="leg{i + 1}_lower" pos="{f(*b)}">
      {joints}
      <geom fromto="0 0 0 {f(*half)}"/>
      <body name="leg{i + 1}_upper">
        <joint name="leg{i + 1}_slide" type="slide" axis="{f(*u)}"/>
        <geom fromto="{f(*half)} {f(*top)}" size="0.004"/>
      </body>
    </body>"""
        conns += (f'\n    <connect name="leg{i + 1}_top" body1="leg{i + 1}_upper" body2="platform" '
                  f'anchor="{f(*top)}"/>')
    write(name, f"""<!-- {comment}
     base radius {RB}, platform radius {RPL} at height {H}; leg pairs {2 * DB} deg apart on
     the base, {2 * DP} deg on the platform. mobility: {mobility} -->
<mujoco model="{name[:-4]}">
  <compiler angle="degree"/>
  <option><flag contact="disable" gravity="disable"/></option>
  <default><geom type="capsule" size="0.006"/></default>
  <worldbody>
    <geom name="base" type="cylinder" size="0.55 0.005" pos="0 0 -0.01"/>{legs}
    <body name="platform" pos="0 0 {f(H)}">
      <freejoint name="platform_free"/>
      <geom type="cylinder" size="{RPL} 0.005"/>
    </body>
  </worldbody>
  <equality>{conns}
  </equality>
</mujoco>
""")


stewart("stewart.xml", "u",
        "Stewart platform (6-UPS hexapod): each leg a universal joint on the base (two hinges\n"
        "     in one body), a slide along the leg (the actuator) and a connect (ball) to the\n"
        "     platform, a free body. The platform's six freedoms are the six leg lengths.",
        "6 (the platform's six freedoms)")
stewart("stewart_sps.xml", "s",
        "Stewart platform with S-P-S legs (a ball joint on the base): each leg also spins\n"
        "     idly about its own line, which the leg lengths do not fix.",
        "12 (the platform's six freedoms and six idle leg spins)")
