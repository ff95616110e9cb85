"""Source systems: the desired trajectory (THEORY.md section 2) and the disturbance
(section 3), each a small Diagram of Drake primitives with named output ports. The
minimum-jerk reference and the step disturbance of section 13 are TrajectorySources of
PiecewisePolynomials."""

import typing

import numpy as np
import numpy.typing as npt
from pydrake.common import RandomDistribution, RandomGenerator
from pydrake.polynomial import Polynomial
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, OutputPort, System
from pydrake.systems.primitives import (
    Adder,
    ConstantVectorSource,
    Demultiplexer,
    Gain,
    Multiplexer,
    RandomSource,
    Sine,
    TrajectorySource,
)
from pydrake.trajectories import PiecewisePolynomial

from afsnc_drake.config.resolve import (
    resolve_disturbance,
    resolve_minimum_jerk,
    resolve_reference,
    resolve_step,
)
from afsnc_drake.config.scenario import MinimumJerk, ReferenceConfig, Sinusoidal, Step, Uniform


def _sine_plus_offset(
    builder: DiagramBuilder,
    amplitude: typing.Any,
    frequency: typing.Any,
    phase: typing.Any,
    offset: typing.Any,
) -> tuple[System, OutputPort]:
    # (the arrays Any: pydrake's stubs spell them ndarray[float64[m, 1]], which numpy's
    # arrays do not match)
    """Adds ``offset + amplitude sin(frequency t + phase)``; returns (sine, y port)."""
    sine = builder.AddNamedSystem("sine", Sine(amplitude, frequency, phase))
    if not np.any(offset):
        return sine, sine.get_output_port(0)
    n = len(offset)
    const = builder.AddNamedSystem("offset", ConstantVectorSource(offset))
    add = builder.AddNamedSystem("add_offset", Adder(2, n))
    builder.Connect(sine.get_output_port(0), add.get_input_port(0))
    builder.Connect(const.get_output_port(), add.get_input_port(1))
    return sine, add.get_output_port()


def make_reference(
    reference_config: typing.Any, num_joints: int, field: str = "reference"
) -> Diagram:
    """The desired trajectory ``qd = offset + amplitude sin(frequency t + phase)`` with its
    analytic derivatives.

    Args:
        reference_config: a :class:`~afsnc_drake.config.scenario.ReferenceConfig`
            (checked here by its section's one check, which a resolved section passes
            unchanged) or a ``MinimumJerk``.
        num_joints: n.
        field: path for error messages.

    Returns:
        A Diagram with outputs ``desired_state`` [qd, vd] (2n) and
        ``desired_acceleration`` (n).
    """
    if isinstance(reference_config, MinimumJerk):
        return make_minimum_jerk_reference(reference_config, num_joints, field)
    n = num_joints
    # (a ReferenceConfig: a MinimumJerk went to its own builder above)
    ref = typing.cast(ReferenceConfig, resolve_reference(reference_config, n, path=field))
    builder = DiagramBuilder()
    sine, qd = _sine_plus_offset(builder, ref.amplitude, ref.frequency, ref.phase, ref.offset)
    mux = builder.AddNamedSystem("mux", Multiplexer([n, n]))
    builder.Connect(qd, mux.get_input_port(0))
    builder.Connect(sine.get_output_port(1), mux.get_input_port(1))
    builder.ExportOutput(mux.get_output_port(), "desired_state")
    builder.ExportOutput(sine.get_output_port(2), "desired_acceleration")
    diagram = builder.Build()
    diagram.set_name("reference")
    return diagram


