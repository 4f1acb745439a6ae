"""The ``report`` stage: the study's tables and figures beside PPLC's own, read from one run's files.

Every number in ``report/report.md`` and its CSVs comes from a file under the
results root (the stages' outputs and Snakemake's benchmark TSVs). The only
values from elsewhere are the source's own, and only where the repository
states them (:mod:`pplc.report.source`); where the source's value is not known
the column is left out rather than filled.
"""
