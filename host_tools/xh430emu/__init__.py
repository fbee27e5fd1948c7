"""Emulated ROBOTIS XH430-W210-R servo chain (Protocol 2.0) on a pseudo-terminal.

Chain (chain.py) is the entry point; conftest.py documents the handle API.
"""

from .chain import Chain, ChainError, ActuatorHandle  # noqa: F401
from .actuator import WriteRefused  # noqa: F401
from .clock import MonotonicClock, ScaledClock, ManualClock  # noqa: F401
from .record import Record, Sample  # noqa: F401
from .faults import FaultSpecError, parse as parse_fault  # noqa: F401