def make_disturbance(
    disturbance_config: typing.Any, num_joints: int, field: str = "disturbance"
) -> tuple[Diagram, list[tuple[System, int]]]:
    """The disturbance lambda_d of THEORY.md section 3.

    Args:
        disturbance_config: the scenario's ``Sinusoidal``, ``Uniform``,
            ``NoDisturbance`` or ``Step`` (checked here by its section's one check, which
            a resolved section passes unchanged).
        num_joints: n.
        field: path for error messages.

    Returns:
        (diagram, random_sources): a Diagram with output ``disturbance`` (n), and the list
        of (RandomSource, seed) pairs whose context must be seeded (see
        :func:`seed_random_sources`).
    """
    n = num_joints
    cfg = disturbance_config
    zeros: typing.Any = np.zeros(n)  # (Any: as in _sine_plus_offset)
    cfg = resolve_disturbance(cfg, n, path=field)
    builder = DiagramBuilder()
    random_sources: list[tuple[System, int]] = []
    if isinstance(cfg, Step):
        out = builder.AddNamedSystem(
            "step", TrajectorySource(step_trajectory(cfg, n, field))
        ).get_output_port()
    elif isinstance(cfg, Sinusoidal):
        _, out = _sine_plus_offset(builder, cfg.amplitude, cfg.frequency, cfg.phase, cfg.offset)
    elif isinstance(cfg, Uniform):
        rand = builder.AddNamedSystem(
            "uniform", RandomSource(RandomDistribution.kUniform, n, cfg.period)
        )
        random_sources.append((rand, cfg.seed))
        out = _affine(builder, rand.get_output_port(), cfg.high - cfg.low, cfg.low)
    else:
        out = builder.AddNamedSystem("zero", ConstantVectorSource(zeros)).get_output_port()
    builder.ExportOutput(out, "disturbance")
    diagram = builder.Build()
    diagram.set_name("disturbance")
    return diagram, random_sources


def _affine(
    builder: DiagramBuilder, port: OutputPort, scale: typing.Any, offset: typing.Any
) -> OutputPort:
    # (the arrays Any: as in _sine_plus_offset)
    """``offset + scale * port`` elementwise, from Gain, ConstantVectorSource and Adder."""
    n = len(scale)
    gains: typing.Any = np.asarray(scale, dtype=float)
    gain = builder.AddNamedSystem("scale", Gain(gains))
    const = builder.AddNamedSystem("low", ConstantVectorSource(offset))
    add = builder.AddNamedSystem("add_low", Adder(2, n))
    builder.Connect(port, gain.get_input_port())
    builder.Connect(gain.get_output_port(), add.get_input_port(0))
    builder.Connect(const.get_output_port(), add.get_input_port(1))
    return add.get_output_port()


def seed_random_sources(
    diagram: System, context: Context, random_sources: typing.Iterable[tuple[System, int]]
) -> None:
    """Seeds each RandomSource's state in ``context`` from its own seed, so that a
    scenario's runs are reproducible and each source independent of the others.

    Args:
        diagram: the root Diagram.
        context: the root context.
        random_sources: (RandomSource, seed) pairs.
    """
    for source, seed in random_sources:
        sub = source.GetMyMutableContextFromRoot(context)
        source.SetRandomContext(sub, RandomGenerator(seed))


# --- THEORY.md section 13: the minimum-jerk reference and the step disturbance ---------------
def minimum_jerk_trajectory(
    cfg: MinimumJerk, num_joints: int, field: str = "reference"
) -> PiecewisePolynomial:
    """The minimum-jerk move of a :class:`~afsnc_drake.config.scenario.MinimumJerk` as one quintic
    segment over [start_time, start_time + move_time]; a PiecewisePolynomial is evaluated
    at the nearest end outside its interval, so qd holds ``start`` before the move and
    ``goal`` after it, with zero velocity and acceleration.

    Args:
        cfg: the :class:`~afsnc_drake.config.scenario.MinimumJerk`.
        num_joints: n.
        field: path for error messages.

    Returns:
        A PiecewisePolynomial with n rows.

    Raises:
        ConfigError: a start or goal of the wrong length or not finite, a negative
            start time or a move time that is not > 0.
    """
    n = num_joints
    cfg = resolve_minimum_jerk(cfg, n, field)  # the section's one check
    start, goal, t0, duration = cfg.start, cfg.goal, cfg.start_time, cfg.move_time
    d = goal - start
    # q(t0 + s) = start + d (10 (s/D)^3 - 15 (s/D)^4 + 6 (s/D)^5), coefficients in s.
    polys = np.empty((n, 1), dtype=object)
    coefficients: typing.Any  # (Any: the stub's Polynomial takes only its ndarray spelling)
    for i in range(n):
        coefficients = [
            start[i],
            0.0,
            0.0,
            10.0 * d[i] / duration**3,
            -15.0 * d[i] / duration**4,
            6.0 * d[i] / duration**5,
        ]
        polys[i, 0] = Polynomial(coefficients)
    return PiecewisePolynomial([polys], [t0, t0 + duration])


