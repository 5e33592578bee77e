"""Browser tests of the HTML dossier (a package, so that its conftest does not shadow tests/conftest.py)."""
