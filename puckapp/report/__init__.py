"""puckapp.report: the PDF Shot Accuracy Report (thesis Appendix B), ReportLab only."""

from puckapp.report.model import ReportData, TargetSpec
from puckapp.report.pdf import write_report

__all__ = ["ReportData", "TargetSpec", "write_report"]
