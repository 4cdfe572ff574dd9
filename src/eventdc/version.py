"""The package version (on its own, so that low layers and ``eventdc --version`` need nothing else)."""

__version__ = "0.1.0"
