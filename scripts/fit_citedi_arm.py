"""Fit the CITEDI 2-DOF arm (paper section 5, Table 1) and write it as a consistent URDF.

The paper identifies the voltage-space model (29)-(33): ``Mbar = K^-1 M``,
``Cbar = K^-1 C``, with, for the planar two-link arm ``M11 = a + 2 b cos q2``,
``M12 = d + b cos q2``, ``M22 = d``::

    theta1 = a/k1  theta2 = b/k1  theta3 = d/k1  theta4 = d/k2  theta5 = b/k2  theta6 = d/k2

Table 1 violates these identities (theta4/theta3 = 4.88, theta5/theta2 = 5.95), so
``x = (A, B, D, rho) = (a/k1, b/k1, d/k1, k1/k2)`` is fitted to theta1..theta6 by least
squares on relative residuals. Only ``K^-1 M`` is observable, so k1 is a design choice;
with it the link masses, centres of mass and inertias are solved from composed rigid
bodies (aluminium bars, motor and payload cylinders) so the URDF reproduces ``x``
exactly. Friction (theta7..theta12) and the 2 V limit (40) are scaled by k_i.

Run without arguments to write ``tsctl/robot/shipped/citedi_2dof.urdf``, the sidecar
``tsctl/robot/shipped/citedi_2dof.tsctl.toml`` and the generated block of ``docs/citedi_arm.md``;
``--check`` regenerates in memory and exits 1 if any of them differs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

ROOT = Path(__file__).resolve().parents[1]
URDF_PATH = ROOT / "tsctl" / "robot" / "shipped" / "citedi_2dof.urdf"
SIDECAR_PATH = ROOT / "tsctl" / "robot" / "shipped" / "citedi_2dof.tsctl.toml"
DOC_PATH = ROOT / "docs" / "citedi_arm.md"
BEGIN, END = "<!-- BEGIN fit_citedi_arm.py -->", "<!-- END fit_citedi_arm.py -->"

# Table 1: theta1..6 [V·s²/rad], theta7..8 [V·s/rad], theta9..12 [V].
THETA_TABLE = np.array([0.0480, 0.0037, 0.0033, 0.0161, 0.0220, 0.0162,
                        0.0070, 0.0071, 0.0571, 0.0067, 0.0554, 0.0105])
U_MAX = 2.0  # voltage limit u_max of both joints [V] (40)
ENCODER_COUNTS = 2000  # [counts/rev]: 500-line encoders read in quadrature (x4), direct drive
VELOCITY_LIMIT = 20.0  # [rad/s], above the 7.5 rad/s of the circular path (5.2.1)
POSITION_LIMIT = (np.pi, np.pi)  # |q_i| bound [rad]; the path needs |q_i| <= 1 rad

# Design choices. K^-1 M fixes only (A, B, D, rho); these fix the scale and the geometry.
K1 = 2.0  # k1 [N·m/V]: 4 N·m at the 2 V limit, a plausible direct-drive DC motor
RHO_AL = 2700.0  # aluminium density [kg/m³]: links are aluminium flat bars
# Shoulder-elbow and elbow-tool distances [m], bench-arm size. A bar plus tip mass
# reaches d/b = D/B = 0.80 only if L2 lies in [d/b, 1.5 d/b] L1 = [0.80, 1.20] L1.
L1, L2 = 0.35, 0.35
W1, T1 = 0.040, 0.006  # link-1 bar width, thickness [m]: a stiff 40 mm x 6 mm section
W2 = 0.025  # link-2 bar width [m]; its mass (hence thickness) is solved: light distal link
# The elbow motor (stator, carried by link 1) is the heavy part that makes link 1's
# z-inertia about the shoulder ~12 d; its mass is solved. Cylinder radius, height [m].
R_MOTOR, H_MOTOR = 0.025, 0.080
R_TIP, H_TIP = 0.015, 0.020  # tool/payload cylinder at the link-2 tip [m], mass solved
Z_ELBOW = 0.020  # link 2 sits this far above link 1 [m]; irrelevant to M for z axes
RPY0 = 'rpy="0 0 0"'


def theta_model(x: np.ndarray) -> np.ndarray:
    """Return theta1..theta6 of (30) for ``x = (A, B, D, rho)``."""
    a, b, d, rho = x
    return np.array([a, b, d, rho * d, rho * b, rho * d])


def fit_inertial() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fit ``x = (A, B, D, rho)`` to Table 1 on relative residuals.

    Returns
    -------
    x : numpy.ndarray
        ``(A, B, D, rho)``, rounded to 10 significant digits so that the generated
        files do not depend on the last bits of the optimiser.
    fitted : numpy.ndarray
        theta1..theta6 of the fitted model [V·s²/rad].
    residual : numpy.ndarray
        Relative residuals ``(fitted - table) / table``.
    """
    table = THETA_TABLE[:6]
    x0 = np.array([table[0], table[1], table[2], table[5] / table[2]])
    sol = least_squares(lambda x: theta_model(x) / table - 1.0, x0, bounds=(0.0, np.inf),
                        ftol=1e-15, xtol=1e-15, gtol=1e-15)
    x = np.array([float(f"{v:.10g}") for v in sol.x])
    fitted = theta_model(x)
    return x, fitted, fitted / table - 1.0


