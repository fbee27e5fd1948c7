"""Emulated ROBOTIS XH430-W210-R servo chain (Protocol 2.0) on a pseudo-terminal:
the servo-chain oracle of the full-loop tests, the virtual Due and `perseus sim`
(runs on the developer's or the lab's PC, never on the arm).

Chain (chain.py) is the entry point, in this process; cli.py is the command
line (`python -m xh430emu`, `.venv/bin/xh430-emulator`) and remote.py drives
one as a subprocess; simtime.py is the chain in simulated time.
tests_hil_sim/conftest.py documents the handle API.
"""

from .chain import Chain, ChainError, ActuatorHandle  # noqa: F401
from .actuator import WriteRefused  # noqa: F401
from .clock import MonotonicClock, ScaledClock, ManualClock  # noqa: F401
from .record import Record, Sample  # noqa: F401
from .faults import FaultSpecError, parse as parse_fault  # noqa: F401
