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

from .validation import (
    ResolvedNoDisturbance,
    ResolvedReference,
    ResolvedSinusoidal,
    ResolvedUniform,
    resolve_disturbance,
    resolve_reference,
)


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
        reference_config: the resolved reference
            (:class:`~afsnc_drake.validation.ResolvedReference`), or a
            :class:`~afsnc_drake.scenario.ReferenceConfig` (resolved here).
        num_joints: n.
        field: path for error messages.

    Returns:
        A Diagram with outputs ``desired_state`` [qd, vd] (2n) and
        ``desired_acceleration`` (n).
    """
    n = num_joints
    ref = reference_config
    if not isinstance(ref, ResolvedReference):
        ref = resolve_reference(ref, n, path=field)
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


def make_disturbance(disturbance_config, num_joints, field="disturbance"):
    """The disturbance lambda_d of THEORY.md section 3.

    Args:
        disturbance_config: the resolved disturbance
            (:class:`~afsnc_drake.validation.ResolvedSinusoidal`, ``ResolvedUniform`` or
            ``ResolvedNoDisturbance``), or the scenario's ``Sinusoidal``, ``Uniform`` or
            ``NoDisturbance`` (resolved here).
        num_joints: n.
        field: path for error messages.

    Returns:
        (diagram, random_sources): a Diagram with output ``disturbance`` (n), and the list
        of (RandomSource, seed) pairs whose context must be seeded (see
        :func:`seed_random_sources`).
    """
    n = num_joints
    cfg = disturbance_config
    if not isinstance(cfg, (ResolvedSinusoidal, ResolvedUniform, ResolvedNoDisturbance)):
        cfg = resolve_disturbance(cfg, n, path=field)
    builder = DiagramBuilder()
    random_sources = []
    if isinstance(cfg, ResolvedSinusoidal):
        _, out = _sine_plus_offset(builder, cfg.amplitude, cfg.frequency, cfg.phase, cfg.offset)
    elif isinstance(cfg, ResolvedUniform):
        rand = builder.AddNamedSystem(
            "uniform", RandomSource(RandomDistribution.kUniform, n, cfg.period)
        )
        random_sources.append((rand, cfg.seed))
        out = _affine(builder, rand.get_output_port(), cfg.high - cfg.low, cfg.low)
    else:
        out = builder.AddNamedSystem("zero", ConstantVectorSource(np.zeros(n))).get_output_port()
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
