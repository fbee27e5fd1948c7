"""The host link client (perseus.link) on what `make mutants` found untested
(docs/testing.md): a command goes out with the link's time-out unless one is
given (a stalled device times the send out; nothing blocks for ever)."""
from perseus.link import Link


class _Transport(object):
    def __init__(self):
        self.sent = []

    def send(self, data, timeout):
        self.sent.append((data, timeout))


def test_a_line_is_sent_with_the_links_timeout_or_the_one_given():
    t = _Transport()
    link = Link(t, timeout=7.5)
    link._send_line("status")
    link._send_line("stop", timeout=0.25)
    assert t.sent == [(b"status\n", 7.5), (b"stop\n", 0.25)]


class _Silent(_Transport):
    """A device that takes lines and never answers: recv waits its time-out, as a socket does."""

    def recv(self, timeout):
        import time
        time.sleep(max(timeout, 0.0))
        return b""


def test_a_device_that_never_answers_times_out_at_the_deadline():
    import time
    import pytest
    from perseus.link import LinkTimeout
    link = Link(_Silent(), timeout=5.0)
    t0 = time.monotonic()
    with pytest.raises(LinkTimeout, match="no complete line from the device in time"):
        link.command("status", timeout=0.3)
    late = time.monotonic() - t0 - 0.3
    assert -0.01 <= late < 0.6                  # at the deadline, not a second after it
