"""Reports rebuilt from study files: statistics over long episode tables, figures, HTML pages.

Reports only read the study file; every number on a page is computed from its records. The
package imports none of its modules: ``study simulate`` uses the claims' metrics
(:mod:`reports.claims`) without loading what the pages are drawn with (:mod:`reports.build`).
"""
