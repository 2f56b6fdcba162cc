"""The MJCF loader against MuJoCo itself: for every model of models/mjcf/, MuJoCo is posed
with the joint values given to `axode axes FILE.xml --set ...` (its equality constraints
closed by Newton steps on MuJoCo's own constraint residual `efc_pos` and Jacobian
`efc_J`), the joint rates are MuJoCo's constraint null space with the `--rate` inputs,
and every link pair's relative twist from `mj_jacBody` must equal what axode prints.
The dimension of that null space must be axode's mobility.

Run by tests/run (pytest in the venv). Needs the debug build of `axode` (AXODE_BIN
overrides) and the `mujoco` package; skips, saying why, when either is missing.
"""

import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("AXODE_BIN", ROOT / "target" / "debug" / "axode"))
MODELS = ROOT / "models" / "mjcf"
TOL = 1e-9

# model: (joint positions, input rates, the links whose pairs are compared or None for all)
CASES = {
    "knee_leg.xml": ({"front_hinge": -0.3}, {"front_hinge": 1.0}, None),
    "parallel_gripper.xml": ({"left_drive": 0.2}, {"left_drive": 1.0}, None),
    "delta.xml": (
        {"arm1_hinge": 0.2, "arm2_hinge": -0.1, "arm3_hinge": 0.3},
        {"arm1_hinge": 1.0, "arm2_hinge": -0.5, "arm3_hinge": 0.25},
        None,
    ),
    # The coupler's idle spin is not fixed by the crank (axode reports its pairs
    # undetermined): compare the other links only.
    "rssr.xml": ({"crank_joint": 0.7}, {"crank_joint": 1.0}, ["world", "crank", "rocker"]),
    "spherical_3rrr.xml": (
        {"leg1_base": 0.1, "leg2_base": 0.2, "leg3_base": -0.1},
        {"leg1_base": 1.0, "leg2_base": 0.3, "leg3_base": -0.7},
        None,
    ),
    "stewart.xml": (
        {f"leg{i}_slide": v for i, v in zip(range(1, 7), (0.05, -0.03, 0.02, 0.04, -0.01, 0.03))},
        {f"leg{i}_slide": v for i, v in zip(range(1, 7), (0.3, -0.2, 0.5, 0.1, -0.4, 0.25))},
        None,
    ),
    # Each S-P-S leg spins idly about its line (axode: undetermined pairs): compare the
    # platform with the world only.
    "stewart_sps.xml": (
        {f"leg{i}_slide": v for i, v in zip(range(1, 7), (0.05, -0.03, 0.02, 0.04, -0.01, 0.03))},
        {f"leg{i}_slide": v for i, v in zip(range(1, 7), (0.3, -0.2, 0.5, 0.1, -0.4, 0.25))},
        ["world", "platform"],
    ),
}


def mujoco_or_skip():
    try:
        import mujoco  # noqa: F401
        import numpy  # noqa: F401
    except ImportError as e:
        print(f"skipping: {e}")
        pytest.skip(f"mujoco is not installed ({e}); pip install -r tests/python/requirements.txt")
    if not BIN.exists():
        print(f"skipping: axode is not built at {BIN}")
        pytest.skip(f"axode is not built at {BIN} (cargo build first, or set AXODE_BIN)")
    import mujoco
    import numpy
    return mujoco, numpy


def axode_axes(path: Path, positions: dict, rates: dict) -> dict:
    cmd = [str(BIN), "axes", str(path), "--format", "json"]
    for k, v in positions.items():
        cmd += ["--set", f"{k}={v!r}"]
    for k, v in rates.items():
        cmd += ["--rate", f"{k}={v!r}"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, f"{' '.join(cmd)}: {r.stderr}"
    return json.loads(r.stdout)


def equality_rows(mujoco, np, m, d):
    mujoco.mj_forward(m, d)
    rows = np.nonzero(d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY)[0]
    jac = np.array(d.efc_J).ravel()[: d.nefc * m.nv].reshape(d.nefc, m.nv)[rows]
    return np.array(d.efc_pos)[rows], jac


def pose(mujoco, np, m, d, positions: dict, steps: int = 50) -> None:
    """qpos0, then `positions` reached in small steps (staying on the reference assembly
    branch), each closed by Newton steps on the other freedoms until every equality
    constraint holds."""
    d.qpos[:] = m.qpos0
    held = {}
    for name, v in positions.items():
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert j >= 0, name
        held[m.jnt_qposadr[j]] = v
    held_dofs = [m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in positions]
    free = [k for k in range(m.nv) if k not in held_dofs]
    for s in np.linspace(0.0, 1.0, steps + 1)[1:]:
        for adr, v in held.items():
            d.qpos[adr] = m.qpos0[adr] + s * v
        for _ in range(100):
            err, jac = equality_rows(mujoco, np, m, d)
            if np.abs(err).max() < 1e-14:
                break
            step = np.zeros(m.nv)
            step[free] = -np.linalg.lstsq(jac[:, free], err, rcond=None)[0]
            mujoco.mj_integratePos(m, d.qpos, step, 1.0)
        else:
            raise AssertionError(f"{positions}: the constraints do not close ({np.abs(err).max():e})")


def body_twists(mujoco, np, m, d, qvel) -> dict:
    """Twist [w; v_O] of every body in the world frame (v_O: velocity of the body point at
    the world origin), the project's convention."""
    out = {}
    jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    for b in range(m.nbody):
        mujoco.mj_jacBody(m, d, jacp, jacr, b)
        w, vp = jacr @ qvel, jacp @ qvel
        out[mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b)] = np.concatenate(
            [w, vp - np.cross(w, d.xpos[b])])
    return out


@pytest.mark.parametrize("model", sorted(CASES))
def test_axode_twists_are_mujocos(model):
    mujoco, np = mujoco_or_skip()
    positions, rates, links = CASES[model]
    path = MODELS / model
    report = axode_axes(path, positions, rates)

    m = mujoco.MjModel.from_xml_path(str(path))
    m.opt.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
    d = mujoco.MjData(m)
    pose(mujoco, np, m, d, positions)
    err, jac = equality_rows(mujoco, np, m, d)
    assert np.abs(err).max() < 1e-12

    # Mobility: the dimension of the constraint null space.
    s = np.linalg.svd(jac, compute_uv=False)
    rank = int((s > 1e-9 * s.max()).sum())
    assert m.nv - rank == report["mobility"], model

    # Joint rates: the null-space motion with the input rates (least squares, exact).
    sel = np.zeros((len(rates), m.nv))
    for i, name in enumerate(rates):
        sel[i, m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)]] = 1.0
    a = np.vstack([jac, sel])
    b = np.concatenate([np.zeros(len(jac)), list(rates.values())])
    qvel = np.linalg.lstsq(a, b, rcond=None)[0]
    assert np.abs(a @ qvel - b).max() < 1e-10
    twists = body_twists(mujoco, np, m, d, qvel)

    compared = 0
    for p in report["pairs"]:
        if links is not None and not (p["a"] in links and p["b"] in links):
            continue
        expected = twists[p["b"]] - twists[p["a"]]
        got = np.array(p["twist"])
        scale = max(1.0, np.abs(expected).max())
        assert np.abs(got - expected).max() < TOL * scale, (
            f"{model} {p['a']}-{p['b']}: axode {got} vs MuJoCo {expected}")
        compared += 1
    least = 1 if links is not None and len(links) == 2 else 3
    assert compared >= least, f"{model}: only {compared} pairs compared"