def box(m: float, sx: float, sy: float, sz: float) -> np.ndarray:
    """Inertia at the centre of a uniform box of mass ``m`` [kg] and sides [m]."""
    return m / 12.0 * np.diag([sy**2 + sz**2, sx**2 + sz**2, sx**2 + sy**2])


def cylinder(m: float, r: float, h: float) -> np.ndarray:
    """Inertia at the centre of a uniform z-axis cylinder, mass [kg], radius, height [m]."""
    return m * np.diag([(3 * r**2 + h**2) / 12, (3 * r**2 + h**2) / 12, r**2 / 2])


def compose(parts: list[tuple[float, np.ndarray, np.ndarray]]) -> dict[str, object]:
    """Combine ``(mass, com, inertia at com)`` parts into one checked rigid body."""
    m = sum(p[0] for p in parts)
    com = sum(p[0] * p[1] for p in parts) / m
    inertia = sum(p[2] + p[0] * (np.dot(p[1] - com, p[1] - com) * np.eye(3)
                                 - np.outer(p[1] - com, p[1] - com)) for p in parts)
    ev = np.linalg.eigvalsh(inertia)
    if m <= 0 or min(p[0] for p in parts) <= 0 or ev[0] <= 0 or 2 * ev.max() > ev.sum():
        raise ValueError(f"physically inconsistent body: m={m}, principal inertia {ev}")
    return {"mass": m, "com": com, "inertia": inertia, "izz_axis": inertia[2, 2]
            + m * (com[0] ** 2 + com[1] ** 2)}


def design(x: np.ndarray) -> dict[str, dict[str, object]]:
    """Solve the link bodies so that ``a, b, d = k1 (A, B, D)`` hold exactly."""
    a, b, d = K1 * x[:3]
    # Link 2 (bar + tip): first moment b/L1 and z-inertia d about the elbow, linear in the
    # two masses; box/cylinder z-inertias do not depend on the unknown bar thickness.
    per_kg = np.array([[L2 / 2, L2], [(L2**2 + W2**2) / 12 + L2**2 / 4, L2**2 + R_TIP**2 / 2]])
    m_bar2, m_tip = np.linalg.solve(per_kg, [b / L1, d])
    t2 = m_bar2 / (RHO_AL * L2 * W2)
    link2 = compose([(m_bar2, np.array([L2 / 2, 0, 0]), box(m_bar2, L2, W2, t2)),
                     (m_tip, np.array([L2, 0, (t2 + H_TIP) / 2]), cylinder(m_tip, R_TIP, H_TIP))])
    # Link 1 (bar + elbow motor): z-inertia about the shoulder a - d - m2 L1².
    m_bar1 = RHO_AL * L1 * W1 * T1
    bar1 = (m_bar1, np.array([L1 / 2, 0, 0]), box(m_bar1, L1, W1, T1))
    j1 = a - d - link2["mass"] * L1**2 - (bar1[2][2, 2] + m_bar1 * L1**2 / 4)
    m_motor = j1 / (R_MOTOR**2 / 2 + L1**2)
    motor = (m_motor, np.array([L1, 0, -(T1 + H_MOTOR) / 2]), cylinder(m_motor, R_MOTOR, H_MOTOR))
    link1 = compose([bar1, motor])
    for body, length in ((link1, L1), (link2, L2)):
        if not 0 < body["com"][0] <= length or abs(body["com"][1]) > 1e-12:
            raise ValueError(f"centre of mass {body['com']} outside the link")
    b_urdf = link2["mass"] * L1 * link2["com"][0]
    a_urdf = link1["izz_axis"] + link2["izz_axis"] + link2["mass"] * L1**2
    if not np.allclose([a_urdf, b_urdf, link2["izz_axis"]], [a, b, d], rtol=1e-12, atol=0):
        raise ValueError("composed bodies do not reproduce a, b, d")
    parts = {"m_bar1": m_bar1, "m_motor": m_motor, "m_bar2": m_bar2, "m_tip": m_tip, "t2": t2}
    return {"link1": link1, "link2": link2, "parts": parts}


