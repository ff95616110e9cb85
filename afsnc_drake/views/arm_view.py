"""One arm in Meshcat: the simulated arm, a translucent *ghost* at the desired
configuration qd(t), and the desired and actual tip paths (:func:`add_arm_view`), for the
project's closed loop or for any diagram with a MultibodyPlant.

The ghost is driven by the reference's ``desired_state`` through a second, visual-only
MultibodyPlant of the same URDF (with its own SceneGraph, so the simulated scene graph
holds only the simulated arm). The tip paths are drawn as lines as the run goes
(:class:`TipPaths`).

Typical use (before ``builder.Build()``)::

    loop = add_closed_loop(builder, scenario, "afsnc")
    view = add_arm_view(builder, loop, start_meshcat())
"""

from __future__ import annotations

import dataclasses
import math
import os
import typing

import numpy as np
import numpy.typing as npt
from pydrake.geometry import (
    IllustrationProperties,
    Meshcat,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Rgba,
    Role,
    SceneGraph,
    SourceId,
)
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import PackageMap, Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex, ModelInstanceIndex, RigidBody
from pydrake.systems.framework import Context, DiagramBuilder, LeafSystem, OutputPort, System
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from afsnc_drake.errors import ConfigError
from afsnc_drake.model.plant import load_arm_into, moving_bodies

if typing.TYPE_CHECKING:
    from afsnc_drake.loop.parts import ClosedLoop

#: Visualizer publish period (s): binary-friendly, so that its events never land a
#: rounding error away from the 5 ms control events (Drake #15021).
PUBLISH_PERIOD = 1.0 / 32.0
#: The ghost arm at qd: translucent gold.
GHOST_COLOR = Rgba(1.0, 0.75, 0.0, 0.5)
#: How far (m) the ghost is drawn behind the arm, away from the camera: the arm keeps
#: its true colours and the ghost shows wherever the arm is not where it should be.
GHOST_DEPTH = 0.1
#: Colour of the actual tip path when the arm keeps its URDF colours.
ACTUAL_PATH_COLOR = Rgba(0.2, 0.4, 0.8, 1.0)
#: Colour of the desired tip path.
DESIRED_PATH_COLOR = Rgba(0.85, 0.6, 0.0, 1.0)


def _recolor(scene_graph: SceneGraph, source_id: SourceId, rgba: Rgba) -> None:
    """Replaces the illustration colour of every geometry of ``source_id``."""
    inspector = scene_graph.model_inspector()
    for gid in inspector.GetAllGeometryIds():
        if inspector.GetOwningSourceName(gid) != inspector.GetName(source_id):
            continue
        old = inspector.GetIllustrationProperties(gid)
        if old is None:
            continue
        props = IllustrationProperties(old)
        props.UpdateProperty("phong", "diffuse", rgba)
        # Remove and assign anew (a kReplace of illustration logs a warning meant for
        # running visualizers; these are not initialized yet).
        scene_graph.RemoveRole(source_id, gid, Role.kIllustration)
        scene_graph.AssignRole(source_id, gid, props)


def tip_point(plant: MultibodyPlant) -> tuple[RigidBody, npt.NDArray[np.float64]]:
    """The point traced as the arm's tip: the centre of mass of the last moving body (for
    the paper's arm, the point mass at the end of link 2), or the body origin when it has
    no mass.

    Args:
        plant: a finalized MultibodyPlant of the arm.

    Returns:
        (body, p_BT): the body and the (3,) position of the point in its frame (m).
    """
    body = moving_bodies(plant)[-1]
    context = plant.CreateDefaultContext()
    mass = body.get_mass(context)
    p = body.CalcCenterOfMassInBodyFrame(context) if mass > 0 else np.zeros(3)
    return body, np.asarray(p, dtype=float).reshape(3)


