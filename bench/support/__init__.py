"""Libraries the benchmarks import; nothing here is run on its own.

``children/`` holds the programs an entry point starts in a subprocess (run by path, they
import nothing from ``bench``)."""
