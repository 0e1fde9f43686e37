"""Reports rebuilt from study files: statistics over long episode tables, figures, HTML pages.

Reports only read the study file; every number on a page is computed from its records.
"""

from reports.build import build_report

__all__ = ["build_report"]
