"""Stop signals as KeyboardInterrupt in a host tool's main thread: Ctrl-C, `kill` and a closed
terminal then all unwind its `finally` blocks, which stop the emulator and firmware processes it
started. Runs on the operator's PC, in the tool's main thread (signal handlers can only be set
there)."""
import signal

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def _raise(signum, frame):
    raise KeyboardInterrupt(signal.Signals(signum).name)


def stop_on_signals():
    """From now on SIGINT, SIGTERM and SIGHUP raise KeyboardInterrupt. SIGINT is set too: a shell
    that starts a tool in the background leaves it ignored, and Python then raises nothing; and
    SIGTERM's default ends the process at once, leaving its children running."""
    for s in STOP_SIGNALS:
        signal.signal(s, _raise)
