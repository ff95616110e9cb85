"""Monte Carlo and parameter sweeps: ``afsnc-drake sweep SWEEP.yaml --out DIR``.

A sweep runs every controller of the sweep file at every parameter point (a grid and/or a
random sample) and every seed, in parallel over local worker processes or on a Dask
cluster, and appends each finished run to ``DIR/results.jsonl`` at once (one JSON object a
line, flushed), so that an interrupted sweep loses no finished run and ``--resume`` skips
them. At the end it writes ``DIR/summary.md``, ``DIR/summary.json`` and
``DIR/rms_distribution.png`` (together: all or none).

The sweep file (YAML; every field optional)::

    scenario: paper              # preset or YAML path (relative to the sweep file)
    duration: 2.0                # overrides the scenario's duration (s)
    controllers: [smc, nnsmc, nnsmac, afsnc]
    seeds: [0, 1, 2]             # or  num_seeds: 50  (seeds 0..49)
    initial_q_std: 0.01          # per seed: q(0) += N(0, std^2) per joint (rad)
    grid:                        # the cartesian product of these lists
      controller.k1: [10, 15, 20]            # the run's own controller
      controllers.afsnc.phi2: [1, 3]         # only AFSNC runs
      disturbance.amplitude: [0.2, 0.4]      # a field of the scenario's disturbance
    random:                      # each grid point is combined with each sample
      count: 20
      seed: 0
      parameters:
        controller.k2: {low: 0.5, high: 2.0}
        disturbance.offset: {low: 0.3, high: 0.7, log: false}
    points:                      # explicit points, each combined with the grid and sample
      - {scale.controller.k1: 2.0}           # scale.<key>: multiply the scenario's value
    true_f: false                # compute f(x) of eq. (15) and record f_error_rms
    extra_metrics: null          # "module:function" called with each SimulationResult in
                                 # the worker; the dict it returns joins the record's metrics

A parameter value is one number, applied to every joint (``num_centers`` takes integers
in a grid; a random one is rounded); with the ``scale.`` prefix it multiplies the
scenario's own value (per joint), so one point fits arms whose gains differ per joint
(THEORY.md section 13). What a seed does: it seeds the scenario's random
sources (the ``!Uniform`` disturbance, the sensor noise of ``faults``: seed 0 keeps the
scenario's own seeds, seed k shifts them by 7919 k) and draws the perturbation of q(0)
when ``initial_q_std > 0``.

Checked before anything runs (bad input: one line naming the field, exit 2): the file's
keys and types (with paths such as ``grid.controller.k1``), duplicate keys, sizes (at
most :data:`~.config.MAX_RUNS` runs in all, each list and count included), the scenario with the
duration applied (against its model, parsed once here), every grid value and both ends of
every random range in the field it sets, and every parameter point when there are at
most :data:`~.config.MAX_CHECKED_POINTS` of them.

Runs never hang the sweep and never mix studies:

- a local worker process that dies while it runs (killed, out of memory) is replaced;
  its run is tried once more on a fresh worker and then recorded as an error; a run
  still going after ``run_timeout`` is stopped and recorded as an error;
- workers are recycled: each exits after building :data:`~.config.MAX_DIAGRAMS_PER_WORKER`
  diagrams (Drake keeps the Python systems of a dropped diagram alive, about 1.4 MB each)
  and a fresh one takes over, so the memory of a worker stays bounded over any sweep;
  ``worker_memory_mb`` also sets each worker's address-space limit, so that a run that
  needs more fails alone (MemoryError) instead of waking the OOM killer;
- on Dask each worker runs the sweep's runs in a child process of its own (the same
  recycling and retry as locally, so a run that kills its process does not kill the Dask
  worker); a Dask worker that dies anyway (Dask's ``KilledWorker``) makes its run an
  error, not the sweep's end; with no scheduler, or no worker, for ``worker_timeout``
  seconds the sweep stops with an error (the finished runs are on disk: ``--resume``);
- ``DIR/sweep.json`` holds the sweep's configuration and the SHA-256 of every file the
  study reads (the scenario, the model, warm-start weights), and each record the study's
  id: ``--resume`` refuses a folder of another study, or one whose files changed;
- a garbled line of results.jsonl is reported by its line number, moved to
  ``results.skipped.txt`` and its run done again; a damaged sweep.json is rewritten when
  every record belongs to this study;
- the command exits with 1 when any run ended as an error.

Reuse of diagrams. Each worker builds one diagram per *structure* and reuses it
(``run_loop`` resets the context and the integrator): the structure is everything but
the controller gains. Gains change through
:meth:`~afsnc_drake.systems.controllers.SlidingModeControllerBase.set_params` (the parameters of
each run's context); ``num_centers`` (and ``delay_compensation``, ``initial_weights``),
the disturbance parameters and the duration are structure (a new diagram, cached per
worker).
"""
