"""Watch the closed loop in Drake's Meshcat, and save replays that open from disk.

Each arm is drawn twice: the simulated arm (solid), and a translucent *ghost* at the
desired configuration qd(t), driven by the reference's ``desired_state`` through a second,
visual-only MultibodyPlant of the same URDF (with its own SceneGraph, so the simulated
scene graph holds only the simulated arm). The tip paths, desired and actual, are drawn as
lines as the run goes (one arm: :func:`~afsnc_drake.views.arm_view.add_arm_view`). Here:
starting Meshcat, laying several arms out on a grid under one camera, running each
controller with its label (:mod:`afsnc_drake.views.labels`), and writing the replay.

The Meshcat server binds to the loopback interface by default (Drake's own default, host
``*``, listens on every interface and so exposes the viewer to the network).

A replay is Meshcat's ``StaticHtml()``: one self-contained HTML file (Meshcat's JavaScript,
the scene and the animation inlined) that opens in a browser from disk, without network.

Typical use::

    meshcat = start_meshcat()                       # http://localhost:7000
    results = simulate_in_meshcat(scenario, ["afsnc"], meshcat, rate=1.0)
    write_replay(meshcat, "afsnc.html")
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import typing
from collections.abc import Callable, Iterable

import numpy as np
import numpy.typing as npt
from pydrake.geometry import Meshcat, MeshcatParams, Rgba
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from afsnc_drake.config.params import CONTROLLER_KINDS, check_kind
from afsnc_drake.core.kinds import get_kind
from afsnc_drake.errors import ConfigError
from afsnc_drake.model.plant import moving_bodies
from afsnc_drake.views.arm_view import (
    ACTUAL_PATH_COLOR,
    PUBLISH_PERIOD,
    ArmView,
    add_arm_view,
    tip_point,
)
from afsnc_drake.views.labels import set_label

if typing.TYPE_CHECKING:
    from afsnc_drake.config.scenario import Scenario
    from afsnc_drake.errors import SimulationDiverged
    from afsnc_drake.loop.parts import ClosedLoop
    from afsnc_drake.loop.simulation import SimulationResult

#: Meshcat binds here unless told otherwise: loopback only.
DEFAULT_HOST = "localhost"
#: Colour of each controller's arm in a comparison (the registry's ``meshcat_rgba``:
#: matplotlib's tab10 red, purple, blue, green for the paper's four).
CONTROLLER_COLORS: dict[str, Rgba] = {
    kind: Rgba(*get_kind(kind).meshcat_rgba) for kind in CONTROLLER_KINDS
}


def start_meshcat(
    host: str = DEFAULT_HOST, port: int | np.integer[typing.Any] | None = None
) -> Meshcat:
    """Starts a Meshcat server (Drake's own) bound to ``host``.

    Args:
        host: interface to listen on: ``localhost`` (default, loopback only), an IP
            address, or ``*`` for every interface (exposes the viewer to the network).
        port: TCP port; None lets Drake pick the first free one in 7000-7099.

    Returns:
        The :class:`pydrake.geometry.Meshcat`.

    Raises:
        ConfigError: ``meshcat.host`` or ``meshcat.port`` is invalid, or the server
            could not listen there (e.g. the port is taken).
    """
    if not isinstance(host, str) or not host.strip() or any(c.isspace() for c in host):
        raise ConfigError(
            "meshcat.host",
            f"must be a host name or IP address such as "
            f"localhost or 127.0.0.1 (or * for every interface), got {host!r}",
        )
    params = MeshcatParams()
    params.host = host
    if port is not None:
        if (
            isinstance(port, bool)
            or not isinstance(port, (int, np.integer))
            or not 1 <= int(port) <= 65535
        ):
            raise ConfigError(
                "meshcat.port", f"must be an integer TCP port in 1..65535, got {port!r}"
            )
        params.port = int(port)
    try:
        return Meshcat(params)
    except RuntimeError as exc:
        where = "meshcat.port" if port is not None else "meshcat.host"
        raise ConfigError(
            where,
            f"Meshcat could not listen on {host}:"
            f"{port if port is not None else '7000-7099'}: "
            f"{str(exc).splitlines()[0]}",
        ) from None


# --- layout, camera ------------------------------------------------------------------


def _extent(
    plant: MultibodyPlant, positions: Iterable[npt.NDArray[np.float64]]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(min, max) world x-z box of every moving body's origin and the tip over a
    sequence of joint positions, with the base at the origin."""
    context = plant.CreateDefaultContext()
    body, p_BT = tip_point(plant)
    # (Any: pydrake's stubs spell arrays as ndarray[float64[m, n]], which numpy's do not match)
    p_BQ: typing.Any = p_BT.reshape(3, 1)
    points: list[typing.Any] = [np.zeros(3)]  # (Any: numpy's and the stubs' arrays, mixed)
    for q in positions:
        q_any: typing.Any = q  # (Any: as p_BQ)
        plant.SetPositions(context, q_any)
        for b in moving_bodies(plant):
            points.append(b.EvalPoseInWorld(context).translation())
        points.append(
            plant.CalcPointsPositions(context, body.body_frame(), p_BQ, plant.world_frame())[:, 0]
        )
    pts = np.array(points)
    return pts.min(axis=0), pts.max(axis=0)


def _desired_positions(scenario: Scenario, n: int, samples: int = 64) -> npt.NDArray[np.float64]:
    """qd at ``samples`` times over the scenario (any reference kind), plus q(0)."""
    from afsnc_drake.systems.sources import reference_positions

    t = np.linspace(0.0, float(scenario.duration), samples)
    qd = reference_positions(scenario.reference, n, t)
    q0 = np.broadcast_to(np.asarray(scenario.initial_state.q, float), (n,))
    return np.vstack([qd, q0[None, :]])


@dataclasses.dataclass
class Layout:
    """Where the arms, labels and legend go (all in metres, world frame).

    Attributes:
        offsets: (count, 3) translation of each arm's view.
        lo: (3,) lower corner of one arm's x-z box over its desired path (base at 0).
        hi: (3,) upper corner of that box.
        label_height: height of an arm's label.
        lo_all: (3,) lower corner of the whole drawing (arms, labels, legend).
        hi_all: (3,) upper corner of the whole drawing.
    """

    offsets: npt.NDArray[np.float64]
    lo: npt.NDArray[np.float64]
    hi: npt.NDArray[np.float64]
    label_height: float
    lo_all: npt.NDArray[np.float64]
    hi_all: npt.NDArray[np.float64]

    def label_position(self, i: int) -> npt.NDArray[np.float64]:
        """Lower-left corner of arm ``i``'s label, above its box.

        Args:
            i: index of the arm (0-based, in the order of :attr:`offsets`).

        Returns:
            The (3,) world position (m).
        """
        return self.offsets[i] + np.array([self.lo[0], -0.2, self.hi[2] + 0.5 * self.label_height])

    def legend_position(self) -> npt.NDArray[np.float64]:
        """Lower-left corner of the legend, above everything.

        Returns:
            The (3,) world position (m).
        """
        return np.array([self.lo_all[0], -0.2, self.hi_all[2] - 1.2 * self.label_height])


def grid_layout(scenario: Scenario, plant: MultibodyPlant, count: int, columns: int = 2) -> Layout:
    """Lays ``count`` copies of the arm out on a grid in the x-z plane, left to right
    then top to bottom (the bottom row at z = 0), spaced by the arm's x-z extent over the
    desired path, with room for a label above each arm and a legend on top.

    Args:
        scenario: the Scenario (for the desired path and q(0)).
        plant: a finalized MultibodyPlant of the arm.
        count: number of arms.
        columns: arms per row (at most ``count``).

    Returns:
        A :class:`Layout`.
    """
    lo, hi = _extent(plant, _desired_positions(scenario, plant.num_positions()))
    # The box holds the body origins and the tip; pad it for the links' thickness.
    pad = 0.04 * max(hi[0] - lo[0], hi[2] - lo[2]) + 0.12
    lo, hi = lo - np.array([pad, 0.0, pad]), hi + np.array([pad, 0.0, pad])
    width, height = hi[0] - lo[0], hi[2] - lo[2]
    label = 0.06 * max(width, height, 0.5)
    columns = max(1, min(columns, count))
    rows = (count + columns - 1) // columns
    dx = width + 0.25 * max(width, 0.5)
    dz = height + 2.0 * label + 0.1 * max(width, 0.5)
    offsets = np.array(
        [[(i % columns) * dx, 0.0, (rows - 1 - i // columns) * dz] for i in range(count)]
    )
    lo_all = lo + offsets.min(axis=0) - np.array([0.05, 0.0, 0.05]) * max(width, 0.5)
    hi_all = hi + offsets.max(axis=0) + np.array([0.05 * max(width, 0.5), 0.0, 3.5 * label])
    # Move the drawing so that its lower-left corner is at the world origin (see
    # frame_camera).
    shift = np.array([-lo_all[0], 0.0, -lo_all[2]])
    return Layout(offsets + shift, lo, hi, label, lo_all + shift, hi_all + shift)


def frame_camera(meshcat: Meshcat, width: float, height: float, aspect: float = 1.6) -> None:
    """Looks at the x-z box [0, width] x [0, height] (m) with an orthographic camera
    from the -y side: the arm moves in the x-z plane, and with an orthographic camera the
    ghost and the arm line up exactly as they are in that plane, whatever their depth.
    Uses Meshcat's 2D render mode, which also hides the grid, axes and background.

    The box is centred vertically and fits any window at least ``aspect`` wide. (The
    viewer keeps the camera's left, top and bottom and recomputes its right edge from
    the window's aspect; Drake 1.51 also sends the bottom equal to the left, so both are
    set to the same value.)

    Args:
        meshcat: the Meshcat.
        width: width of the box (m), > 0.
        height: height of the box (m), > 0.
        aspect: narrowest window width / height that must show the whole box.
    """
    top = max(float(height), float(width) / float(aspect))
    margin = (top - float(height)) / 2.0
    # (Any: the stubs take an ndarray where pybind11 converts any sequence)
    p_WC: typing.Any = [0.0, -10.0, 0.0]
    meshcat.Set2dRenderMode(
        RigidTransform(p_WC), -margin, width + margin, -margin, float(height) + margin
    )


# --- running -------------------------------------------------------------------------


@dataclasses.dataclass
class MeshcatRun:
    """One controller's run drawn in Meshcat.

    Attributes:
        kind: the controller kind.
        loop: the built ClosedLoop.
        view: its :class:`ArmView`.
        result: the :class:`~afsnc_drake.loop.simulation.SimulationResult` (None if the run
            diverged).
        error: the :class:`~afsnc_drake.errors.SimulationDiverged` of a run that
            diverged, else None.
    """

    kind: str
    loop: ClosedLoop
    view: ArmView
    result: SimulationResult | None = None
    error: SimulationDiverged | None = None


def _check_rate(rate: float) -> float:
    try:
        value = float(rate)
    except (TypeError, ValueError):
        value = float("nan")
    if not math.isfinite(value) or value < 0:
        raise ConfigError(
            "rate",
            f"must be a target real-time rate >= 0 (1 = real time, "
            f"0 = as fast as possible), got {rate!r}",
        )
    return value


def simulate_in_meshcat(
    scenario: Scenario,
    controllers: Iterable[str],
    meshcat: Meshcat,
    rate: float = 1.0,
    record: bool = True,
    live: bool = True,
    publish_period: float = PUBLISH_PERIOD,
    on_result: Callable[[str, SimulationResult | SimulationDiverged], object] | None = None,
    keep_going: bool = False,
) -> list[MeshcatRun]:
    """Runs each controller on ``scenario`` in turn, drawing it in ``meshcat``: one arm
    (with its ghost at qd and tip paths) per controller, laid out side by side when there
    are several, coloured per controller with a label.

    Each controller runs in its own diagram, exactly as
    :func:`~afsnc_drake.loop.simulation.simulate` runs it (the visualizers only read ports), so
    the logged results do not depend on the drawing.

    Args:
        scenario: a :class:`~afsnc_drake.config.scenario.Scenario`.
        controllers: controller kinds, e.g. ``["afsnc"]`` or all four.
        meshcat: a Meshcat (see :func:`start_meshcat`).
        rate: target real-time rate of each run (1 = real time, 0 = as fast as possible).
        record: record the runs into Meshcat's animation (for :func:`write_replay`);
            all runs go into one animation, on the same clock.
        live: send the drawing to connected browsers as it runs (False: only record).
        publish_period: visualizer period (s).
        on_result: optional callable ``(kind, result)`` called after each run
            (``result`` is the SimulationDiverged of a run that diverged).
        keep_going: when a run diverges (SimulationDiverged), record it in its
            :class:`MeshcatRun` and go on with the next controller; else raise it. Either
            way the recording so far is published, so a replay can still be written.

    Returns:
        A list of :class:`MeshcatRun`, one per controller, in order.
    """
    from afsnc_drake.errors import SimulationDiverged
    from afsnc_drake.loop.assembly import add_closed_loop
    from afsnc_drake.loop.simulation import run_checked

    rate = _check_rate(rate)
    controllers = list(controllers)
    if not controllers:
        raise ConfigError("controller", "give at least one controller kind")
    for kind in controllers:
        check_kind(kind)
    several = len(controllers) > 1
    if record:
        meshcat.StartRecording(
            frames_per_second=1.0 / float(publish_period),
            set_visualizations_while_recording=bool(live),
        )
    runs: list[MeshcatRun] = []
    layout: Layout | None = None
    try:
        for i, kind in enumerate(controllers):
            builder = DiagramBuilder()
            loop = add_closed_loop(builder, scenario, kind)
            if layout is None:
                layout = grid_layout(scenario, loop.plant, len(controllers))
                frame_camera(meshcat, *(layout.hi_all - layout.lo_all)[[0, 2]])
            color = CONTROLLER_COLORS[kind] if several else None
            view = add_arm_view(
                builder,
                loop,
                meshcat,
                prefix=kind,
                offset=layout.offsets[i],
                color=color,
                publish_period=publish_period,
            )
            loop.diagram = builder.Build()
            loop.diagram.set_name(f"closed_loop_{kind}_meshcat")
            label_color = CONTROLLER_COLORS[kind] if several else ACTUAL_PATH_COLOR
            label = functools.partial(
                set_label,
                meshcat=meshcat,
                path=f"/drake/labels/{kind}",
                color=label_color,
                position=layout.label_position(i),
                height=layout.label_height,
            )
            label(text=kind.upper())
            simulator = Simulator(loop.diagram)
            simulator.set_target_realtime_rate(rate)
            run = MeshcatRun(kind, loop, view)
            runs.append(run)
            outcome: SimulationResult | SimulationDiverged
            try:
                outcome = run.result = run_checked(loop, simulator)
            except SimulationDiverged as exc:
                if not keep_going:
                    raise
                outcome = run.error = exc
                label(text=f"{kind.upper()}  diverged at t = {exc.time:.3f} s")
            else:
                rms = " / ".join(f"{x:.4f}" for x in run.result.metrics["rms"])
                label(text=f"{kind.upper()}  rms {rms} rad")
            if on_result is not None:
                on_result(kind, outcome)
    finally:
        if layout is not None:
            set_label(
                meshcat,
                "/drake/labels/legend",
                "solid: simulated arm    gold ghost: desired qd(t)    lines: tip paths",
                Rgba(0.15, 0.15, 0.15, 1.0),
                layout.legend_position(),
                0.7 * layout.label_height,
                max_width=layout.hi_all[0] - layout.lo_all[0] - layout.lo[0],
            )
        if record:
            meshcat.StopRecording()
            meshcat.PublishRecording()
    return runs


def write_replay(meshcat: Meshcat, path: str | os.PathLike[str]) -> int:
    """Writes Meshcat's self-contained ``StaticHtml()`` (scene plus recorded animation)
    to ``path``, atomically. Publish the recording first (as
    :func:`simulate_in_meshcat` does).

    Args:
        meshcat: the Meshcat.
        path: the .html file to write.

    Returns:
        The number of bytes written.
    """
    from afsnc_drake.files.outputs import write_bytes

    html = meshcat.StaticHtml().encode("utf-8")
    write_bytes(path, html)  # atomic, with the usual 0666 & ~umask mode
    return len(html)
