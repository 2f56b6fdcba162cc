#!/usr/bin/env python3
"""Generates the closed-chain URDFs in urdf/ (python3 stdlib only).

Every mechanism is described by its joints at a reference pose: a point on each axis
and the axis direction, in metres, in the ground frame. Every link frame then has the
ground's orientation and sits on the point of its tree joint, so all joint values are
zero at the reference pose and the loops are closed there exactly.

Closures are written in the three conventions of DESIGN.md:
  form "loop":  <loop_joint> with link1/link2 frames;
  form "extra": a plain extra <joint> whose child (a frame fixed to the link at the
                pin) already has a parent;
  a sidecar (config/*.yaml) for an untouched tree-only URDF.

Run from the repository root:  python3 tools/gen_urdf.py
"""

import math
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def sub(a, b):
    return [a[i] - b[i] for i in range(3)]


def add(a, b):
    return [a[i] + b[i] for i in range(3)]


def mul(a, k):
    return [x * k for x in a]


def dot(a, b):
    return sum(a[i] * b[i] for i in range(3))


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def norm(a):
    return math.sqrt(dot(a, a))


def unit(a):
    n = norm(a)
    return [x / n for x in a]


def circles(p1, r1, p2, r2, side):
    """Intersection of the circles (p1, r1) and (p2, r2) in the xy plane; side=+1 picks
    the point to the left of p1->p2, -1 to the right."""
    d = sub(p2, p1)
    dd = math.hypot(d[0], d[1])
    a = (r1 * r1 - r2 * r2 + dd * dd) / (2 * dd)
    h2 = r1 * r1 - a * a
    assert h2 > 0, "the dyad cannot be assembled"
    h = math.sqrt(h2)
    ex = [d[0] / dd, d[1] / dd]
    return [p1[0] + a * ex[0] - side * h * ex[1], p1[1] + a * ex[1] + side * h * ex[0], 0.0]


def fmt(v):
    return " ".join("%.15g" % (x + 0.0) for x in v)


Z = [0.0, 0.0, 1.0]
COLOURS = ["0.8 0.3 0.2 1", "0.2 0.5 0.8 1", "0.3 0.7 0.3 1", "0.8 0.7 0.2 1",
           "0.6 0.3 0.7 1", "0.2 0.7 0.7 1", "0.9 0.5 0.1 1", "0.5 0.5 0.5 1"]