class TipPaths(LeafSystem):
    """Draws the desired and actual tip paths in Meshcat as the run goes.

    A publish-only system: every ``period`` it appends the tip positions of the arm at
    ``state`` [q, v] and at ``desired_state`` [qd, vd] and redraws both lines. The lines
    start afresh at each initialization.

    Ports:
        inputs: ``state`` (2n), ``desired_state`` (2n).

    Args:
        plant: a finalized MultibodyPlant of the arm (for forward kinematics only).
        meshcat: the Meshcat to draw in.
        path: Meshcat path; the lines go to ``path/actual`` and ``path/desired``.
        actual_color: Rgba of the actual path.
        desired_color: Rgba of the desired path.
        period: seconds between points.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        meshcat: Meshcat,
        path: str,
        actual_color: Rgba,
        desired_color: Rgba,
        period: float = PUBLISH_PERIOD,
    ) -> None:
        LeafSystem.__init__(self)
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        self._body, self._p_BT = tip_point(plant)
        self._meshcat = meshcat
        self._path = path
        self._colors = {"actual": actual_color, "desired": desired_color}
        self._points: dict[str, list[npt.NDArray[np.float64]]] = {"actual": [], "desired": []}
        n = plant.num_positions()
        self._n = n
        self.DeclareVectorInputPort("state", 2 * n)
        self.DeclareVectorInputPort("desired_state", 2 * n)
        self.DeclareInitializationPublishEvent(self._restart)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._append)
        self.DeclareForcedPublishEvent(self._append)

    def tip_position(self, q: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """World position of the traced tip point at joint positions ``q``.

        Args:
            q: joint positions (n).

        Returns:
            The (3,) position in the world frame (m).
        """
        # (Any: pydrake's stubs spell arrays as ndarray[float64[m, 1]], which numpy's do not
        # match)
        positions: typing.Any = q
        p_BT: typing.Any = self._p_BT.reshape(3, 1)
        self._plant.SetPositions(self._context, positions)
        return self._plant.CalcPointsPositions(
            self._context,
            self._body.body_frame(),
            p_BT,
            self._plant.world_frame(),
        )[:, 0]

    def _restart(self, context: Context) -> None:
        # The periodic event at t = 0 draws the first point.
        for points in self._points.values():
            points.clear()

    def _append(self, context: Context) -> None:
        for name, port in (("actual", 0), ("desired", 1)):
            # (Any: the stubs' Eval returns object)
            state: typing.Any = self.get_input_port(port).Eval(context)
            q = state[: self._n]
            self._points[name].append(self.tip_position(q))
            # (Any: as in tip_position, for SetLine's (3, n) vertices)
            pts: typing.Any = np.array(self._points[name]).T
            if pts.shape[1] >= 2:
                self._meshcat.SetLine(f"{self._path}/{name}", pts, 2.0, self._colors[name])


def _load_ghost(
    ghost_plant: MultibodyPlant, model: str | os.PathLike[str], package_map: PackageMap | None
) -> None:
    """Parses the arm's ``model`` into the ghost plant: a file path as the simulation
    does (:func:`~afsnc_drake.model.plant.load_arm_into`), or a ``package://`` URL through
    Drake's package map (``package_map``: the packages the user's own Parser knew)."""
    if isinstance(model, str) and model.startswith("package://"):
        parser = Parser(ghost_plant)
        if package_map is not None:
            parser.package_map().AddMap(package_map)
        try:
            # (Drake binds AddModels(url=) to this very method; the stubs know only this name)
            parser.AddModelsFromUrl(model)
        except Exception as exc:
            first = str(exc).strip().splitlines()[0][:200] if str(exc).strip() else type(exc)
            raise ConfigError(
                "model",
                f"could not load {model} (pass the package_map your Parser used): {first}",
            ) from None
        return
    load_arm_into(ghost_plant, model, field="model")


def _copy_base_welds(
    plant: MultibodyPlant,
    model_instance: ModelInstanceIndex | None,
    ghost_plant: MultibodyPlant,
) -> None:
    """Welds each root body of the (unfinalized) ghost, one no joint of its model
    moves, to the world at the pose the same body has in ``plant`` where the user welded
    it there (e.g. ``plant.WeldFrames(world, base, X_WB)`` in their code): without it the
    ghost would float (7 more positions) and ignore the weld's pose."""
    children = {
        int(ghost_plant.get_joint(j).child_body().index()) for j in ghost_plant.GetJointIndices()
    }
    world = plant.world_body()
    default = None
    for index in range(1, ghost_plant.num_bodies()):
        body = ghost_plant.get_body(BodyIndex(index))
        if int(body.index()) in children:
            continue
        name = body.name()
        if model_instance is not None:
            if not plant.HasBodyNamed(name, model_instance):
                continue
            mine = plant.GetBodyByName(name, model_instance)
        else:
            if not plant.HasBodyNamed(name):
                continue
            mine = plant.GetBodyByName(name)
        welded = {int(b.index()) for b in plant.GetBodiesWeldedTo(mine)}
        if int(world.index()) not in welded:
            continue
        if default is None:
            default = plant.CreateDefaultContext()
        X_WB = plant.EvalBodyPoseInWorld(default, mine)
        ghost_plant.WeldFrames(ghost_plant.world_frame(), body.body_frame(), X_WB)


