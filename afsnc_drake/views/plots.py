"""The paper's Figures 2-6 from the logs of the four controllers (matplotlib, Agg).

Every function takes ``logs``, a dict from controller kind to the arrays of its
``log.npz`` (``t``, ``q``, ``v``, ``qd``, ``vd``, ``tau``, ``f_hat``, ``f``), in the
order the curves are drawn, and writes one PNG atomically.
"""

from __future__ import annotations

import contextlib
import functools
import io as _io
import os
import types
import typing
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
import numpy.typing as npt

from afsnc_drake.config.params import CONTROLLER_KINDS
from afsnc_drake.core.kinds import get_kind
from afsnc_drake.core.metrics import AVERAGE_S, moving_average  # noqa: F401  (re-exported)
from afsnc_drake.files.outputs import write_bytes

if typing.TYPE_CHECKING:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.transforms import Bbox
    from matplotlib.typing import RcKeyType

#: One controller's logged arrays by name (its ``log.npz``, or
#: :meth:`~afsnc_drake.loop.simulation.SimulationResult.arrays`).
Log = Mapping[str, npt.NDArray[np.float64]]
#: The logs of a comparison: controller kind -> its :data:`Log`, in drawing order.
Logs = Mapping[str, Log]
#: A function of one log giving an (N, n) array to draw.
Series = Callable[[Log], npt.NDArray[np.float64]]
#: A function (logs, joint index) -> (low, high) y-limits of a zoomed Axes.
ZoomLimits = Callable[[Logs, int], tuple[float, float]]


class FigureFrame(typing.TypedDict, total=False):
    """The one Figure that Figs. 2-5 of a :func:`make_figures` are drawn on in turn (the
    ``frame`` of :func:`figure_position` and its siblings): pass an empty dict; the first
    figure fills it.

    Attributes:
        n: the number of joints (rows) of the Axes.
        fig: the Figure.
        axes: its (n, 2) array of Axes.
        dpi: the Figure's dpi as made (restored before each reuse).
    """

    n: int
    fig: Figure
    # (Any: an object array of Axes; numpy types its items as object_, without the Axes'
    # methods)
    axes: typing.Any
    dpi: float


#: The figures ``compare`` draws (Figures 2-6 of the paper; the file names, THEORY.md
#: section 9).
FIGURES = (
    "fig2_position.png",
    "fig3_velocity.png",
    "fig4_torque.png",
    "fig5_error.png",
    "fig6_f_estimate.png",
)


@functools.cache
def pyplot() -> types.ModuleType:  # matplotlib.pyplot (a module has no finer type)
    """matplotlib.pyplot on the Agg backend, imported on first use (importing this module,
    for :data:`FIGURES` or :data:`STYLE`, costs no matplotlib).

    Returns:
        The ``matplotlib.pyplot`` module.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


# (kwargs Any: the keywords of matplotlib's Figure, each typed there)
def new_figure(**kwargs: typing.Any) -> Figure:
    """A matplotlib Figure on its own Agg canvas, outside pyplot (so not to be closed
    with pyplot; nothing holds it once dropped): ``matplotlib.pyplot`` is not imported.

    Args:
        **kwargs: as for ``matplotlib.figure.Figure`` (e.g. ``figsize``); the defaults
            come from matplotlib's rcParams, as for ``pyplot.figure``.

    Returns:
        The Figure (``fig.subplots(...)`` adds its Axes).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def _close(fig: Figure) -> None:
    """Closes a figure of pyplot's; one of :func:`new_figure` needs nothing."""
    if fig.canvas.manager is not None:
        pyplot().close(fig)


#: Line colours and labels per controller kind (the registry's ``plot_color`` and
#: ``figure_label``; AFSNC drawn last, on top).
STYLE: dict[str, dict[str, str]] = {
    kind: dict(color=get_kind(kind).plot_color, label=get_kind(kind).figure_label)
    for kind in CONTROLLER_KINDS
}
#: Length (s) of the zoomed right-hand column (the transient).
ZOOM_S = 3.0


#: Resolution (dots per inch) of the PNG files.
DPI = 110


#: zlib level of the PNG files: 3 encodes in about 0.55 of the time of matplotlib's 6, the
#: files (RGB, the figures being opaque) about as small as matplotlib's RGBA ones.
PNG_COMPRESS_LEVEL = 3


