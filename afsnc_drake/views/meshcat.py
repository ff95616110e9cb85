"""Watch the closed loop in Drake's Meshcat, and save replays that open from disk.

Each arm is drawn twice: the simulated arm (solid), and a translucent *ghost* at the
desired configuration qd(t), driven by the reference's ``desired_state`` through a second,
visual-only MultibodyPlant of the same URDF (with its own SceneGraph, so the simulated
scene graph holds only the simulated arm). The tip paths, desired and actual, are drawn as
lines as the run goes.

The Meshcat server binds to the loopback interface by default (Drake's own default, host
``*``, listens on every interface and so exposes the viewer to the network).

A replay is Meshcat's ``StaticHtml()``: one self-contained HTML file (Meshcat's JavaScript,
the scene and the animation inlined) that opens in a browser from disk, without network.

Typical use::

    meshcat = start_meshcat()                       # http://localhost:7000
    results = simulate_in_meshcat(scenario, ["afsnc"], meshcat, rate=1.0)
    write_replay(meshcat, "afsnc.html")
"""

import base64
import dataclasses
import io
import json
import math

import numpy as np
from pydrake.common import MemoryFile
from pydrake.geometry import (
    IllustrationProperties,
    InMemoryMesh,
    Mesh,
    Meshcat,
    MeshcatParams,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Rgba,
    Role,
    SceneGraph,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from afsnc_drake.config.params import check_kind
from afsnc_drake.errors import ConfigError
from afsnc_drake.model.plant import load_arm_into, moving_bodies

#: Meshcat binds here unless told otherwise: loopback only.
DEFAULT_HOST = "localhost"
#: Visualizer publish period (s): binary-friendly, so that its events never land a
#: rounding error away from the 5 ms control events (Drake #15021).
PUBLISH_PERIOD = 1.0 / 32.0
#: Colour of each controller's arm in a comparison (matplotlib's tab10 red, purple,
#: blue, green).
CONTROLLER_COLORS = {
    "smc": Rgba(0.84, 0.15, 0.16, 1.0),
    "nnsmc": Rgba(0.58, 0.40, 0.74, 1.0),
    "nnsmac": Rgba(0.12, 0.47, 0.71, 1.0),
    "afsnc": Rgba(0.17, 0.63, 0.17, 1.0),
}
#: The ghost arm at qd: translucent gold.
GHOST_COLOR = Rgba(1.0, 0.75, 0.0, 0.5)
#: How far (m) the ghost is drawn behind the arm, away from the camera: the arm keeps
#: its true colours and the ghost shows wherever the arm is not where it should be.
GHOST_DEPTH = 0.1
#: Colour of the actual tip path when the arm keeps its URDF colours.
ACTUAL_PATH_COLOR = Rgba(0.2, 0.4, 0.8, 1.0)
#: Colour of the desired tip path.
DESIRED_PATH_COLOR = Rgba(0.85, 0.6, 0.0, 1.0)


def start_meshcat(host=DEFAULT_HOST, port=None):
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


def _recolor(scene_graph, source_id, rgba):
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


def _tip_point(plant):
    """(body, p_BT): the point traced as the arm's tip: the centre of mass of the last
    moving body (for the paper's arm, the point mass at the end of link 2), or the body
    origin when it has no mass."""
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

    def __init__(self, plant, meshcat, path, actual_color, desired_color, period=PUBLISH_PERIOD):
        LeafSystem.__init__(self)
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        self._body, self._p_BT = _tip_point(plant)
        self._meshcat = meshcat
        self._path = path
        self._colors = {"actual": actual_color, "desired": desired_color}
        self._points = {"actual": [], "desired": []}
        n = plant.num_positions()
        self._n = n
        self.DeclareVectorInputPort("state", 2 * n)
        self.DeclareVectorInputPort("desired_state", 2 * n)
        self.DeclareInitializationPublishEvent(self._restart)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._append)
        self.DeclareForcedPublishEvent(self._append)

    def tip_position(self, q):
        """World position of the traced tip point at joint positions ``q``.

        Args:
            q: joint positions (n).

        Returns:
            The (3,) position in the world frame (m).
        """
        self._plant.SetPositions(self._context, q)
        return self._plant.CalcPointsPositions(
            self._context,
            self._body.body_frame(),
            self._p_BT.reshape(3, 1),
            self._plant.world_frame(),
        )[:, 0]

    def _restart(self, context):
        # The periodic event at t = 0 draws the first point.
        for points in self._points.values():
            points.clear()

    def _append(self, context):
        for name, port in (("actual", 0), ("desired", 1)):
            q = self.get_input_port(port).Eval(context)[: self._n]
            self._points[name].append(self.tip_position(q))
            pts = np.array(self._points[name]).T
            if pts.shape[1] >= 2:
                self._meshcat.SetLine(f"{self._path}/{name}", pts, 2.0, self._colors[name])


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
    visualizer: object
    ghost_visualizer: object
    ghost_plant: object
    tip_paths: object
    offset: np.ndarray