def gains(x: np.ndarray) -> np.ndarray:
    """Return ``(k1, k2)`` [N·m/V], ``k2 = k1 / rho``."""
    return np.array([K1, K1 / x[3]])


def fmt(v: float) -> str:
    """Format a number with 12 significant digits."""
    return f"{v:.12g}"


def urdf_link(name: str, body: dict[str, object], visuals: str) -> str:
    """Render one URDF link with inertial and visual elements."""
    c, i = body["com"], body["inertia"]
    return (f'  <link name="{name}">\n    <inertial>\n'
            f'      <origin xyz="{fmt(c[0])} {fmt(c[1])} {fmt(c[2])}" {RPY0}/>\n'
            f'      <mass value="{fmt(body["mass"])}"/>\n'
            f'      <inertia ixx="{fmt(i[0, 0])}" ixy="{fmt(i[0, 1])}" ixz="{fmt(i[0, 2])}" '
            f'iyy="{fmt(i[1, 1])}" iyz="{fmt(i[1, 2])}" izz="{fmt(i[2, 2])}"/>\n'
            f"    </inertial>\n{visuals}  </link>\n")


def visual(xyz: tuple[float, float, float], geometry: str, material: str) -> str:
    """Render a URDF visual element."""
    return (f'    <visual>\n      <origin xyz="{" ".join(fmt(v) for v in xyz)}" {RPY0}/>\n'
            f"      <geometry>{geometry}</geometry>\n"
            f'      <material name="{material}"/>\n    </visual>\n')