class Mech:
    def __init__(self, name, comment, mobility, radius=0.008):
        self.name = name
        self.comment = comment
        self.mobility = mobility
        self.links = []  # (name, has_geometry)
        self.joints = []
        self.radius = radius
        self.extra_points = {}

    def link(self, name, geometry=True):
        self.links.append((name, geometry))
        return self

    def joint(self, name, jtype, parent, child, point, axis=Z, form="tree", **kw):
        j = dict(name=name, type=jtype, parent=parent, child=child, point=list(point),
                 axis=list(axis), form=form)
        j.update(kw)
        self.joints.append(j)
        return self

    def write(self, path, tree_only=False):
        frame = {self.links[0][0]: [0.0, 0.0, 0.0]}
        out = []
        extra_links = []
        joint_xml = []
        points = {n: [] for n, _ in self.links}
        for j in self.joints:
            p = j["point"]
            points[j["parent"]].append(p)
            points[j["child"]].append(p)
        for n, ps in self.extra_points.items():
            points[n].extend(ps)
        for j in self.joints:
            p, par, ch = j["point"], j["parent"], j["child"]
            if j["form"] == "tree":
                frame[ch] = p
        for j in self.joints:
            p, par, ch = j["point"], j["parent"], j["child"]
            if j["form"] == "tree":
                jt = j["type"]
                x = ['  <joint name="%s" type="%s">' % (j["name"], jt),
                     '    <parent link="%s"/>' % par, '    <child link="%s"/>' % ch,
                     '    <origin xyz="%s" rpy="0 0 0"/>' % fmt(sub(p, frame[par]))]
                if jt != "fixed":
                    x.append('    <axis xyz="%s"/>' % fmt(j["axis"]))
                if jt in ("revolute", "prismatic"):
                    x.append('    <limit lower="-1" upper="1" effort="10" velocity="10"/>')
                if "mimic" in j:
                    x.append('    <mimic joint="%s" multiplier="%.15g" offset="0"/>' % j["mimic"])
                x.append("  </joint>")
                joint_xml.append("\n".join(x))
            elif tree_only:
                continue
            elif j["form"] == "extra":
                fl = "%s_%s_frame" % (ch, j["name"])
                extra_links.append('  <link name="%s"/>  <!-- pin frame fixed to %s -->' % (fl, ch))
                joint_xml.append("\n".join([
                    '  <joint name="%s_fix" type="fixed">' % fl,
                    '    <parent link="%s"/>' % ch, '    <child link="%s"/>' % fl,
                    '    <origin xyz="%s" rpy="0 0 0"/>' % fmt(sub(p, frame[ch])),
                    "  </joint>",
                    '  <!-- closes the loop: %s already has a parent -->' % fl,
                    '  <joint name="%s" type="%s">' % (j["name"], j["type"]),
                    '    <parent link="%s"/>' % par, '    <child link="%s"/>' % fl,
                    '    <origin xyz="%s" rpy="0 0 0"/>' % fmt(sub(p, frame[par])),
                    '    <axis xyz="%s"/>' % fmt(j["axis"]),
                    "  </joint>"]))
            else:
                x = ['  <loop_joint name="%s" type="%s">' % (j["name"], j["type"]),
                     '    <link1 link="%s" xyz="%s" rpy="0 0 0"/>' % (par, fmt(sub(p, frame[par]))),
                     '    <link2 link="%s" xyz="%s" rpy="0 0 0"/>' % (ch, fmt(sub(p, frame[ch])))]
                if j["type"] not in ("spherical", "fixed"):
                    x.append('    <axis xyz="%s"/>' % fmt(j["axis"]))
                if "axis2" in j:
                    x.append('    <axis2 xyz="%s"/>' % fmt(j["axis2"]))
                if "pitch" in j:
                    x.append('    <pitch value="%.15g"/>' % j["pitch"])
                x.append("  </loop_joint>")
                joint_xml.append("\n".join(x))
        out.append('<?xml version="1.0"?>')
        out.append("<!-- %s -->" % self.comment)
        out.append("<!-- mobility: %d -->" % self.mobility)
        out.append("<!-- generated by tools/gen_urdf.py; dimensions in metres -->")
        out.append('<robot name="%s">' % self.name)
        for i, (n, geo) in enumerate(self.links):
            if not geo:
                out.append('  <link name="%s"/>  <!-- dummy frame -->' % n)
                continue
            out.append('  <link name="%s">' % n)
            pts = []
            for p in points[n]:
                if all(norm(sub(p, q)) > 1e-9 for q in pts):
                    pts.append(p)
            bars = []
            if len(pts) <= 3:
                bars = [(pts[a], pts[b]) for a in range(len(pts)) for b in range(a + 1, len(pts))]
            else:
                bars = [(pts[a], pts[(a + 1) % len(pts)]) for a in range(len(pts))]
            col = COLOURS[i % len(COLOURS)]
            for a, b in bars:
                d = sub(b, a)
                length = norm(d)
                if length < 1e-9:
                    continue
                pitch = math.atan2(math.hypot(d[0], d[1]), d[2])
                yaw = math.atan2(d[1], d[0])
                mid = sub(mul(add(a, b), 0.5), frame[n])
                out.append('    <visual><origin xyz="%s" rpy="0 %.15g %.15g"/>' % (fmt(mid), pitch, yaw))
                out.append('      <geometry><cylinder radius="%g" length="%.15g"/></geometry>' % (self.radius, length))
                out.append('      <material name="%s_c"><color rgba="%s"/></material></visual>' % (n, col))
            if not bars:
                c = sub(pts[0], frame[n]) if pts else [0, 0, 0]
                s = 4 * self.radius
                out.append('    <visual><origin xyz="%s" rpy="0 0 0"/>' % fmt(c))
                out.append('      <geometry><box size="%g %g %g"/></geometry>' % (s, s, s))
                out.append('      <material name="%s_c"><color rgba="%s"/></material></visual>' % (n, col))
            out.append("  </link>")
        out.extend(extra_links)
        out.extend(joint_xml)
        out.append("</robot>")
        with open(path, "w") as f:
            f.write("\n".join(out) + "\n")


def planar_revolute_mech(name, comment, mobility, links, joints, radius=0.008):
    m = Mech(name, comment, mobility, radius)
    for l in links:
        m.link(l)
    for (n, par, ch, p, form) in joints:
        m.joint(n, "revolute" if form == "loop" else "continuous", par, ch, p, Z, form)
    return m


def fourbar_points():
    o2, o4 = [0.0, 0.0, 0.0], [0.4, 0.0, 0.0]
    a = [0.0, 0.1, 0.0]
    b = circles(a, 0.35, o4, 0.3, 1)
    return o2, o4, a, b


