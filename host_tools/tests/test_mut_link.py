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
