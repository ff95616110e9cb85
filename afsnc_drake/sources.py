"""Source systems: the desired trajectory (THEORY.md section 2) and the disturbance
(section 3), each a small Diagram of Drake primitives with named output ports."""

import numpy as np
from pydrake.common import RandomDistribution, RandomGenerator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    Adder,
    ConstantVectorSource,
    Gain,
    Multiplexer,
    RandomSource,
    Sine,
)

from .errors import ConfigError
from .params import per_joint
from .scenario import NoDisturbance, Sinusoidal, Uniform


def _sine_plus_offset(builder, amplitude, frequency, phase, offset):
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


def make_reference(reference_config, num_joints, field="reference"):
    """The desired trajectory ``qd = offset + amplitude sin(frequency t + phase)`` with its
    analytic derivatives.

    Args:
        reference_config: :class:`~afsnc_drake.scenario.ReferenceConfig`.
        num_joints: n.
        field: path for error messages.

    Returns:
        A Diagram with outputs ``desired_state`` [qd, vd] (2n) and
        ``desired_acceleration`` (n).
    """
    n = num_joints
    amp = per_joint(
        reference_config.amplitude, n, f"{field}.amplitude", inclusive=True, low=-np.inf
    )
    freq = per_joint(reference_config.frequency, n, f"{field}.frequency", inclusive=True)
    phase = per_joint(reference_config.phase, n, f"{field}.phase", low=-np.inf)
    offset = per_joint(reference_config.offset, n, f"{field}.offset", low=-np.inf)
    builder = DiagramBuilder()
    sine, qd = _sine_plus_offset(builder, amp, freq, phase, offset)
    mux = builder.AddNamedSystem("mux", Multiplexer([n, n]))
    builder.Connect(qd, mux.get_input_port(0))
    builder.Connect(sine.get_output_port(1), mux.get_input_port(1))
    builder.ExportOutput(mux.get_output_port(), "desired_state")
    builder.ExportOutput(sine.get_output_port(2), "desired_acceleration")
    diagram = builder.Build()
    diagram.set_name("reference")
    return diagram


def make_disturbance(disturbance_config, num_joints, field="disturbance"):
    """The disturbance lambda_d of THEORY.md section 3.

    Args:
        disturbance_config: :class:`~afsnc_drake.scenario.Sinusoidal`,
            :class:`~afsnc_drake.scenario.Uniform` or
            :class:`~afsnc_drake.scenario.NoDisturbance`.
        num_joints: n.
        field: path for error messages.

    Returns:
        (diagram, random_sources): a Diagram with output ``disturbance`` (n), and the list
        of (RandomSource, seed) pairs whose context must be seeded (see
        :func:`seed_random_sources`).
    """
    n = num_joints
    builder = DiagramBuilder()
    random_sources = []
    cfg = disturbance_config
    if isinstance(cfg, Sinusoidal):
        _, out = _sine_plus_offset(
            builder,
            per_joint(cfg.amplitude, n, f"{field}.amplitude", low=-np.inf),
            per_joint(cfg.frequency, n, f"{field}.frequency", inclusive=True),
            per_joint(cfg.phase, n, f"{field}.phase", low=-np.inf),
            per_joint(cfg.offset, n, f"{field}.offset", low=-np.inf),
        )
    elif isinstance(cfg, Uniform):
        low = per_joint(cfg.low, n, f"{field}.low", low=-np.inf)
        high = per_joint(cfg.high, n, f"{field}.high", low=-np.inf)
        if np.any(high <= low):
            raise ConfigError(
                f"{field}.high",
                f"must be > low per joint, got low = {low.tolist()}, high = {high.tolist()}",
            )
        period = per_joint(cfg.period, 1, f"{field}.period")[0]
        seed = _seed(cfg.seed, f"{field}.seed")
        rand = builder.AddNamedSystem(
            "uniform", RandomSource(RandomDistribution.kUniform, n, period)
        )
        random_sources.append((rand, seed))
        out = _affine(builder, rand.get_output_port(), high - low, low)
    elif isinstance(cfg, NoDisturbance):
        out = builder.AddNamedSystem("zero", ConstantVectorSource(np.zeros(n))).get_output_port()
    else:
        raise ConfigError(
            field, f"must be !Sinusoidal, !Uniform or !NoDisturbance, got {type(cfg).__name__}"
        )
    builder.ExportOutput(out, "disturbance")
    diagram = builder.Build()
    diagram.set_name("disturbance")
    return diagram, random_sources


def _affine(builder, port, scale, offset):
    """``offset + scale * port`` elementwise, from Gain, ConstantVectorSource and Adder."""
    n = len(scale)
    gain = builder.AddNamedSystem("scale", Gain(np.asarray(scale, dtype=float)))
    const = builder.AddNamedSystem("low", ConstantVectorSource(offset))
    add = builder.AddNamedSystem("add_low", Adder(2, n))
    builder.Connect(port, gain.get_input_port())
    builder.Connect(gain.get_output_port(), add.get_input_port(0))
    builder.Connect(const.get_output_port(), add.get_input_port(1))
    return add.get_output_port()


def _seed(value, field):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ConfigError(field, f"must be an integer >= 0, got {value!r}")
    return int(value)


def seed_random_sources(diagram, context, random_sources):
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
