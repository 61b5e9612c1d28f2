"""Write a URDF from a D-H table, with simple visual geometry for Meshcat.

Joint i of the URDF sits at ``B_{i-1} · Rz(theta0_i)`` in link i-1, where
``B_i = Tz(d_i) · Tx(a_i) · Rx(alpha_i) · Ry(beta_i)`` and ``B_0 = I``; a fixed joint puts the
camera at ``B_n`` in link n. Then the URDF's forward kinematics equals the D-H product exactly.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from pinocal.model.dh import DHTable, elementary

COLOURS = {"link": "0.75 0.75 0.78 1", "joint": "0.20 0.35 0.70 1", "camera": "0.15 0.15 0.15 1"}


def link_offset(table: DHTable, i: int) -> np.ndarray:
    """B_i = Tz(d) Tx(a) Rx(alpha) Ry(beta) for 0-based link i, shape (4, 4)."""
    T = np.eye(4)
    for kind in ("d", "a", "alpha", "beta"):
        T = T @ elementary(kind, table.column(kind)[i])
    return T


def joint_origin(table: DHTable, i: int) -> np.ndarray:
    """Placement of URDF joint i (0-based) in its parent link, shape (4, 4)."""
    previous = np.eye(4) if i == 0 else link_offset(table, i - 1)
    return previous @ elementary("theta", table.theta0[i])


def _num(value: float) -> str:
    """Shortest text that reads back as the same float."""
    return repr(float(value))


def _origin(T: np.ndarray) -> str:
    xyz = " ".join(_num(v) for v in T[:3, 3])
    rpy = " ".join(_num(v) for v in pin.rpy.matrixToRpy(T[:3, :3]))
    return f'<origin xyz="{xyz}" rpy="{rpy}"/>'


def _visual(shape: str, xyz: str, rpy: str, colour: str) -> str:
    return (
        f'    <visual><origin xyz="{xyz}" rpy="{rpy}"/><geometry>{shape}</geometry>'
        f'<material name="{colour}"><color rgba="{COLOURS[colour]}"/></material></visual>'
    )


def _link_visuals(table: DHTable, i: int) -> list[str]:
    """A joint drum on the link's z axis and two rods to the next joint: along z by d, x by a."""
    d, a = table.d[i], table.a[i]
    visuals = [_visual('<cylinder radius="0.07" length="0.18"/>', "0 0 0", "0 0 0", "joint")]
    if abs(d) > 1e-9:
        cyl = f'<cylinder radius="0.045" length="{_num(abs(d))}"/>'
        visuals.append(_visual(cyl, f"0 0 {_num(d / 2)}", "0 0 0", "link"))
    if abs(a) > 1e-9:
        cyl = f'<cylinder radius="0.045" length="{_num(abs(a))}"/>'
        visuals.append(_visual(cyl, f"{_num(a / 2)} 0 {_num(d)}", f"0 {_num(np.pi / 2)} 0", "link"))
    return visuals


def urdf_from_dh(table: DHTable) -> str:
    """The URDF text of a D-H table: links ``link0..linkn``, joints ``joint1..jointn``, camera."""
    base = _visual('<cylinder radius="0.12" length="0.10"/>', "0 0 -0.05", "0 0 0", "joint")
    parts = [f'<robot name="{table.name}">', '  <link name="link0">', base, "  </link>"]
    for i in range(table.n):
        parts += [f'  <link name="link{i + 1}">', *_link_visuals(table, i), "  </link>"]
        parts += [
            f'  <joint name="joint{i + 1}" type="revolute">',
            f'    <parent link="link{i}"/><child link="link{i + 1}"/>',
            f"    {_origin(joint_origin(table, i))}",
            '    <axis xyz="0 0 1"/>',
            f'    <limit lower="{_num(table.lower[i])}" upper="{_num(table.upper[i])}"'
            ' effort="100" velocity="1"/>',
            "  </joint>",
        ]
    camera = [
        _visual('<box size="0.08 0.08 0.10"/>', "0 0 -0.05", "0 0 0", "camera"),
        _visual('<cylinder radius="0.025" length="0.04"/>', "0 0 0.02", "0 0 0", "joint"),
    ]
    parts += [f'  <link name="{table.camera_frame}">', *camera, "  </link>"]
    parts += [
        f'  <joint name="{table.camera_frame}_mount" type="fixed">',
        f'    <parent link="link{table.n}"/><child link="{table.camera_frame}"/>',
        f"    {_origin(link_offset(table, table.n - 1))}",
        "  </joint>",
        "</robot>",
        "",
    ]
    return "\n".join(parts)
