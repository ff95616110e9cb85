"""The registry of controller kinds: one entry says everything the library needs to know
of a kind (its law's pieces, its gains, how it is labelled and drawn, the paper's numbers
for it), so that adding a kind that reuses existing law pieces is one :func:`register`
call and nothing else.

Every table that used to list the four kinds (labels, colours, surfaces, tunable gains,
the paper's RMS, which kinds write ``weights.npz``) is a look-up here. A new *law* (a
surface or torque term that does not exist yet) also needs its math in this layer
(:mod:`afsnc_drake.core.update` and the compiled step); see docs/DESIGN.md.

Plain data: importable without pydrake.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from types import MappingProxyType

from afsnc_drake.errors import ConfigError

#: The sliding surfaces the control step implements (THEORY.md section 4).
SURFACES = ("linear", "fast")
#: The families of kinds: the sliding-mode laws of THEORY.md section 4 (surface, network,
#: adaptive gain) and the model-based laws of section 15 (a nominal model of the arm).
FAMILIES = ("sliding_mode", "model_based")
#: The model-based laws (:data:`afsnc_drake.core.model_laws.MODEL_LAWS`'s names).
MODEL_LAW_NAMES = ("computed_torque", "gravity_pd")


@dataclasses.dataclass(frozen=True)
class ControllerKind:
    """What a controller kind is (THEORY.md sections 4 and 13).

    Attributes:
        name: the kind's name in scenarios, commands and files (``afsnc``).
        class_name: the float controller class's name (``AfsncController``).
        summary: the law in one line (the first line of the class's docstring).
        label: its name in tables (``AFSNC``).
        figure_label: its name in figure legends (``AFSNC (proposed)``).
        plot_color: its matplotlib colour in figures.
        meshcat_rgba: its arm's colour (r, g, b, a) in a Meshcat comparison.
        line_width: the width of its curves in figures.
        line_alpha: the opacity of its curves in figures.
        surface: ``linear`` (s = e_dot + Lambda e) or ``fast`` (eq. (18)); sliding-mode
            kinds only.
        uses_network: whether it has the RBF network (f_hat, weights.npz).
        uses_adaptive_gain: whether it has the adaptive gain xi (THEORY.md section 4).
        tunable: the gains ``tune`` varies for it, in this order.
        default_changes: its defaults where they differ from the paper preset of
            :class:`~afsnc_drake.config.params.ControllerParams` (field -> value).
        paper_rms: the paper's Table RMS per joint (rad), or None.
        proposed: whether it is the paper's proposed method (the fair study's claims).
        family: ``sliding_mode`` (the law of THEORY.md section 4, made of ``surface``,
            ``uses_network`` and ``uses_adaptive_gain``) or ``model_based`` (``model_law``
            on a nominal model of the arm, section 15).
        model_law: the model-based law (one of :data:`MODEL_LAW_NAMES`), or None for a
            sliding-mode kind.
    """

    name: str
    class_name: str
    summary: str
    label: str
    figure_label: str
    plot_color: str
    meshcat_rgba: tuple[float, float, float, float]
    line_width: float
    line_alpha: float
    surface: str
    uses_network: bool
    uses_adaptive_gain: bool
    tunable: tuple[str, ...]
    default_changes: Mapping[str, float] = dataclasses.field(default_factory=dict)
    paper_rms: tuple[float, float] | None = None
    proposed: bool = False
    family: str = "sliding_mode"
    model_law: str | None = None

    def __post_init__(self) -> None:
        if self.family not in FAMILIES:
            raise ConfigError(
                f"kinds.{self.name}.family",
                f"must be one of {', '.join(FAMILIES)}, got {self.family!r}",
            )
        model_based = self.family == "model_based"
        if model_based != (self.model_law is not None) or (
            model_based and self.model_law not in MODEL_LAW_NAMES
        ):
            raise ConfigError(
                f"kinds.{self.name}.model_law",
                f"a model_based kind needs one of {', '.join(MODEL_LAW_NAMES)} and a "
                f"sliding_mode kind none, got {self.model_law!r}",
            )
        if model_based and (self.uses_network or self.uses_adaptive_gain):
            raise ConfigError(
                f"kinds.{self.name}.uses_network",
                "a model_based kind has neither the network nor the adaptive gain",
            )
        if self.surface not in SURFACES:
            raise ConfigError(
                f"kinds.{self.name}.surface",
                f"must be one of {', '.join(SURFACES)}, got {self.surface!r}",
            )
        if self.uses_adaptive_gain and not self.uses_network:
            raise ConfigError(
                f"kinds.{self.name}.uses_adaptive_gain",
                "needs uses_network (the adaptive gain's update reads the network's estimate)",
            )
        object.__setattr__(self, "default_changes", MappingProxyType(dict(self.default_changes)))


_REGISTRY: dict[str, ControllerKind] = {}


def register(kind: ControllerKind) -> ControllerKind:
    """Adds a kind to the registry (its name must be new) and returns it."""
    if kind.name in _REGISTRY:
        raise ConfigError(f"kinds.{kind.name}", "already registered")
    _REGISTRY[kind.name] = kind
    return kind


def kind_names() -> tuple[str, ...]:
    """The registered kinds' names, in registration order (the paper's order first)."""
    return tuple(_REGISTRY)


def get_kind(name: str) -> ControllerKind:
    """The registry entry of ``name``.

    Raises:
        KeyError: ``name`` is not a registered kind (user input is checked, with the
            kinds accepted named, by :func:`afsnc_drake.config.params.check_kind`).
    """
    return _REGISTRY[name]


def paper_kinds() -> tuple[str, ...]:
    """The kinds the paper reports (an RMS in its Table), in the paper's order: its RMS
    ranking, worst first (THEORY.md section 7)."""
    return tuple(name for name, kind in _REGISTRY.items() if kind.paper_rms is not None)


def proposed_kind() -> str:
    """The paper's proposed method (``afsnc``): the kind its claims are about."""
    return next(name for name, kind in _REGISTRY.items() if kind.proposed)