def render_png(fig: Figure, dpi: float = DPI) -> bytes:
    """The figure drawn once, at ``dpi``, and encoded as PNG: the pixels of
    ``fig.savefig(..., format="png", dpi=dpi)``, which draws a figure twice when a layout
    was applied (``fig.tight_layout()`` leaves a placeholder layout engine, and savefig
    draws once to run an engine before the real render). An active engine (e.g.
    ``layout="constrained"``) runs within the one draw. RGB when every pixel is opaque,
    RGBA otherwise; the figure's dpi is left at ``dpi``.

    Args:
        fig: a matplotlib Figure on the Agg canvas.
        dpi: the resolution.

    Returns:
        The PNG file's bytes.
    """
    import matplotlib as mpl
    from PIL import Image, PngImagePlugin

    fig.set_dpi(dpi)
    canvas = typing.cast("FigureCanvasAgg", fig.canvas)  # (the Agg canvas, as documented)
    raw, (width, height) = canvas.print_to_buffer()  # one draw, at ``dpi``
    rgba = np.frombuffer(raw, dtype=np.uint8).reshape(height, width, 4)
    opaque = bool((rgba[..., 3] == 255).all())
    image = Image.fromarray(np.ascontiguousarray(rgba[..., :3]) if opaque else rgba)
    info = PngImagePlugin.PngInfo()
    info.add_text("Software", f"Matplotlib version{mpl.__version__}, https://matplotlib.org/")
    png = _io.BytesIO()
    image.save(png, format="png", dpi=(dpi, dpi), pnginfo=info, compress_level=PNG_COMPRESS_LEVEL)
    return png.getvalue()


def save_figure(fig: Figure, path: str | os.PathLike[str], dpi: float = DPI) -> None:
    """Renders ``fig`` once (:func:`render_png`), closes it and writes the PNG to ``path``
    atomically.

    Args:
        fig: a matplotlib Figure on the Agg canvas.
        path: the PNG file to write (pathlib.Path or str).
        dpi: the resolution.
    """
    try:
        data = render_png(fig, dpi)
    finally:
        _close(fig)
    write_bytes(path, data)


def tight_layout_once(
    fig: Figure, rect: tuple[float, float, float, float] | None = None, pad: float = 1.08
) -> None:
    """``fig.tight_layout(rect=rect, pad=pad)`` with the decorations measured once.

    matplotlib's tight layout with a ``rect`` measures every Axes' tick labels, labels
    and titles twice (the second pass only redoes the arithmetic with the rect's
    margins); this measures them once and does the same arithmetic (that of
    ``matplotlib._tight_layout._auto_adjust_subplotpars``), so the subplot parameters
    are the same. For figures whose Axes come from one ``subplots`` grid (no suplabels,
    no warning cases: it leaves the layout as it is where tight_layout would warn).

    Args:
        fig: a matplotlib Figure whose Axes all come from one grid.
        rect: (left, bottom, right, top) in figure fractions the decorated grid must fit
            into, or None for the whole figure.
        pad: padding at the figure's edges and between Axes, in font sizes.
    """
    import matplotlib as mpl
    from matplotlib.font_manager import FontProperties

    # (a Figure of pyplot()'s or of new_figure(): the Agg canvas)
    renderer = typing.cast("FigureCanvasAgg", fig.canvas).get_renderer()
    to_fig = fig.transFigure.inverted()
    specs = [
        (ax, spec)
        for ax in fig.axes
        if (spec := ax.get_subplotspec()) is not None and ax.get_visible()
    ]
    axes = [ax for ax, _ in specs]
    if not axes:
        return
    rows, cols = specs[0][1].get_gridspec().get_geometry()
    vspaces = np.zeros((rows + 1, cols))
    hspaces = np.zeros((rows, cols + 1))
    with getattr(renderer, "_draw_disabled", contextlib.nullcontext)():
        boxes = [ax.get_tightbbox(renderer, for_layout_only=True) for ax in axes]
    for (_, spec), raw in zip(specs, boxes):
        box = spec.get_position(fig)
        # (get_tightbbox gives None only for an invisible Axes, left out above)
        tight = to_fig.transform_bbox(typing.cast("Bbox", raw))
        rs, cs = spec.rowspan, spec.colspan
        hspaces[rs, cs.start] += box.xmin - tight.xmin
        hspaces[rs, cs.stop] += tight.xmax - box.xmax
        vspaces[rs.start, cs] += tight.ymax - box.ymax
        vspaces[rs.stop, cs] += box.ymin - tight.ymin
    width, height = fig.get_size_inches()
    pad_inch = pad * FontProperties(size=mpl.rcParams["font.size"]).get_size_in_points() / 72
    pad_w, pad_h = pad_inch / width, pad_inch / height
    # The suptitle's Text, as matplotlib's own tight layout reads it (no public getter
    # gives the artist; Figure's types do not declare the attribute).
    suptitle = fig._suptitle  # type: ignore[attr-defined]
    title_h = 0.0
    if suptitle is not None and suptitle.get_in_layout():
        title_h = to_fig.transform_bbox(suptitle.get_window_extent(renderer)).height + pad_h

    def adjust(left: float, bottom: float, right: float, top: float) -> dict[str, float] | None:
        # margins given by the rect (non-zero) are kept; the others come from the Axes
        margin_left = left or max(hspaces[:, 0].max(), 0) + pad_w
        margin_right = (1 - right if right else None) or max(hspaces[:, -1].max(), 0) + pad_w
        margin_top = (1 - top if top else None) or (max(vspaces[0, :].max(), 0) + pad_h + title_h)
        margin_bottom = bottom or max(vspaces[-1, :].max(), 0) + pad_h
        if margin_left + margin_right >= 1 or margin_bottom + margin_top >= 1:
            return None
        kwargs: dict[str, float] = dict(
            left=margin_left, right=1 - margin_right, bottom=margin_bottom, top=1 - margin_top
        )
        if cols > 1:
            hspace = hspaces[:, 1:-1].max() + pad_w
            h_axes = (1 - margin_right - margin_left - hspace * (cols - 1)) / cols
            if h_axes < 0:
                return None
            kwargs["wspace"] = hspace / h_axes
        if rows > 1:
            vspace = vspaces[1:-1, :].max() + pad_h
            v_axes = (1 - margin_top - margin_bottom - vspace * (rows - 1)) / rows
            if v_axes < 0:
                return None
            kwargs["hspace"] = vspace / v_axes
        return kwargs

    kwargs = adjust(0, 0, 0, 0)
    if rect is not None and kwargs is not None:
        left, bottom, right, top = rect
        kwargs = adjust(
            left + kwargs["left"],
            bottom + kwargs["bottom"],
            right - (1 - kwargs["right"]),
            top - (1 - kwargs["top"]),
        )
    if kwargs:
        fig.subplots_adjust(**kwargs)


