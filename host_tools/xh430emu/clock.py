"""Clocks for the actuator model. The wire (bus timing) always runs on real
time; the actuators (motion, Realtime Tick, Bus Watchdog, reboot) run on one of
these, so tests can run the model faster than real time or step it by hand."""

import threading
import time


class MonotonicClock(object):
    """Real time: time.monotonic(), the same as the firmware's CLOCK_MONOTONIC."""

    rate = 1.0

    def now(self):
        return time.monotonic()

    def subscribe(self, callback):
        pass


class ScaledClock(object):
    """Model time runs `rate` times faster than real time from the moment of creation."""

    def __init__(self, rate=1.0, start=None):
        if rate <= 0:
            raise ValueError("clock rate must be > 0, got %r" % rate)
        self.rate = float(rate)
        self._real0 = time.monotonic()
        self._t0 = self._real0 if start is None else float(start)

    def now(self):
        return self._t0 + (time.monotonic() - self._real0) * self.rate

    def subscribe(self, callback):
        pass


class ManualClock(object):
    """Model time moves only when a test calls advance() or set()."""

    rate = 0.0

    def __init__(self, start=1000.0):
        self._t = float(start)
        self._lock = threading.Lock()
        self._subscribers = []

    def now(self):
        return self._t

    def advance(self, dt):
        """Move time forward by dt seconds. Subscribed emulators first finish
        the traffic already on the wire (at the old time), then catch up."""
        if dt < 0:
            raise ValueError("a clock cannot go backwards (dt=%r)" % dt)
        for cb in list(self._subscribers):
            cb("before")
        with self._lock:
            self._t += dt
        for cb in list(self._subscribers):
            cb("after")

    def set(self, t):
        """Jump to absolute time t (not earlier than now)."""
        self.advance(t - self._t)

    def subscribe(self, callback):
        self._subscribers.append(callback)
