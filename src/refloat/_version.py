"""refloat's version: the one place it is written (pyproject.toml reads it from here).

A constant rather than a look-up in the installed distribution's metadata, which costs
``import refloat`` tens of milliseconds (``importlib.metadata`` and the email parser it loads).
"""

__version__ = "0.1.0"
