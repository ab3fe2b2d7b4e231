"""The HTML report (no dependencies beyond the standard library): see :mod:`pregme.report.html`."""
