"""Generator of planar n-link point-mass arms (URDF), the family of the paper's appendix arm.

The arm moves in the vertical x-z plane. Link i is massless with a point mass ``m_i`` at its
distal end, ``l_i`` from joint i. Joint angles are measured from the horizontal (+x) for
joint 1 and relative to the previous link for the others; every axis is -y, so a positive
angle lifts the tip (+z, against gravity). With n = 2 and unit masses and lengths this is
the paper's appendix arm (``models/two_link_arm.urdf``).

Command line (writes the shipped ``models/three_link_arm.urdf``)::

    python -m afsnc_drake.model.models_gen 3 --out afsnc_drake/models/three_link_arm.urdf
    python -m afsnc_drake.model.models_gen 5 --mass 1 --length 0.6 --out five_link_arm.urdf
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy.typing as npt

from afsnc_drake.config.checks import integer
from afsnc_drake.config.params import per_joint
from afsnc_drake.errors import ConfigError

_COLORS = (
    "0.2 0.4 0.8 1",
    "0.9 0.5 0.1 1",
    "0.2 0.7 0.3 1",
    "0.7 0.2 0.6 1",
    "0.8 0.7 0.1 1",
    "0.1 0.6 0.7 1",
)


#: The most links an arm may have: far beyond any arm the controllers are for (the
#: iiwa has 7), and a URDF that Drake parses in well under a second.
MAX_LINKS = 1000


def point_mass_arm_urdf(
    num_links: int,
    masses: npt.ArrayLike = 1.0,
    lengths: npt.ArrayLike = 1.0,
    name: str | None = None,
    base_xyz: Sequence[float] = (0, 0, 0),
) -> str:
    """URDF text of a planar n-link point-mass arm.

    Args:
        num_links: n, the number of links and revolute (continuous) joints (1 to
            :data:`MAX_LINKS`).
        masses: point mass at the tip of each link (kg); a scalar or n values (> 0).
        lengths: length of each link (m); a scalar or n values (> 0).
        name: the robot's name (default ``"<n>_link_point_mass_arm"``).
        base_xyz: where the base is welded to the world (m), e.g. to place two arms side
            by side in one plant.

    Returns:
        The URDF as a string: one actuator per joint, no effort limits.

    Raises:
        ConfigError: ``num_links`` is not an integer >= 1, or a mass or length is not
            finite and > 0 or has the wrong count.
    """
    n = integer(num_links, "num_links", low=1, high=MAX_LINKS)
    m = per_joint(masses, n, "masses")
    lengths = per_joint(lengths, n, "lengths")
    name = name or f"{n}_link_point_mass_arm"
    parts = [
        '<?xml version="1.0"?>',
        "<!--",
        f"  Planar {n}-link point-mass arm in the vertical x-z plane, written by",
        "  afsnc_drake.model.models_gen. Point masses (kg) at the distal link ends: "
        + ", ".join(f"{x:g}" for x in m)
        + ".",
        "  Link lengths (m): " + ", ".join(f"{x:g}" for x in lengths) + ".",
        "  Angles from the horizontal (+x), joint i > 1 relative to link i-1; axes -y, so a",
        "  positive angle lifts the tip. The links themselves carry no mass.",
        "-->",
        f'<robot name="{name}">',
        '  <link name="base">',
        "    <visual>",
        '      <geometry><box size="0.1 0.1 0.1"/></geometry>',
        '      <material name="grey"><color rgba="0.4 0.4 0.4 1"/></material>',
        "    </visual>",
        "  </link>",
    ]
    for i in range(1, n + 1):
        li, mi = float(lengths[i - 1]), float(m[i - 1])
        color = _COLORS[(i - 1) % len(_COLORS)]
        parts += [
            f'  <link name="link{i}">',
            "    <inertial>",
            f'      <origin xyz="{li!r} 0 0"/>',
            f'      <mass value="{mi!r}"/>',
            '      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>',
            "    </inertial>",
            "    <visual>",
            f'      <origin xyz="{li / 2!r} 0 0" rpy="0 1.5707963267948966 0"/>',
            f'      <geometry><cylinder radius="0.02" length="{li!r}"/></geometry>',
            f'      <material name="link{i}_color"><color rgba="{color}"/></material>',
            "    </visual>",
            "    <visual>",
            f'      <origin xyz="{li!r} 0 0"/>',
            '      <geometry><sphere radius="0.06"/></geometry>',
            '      <material name="dark"><color rgba="0.1 0.1 0.1 1"/></material>',
            "    </visual>",
            "  </link>",
        ]
    parts += [
        '  <joint name="base_weld" type="fixed">',
        '    <parent link="world"/>',
        '    <child link="base"/>',
        '    <origin xyz="' + " ".join(repr(float(c)) for c in base_xyz) + '"/>',
        "  </joint>",
    ]
    for i in range(1, n + 1):
        parent = "base" if i == 1 else f"link{i - 1}"
        origin = "0 0 0" if i == 1 else f"{float(lengths[i - 2])!r} 0 0"
        parts += [
            f'  <joint name="joint{i}" type="continuous">',
            f'    <parent link="{parent}"/>',
            f'    <child link="link{i}"/>',
            f'    <origin xyz="{origin}"/>',
            '    <axis xyz="0 -1 0"/>',
            "  </joint>",
        ]
    for i in range(1, n + 1):
        parts += [
            f'  <transmission name="t{i}">',
            "    <type>transmission_interface/SimpleTransmission</type>",
            f'    <joint name="joint{i}"><hardwareInterface>EffortJointInterface'
            "</hardwareInterface></joint>",
            f'    <actuator name="motor{i}"/>',
            "  </transmission>",
        ]
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


def write_point_mass_arm(
    path: str | os.PathLike[str],
    num_links: int,
    masses: npt.ArrayLike = 1.0,
    lengths: npt.ArrayLike = 1.0,
    name: str | None = None,
) -> Path:
    """Writes :func:`point_mass_arm_urdf` to ``path`` (parent folders are created).

    Args:
        path: output file.
        num_links: n (>= 1).
        masses: tip mass per link (kg), scalar or n values.
        lengths: length per link (m), scalar or n values.
        name: the robot's name.

    Returns:
        The path written, as a :class:`pathlib.Path`.
    """
    text = point_mass_arm_urdf(num_links, masses, lengths, name)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def _floats(text: str) -> list[float]:
    return [float(x) for x in text.split(",")]


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m afsnc_drake.model.models_gen N --out FILE [--mass M] [--length L]``.

    Args:
        argv: command-line arguments (default: ``sys.argv[1:]``).

    Returns:
        The exit status: 0, or 2 for bad input (one line on stderr).
    """
    parser = argparse.ArgumentParser(
        prog="python -m afsnc_drake.model.models_gen",
        description="Write the URDF of a planar n-link point-mass arm.",
    )
    parser.add_argument("num_links", type=int, help="number of links (>= 1)")
    parser.add_argument("--out", required=True, help="output URDF file")
    parser.add_argument(
        "--mass",
        type=_floats,
        default=[1.0],
        help="tip mass (kg): one value or n comma-separated values (default 1)",
    )
    parser.add_argument(
        "--length",
        type=_floats,
        default=[1.0],
        help="link length (m): one value or n comma-separated values (default 1)",
    )
    parser.add_argument("--name", default=None, help="robot name")
    args = parser.parse_args(argv)
    masses = args.mass[0] if len(args.mass) == 1 else args.mass
    lengths = args.length[0] if len(args.length) == 1 else args.length
    try:
        path = write_point_mass_arm(args.out, args.num_links, masses, lengths, args.name)
    except ConfigError as exc:
        print(f"models_gen: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(
            f"models_gen: error: --out: cannot write {args.out}: {exc.strerror or exc}",
            file=sys.stderr,
        )
        return 2
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