# --- the paper's four kinds (the paper's order: its ranking, worst first) -------------------
register(
    ControllerKind(
        name="smc",
        class_name="SmcController",
        summary="Sliding-mode control: ``tau = K1 s + K2 sw(s)`` on the linear surface.",
        label="SMC",
        figure_label="SMC",
        plot_color="tab:red",
        meshcat_rgba=(0.84, 0.15, 0.16, 1.0),
        line_width=0.8,
        line_alpha=0.55,
        surface="linear",
        uses_network=False,
        uses_adaptive_gain=False,
        tunable=("k1", "k2", "lam"),
        default_changes={"k2": 35.0},
        paper_rms=(0.0185, 0.0082),
    )
)
register(
    ControllerKind(
        name="nnsmc",
        class_name="NnsmcController",
        summary="Neural-network SMC: ``tau = f_hat + K1 s + K2 sw(s)`` on the linear surface.",
        label="NNSMC",
        figure_label="NNSMC",
        plot_color="tab:green",
        meshcat_rgba=(0.58, 0.40, 0.74, 1.0),
        line_width=1.3,
        line_alpha=0.95,
        surface="linear",
        uses_network=True,
        uses_adaptive_gain=False,
        tunable=("k1", "k2", "lam", "q_gain"),
        paper_rms=(0.0150, 0.0078),
    )
)
register(
    ControllerKind(
        name="nnsmac",
        class_name="NnsmacController",
        summary="Neural-network sliding-mode adaptive control: "
        "``tau = f_hat + (K1 + xi) s + K2 sw(s)`` on the linear surface.",
        label="NNSMAC",
        figure_label="NNSMAC",
        plot_color="tab:purple",
        meshcat_rgba=(0.12, 0.47, 0.71, 1.0),
        line_width=1.3,
        line_alpha=0.95,
        surface="linear",
        uses_network=True,
        uses_adaptive_gain=True,
        tunable=("k1", "k2", "lam", "q_gain"),
        paper_rms=(0.0128, 0.0066),
    )
)
register(
    ControllerKind(
        name="afsnc",
        class_name="AfsncController",
        summary="Adaptive fast sliding neural control (the paper's method): "
        "``tau = f_hat + (K1 + xi) s + K2 sw(s)`` on the fast surface of eq. (6).",
        label="AFSNC",
        figure_label="AFSNC (proposed)",
        plot_color="tab:blue",
        meshcat_rgba=(0.17, 0.63, 0.17, 1.0),
        line_width=1.3,
        line_alpha=0.95,
        surface="fast",
        uses_network=True,
        uses_adaptive_gain=True,
        tunable=("k1", "k2", "phi1", "phi2", "q_gain"),
        paper_rms=(0.0087, 0.0045),
        proposed=True,
    )
)

# --- beyond the paper: model-based baselines (THEORY.md section 15) ------------------------
register(
    ControllerKind(
        name="ctc",
        class_name="CtcController",
        summary="Computed torque on the nominal model: "
        "``tau = M_hat(q)(qd_ddot + Kd e_dot + Kp e) + C_hat(q, v) v + g_hat(q)``.",
        label="CTC",
        figure_label="CTC (model-based)",
        plot_color="tab:orange",
        meshcat_rgba=(1.0, 0.50, 0.05, 1.0),
        line_width=1.1,
        line_alpha=0.85,
        surface="linear",
        uses_network=False,
        uses_adaptive_gain=False,
        tunable=("kp", "kd"),
        default_changes={"kp": 400.0, "kd": 40.0},
        family="model_based",
        model_law="computed_torque",
    )
)
register(
    ControllerKind(
        name="pd",
        class_name="PdController",
        summary="PD with nominal gravity compensation: ``tau = Kp e + Kd e_dot + g_hat(q)``.",
        label="PD+g",
        figure_label="PD + gravity",
        plot_color="tab:gray",
        meshcat_rgba=(0.50, 0.50, 0.50, 1.0),
        line_width=1.1,
        line_alpha=0.85,
        surface="linear",
        uses_network=False,
        uses_adaptive_gain=False,
        tunable=("kp", "kd"),
        default_changes={"kp": 300.0, "kd": 15.0},
        family="model_based",
        model_law="gravity_pd",
    )
)

#: The kind used where none is named (``simulate``, ``run``, ``drive``): the paper's proposed
#: method.
DEFAULT_KIND = proposed_kind()