def main():
    d = os.path.join(ROOT, "urdf")
    os.makedirs(d, exist_ok=True)

    # 1. Planar four-bar, crank-rocker (Grashof: 0.1 + 0.4 < 0.35 + 0.3), crank at 90 deg.
    o2, o4, a, b = fourbar_points()
    planar_revolute_mech(
        "fourbar", "Planar four-bar crank-rocker: ground 0.4, crank 0.1 (at 90 deg), coupler 0.35, "
        "rocker 0.3; the rocker pin closes the loop as a plain extra <joint>", 1,
        ["ground", "crank", "coupler", "rocker"],
        [("crank_joint", "ground", "crank", o2, "tree"),
         ("coupler_joint", "crank", "coupler", a, "tree"),
         ("rocker_joint", "ground", "rocker", o4, "tree"),
         ("rocker_pin", "coupler", "rocker", b, "extra")]).write(os.path.join(d, "fourbar.urdf"))

    # 1b. The same four-bar as an untouched tree; the closure lives in config/fourbar_open.yaml.
    m = planar_revolute_mech(
        "fourbar_open", "Planar four-bar crank-rocker as an open tree (URDF left untouched); "
        "config/fourbar_open.yaml closes the loop. Alone it is an open chain", 3,
        ["ground", "crank", "coupler", "rocker"],
        [("crank_joint", "ground", "crank", o2, "tree"),
         ("coupler_joint", "crank", "coupler", a, "tree"),
         ("rocker_joint", "ground", "rocker", o4, "tree"),
         ("rocker_pin", "coupler", "rocker", b, "loop")])
    m.write(os.path.join(d, "fourbar_open.urdf"), tree_only=True)
    with open(os.path.join(ROOT, "config", "fourbar_open.yaml"), "w") as f:
        f.write("# Loop closure of urdf/fourbar_open.urdf (which stays untouched): the rocker pin.\n")
        f.write("# Generated by tools/gen_urdf.py. Frames: the joint frame in each link's frame.\n")
        f.write("urdf: ../urdf/fourbar_open.urdf\nclosures:\n")
        f.write("  - name: rocker_pin\n    type: revolute\n")
        f.write("    link1: {link: coupler, xyz: [%s], rpy: [0, 0, 0]}\n" % ", ".join("%.15g" % x for x in sub(b, a)))
        f.write("    link2: {link: rocker, xyz: [%s]}\n" % ", ".join("%.15g" % x for x in sub(b, o4)))
        f.write("    axis: [0, 0, 1]\n")

    # 2. Offset slider-crank: crank 0.1 at 60 deg, rod 0.3, offset 0.02.
    r, l, e, th = 0.1, 0.3, 0.02, math.radians(60)
    A = [r * math.cos(th), r * math.sin(th), 0.0]
    B = [r * math.cos(th) + math.sqrt(l * l - (r * math.sin(th) - e) ** 2), e, 0.0]
    m = Mech("slider_crank", "Offset slider-crank: crank 0.1 (at 60 deg), connecting rod 0.3, "
             "slider offset 0.02 on a guide along x; the wrist pin is a <loop_joint>", 1)
    for n in ["ground", "crank", "rod", "slider"]:
        m.link(n)
    m.joint("crank_joint", "continuous", "ground", "crank", [0, 0, 0])
    m.joint("rod_joint", "continuous", "crank", "rod", A)
    m.joint("slider_joint", "prismatic", "ground", "slider", B, [1, 0, 0])
    m.joint("wrist_pin", "revolute", "rod", "slider", B, Z, "loop")
    m.write(os.path.join(d, "slider_crank.urdf"))

    # 3. Watt six-bar: four-bar 1-2-3-4 with ternary coupler 3 and ternary rocker 4
    #    (adjacent ternaries joined at B), dyad 5-6 between C on 3 and D on 4.
    o2, o4, a, b = fourbar_points()
    n34 = unit(sub(b, a))
    c = add(mul(add(a, b), 0.5), mul([-n34[1], n34[0], 0], 0.1))
    n4 = unit(sub(b, o4))
    dd = add(mul(add(o4, b), 0.5), mul([n4[1], -n4[0], 0], 0.08))
    ee = circles(c, 0.3, dd, 0.25, 1)
    planar_revolute_mech(
        "watt_sixbar", "Watt six-bar (ternary links 3 and 4 adjacent): the four-bar of fourbar.urdf "
        "plus the dyad 5-6 from the coupler to the rocker; closures are <loop_joint>s", 1,
        ["l1", "l2", "l3", "l4", "l5", "l6"],
        [("J12", "l1", "l2", o2, "tree"), ("J23", "l2", "l3", a, "tree"),
         ("J14", "l1", "l4", o4, "tree"), ("J35", "l3", "l5", c, "tree"),
         ("J46", "l4", "l6", dd, "tree"), ("J34", "l3", "l4", b, "loop"),
         ("J56", "l5", "l6", ee, "loop")]).write(os.path.join(d, "watt_sixbar.urdf"))

    # 4. Stephenson six-bar: ternary ground (O2, O4, O6) and ternary coupler 3 (A, B, C).
    o6 = [0.45, 0.45, 0.0]

    def coupler_point(th):
        at = [0.1 * math.cos(th), 0.1 * math.sin(th), 0.0]
        bt = circles(at, 0.35, o4, 0.3, 1)
        u = unit(sub(bt, at))
        return add(mul(add(at, bt), 0.5), mul([-u[1], u[0], 0], 0.12))

    # Dyad lengths such that C reaches O6's circle pair over the whole crank turn.
    dist = [norm(sub(coupler_point(math.radians(90 + k)), o6)) for k in range(360)]
    l5 = 0.5 * (max(dist) + min(dist)) + 0.02
    l6 = 0.5 * (max(dist) - min(dist)) + 0.04
    c = coupler_point(math.radians(90))
    dd = circles(c, l5, o6, l6, -1)
    planar_revolute_mech(
        "stephenson_sixbar", "Stephenson six-bar (ternary ground and ternary coupler, not adjacent): "
        "four-bar 1-2-3-4 and dyad 5-6 from coupler point C to ground pivot O6 (%.4f and %.4f, so "
        "that the crank turns fully); closures are plain extra <joint>s" % (l5, l6), 1,
        ["l1", "l2", "l3", "l4", "l5", "l6"],
        [("J12", "l1", "l2", o2, "tree"), ("J23", "l2", "l3", a, "tree"),
         ("J14", "l1", "l4", o4, "tree"), ("J35", "l3", "l5", c, "tree"),
         ("J16", "l1", "l6", o6, "tree"), ("J34", "l3", "l4", b, "extra"),
         ("J56", "l5", "l6", dd, "extra")]).write(os.path.join(d, "stephenson_sixbar.urdf"))

    # 5. The thesis's single-flyer eight-bar (sec. 3.3), joint positions from
    #    fixtures/planar_single_flyer.json in mm, here in m; posed at the thesis's
    #    instant for zero joint values.
    P = {"J12": (0, 0), "J23": (70, 184), "J34": (160, 120), "J14": (180, 0), "J25": (10, 176),
         "J58": (-52, 240), "J68": (32, 260), "J36": (172, 260), "J78": (140, 420), "J47": (252, 168)}
    pt = lambda k: [P[k][0] / 1000.0, P[k][1] / 1000.0, 0.0]
    planar_revolute_mech(
        "planar_single_flyer", "The single-flyer eight-bar of the thesis (sec. 3.3, Fig. 3.3; Klein), "
        "joint positions of fixtures/planar_single_flyer.json scaled from mm to m, posed at the "
        "thesis's instant for zero joint values; closures J34, J68, J78 are <loop_joint>s. From this "
        "instant it assembles for J12 in about (-0.94, 0.117) rad (dead points beyond)", 1,
        ["l%d" % i for i in range(1, 9)],
        [("J12", "l1", "l2", pt("J12"), "tree"), ("J14", "l1", "l4", pt("J14"), "tree"),
         ("J23", "l2", "l3", pt("J23"), "tree"), ("J25", "l2", "l5", pt("J25"), "tree"),
         ("J47", "l4", "l7", pt("J47"), "tree"), ("J36", "l3", "l6", pt("J36"), "tree"),
         ("J58", "l5", "l8", pt("J58"), "tree"), ("J34", "l3", "l4", pt("J34"), "loop"),
         ("J68", "l6", "l8", pt("J68"), "loop"), ("J78", "l7", "l8", pt("J78"), "loop")],
        radius=0.004).write(os.path.join(d, "planar_single_flyer.urdf"))

    # 6. Theo Jansen's leg, Holy numbers (in cm there, here /100 in m).
    H = dict(a=38.0, b=41.5, c=39.3, d=40.1, e=55.8, f=39.4, g=36.7, h=65.7, i=49.0,
             j=50.0, k=61.9, l=7.8, m=15.0)
    H = {k: v / 100.0 for k, v in H.items()}
    O = [0.0, 0.0, 0.0]
    Pv = [-H["a"], -H["l"], 0.0]
    C = [H["m"], 0.0, 0.0]
    U = circles(C, H["j"], Pv, H["b"], -1)   # upper node
    L = circles(C, H["k"], Pv, H["c"], 1)    # lower node
    X = circles(U, H["e"], Pv, H["d"], -1)   # outer node of triangle b-d-e (|UX| = e, |PX| = d)
    Y = circles(X, H["f"], L, H["g"], -1)    # upper node of the foot triangle
    F = circles(Y, H["h"], L, H["i"], -1)    # the foot
    m = Mech("jansen_leg", "Theo Jansen's Strandbeest leg with the Holy numbers (a=38, b=41.5, c=39.3, "
             "d=40.1, e=55.8, f=39.4, g=36.7, h=65.7, i=49, j=50, k=61.9, l=7.8, m=15, in cm; here in m): "
             "crank about O, fixed pivot P, triangle b-d-e, foot triangle g-h-i; crank at 0 deg for zero "
             "joint values; closures U, L1, Y are <loop_joint>s", 1, radius=0.01)
    for n in ["ground", "crank", "bar_j", "tri_bde", "bar_c", "bar_k", "bar_f", "foot"]:
        m.link(n)
    m.joint("crank_joint", "continuous", "ground", "crank", O)
    m.joint("P_bde", "continuous", "ground", "tri_bde", Pv)
    m.joint("P_c", "continuous", "ground", "bar_c", Pv)
    m.joint("C_j", "continuous", "crank", "bar_j", C)
    m.joint("C_k", "continuous", "crank", "bar_k", C)
    m.joint("X_f", "continuous", "tri_bde", "bar_f", X)
    m.joint("L_foot", "continuous", "bar_c", "foot", L)
    m.joint("U", "revolute", "bar_j", "tri_bde", U, Z, "loop")
    m.joint("L_k", "revolute", "bar_k", "bar_c", L, Z, "loop")
    m.joint("Y", "revolute", "bar_f", "foot", Y, Z, "loop")
    m.extra_points = {"foot": [F]}  # the foot point is drawn, not jointed
    m.write(os.path.join(d, "jansen_leg.urdf"))

    # 7. Spherical four-bar: all axes through the origin. Angular lengths: ground 80 deg,
    #    crank 30 deg, coupler 70 deg, rocker 60 deg (spherical Grashof crank-rocker).
    R = 0.2
    u1 = [1.0, 0.0, 0.0]
    g = math.radians(80)
    u4 = [math.cos(g), math.sin(g), 0.0]
    cr = math.radians(30)
    u2 = [math.cos(cr), 0.0, math.sin(cr)]  # crank turned 90 deg out of the ground plane
    # u3: angle 70 deg to u2 and 60 deg to u4.
    c23, c34 = math.cos(math.radians(70)), math.cos(math.radians(60))
    n = unit(cross(u2, u4))
    g24 = dot(u2, u4)
    # u3 = x u2 + y u4 + z n, with u3.u2 = c23, u3.u4 = c34, |u3| = 1.
    det = 1 - g24 * g24
    xx = (c23 - g24 * c34) / det
    yy = (c34 - g24 * c23) / det
    zz = math.sqrt(1 - (xx * xx + yy * yy + 2 * xx * yy * g24))
    u3 = add(add(mul(u2, xx), mul(u4, yy)), mul(n, zz))
    m = Mech("spherical_fourbar", "Spherical four-bar crank-rocker: four revolute axes through the "
             "origin; angular lengths ground 80, crank 30, coupler 70, rocker 60 deg; links drawn at "
             "radius 0.2 m; the coupler-rocker joint is a <loop_joint>", 1, radius=0.006)
    for nme in ["ground", "crank", "coupler", "rocker"]:
        m.link(nme)
    m.joint("crank_joint", "continuous", "ground", "crank", mul(u1, R), u1)
    m.joint("coupler_joint", "continuous", "crank", "coupler", mul(u2, R), u2)
    m.joint("rocker_joint", "continuous", "ground", "rocker", mul(u4, R), u4)
    m.joint("rocker_pin", "revolute", "coupler", "rocker", mul(u3, R), u3, "loop")
    m.write(os.path.join(d, "spherical_fourbar.urdf"))

    # 8. Bennett linkage: a1 = a3 = 0.3, alpha1 = alpha3 = 30 deg, a2 = a4 = 0.3 sin60/sin30,
    #    alpha2 = alpha4 = 60 deg, no offsets (a / sin(alpha) equal). Posed by a numerical
    #    closure at theta1 = 70 deg.
    bennett(d)

    # 9. RSSR: crank 0.08 about z at the origin, rocker 0.2 about x at (0.3, 0.2, 0.15); the spherical
    #    joint at the crank tip is composed of three revolutes through two dummy frames, the
    #    one at the rocker tip is a <loop_joint type="spherical">.
    A = [0.08, 0.0, 0.0]
    O4 = [0.3, 0.2, 0.15]
    p60 = math.radians(60)
    Bp = add(O4, [0.0, 0.2 * math.sin(p60), -0.2 * math.cos(p60)])  # a full-turn crank
    m = Mech("rssr", "Spatial RSSR crank-rocker: crank 0.08 about z, rocker 0.2 about x through (0.3, 0.2, 0.15) "
             "(at 60 deg from -z), "
             "coupler %.4f between two ball joints; the crank-tip ball is composed of three revolutes "
             "through dummy frames (left out of the axis table), the rocker-tip ball is a <loop_joint>; "
             "mobility 2 = the crank plus the idle spin of the coupler about its own line" % norm(sub(Bp, A)), 2)
    for nme, geo in [("ground", True), ("crank", True), ("ball_x", False), ("ball_y", False),
                     ("coupler", True), ("rocker", True)]:
        m.link(nme, geo)
    m.joint("crank_joint", "continuous", "ground", "crank", [0, 0, 0], Z)
    m.joint("ball_rx", "continuous", "crank", "ball_x", A, [1, 0, 0])
    m.joint("ball_ry", "continuous", "ball_x", "ball_y", A, [0, 1, 0])
    m.joint("ball_rz", "continuous", "ball_y", "coupler", A, [0, 0, 1])
    m.joint("rocker_joint", "continuous", "ground", "rocker", O4, [1, 0, 0])
    m.joint("rocker_ball", "spherical", "coupler", "rocker", Bp, Z, "loop")
    m.write(os.path.join(d, "rssr.urdf"))

    # 9b. RSUR: the RSSR with the rocker-tip ball replaced by a universal joint (no idle
    #     freedom): first axis fixed in the coupler, second in the rocker.
    m = Mech("rsur", "Spatial RSUR: the RSSR of rssr.urdf with the rocker-tip ball replaced by a "
             "universal joint (<loop_joint type=\"universal\"> with axis and axis2), which removes "
             "the coupler's idle spin", 1)
    for nme, geo in [("ground", True), ("crank", True), ("ball_x", False), ("ball_y", False),
                     ("coupler", True), ("rocker", True)]:
        m.link(nme, geo)
    m.joint("crank_joint", "continuous", "ground", "crank", [0, 0, 0], Z)
    m.joint("ball_rx", "continuous", "crank", "ball_x", A, [1, 0, 0])
    m.joint("ball_ry", "continuous", "ball_x", "ball_y", A, [0, 1, 0])
    m.joint("ball_rz", "continuous", "ball_y", "coupler", A, [0, 0, 1])
    m.joint("rocker_joint", "continuous", "ground", "rocker", O4, [1, 0, 0])
    m.joint("rocker_cardan", "universal", "coupler", "rocker", Bp, [0, 0, 1], "loop", axis2=[0, 1, 0])
    m.write(os.path.join(d, "rsur.urdf"))

    # 10. RCCC of the thesis (sec. 7.1, Fig. 7.1), from fixtures/spatial_rccc.json
    #     (mm -> m), posed at the thesis's instant for zero joint values.
    m = Mech("spatial_rccc", "The spatial RCCC of the thesis (sec. 7.1-7.2, Fig. 7.1): axes and points "
             "of fixtures/spatial_rccc.json scaled from mm to m, posed at the thesis's instant for "
             "zero joint values; J41 is a <loop_joint type=\"cylindrical\"> from link 4 to link 1; it "
             "assembles for J12 in about (-1.0, 0.47) rad from this instant", 1, radius=0.01)
    for i in range(1, 5):
        m.link("l%d" % i)
    s30 = math.sqrt(30)
    rccc(m, d)

    # 11. Screw-driven slider: a lead screw turning about x drives a nut guided along x.
    pitch = 0.005 / (2 * math.pi)  # 5 mm lead
    m = Mech("screw_slider", "Lead-screw slider: screw shaft about x (R), nut guided along x (P), "
             "screw-nut helical pair as a <loop_joint type=\"helical\"> of pitch 5 mm per turn", 1)
    for nme in ["ground", "screw", "nut"]:
        m.link(nme)
    m.joint("screw_joint", "continuous", "ground", "screw", [0, 0, 0], [1, 0, 0])
    m.joint("nut_guide", "prismatic", "ground", "nut", [0.1, 0, 0], [1, 0, 0])
    m.joint("screw_nut", "helical", "screw", "nut", [0.1, 0, 0], [1, 0, 0], "loop", pitch=pitch)
    m.write(os.path.join(d, "screw_slider.urdf"))

    # 11b. The same with the helical pair written the standard-URDF way: a dummy frame
    #      turning with the nut and a prismatic joint mimicking that revolute.
    m = Mech("screw_slider_mimic", "Lead-screw slider with the helical pair as a prismatic joint "
             "mimicking a coaxial revolute (multiplier = pitch, 5 mm per turn) through a dummy frame; "
             "the nut guide closes the loop as a <loop_joint type=\"prismatic\">", 1)
    for nme, geo in [("ground", True), ("screw", True), ("nut_spin", False), ("nut", True)]:
        m.link(nme, geo)
    m.joint("screw_joint", "continuous", "ground", "screw", [0, 0, 0], [1, 0, 0])
    m.joint("nut_turn", "continuous", "screw", "nut_spin", [0.1, 0, 0], [1, 0, 0])
    m.joint("nut_advance", "prismatic", "nut_spin", "nut", [0.1, 0, 0], [1, 0, 0],
            mimic=("nut_turn", pitch))
    m.joint("nut_guide", "prismatic", "ground", "nut", [0.1, 0, 0], [1, 0, 0], "loop")
    m.write(os.path.join(d, "screw_slider_mimic.urdf"))

    # 12. Planar 3-RRR parallel robot: base triangle radius 0.3, platform radius 0.08,
    #     proximal and distal links 0.15; mobility 3.
    m = Mech("planar_3rrr", "Planar 3-RRR parallel robot: base joints on a circle of radius 0.3 "
             "(90, 210, 330 deg), platform joints on a circle of radius 0.08, proximal and distal "
             "links 0.15; platform closed to legs 2 and 3 by <loop_joint>s; mobility 3", 3)
    m.link("ground")
    for i in range(3):
        m.link("proximal%d" % (i + 1)).link("distal%d" % (i + 1))
    m.link("platform")
    for i in range(3):
        ang = math.radians(90 + 120 * i)
        Bi = [0.3 * math.cos(ang), 0.3 * math.sin(ang), 0.0]
        Pi = [0.08 * math.cos(ang + 0.3), 0.08 * math.sin(ang + 0.3), 0.0]
        Ei = circles(Bi, 0.15, Pi, 0.15, 1)
        k = i + 1
        m.joint("base%d" % k, "continuous", "ground", "proximal%d" % k, Bi)
        m.joint("elbow%d" % k, "continuous", "proximal%d" % k, "distal%d" % k, Ei)
        if i == 0:
            m.joint("wrist1", "continuous", "distal1", "platform", Pi)
        else:
            m.joint("wrist%d" % k, "revolute", "distal%d" % k, "platform", Pi, Z, "loop")
    m.write(os.path.join(d, "planar_3rrr.urdf"))