def render_urdf(x: np.ndarray, bodies: dict[str, dict[str, object]]) -> str:
    """Render ``tsctl/robot/shipped/citedi_2dof.urdf``."""
    k, t2 = gains(x), bodies["parts"]["t2"]
    th = THETA_TABLE

    def joint(i: int, parent: str, child: str, xyz: str) -> str:
        coulomb = k[i] * (th[8 + 2 * i] + th[9 + 2 * i]) / 2
        return (f'  <joint name="joint{i + 1}" type="revolute">\n'
                f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
                f'    <origin xyz="{xyz}" {RPY0}/>\n    <axis xyz="0 0 1"/>\n'
                f'    <limit lower="{fmt(-POSITION_LIMIT[i])}" upper="{fmt(POSITION_LIMIT[i])}" '
                f'effort="{fmt(k[i] * U_MAX)}" velocity="{fmt(VELOCITY_LIMIT)}"/>\n'
                f'    <dynamics damping="{fmt(k[i] * th[6 + i])}" friction="{fmt(coulomb)}"/>\n'
                f"  </joint>\n")
    cyl = '<cylinder radius="{}" length="{}"/>'.format
    return ("<?xml version=\"1.0\"?>\n<!-- Generated by scripts/fit_citedi_arm.py; do not edit."
            " CITEDI-IPN planar 2-DOF direct-drive arm (paper section 5), joint axes along"
            " gravity (z up): g(q) = 0. -->\n<robot name=\"citedi_2dof\">\n"
            '  <material name="aluminium"><color rgba="0.77 0.78 0.80 1"/></material>\n'
            '  <material name="motor"><color rgba="0.15 0.15 0.17 1"/></material>\n'
            '  <material name="payload"><color rgba="0.90 0.45 0.10 1"/></material>\n'
            '  <link name="base_link">\n'
            + visual((0, 0, -(T1 + H_MOTOR) / 2), cyl(0.04, fmt(H_MOTOR)), "motor")
            + "  </link>\n"
            + urdf_link("link1", bodies["link1"],
                        visual((L1 / 2, 0, 0), f'<box size="{L1} {W1} {T1}"/>', "aluminium")
                        + visual((L1, 0, -(T1 + H_MOTOR) / 2), cyl(R_MOTOR, H_MOTOR), "motor"))
            + urdf_link("link2", bodies["link2"],
                        visual((L2 / 2, 0, 0), f'<box size="{L2} {W2} {fmt(t2)}"/>', "aluminium")
                        + visual((L2, 0, (t2 + H_TIP) / 2), cyl(R_TIP, H_TIP), "payload"))
            + '  <link name="tool"/>\n'
            + joint(0, "base_link", "link1", "0 0 0")
            + joint(1, "link1", "link2", f"{L1} 0 {Z_ELBOW}")
            + '  <joint name="tool_joint" type="fixed">\n    <parent link="link2"/>\n'
            f'    <child link="tool"/>\n    <origin xyz="{L2} 0 0" {RPY0}/>\n  </joint>\n'
            "</robot>\n")


def render_sidecar(x: np.ndarray) -> str:
    """Render ``tsctl/robot/shipped/citedi_2dof.tsctl.toml``."""
    k, th = gains(x), THETA_TABLE
    text = ("# tsctl robot sidecar: values that URDF cannot hold. Read by tsctl.load_robot.\n"
            "[robot]\n"
            'name = "citedi_2dof"\n'
            'description = "CITEDI-IPN planar 2-DOF direct-drive arm (paper section 5), '
            'horizontal: g = 0"\n'
            'command_unit = "V"\n'
            'controlled_joints = ["joint1", "joint2"]\n'
            "initial_configuration = [1.0, 0.0]   # q(0) [rad]\n"
            'tool_frame = "tool"\n')
    for i in range(2):
        n, tv, tp, tn = i + 1, 7 + i, 9 + 2 * i, 10 + 2 * i
        rows = [("command_gain", k[i], f"k_{n} [N·m/V], tau = K u (27)"),
                ("command_limit", U_MAX, "u_max [V] (40)"),
                ("viscous", k[i] * th[tv - 1], f"F_v [N·m·s/rad]  (= k_{n} theta{tv})"),
                ("coulomb_positive", k[i] * th[tp - 1],
                 f"f_c for qdot >= 0 [N·m] (= k_{n} theta{tp})"),
                ("coulomb_negative", k[i] * th[tn - 1],
                 f"|f_c| for qdot < 0 [N·m] (= k_{n} theta{tn})")]
        text += f"\n[joints.joint{n}]\n" + "".join(
            f"{f'{key} = {float(fmt(value))!r}':<36}# {note}\n" for key, value, note in rows)
        text += (f"{f'encoder_counts = {ENCODER_COUNTS}':<36}# counts/rev, 500 lines x 4 "
                 "(quadrature); docs/citedi_arm.md\n")
    return text


