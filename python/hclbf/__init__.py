"""hclbf: an STL specification compiled into a harmonic control Lyapunov-barrier function on
a grid, the safety filter around a policy, and the closed loop one control step at a time.

All errors are ``ValueError`` carrying the Rust message. See ``python/README.md``.
"""

from ._hclbf import Controller, Scenario, __version__, robustness
from ._status import Status
from .episode import EpisodeWriter, write_episode

__all__ = ["Scenario", "Controller", "Status", "EpisodeWriter", "write_episode", "robustness", "__version__"]
