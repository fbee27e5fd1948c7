"""perseus.stopsignals: after stop_on_signals(), each stop signal reaches the main thread as a
KeyboardInterrupt naming it (the host tools' finally blocks then stop what they started)."""
import os
import signal

import pytest

from perseus import stopsignals


@pytest.fixture
def restored():
    old = {s: signal.getsignal(s) for s in stopsignals.STOP_SIGNALS}
    yield
    for s, h in old.items():
        signal.signal(s, h)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_a_stop_signal_raises_keyboard_interrupt(restored, sig):
    signal.signal(sig, signal.SIG_IGN)   # as a shell leaves SIGINT for a background job
    stopsignals.stop_on_signals()
    with pytest.raises(KeyboardInterrupt, match=signal.Signals(sig).name):
        os.kill(os.getpid(), sig)   # to ourselves: the handler runs as os.kill returns
        for _ in range(1000):
            pass
