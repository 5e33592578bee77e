"""Studies of a lift plan: many runs of one scenario, and what they say about its risk.

Modules, in the order a study uses them (each imports only those before it):

* :mod:`~refloat.studies.sampling` -- drawing the ``[uncertainty]`` values, a run's plant
  and a sweep point's design (:meth:`refloat.scenario.schema.Scenario.with_values`);
* :mod:`~refloat.studies.plan` -- what a study runs: Monte Carlo and sweep plans, run
  seeds, the study hash;
* :mod:`~refloat.studies.risk` -- failure flags, Wilson intervals, sensitivity, ``risk.json``;
* :mod:`~refloat.studies.store` -- finished chunks on disk (resumable) or in memory;
* :mod:`~refloat.studies.result` -- :class:`~refloat.studies.result.StudyResult`: the run
  table, the risk table, figures, the files of ``refloat montecarlo``;
* :mod:`~refloat.studies.runner` -- :func:`~refloat.studies.runner.run_study`: chunks on
  local processes or a Dask cluster, progress, resume;
* :mod:`~refloat.studies.tuning` and :mod:`~refloat.studies.tuning_report` -- tuning the
  controller under uncertainty (``refloat tune``) and its files.
* :mod:`~refloat.studies.battery` and :mod:`~refloat.studies.battery_report` -- the standard
  fault battery of a plan (``refloat faults``, docs/faults.md) and its files.
"""
