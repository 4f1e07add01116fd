"""The `report` stage: an interactive, self-contained HTML page per part and an index for the batch.

`ocmg run` stores each part's report data (report.npz) beside its summary.json and draws report.html from them;
`ocmg report DIR` redraws every page of a finished run from the same files, without re-planning.
"""
from .data import ReportData, report_data
from .index import rebuild_part, rebuild_reports, write_index
from .part import part_report

__all__ = ["ReportData", "part_report", "rebuild_part", "rebuild_reports", "report_data", "write_index"]