@dataclasses.dataclass
class ArmView:
    """What :func:`add_arm_view` added for one arm.

    Attributes:
        prefix: Meshcat path of the arm under ``/drake``: the simulated arm is at
            ``/drake/<prefix>/actual``, the ghost at ``/drake/<prefix>/desired/arm``
            (``/drake/<prefix>/desired`` is shifted GHOST_DEPTH away from the camera),
            the tip paths at ``/drake/<prefix>/tip_path/{actual,desired}``.
        visualizer: the MeshcatVisualizer of the simulated arm.
        ghost_visualizer: the MeshcatVisualizer of the ghost (None without ghost).
        ghost_plant: the visual-only plant of the ghost (None without ghost).
        tip_paths: the :class:`TipPaths` system (None without tip paths).
        offset: (3,) translation of the whole view in the world (m).
    """

    prefix: str
    visualizer: MeshcatVisualizer
    ghost_visualizer: MeshcatVisualizer | None
    ghost_plant: MultibodyPlant | None
    tip_paths: TipPaths | None
    offset: npt.NDArray[np.float64]


def add_arm_view(
    builder: DiagramBuilder,
    loop: ClosedLoop | None = None,
    meshcat: Meshcat | None = None,
    prefix: str = "arm",
    offset: npt.ArrayLike = (0.0, 0.0, 0.0),
    color: Rgba | None = None,
    ghost: bool = True,
    tip_paths: bool = True,
    publish_period: float = PUBLISH_PERIOD,
    *,
    plant: MultibodyPlant | None = None,
    scene_graph: SceneGraph | None = None,
    desired_state: OutputPort | None = None,
    model: str | os.PathLike[str] | None = None,
    model_instance: ModelInstanceIndex | None = None,
    package_map: PackageMap | None = None,
) -> ArmView:
    """Adds a simulated arm, a ghost arm at qd and the tip paths to ``meshcat``, for the
    project's closed loop (``loop``) or for any diagram with a MultibodyPlant (``plant``,
    ``scene_graph``, ``model`` and ``desired_state``). Call before ``builder.Build()``.

    Args:
        builder: the DiagramBuilder holding the plant.
        loop: a :class:`~afsnc_drake.loop.parts.ClosedLoop` not yet built, or None to name
            the parts below instead.
        meshcat: a :class:`pydrake.geometry.Meshcat` (see
            :func:`~afsnc_drake.views.meshcat.start_meshcat`).
        plant: (without ``loop``) the MultibodyPlant; it may hold other models too.
        scene_graph: (without ``loop``) its SceneGraph.
        desired_state: (without ``loop``) the output port of the arm's [qd, vd], for the
            ghost and the desired tip path (None: neither is drawn).
        model: (without ``loop``) the arm's URDF (the ghost is a copy of it): a path or a
            ``package://`` URL. An arm whose base the diagram welds to the world in code
            (``plant.WeldFrames``) gets the same weld, at the same pose, in the ghost.
        model_instance: (without ``loop``) the arm's model instance in ``plant`` (its
            state drives the actual tip path); None: the whole plant is the arm.
        package_map: (with a ``package://`` model) a PackageMap holding the packages your
            own Parser used (e.g. ``parser.package_map()``); None: Drake's default map.
        prefix: Meshcat path under ``/drake`` for this arm (see :class:`ArmView`).
        offset: (3,) world translation of the view (m), to place several arms side by
            side; it moves the drawing only, not the simulation.
        color: an Rgba for the whole simulated arm, or None for the URDF's colours.
        ghost: draw the translucent ghost arm at qd.
        tip_paths: draw the desired and actual tip paths.
        publish_period: visualizer period (s); keep it binary-friendly (1/32, 1/64)
            beside the 5 ms controller.

    Returns:
        An :class:`ArmView`.

    Raises:
        ConfigError: ``prefix`` is empty, ``publish_period`` is not > 0, or ``model`` cannot
            be loaded or has another number of joints than ``desired_state``.
    """
    if not isinstance(prefix, str) or not prefix.strip("/") or " " in prefix:
        raise ConfigError(
            "meshcat.prefix", f"must be a non-empty Meshcat path without spaces, got {prefix!r}"
        )
    prefix = prefix.strip("/")
    period = float(publish_period)
    if not math.isfinite(period) or period <= 0:
        raise ConfigError(
            "meshcat.publish_period", f"must be a number of seconds > 0, got {publish_period!r}"
        )
    # (Any: pydrake's stubs spell arrays as ndarray[float64[3, 1]], which numpy's do not match)
    p_WV: typing.Any = np.asarray(offset, dtype=float).reshape(3)
    if meshcat is None:
        raise ConfigError("meshcat", "add_arm_view needs a Meshcat (start_meshcat())")
    if loop is not None:
        # (ClosedLoop types its SceneGraph and its reference Diagram as object)
        plant, scene_graph = loop.plant, typing.cast(SceneGraph, loop.scene_graph)
        desired_state = typing.cast(System, loop.reference).GetOutputPort("desired_state")
        model, model_instance = loop.scenario.plant.model, None
    elif plant is None or scene_graph is None or model is None:
        raise ConfigError(
            "add_arm_view", "needs a loop, or plant, scene_graph and model (the arm's URDF)"
        )
    if desired_state is None:
        ghost = tip_paths = False
    desired_port = desired_state
    state_port = (
        plant.get_state_output_port()
        if model_instance is None
        else plant.get_state_output_port(model_instance)
    )
    if color is not None:
        # (the plant of a SceneGraph has a SourceId; the stubs allow None)
        _recolor(scene_graph, typing.cast(SourceId, plant.get_source_id()), color)
    visualizer = MeshcatVisualizer.AddToBuilder(
        builder,
        scene_graph,
        meshcat,
        MeshcatVisualizerParams(
            publish_period=period, prefix=f"{prefix}/actual", role=Role.kIllustration
        ),
    )
    visualizer.set_name(f"meshcat_{prefix.replace('/', '_')}_actual")

    ghost_plant: MultibodyPlant | None = None
    ghost_visualizer: MeshcatVisualizer | None = None
    paths: TipPaths | None = None
    # (desired_port is None only when neither the ghost nor the tip paths are drawn)
    if desired_port is not None and (ghost or tip_paths):
        # A second, visual-only plant of the same URDF, with its own SceneGraph.
        ghost_plant = MultibodyPlant(0.0)
        ghost_plant.set_name(f"{prefix.replace('/', '_')}_ghost_plant")
        ghost_scene_graph = SceneGraph() if ghost else None
        if ghost_scene_graph is not None:
            builder.AddNamedSystem(
                f"{prefix.replace('/', '_')}_ghost_scene_graph", ghost_scene_graph
            )
            ghost_plant.RegisterAsSourceForSceneGraph(ghost_scene_graph)
        _load_ghost(ghost_plant, model, package_map)
        _copy_base_welds(plant, model_instance, ghost_plant)
        ghost_plant.Finalize()
        size = desired_port.size()
        if 2 * ghost_plant.num_positions() != size or ghost_plant.num_velocities() * 2 != size:
            raise ConfigError(
                "model",
                f"the ghost of {model} has {ghost_plant.num_positions()} positions and "
                f"{ghost_plant.num_velocities()} velocities; desired_state has {size} entries "
                "([qd, vd] of the arm's joints)",
            )
        if ghost_scene_graph is not None:  # the ghost
            to_pose = MultibodyPositionToGeometryPose(ghost_plant, input_multibody_state=True)
            builder.AddNamedSystem(f"{prefix.replace('/', '_')}_ghost_pose", to_pose)
            builder.Connect(desired_port, to_pose.get_input_port())
            # (registered with ghost_scene_graph above: it has a SourceId)
            ghost_source = typing.cast(SourceId, ghost_plant.get_source_id())
            builder.Connect(
                to_pose.get_output_port(),
                ghost_scene_graph.get_source_pose_port(ghost_source),
            )
            _recolor(ghost_scene_graph, ghost_source, GHOST_COLOR)
            ghost_visualizer = MeshcatVisualizer.AddToBuilder(
                builder,
                ghost_scene_graph,
                meshcat,
                MeshcatVisualizerParams(
                    publish_period=period, prefix=f"{prefix}/desired/arm", role=Role.kIllustration
                ),
            )
            ghost_visualizer.set_name(f"meshcat_{prefix.replace('/', '_')}_desired")
        if tip_paths:
            paths = TipPaths(
                ghost_plant,
                meshcat,
                f"/drake/{prefix}/tip_path",
                color if color is not None else ACTUAL_PATH_COLOR,
                DESIRED_PATH_COLOR,
                period,
            )
            builder.AddNamedSystem(f"{prefix.replace('/', '_')}_tip_paths", paths)
            builder.Connect(state_port, paths.get_input_port(0))
            builder.Connect(desired_port, paths.get_input_port(1))

    # The offset sits on the parent of the visualizers' prefixes, which they never delete.
    meshcat.SetTransform(f"/drake/{prefix}", RigidTransform(p_WV))
    # The ghost sits GHOST_DEPTH behind the arm (away from the -y camera): no z-fighting
    # where they coincide, and no visible shift under the orthographic camera.
    if ghost:
        # (Any: the stubs take an ndarray where pybind11 converts any sequence)
        p_VD: typing.Any = [0.0, GHOST_DEPTH, 0.0]
        meshcat.SetTransform(f"/drake/{prefix}/desired", RigidTransform(p_VD))
    return ArmView(prefix, visualizer, ghost_visualizer, ghost_plant, paths, p_WV)
