"""The executive's clock: the only time source of time-based nodes (Timeout, Delay, Sleep,
RateController).

Nodes never read ``time.time()``: during a simulated run the runtime passes a clock that follows
simulation time, so runs are deterministic and faster than real time; on a vehicle it would pass
one that follows the vehicle's time.  Anything with a ``now() -> seconds`` method is a clock.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable


@runtime_checkable
class Clock(Protocol):
    """Where time-based nodes read the time: anything with ``now()`` (see the module docstring)."""

    def now(self) -> float:
        """Current time in seconds (any origin; only differences are used)."""


class ManualClock:
    """A clock that moves only when told to: the CLI's fixed-step runs and the tests."""

    def __init__(self, start: float = 0.0):
        self._ns = round(start * 1e9)  # integer nanoseconds: no drift over many steps

    def now(self) -> float:
        """The time last set or advanced to."""
        return self._ns / 1e9

    def set(self, t: float) -> None:
        """Move to time ``t`` (the runtime's: simulation time at each tick); never backwards."""
        self._ns = max(self._ns, round(t * 1e9))

    def advance(self, dt: float) -> None:
        """Move forward by ``dt`` seconds (a fixed-step run's step); a negative one is an error."""
        if dt < 0:
            raise ValueError("a clock does not go backwards")
        self._ns += round(dt * 1e9)