def render_doc_block(x: np.ndarray, fitted: np.ndarray, resid: np.ndarray,
                     bodies: dict[str, dict[str, object]]) -> str:
    """Render the generated block of ``docs/citedi_arm.md``."""
    k, p, th = gains(x), bodies["parts"], THETA_TABLE
    rms = float(np.sqrt(np.mean(resid**2)))
    lines = [BEGIN, "", "| θ | Table 1 [V·s²/rad] | fitted [V·s²/rad] | relative residual |",
             "|---|---:|---:|---:|"]
    lines += [f"| θ{i + 1} | {th[i]:.4f} | {fitted[i]:.6f} | {resid[i]:+.4f} |"
              for i in range(6)]
    lines += ["", f"RMS relative residual over θ1..θ6: {rms:.4f}. Fitted parameters: "
              f"A = {x[0]:.6g} V·s²/rad, B = {x[1]:.6g} V·s²/rad, D = {x[2]:.6g} V·s²/rad, "
              f"rho = k1/k2 = {x[3]:.6g}.", "",
              "| joint | k_i [N·m/V] | effort k_i·2 V [N·m] | F_v [N·m·s/rad] "
              "| f_c, qdot >= 0 [N·m] | \\|f_c\\|, qdot < 0 [N·m] |",
              "|---|---:|---:|---:|---:|---:|"]
    lines += [f"| joint{i + 1} | {k[i]:.6g} | {2 * k[i]:.6g} | {k[i] * th[6 + i]:.6g} | "
              f"{k[i] * th[8 + 2 * i]:.6g} | {k[i] * th[9 + 2 * i]:.6g} |" for i in range(2)]
    lines += ["", f"Geometry (chosen): L1 = {L1} m, L2 = {L2} m; link-1 aluminium bar "
              f"{1e3 * W1:.0f} mm wide, {1e3 * T1:.0f} mm thick ({p['m_bar1']:.4f} kg); "
              f"elbow-motor cylinder r = {1e3 * R_MOTOR:.0f} mm, h = {1e3 * H_MOTOR:.0f} mm; "
              f"link-2 bar width {1e3 * W2:.0f} mm; tip cylinder r = {1e3 * R_TIP:.0f} mm, "
              f"h = {1e3 * H_TIP:.0f} mm; k1 = {K1} N·m/V.", "",
              f"Solved: elbow motor {p['m_motor']:.4f} kg, link-2 bar {p['m_bar2']:.4f} kg "
              f"(thickness {1e3 * p['t2']:.2f} mm), tip payload {p['m_tip']:.4f} kg.", "",
              "| body | mass [kg] | COM x [m] | I_zz at COM [kg·m²] | I_zz about joint [kg·m²] |",
              "|---|---:|---:|---:|---:|"]
    for name in ("link1", "link2"):
        body = bodies[name]
        lines.append(f"| {name} | {body['mass']:.4f} | {body['com'][0]:.4f} | "
                     f"{body['inertia'][2, 2]:.6f} | {body['izz_axis']:.6f} |")
    return "\n".join([*lines, "", END])


def main(argv: list[str] | None = None) -> int:
    """Fit, print the report, and write or ``--check`` the generated files."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true",
                        help="exit 1 if the committed files differ from a regeneration")
    args = parser.parse_args(argv)
    x, fitted, resid = fit_inertial()
    bodies = design(x)
    for i in range(6):
        print(f"theta{i + 1}: table {THETA_TABLE[i]:.4f}  fitted {fitted[i]:.6f}  "
              f"relative residual {resid[i]:+.4f}")
    print(f"RMS relative residual {np.sqrt(np.mean(resid**2)):.4f}; k1 = {K1:g} N·m/V, "
          f"k2 = {gains(x)[1]:.6g} N·m/V")
    block = render_doc_block(x, fitted, resid, bodies)
    doc = DOC_PATH.read_text(encoding="utf-8") if DOC_PATH.exists() else f"{BEGIN}\n{END}\n"
    head, _, rest = doc.partition(BEGIN)
    _, _, tail = rest.partition(END)
    outputs = {URDF_PATH: render_urdf(x, bodies), SIDECAR_PATH: render_sidecar(x),
               DOC_PATH: head + block + tail}
    stale = [path for path, text in outputs.items()
             if not path.exists() or path.read_text(encoding="utf-8") != text]
    if args.check:
        for path in stale:
            print(f"stale: {path.relative_to(ROOT)}", file=sys.stderr)
        return 1 if stale else 0
    for path in stale:
        path.write_text(outputs[path], encoding="utf-8")
        print(f"wrote {path.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