#: The keywords of ``Figure.subplots_adjust`` and the rcParams entries of their defaults
#: (a reused Figure gets them back, as a new Figure has them).
_SUBPLOT_DEFAULTS: tuple[tuple[str, RcKeyType], ...] = (
    ("left", "figure.subplot.left"),
    ("right", "figure.subplot.right"),
    ("bottom", "figure.subplot.bottom"),
    ("top", "figure.subplot.top"),
    ("wspace", "figure.subplot.wspace"),
    ("hspace", "figure.subplot.hspace"),
)


def _two_joint_axes(
    n: int, frame: FigureFrame | None
) -> tuple[Figure, typing.Any]:  # (Any: the (n, 2) Axes, as FigureFrame.axes)
    """The Figure and its (n, 2) Axes for a two-joint figure: new ones, or with ``frame``
    (a dict shared by the figures of one :func:`make_figures`) those of the previous
    figure, emptied: no curves, no legend, autoscaled y, matplotlib's default subplot
    parameters and dpi, i.e. as a new Figure would be, without building its Axes and
    ticks again."""
    import matplotlib as mpl

    if frame is not None and frame.get("n") == n:
        fig, axes = frame["fig"], frame["axes"]
        fig.set_dpi(frame["dpi"])
        fig.subplots_adjust(**{k: mpl.rcParams[key] for k, key in _SUBPLOT_DEFAULTS})
        for legend in list(fig.legends):
            legend.remove()
        for ax in axes.flat:
            for line in list(ax.lines):
                line.remove()
            ax.relim()
            ax.set_prop_cycle(None)
            ax.set_autoscaley_on(True)
        return fig, axes
    fig = new_figure(figsize=(13, 3.4 * n))
    axes = fig.subplots(n, 2, squeeze=False, gridspec_kw=dict(width_ratios=[2.2, 1]))
    if frame is not None:
        frame.update({"n": n, "fig": fig, "axes": axes, "dpi": fig.dpi})
    return fig, axes


