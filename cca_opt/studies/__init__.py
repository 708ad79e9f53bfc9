"""Validation and reports.

Agreement with the references, the paper's figures, accuracy against time, closed
loop under noise, and the benchmark.

Every sweep goes through :class:`~cca_opt.studies.executor.Executor` (local
processes, or a Dask cluster). ``cca-opt report`` runs them all; the scripts in
``validation/`` run one part each.
"""
