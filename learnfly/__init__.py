"""Cross-process contracts and small shared utilities of learnfly.

* :mod:`learnfly.config` -- YAML loading and validation with errors that name file and field.
* :mod:`learnfly.parallel` -- an Executor-shaped map for Monte Carlo studies.
"""
