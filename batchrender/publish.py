"""Publishing a run's records: ``out/report.json`` and ``out/index.html`` (and JUnit XML
when asked), for both the render and the check command."""

from __future__ import annotations

from pathlib import Path

from .contact_sheet import write_index
from .outdir import REPORT
from .output import write_json
from .records import BatchResult


def publish(result: BatchResult, junit: Path | None = None) -> None:
    """Write the report and the contact sheet into ``result.out_dir``; JUnit XML to
    ``junit`` when given."""
    write_json(result.out_dir / REPORT, result.as_dict())
    write_index(result.out_dir, result.scenes)
    if junit is not None:
        from .junit import write_junit  # xml.etree: only when asked for

        write_junit(junit, result.scenes)
