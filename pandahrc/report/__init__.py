"""Reports of recorded bags: PNG figures chosen by the topics present, and a summary.

``pandahrc report PATH -o DIR`` / :func:`make_report`. Figures are small functions registered
with :func:`pandahrc.report.registry.figure`, each declaring the topics it needs
(:mod:`~pandahrc.report.ee`: EE path in 3-D with reference and obstacle spheres, per-axis
position/velocity/force; :mod:`~pandahrc.report.joints`: commanded vs measured joint torques;
:mod:`~pandahrc.report.status`: every Float64MultiArray topic, labelled from its layout).
:mod:`~pandahrc.report.summary` writes ``summary.json`` and ``summary.txt``.
"""

from pandahrc.report.build import ReportResult, make_report

__all__ = ["ReportResult", "make_report"]