def _two_joint_figure(
    logs: Logs,
    series: Series,
    ylabel: str,
    title: str,
    path: str | os.PathLike[str],
    reference: Series | None = None,
    zoom_ylim: ZoomLimits | None = None,
    frame: FigureFrame | None = None,
) -> None:
    """Rows: joints; columns: the whole run and its first ZOOM_S seconds.

    Args:
        logs: dict kind -> arrays of its log.npz.
        series: function of one log giving the (N, n) array to draw.
        ylabel: y-axis label; ``@`` stands for the joint number.
        title: the figure's title.
        path: the PNG file to write.
        reference: optional function of a log giving the (N, n) reference (dashed).
        zoom_ylim: optional function (logs, joint) -> (low, high) for the zoomed column.
        frame: None (a Figure of its own, closed when written), or a dict shared by
            several calls, which then draw on one Figure (see :func:`make_figures`).
    """
    n = next(iter(logs.values()))["q"].shape[1]
    fig, axes = _two_joint_axes(n, frame)
    for i in range(n):
        for col, ax in enumerate(axes[i]):
            if reference is not None:
                any_log = next(iter(logs.values()))
                ax.plot(
                    any_log["t"],
                    reference(any_log)[:, i],
                    "k--",
                    lw=1.6,
                    label="reference",
                    zorder=5,
                )
            for z, (kind, log) in enumerate(logs.items()):
                style = STYLE.get(kind, dict(label=kind))
                # SMC chatters over a wide band: the registry draws it thin and light.
                ax.plot(
                    log["t"],
                    series(log)[:, i],
                    lw=get_kind(kind).line_width,
                    alpha=get_kind(kind).line_alpha,
                    zorder=1 + z,
                    **style,
                )
            ax.grid(True, alpha=0.3)
            ax.set_xlabel("time t (s)")
            if col == 0:
                ax.set_ylabel(ylabel.replace("@", str(i + 1)))
                ax.set_title(f"({chr(97 + i)}) joint {i + 1}", loc="left")
            else:
                ax.set_xlim(0.0, ZOOM_S)
                ax.set_title(f"joint {i + 1}: first {ZOOM_S:g} s", loc="left")
                if zoom_ylim is not None:
                    ax.set_ylim(*zoom_ylim(logs, i))
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.suptitle(title, fontsize=13, y=0.995)
    fig.legend(
        handles,
        labels,
        loc="upper center",
        ncol=len(labels),
        fontsize=10,
        bbox_to_anchor=(0.5, 0.97),
        frameon=False,
    )
    tight_layout_once(fig, rect=(0, 0, 1, 0.95))
    if frame is None:
        save_figure(fig, path)
    else:
        write_bytes(path, render_png(fig))


def _zoom_limits(series: Series, t_end: float = ZOOM_S, margin: float = 0.08) -> ZoomLimits:
    """y-limits fitting the curves over [0, t_end].

    Args:
        series: function of one log giving the (N, n) array drawn.
        t_end: end of the zoom window (s).
        margin: padding, as a fraction of the range.

    Returns:
        The function (logs, joint) -> (low, high).
    """

    def limits(logs: Logs, i: int) -> tuple[float, float]:
        values = np.concatenate([series(log)[log["t"] <= t_end, i] for log in logs.values()])
        lo, hi = float(np.min(values)), float(np.max(values))
        pad = margin * max(hi - lo, 1e-9)
        return lo - pad, hi + pad

    return limits


def figure_position(
    logs: Logs, path: str | os.PathLike[str], *, frame: FigureFrame | None = None
) -> None:
    """Fig. 2: joint positions q_i and the reference qd_i (rad).

    Args:
        logs: dict kind -> arrays of its log.npz.
        path: the PNG file to write.
        frame: None, or a dict shared by the figures drawn on one reused Figure
            (:func:`make_figures`).
    """
    _two_joint_figure(
        logs,
        lambda log: log["q"],
        "position $q_@$ (rad)",
        "Fig. 2: position tracking",
        path,
        reference=lambda log: log["qd"],
        zoom_ylim=_zoom_limits(lambda log: log["q"]),
        frame=frame,
    )


def figure_velocity(
    logs: Logs, path: str | os.PathLike[str], *, frame: FigureFrame | None = None
) -> None:
    """Fig. 3: joint velocities and the reference velocities (rad/s).

    Args:
        logs: dict kind -> arrays of its log.npz.
        path: the PNG file to write.
        frame: None, or a dict shared by the figures drawn on one reused Figure
            (:func:`make_figures`).
    """
    _two_joint_figure(
        logs,
        lambda log: log["v"],
        "velocity $\\dot q_@$ (rad/s)",
        "Fig. 3: velocity tracking",
        path,
        reference=lambda log: log["vd"],
        zoom_ylim=_zoom_limits(lambda log: log["v"]),
        frame=frame,
    )