def rot(axis, ang):
    """Rotation matrix (rows) about a unit axis."""
    x, y, z = axis
    c, s = math.cos(ang), math.sin(ang)
    t = 1 - c
    return [[t * x * x + c, t * x * y - s * z, t * x * z + s * y],
            [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
            [t * x * z - s * y, t * y * z + s * x, t * z * z + c]]


def mv(m, v):
    return [dot(m[i], v) for i in range(3)]


def mm(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def bennett(d):
    a1, al1 = 0.3, math.radians(30)
    al2 = math.radians(60)
    a2 = a1 * math.sin(al2) / math.sin(al1)
    params = [(a1, al1), (a2, al2), (a1, al1), (a2, al2)]

    def chain(th):
        """DH chain: frame i+1 = frame i * Rz(th_i) Tz(0) Tx(a_i) Rx(alpha_i). Returns the
        joint frames (origin, z axis) and the final pose."""
        R = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
        p = [0.0, 0.0, 0.0]
        frames = []
        for (a, al), t in zip(params, th):
            frames.append((p[:], [R[0][2], R[1][2], R[2][2]]))
            R = mm(R, rot([0, 0, 1], t))
            p = add(p, mv(R, [a, 0, 0]))
            R = mm(R, rot([1, 0, 0], al))
        return frames, R, p

    def resid(th):
        _, R, p = chain(th)
        return [R[0][0] - 1, R[0][1], R[0][2], R[1][0], R[1][1] - 1, R[1][2], R[2][0], R[2][1],
                R[2][2] - 1] + p

    th = [math.radians(70), math.radians(-150), math.radians(-70), math.radians(150)]
    # Gauss-Newton on theta2..4 with theta1 fixed (numerical Jacobian).
    for _ in range(60):
        r = resid(th)
        J = []
        for k in range(1, 4):
            t2 = th[:]
            t2[k] += 1e-7
            r2 = resid(t2)
            J.append([(r2[i] - r[i]) / 1e-7 for i in range(len(r))])
        A = [[sum(J[a][i] * J[b][i] for i in range(len(r))) for b in range(3)] for a in range(3)]
        g = [sum(J[a][i] * r[i] for i in range(len(r))) for a in range(3)]
        dx = solve3(A, [-x for x in g])
        for k in range(3):
            th[k + 1] += dx[k]
    r = resid(th)
    assert max(abs(x) for x in r) < 1e-12, r
    frames, _, _ = chain(th)
    m = Mech("bennett", "Bennett linkage (overconstrained spatial 4R, Grubler count -2): a1 = a3 = 0.3, "
             "alpha1 = alpha3 = 30 deg, a2 = a4 = %.6f, alpha2 = alpha4 = 60 deg, no offsets; posed at "
             "theta1 = 70 deg; the fourth joint is a <loop_joint>" % a2, 1, radius=0.008)
    for nme in ["ground", "link1", "link2", "link3"]:
        m.link(nme)
    names = ["ground", "link1", "link2", "link3"]
    for i in range(3):
        m.joint("J%d" % (i + 1), "continuous", names[i], names[i + 1], frames[i][0], frames[i][1])
    m.joint("J4", "revolute", "link3", "ground", frames[3][0], frames[3][1], "loop")
    m.write(os.path.join(d, "bennett.urdf"))


def solve3(A, b):
    M = [A[i][:] + [b[i]] for i in range(3)]
    for c in range(3):
        p = max(range(c, 3), key=lambda r: abs(M[r][c]))
        M[c], M[p] = M[p], M[c]
        for r in range(3):
            if r != c:
                f = M[r][c] / M[c][c]
                M[r] = [M[r][k] - f * M[c][k] for k in range(4)]
    return [M[i][3] / M[i][i] for i in range(3)]


def rccc(m, d):
    """RCCC from the fixture. URDF tree joints have no cylindrical type, so the tree is
    R J12 (l1->l2), and C J23, C J34 as <loop_joint>s would leave l3, l4 unplaced; instead
    each C of the tree is a revolute and a coaxial prismatic through a dummy frame, and
    J41 closes the loop as a cylindrical <loop_joint>."""
    s29, s161, s22 = math.sqrt(29), math.sqrt(161), math.sqrt(22)
    u23 = [4 / s29, 3 / s29, -2 / s29]
    u34 = [12 / s161, 1 / s161, 4 / s161]
    u41 = [3 / s22, 2 / s22, 3 / s22]
    p23 = [0.246, 0.388, -0.176]
    p34 = [0.580, 0.224, 0.175]
    p41 = [0.671, 0.027, -0.028]
    s30 = math.sqrt(30)
    m.links = [("l1", True), ("l2", True), ("c23", False), ("l3", True), ("c34", False), ("l4", True)]
    m.joint("J12", "continuous", "l1", "l2", [0, 0, 0], [-s30 / 6, s30 / 15, s30 / 30])
    m.joint("J23_r", "continuous", "l2", "c23", p23, u23)
    m.joint("J23_p", "prismatic", "c23", "l3", p23, u23)
    m.joint("J34_r", "continuous", "l3", "c34", p34, u34)
    m.joint("J34_p", "prismatic", "c34", "l4", p34, u34)
    m.joint("J41", "cylindrical", "l4", "l1", p41, u41, "loop")
    m.comment += ("; the tree's cylindrical pairs J23, J34 are each a revolute and a coaxial "
                  "prismatic through a dummy frame (c23, c34)")
    m.write(os.path.join(d, "spatial_rccc.urdf"))


if __name__ == "__main__":
    main()
