"""DART (dartpy: Featherstone articulated bodies, velocity-level boxed-LCP contact) engine: docs/engines/dart.md."""

from .engine import ENGINE

__all__ = ["ENGINE"]