def add_arm_view(
    builder,
    loop=None,
    meshcat=None,
    prefix="arm",
    offset=(0.0, 0.0, 0.0),
    color=None,
    ghost=True,
    tip_paths=True,
    publish_period=PUBLISH_PERIOD,
    *,
    plant=None,
    scene_graph=None,
    desired_state=None,
    model=None,
    model_instance=None,
):
    """Adds a simulated arm, a ghost arm at qd and the tip paths to ``meshcat``, for the
    project's closed loop (``loop``) or for any diagram with a MultibodyPlant (``plant``,
    ``scene_graph``, ``model`` and ``desired_state``). Call before ``builder.Build()``.

    Args:
        builder: the DiagramBuilder holding the plant.
        loop: a :class:`~afsnc_drake.loop.parts.ClosedLoop` not yet built, or None to name
            the parts below instead.
        meshcat: a :class:`pydrake.geometry.Meshcat` (see :func:`start_meshcat`).
        plant: (without ``loop``) the MultibodyPlant; it may hold other models too.
        scene_graph: (without ``loop``) its SceneGraph.
        desired_state: (without ``loop``) the output port of the arm's [qd, vd], for the
            ghost and the desired tip path (None: neither is drawn).
        model: (without ``loop``) the arm's URDF (the ghost is a copy of it).
        model_instance: (without ``loop``) the arm's model instance in ``plant`` (its
            state drives the actual tip path); None: the whole plant is the arm.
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
        ConfigError: ``prefix`` is empty or ``publish_period`` is not > 0.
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
    offset = np.asarray(offset, dtype=float).reshape(3)
    if meshcat is None:
        raise ConfigError("meshcat", "add_arm_view needs a Meshcat (start_meshcat())")
    if loop is not None:
        plant, scene_graph = loop.plant, loop.scene_graph
        desired_state = loop.reference.GetOutputPort("desired_state")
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
        _recolor(scene_graph, plant.get_source_id(), color)
    visualizer = MeshcatVisualizer.AddToBuilder(
        builder,
        scene_graph,
        meshcat,
        MeshcatVisualizerParams(
            publish_period=period, prefix=f"{prefix}/actual", role=Role.kIllustration
        ),
    )
    visualizer.set_name(f"meshcat_{prefix.replace('/', '_')}_actual")

    ghost_plant = ghost_visualizer = None
    if ghost or tip_paths:
        # A second, visual-only plant of the same URDF, with its own SceneGraph.
        ghost_plant = MultibodyPlant(0.0)
        ghost_plant.set_name(f"{prefix.replace('/', '_')}_ghost_plant")
        ghost_scene_graph = None
        if ghost:
            ghost_scene_graph = builder.AddNamedSystem(
                f"{prefix.replace('/', '_')}_ghost_scene_graph", SceneGraph()
            )
            ghost_plant.RegisterAsSourceForSceneGraph(ghost_scene_graph)
        load_arm_into(ghost_plant, model)
        ghost_plant.Finalize()
    if ghost:
        to_pose = builder.AddNamedSystem(
            f"{prefix.replace('/', '_')}_ghost_pose",
            MultibodyPositionToGeometryPose(ghost_plant, input_multibody_state=True),
        )
        builder.Connect(desired_port, to_pose.get_input_port())
        builder.Connect(
            to_pose.get_output_port(),
            ghost_scene_graph.get_source_pose_port(ghost_plant.get_source_id()),
        )
        _recolor(ghost_scene_graph, ghost_plant.get_source_id(), GHOST_COLOR)
        ghost_visualizer = MeshcatVisualizer.AddToBuilder(
            builder,
            ghost_scene_graph,
            meshcat,
            MeshcatVisualizerParams(
                publish_period=period, prefix=f"{prefix}/desired/arm", role=Role.kIllustration
            ),
        )
        ghost_visualizer.set_name(f"meshcat_{prefix.replace('/', '_')}_desired")

    paths = None
    if tip_paths:
        paths = builder.AddNamedSystem(
            f"{prefix.replace('/', '_')}_tip_paths",
            TipPaths(
                ghost_plant,
                meshcat,
                f"/drake/{prefix}/tip_path",
                color if color is not None else ACTUAL_PATH_COLOR,
                DESIRED_PATH_COLOR,
                period,
            ),
        )
        builder.Connect(state_port, paths.get_input_port(0))
        builder.Connect(desired_port, paths.get_input_port(1))

    # The offset sits on the parent of the visualizers' prefixes, which they never delete.
    meshcat.SetTransform(f"/drake/{prefix}", RigidTransform(offset))
    # The ghost sits GHOST_DEPTH behind the arm (away from the -y camera): no z-fighting
    # where they coincide, and no visible shift under the orthographic camera.
    if ghost:
        meshcat.SetTransform(f"/drake/{prefix}/desired", RigidTransform([0.0, GHOST_DEPTH, 0.0]))
    return ArmView(prefix, visualizer, ghost_visualizer, ghost_plant, paths, offset)


# --- text labels --------------------------------------------------------------------


def _text_png(text, rgb, height_px=96):
    """PNG bytes of ``text`` in colour ``rgb`` (0..1) on a transparent background."""
    import matplotlib
    from PIL import Image, ImageDraw, ImageFont

    font_path = matplotlib.get_data_path() + "/fonts/ttf/DejaVuSans-Bold.ttf"
    font = ImageFont.truetype(font_path, int(height_px * 0.75))
    left, top, right, bottom = font.getbbox(text)
    pad = height_px // 8
    width = right - left + 2 * pad
    # Power-of-two-friendly sizes are not required by WebGL 2; keep it tight.
    image = Image.new("RGBA", (width, height_px), (255, 255, 255, 0))
    draw = ImageDraw.Draw(image)
    fill = tuple(int(round(255 * c)) for c in rgb) + (255,)
    draw.text((pad - left, (height_px - (bottom - top)) // 2 - top), text, font=font, fill=fill)
    buf = io.BytesIO()
    image.save(buf, format="PNG")
    return buf.getvalue(), width / height_px


def _label_gltf(png, aspect, height):
    """An embedded glTF 2.0 of one unlit, textured, double-sided quad, ``height`` m tall
    and ``aspect * height`` wide, in the x-z plane facing -y (Drake's frame; Drake reads
    glTF as y-up, so the quad is written in glTF axes: x right, y up, z towards -y)."""
    w, h = aspect * height, height
    # glTF (x, y, z) = Drake (x, z, -y).
    positions = np.array([[0, 0, 0], [w, 0, 0], [w, h, 0], [0, h, 0]], np.float32)
    normals = np.tile(np.array([0, 0, 1], np.float32), (4, 1))
    uvs = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32)
    indices = np.array([0, 1, 2, 0, 2, 3], np.uint16)
    blobs = [positions.tobytes(), normals.tobytes(), uvs.tobytes(), indices.tobytes()]
    offsets = np.cumsum([0] + [len(b) for b in blobs])
    data = b"".join(blobs)
    views = [
        {"buffer": 0, "byteOffset": int(offsets[i]), "byteLength": len(blobs[i])} for i in range(4)
    ]
    gltf = {
        "asset": {"version": "2.0", "generator": "afsnc_drake"},
        "extensionsUsed": ["KHR_materials_unlit"],
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [
            {
                "primitives": [
                    {
                        "attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2},
                        "indices": 3,
                        "material": 0,
                    }
                ]
            }
        ],
        "materials": [
            {
                "pbrMetallicRoughness": {
                    "baseColorTexture": {"index": 0},
                    "metallicFactor": 0.0,
                    "roughnessFactor": 1.0,
                },
                "alphaMode": "BLEND",
                "doubleSided": True,
                "extensions": {"KHR_materials_unlit": {}},
            }
        ],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"magFilter": 9729, "minFilter": 9729}],
        "images": [{"uri": "data:image/png;base64," + base64.b64encode(png).decode()}],
        "buffers": [
            {
                "byteLength": len(data),
                "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode(),
            }
        ],
        "bufferViews": views,
        "accessors": [
            {
                "bufferView": 0,
                "componentType": 5126,
                "count": 4,
                "type": "VEC3",
                "min": [0.0, 0.0, 0.0],
                "max": [float(w), float(h), 0.0],
            },
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"},
        ],
    }
    return json.dumps(gltf)


def set_label(meshcat, path, text, color, position, height=0.12, max_width=None):
    """Draws ``text`` as a flat label in the x-z plane (readable from -y) at ``path``.

    Meshcat has no text primitive; the label is a textured quad (an embedded glTF held
    in memory, so no file has to outlive the call), part of the scene and of a
    StaticHtml replay.

    Args:
        meshcat: the Meshcat.
        path: Meshcat path of the label.
        text: the text.
        color: an Rgba (its alpha is ignored).
        position: (3,) world position of the label's lower-left corner (m).
        height: label height (m).
        max_width: optional width limit (m): a longer label is drawn smaller.
    """
    png, aspect = _text_png(str(text), (color.r(), color.g(), color.b()))
    height = float(height)
    if max_width is not None:
        height = min(height, float(max_width) / aspect)
    gltf = _label_gltf(png, aspect, height)
    mesh = Mesh(InMemoryMesh(mesh_file=MemoryFile(gltf, ".gltf", "label.gltf")))
    meshcat.SetObject(path, mesh)
    meshcat.SetTransform(path, RigidTransform(np.asarray(position, dtype=float)))


# --- layout, camera ------------------------------------------------------------------


def _extent(plant, positions):
    """(min, max) world x-z box of every moving body's origin and the tip over a
    sequence of joint positions, with the base at the origin."""
    context = plant.CreateDefaultContext()
    body, p_BT = _tip_point(plant)
    points = [np.zeros(3)]
    for q in positions:
        plant.SetPositions(context, q)
        for b in moving_bodies(plant):
            points.append(b.EvalPoseInWorld(context).translation())
        points.append(
            plant.CalcPointsPositions(
                context, body.body_frame(), p_BT.reshape(3, 1), plant.world_frame()
            )[:, 0]
        )
    pts = np.array(points)
    return pts.min(axis=0), pts.max(axis=0)


def _desired_positions(scenario, n, samples=64):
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

    offsets: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    label_height: float
    lo_all: np.ndarray
    hi_all: np.ndarray

    def label_position(self, i):
        """Lower-left corner of arm ``i``'s label, above its box.

        Args:
            i: index of the arm (0-based, in the order of :attr:`offsets`).

        Returns:
            The (3,) world position (m).
        """
        return self.offsets[i] + np.array([self.lo[0], -0.2, self.hi[2] + 0.5 * self.label_height])

    def legend_position(self):
        """Lower-left corner of the legend, above everything.

        Returns:
            The (3,) world position (m).
        """
        return np.array([self.lo_all[0], -0.2, self.hi_all[2] - 1.2 * self.label_height])


def grid_layout(scenario, plant, count, columns=2):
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


def frame_camera(meshcat, width, height, aspect=1.6):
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
    meshcat.Set2dRenderMode(
        RigidTransform([0.0, -10.0, 0.0]), -margin, width + margin, -margin, float(height) + margin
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
    loop: object
    view: ArmView
    result: object = None
    error: object = None


def _check_rate(rate):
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
    scenario,
    controllers,
    meshcat,
    rate=1.0,
    record=True,
    live=True,
    publish_period=PUBLISH_PERIOD,
    on_result=None,
    keep_going=False,
):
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
    runs = []
    layout = None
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
            label = dict(
                meshcat=meshcat,
                path=f"/drake/labels/{kind}",
                color=label_color,
                position=layout.label_position(i),
                height=layout.label_height,
            )
            set_label(text=kind.upper(), **label)
            simulator = Simulator(loop.diagram)
            simulator.set_target_realtime_rate(rate)
            run = MeshcatRun(kind, loop, view)
            runs.append(run)
            try:
                run.result = run_checked(loop, simulator)
            except SimulationDiverged as exc:
                if not keep_going:
                    raise
                run.error = exc
                set_label(text=f"{kind.upper()}  diverged at t = {exc.time:.3f} s", **label)
            else:
                rms = " / ".join(f"{x:.4f}" for x in run.result.metrics["rms"])
                set_label(text=f"{kind.upper()}  rms {rms} rad", **label)
            if on_result is not None:
                on_result(kind, run.result if run.error is None else run.error)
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


def write_replay(meshcat, path):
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