def make_minimum_jerk_reference(
    cfg: MinimumJerk, num_joints: int, field: str = "reference"
) -> Diagram:
    """The minimum-jerk reference as a Diagram: a TrajectorySource of
    :func:`minimum_jerk_trajectory` with its first two derivatives, split into
    ``desired_state`` [qd, vd] and ``desired_acceleration``.

    Args:
        cfg: the :class:`~afsnc_drake.config.scenario.MinimumJerk`.
        num_joints: n.
        field: path for error messages.

    Returns:
        A Diagram with the outputs of :func:`make_reference`.
    """
    n = num_joints
    builder = DiagramBuilder()
    source = builder.AddNamedSystem(
        "minimum_jerk",
        TrajectorySource(minimum_jerk_trajectory(cfg, n, field), output_derivative_order=2),
    )
    split = builder.AddNamedSystem("split", Demultiplexer([2 * n, n]))
    builder.Connect(source.get_output_port(), split.get_input_port())
    builder.ExportOutput(split.get_output_port(0), "desired_state")
    builder.ExportOutput(split.get_output_port(1), "desired_acceleration")
    diagram = builder.Build()
    diagram.set_name("reference")
    return diagram


def step_trajectory(cfg: Step, num_joints: int, field: str = "disturbance") -> PiecewisePolynomial:
    """The step disturbance of a :class:`~afsnc_drake.config.scenario.Step` as a zero-order-hold
    PiecewisePolynomial: ``before`` on [0, time), ``after`` from ``time`` on.

    Args:
        cfg: the :class:`~afsnc_drake.config.scenario.Step`.
        num_joints: n.
        field: path for error messages.

    Returns:
        A PiecewisePolynomial with n rows.
    """
    cfg = resolve_step(cfg, num_joints, field)  # the section's one check
    before, after, t = cfg.before, cfg.after, cfg.time
    # (Any: the stubs of drake 1.58 take a sequence of arrays, not one 2-d array as Drake does)
    samples: typing.Any
    if t == 0.0:
        samples = np.column_stack([after, after])
        return PiecewisePolynomial.ZeroOrderHold([0.0, 1.0], samples)
    # Evaluated past its last break, a PiecewisePolynomial holds its last segment: after.
    samples = np.column_stack([before, after, after])
    return PiecewisePolynomial.ZeroOrderHold([0.0, t, t + 1.0], samples)


def reference_positions(
    reference_config: typing.Any, num_joints: int, t: npt.ArrayLike
) -> np.ndarray:
    """qd at the times ``t`` for any reference kind (e.g. to frame a drawing of the path).

    Args:
        reference_config: a ``ReferenceConfig`` or ``MinimumJerk``.
        num_joints: n.
        t: (N,) times (s).

    Returns:
        The (N, n) desired positions.
    """
    t = np.asarray(t, dtype=float)
    n = num_joints
    if isinstance(reference_config, MinimumJerk):
        traj = minimum_jerk_trajectory(reference_config, n)
        return np.array([traj.value(ti)[:, 0] for ti in t])
    # the section's one check (a ReferenceConfig: a MinimumJerk was handled above)
    ref = typing.cast(ReferenceConfig, resolve_reference(reference_config, n))
    return ref.offset + ref.amplitude * np.sin(ref.frequency * t[:, None] + ref.phase)
