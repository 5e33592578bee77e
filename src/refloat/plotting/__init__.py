"""Figures: each function takes plain arrays, tables or results, ``ax=None``, and returns a
matplotlib figure; none writes a file (the callers save them).

* :mod:`~refloat.plotting.figures` -- a run's [V18] figure set, time series, the
  controller comparison;
* :mod:`~refloat.plotting.montecarlo` -- a study's fan chart, histograms, sensitivity;
* :mod:`~refloat.plotting.fuzzy` -- membership functions and control surfaces of any
  fuzzy system;
* :mod:`~refloat.plotting.tuning` -- the convergence of a controller search;
* :mod:`~refloat.plotting.layout` -- the bag layout seen from the side, to scale;
* :mod:`~refloat.plotting.canvas` -- new figures outside pyplot.
"""
