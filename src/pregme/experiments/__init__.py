"""The paper's experiments: Monte Carlo sweeps, Table I, figures, the report, the tuned preset.

Commands (each writes only into its ``--out`` directory):

* ``pregme reproduce --quick``: all six experiments, few trials, short flights (minutes on 2 cores);
  ``pregme reproduce [--trials 10]``: the full run. Figures, tables and ``report.html``.
* ``pregme table [--trials 10]``: Table I (setpoint, circle, figure8) as Markdown, CSV and JSON.
* ``pregme tune [--controller NAME]``: the one CMA-ES tuner, the same for every controller, in its
  parameter space (:mod:`~pregme.experiments.tune_controller`; optional extra ``tune``); its shipped
  results are the rows ``<controller> (tuned)`` (``presets/tuned/``), compared at equal budget in
  the fair benchmark (:mod:`~pregme.experiments.fair`).
* ``--backend ray [--address ADDR]`` runs the same sweep on a Ray cluster (optional extra ``ray``).

Seeds: evaluation trials use ``0 .. N-1``, training (tuning) ``1_000_000 ..``
(:mod:`pregme.experiments.sweep`). Every finished trial is stored at once; rerunning a command
resumes it. Modules: :mod:`~pregme.experiments.sweep` (running and storing trials),
:mod:`~pregme.experiments.table` (statistics and the paper's numbers),
:mod:`~pregme.experiments.reproduce` (the experiments and the report),
:mod:`~pregme.experiments.tune_controller`, :mod:`~pregme.experiments.fair`, :mod:`~pregme.experiments.video` (offscreen flight video),
:mod:`~pregme.metrics` (per-trial metrics), :mod:`~pregme.experiments.compare`
(rows with intervals, rankings by paired tests), :mod:`~pregme.experiments.stats`
(bootstrap confidence intervals, paired tests over seeds), :mod:`~pregme.experiments.synthetic`
(made-up trials for tests).
"""