def figure_torque(
    logs: Logs, path: str | os.PathLike[str], *, frame: FigureFrame | None = None
) -> None:
    """Fig. 4: control torques tau_i (N m), as held over each period.

    Args:
        logs: dict kind -> arrays of its log.npz.
        path: the PNG file to write.
        frame: None, or a dict shared by the figures drawn on one reused Figure
            (:func:`make_figures`).
    """
    _two_joint_figure(
        logs,
        lambda log: log["tau"],
        "torque $\\tau_@$ (N m)",
        "Fig. 4: control input",
        path,
        frame=frame,
    )


def figure_error(
    logs: Logs, path: str | os.PathLike[str], *, frame: FigureFrame | None = None
) -> None:
    """Fig. 5: tracking error q_i - qd_i (rad), the paper's sign.

    Args:
        logs: dict kind -> arrays of its log.npz.
        path: the PNG file to write.
        frame: None, or a dict shared by the figures drawn on one reused Figure
            (:func:`make_figures`).
    """
    _two_joint_figure(
        logs,
        lambda log: log["q"] - log["qd"],
        "error $q_@ - q_{d,@}$ (rad)",
        "Fig. 5: tracking error e = q - qd",
        path,
        frame=frame,
    )


def figure_f_estimate(logs: Logs, path: str | os.PathLike[str]) -> None:
    """Fig. 6: the true f_i(x) of eq. (15) and the network's estimate f_hat_i (N m), one
    column per network controller (each has its own f: it depends on the surface).

    Args:
        logs: dict kind -> arrays of its log.npz.
        path: the PNG file to write.
    """
    kinds = [k for k in logs if get_kind(k).uses_network]
    n = next(iter(logs.values()))["q"].shape[1]
    fig = new_figure(figsize=(4.6 * len(kinds), 3.4 * n))
    axes = fig.subplots(n, len(kinds), squeeze=False, sharex=True)
    for j, kind in enumerate(kinds):
        log = logs[kind]
        style = STYLE.get(kind, dict(label=kind))
        for i in range(n):
            ax = axes[i, j]
            f = log["f"][:, i]
            ax.plot(log["t"], f, color="0.6", lw=0.6, label="true f(x), eq. (15)")
            ax.plot(
                log["t"],
                moving_average(f, log["t"]),
                color="k",
                lw=1.1,
                label=f"f(x), {AVERAGE_S:g} s moving average",
            )
            ax.plot(
                log["t"],
                log["f_hat"][:, i],
                color=style.get("color"),
                lw=1.6,
                label="estimate $\\hat f(x)$",
            )
            # Scale to the estimate and the bulk of f (f of the fast surface has spikes).
            values = np.concatenate([log["f_hat"][:, i], np.percentile(log["f"][:, i], [1, 99])])
            lo, hi = float(values.min()), float(values.max())
            pad = 0.1 * max(hi - lo, 1.0)
            ax.set_ylim(lo - pad, hi + pad)
            ax.grid(True, alpha=0.3)
            ax.set_title(f"{style.get('label', kind)}: joint {i + 1}", loc="left")
            if j == 0:
                ax.set_ylabel(f"$f_{{{i + 1}}}$ (N m)")
            if i == n - 1:
                ax.set_xlabel("time t (s)")
            ax.legend(loc="lower right", fontsize=8, framealpha=0.9)
    fig.suptitle("Fig. 6: nonlinear function f(x) and its RBF estimate", fontsize=13)
    tight_layout_once(fig)
    save_figure(fig, path)


def make_figures(logs: Logs, out_dir: str | os.PathLike[str]) -> list[Path]:
    """Writes the five figures into ``out_dir``.

    Args:
        logs: dict kind -> arrays of its log.npz (all four controllers, or a subset;
            Fig. 6 needs at least one network controller).
        out_dir: a pathlib.Path or str.

    Returns:
        The list of paths written.
    """
    folder = Path(out_dir)
    two_joint = (figure_position, figure_velocity, figure_torque, figure_error)
    paths = []
    frame: FigureFrame = {}  # Figs. 2-5 are drawn on one Figure, its Axes and ticks built once
    try:
        for name, writer in zip(FIGURES, two_joint):
            writer(logs, folder / name, frame=frame)
            paths.append(folder / name)
        if any(get_kind(k).uses_network for k in logs):
            figure_f_estimate(logs, folder / FIGURES[4])
            paths.append(folder / FIGURES[4])
    finally:
        if "fig" in frame:
            _close(frame["fig"])
    return paths
