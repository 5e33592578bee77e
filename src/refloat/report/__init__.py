"""The lift-plan dossier: a computed bundle read back, summarised and rendered as one HTML page."""
