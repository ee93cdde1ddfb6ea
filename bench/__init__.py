"""batchrender's benchmarks. Each ``bench/<name>.py`` is an entry point, run from the
repository root as ``python -m bench.<name>``; bench/README.md lists them and says how the
folder is laid out."""
