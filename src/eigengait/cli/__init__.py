"""The ``eigengait`` command line (``eigengait --help``; see docs/cli.md).

:func:`eigengait.cli.main.main` runs it in-process (``main(["models", "--json"])``) and
returns the exit code; :mod:`eigengait.report.demo` holds the ``eigengait demo`` job. Nothing
is imported here, so ``python -m eigengait.cli.main`` loads the module only once.
"""
