"""Studies: design-of-experiments over any scenario, run on Dask distributed.

:mod:`~hyst_experiments.study.spec` reads and checks a study file,
:mod:`~hyst_experiments.study.cases` runs one case (batch path or node
graph), :mod:`~hyst_experiments.study.metrics` names the metric sets,
:mod:`~hyst_experiments.study.engine` maps cases over a Dask cluster,
:mod:`~hyst_experiments.study.table` keeps the table (Parquet and CSV),
:mod:`~hyst_experiments.study.plots` draws a metric against parameters and
:mod:`~hyst_experiments.study.cli` is ``hyst_study``.
"""
