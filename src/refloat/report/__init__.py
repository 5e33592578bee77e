"""The lift-plan dossier: one self-contained HTML document made from refloat's results.

``bundle`` reads and checks a folder of results; the dossier is built from it and rendered
to HTML (docs/report.md).
"""
