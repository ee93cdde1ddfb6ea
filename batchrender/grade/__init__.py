"""Grading submitted scenes and shaders against a rubric (``batchrender grade``).

Modules, in the order data flows through them:

- :mod:`.rubric` — the rubric file → validated :class:`~.rubric.Rubric`; the shipped default
- :mod:`.runner` — the parent: submissions → one spawned worker each, limits, outputs
- :mod:`.worker` — the worker process: confinement, its own context, the items in order
- :mod:`.graders` — preflight (sandbox, limits, roles, compiling) and one grader per check
- :mod:`.probes` — probe scenes, renders and the image measures (threshold, budget, FLIP)
- :mod:`.results` — findings and results (picklable, no timings)
- :mod:`.report` — report.json, evidence images, summary.csv, the pages
- :mod:`.cli` — the command line
"""
