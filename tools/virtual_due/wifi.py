"""The WiFi shield as the WiFi 1.2.7 library speaks to it over SPI0 (chip select pin 10 = PC29,
handshake pin 7 = PC23 low = ready), with its server socket bridged to a TCP port on localhost.
Runs in the virtual Due's process: the SPI model calls exchange() per byte while the shield is
selected; the run loop calls service() between slices for the TCP side.

Frames (WiFi library, utility/spi_drv.cpp): the host sends START_CMD 0xE0, the command, the
number of parameters, each parameter as its length (8 bits; 16 bits for the data commands,
bit 0x40) and bytes, END_CMD 0xEE; the reply is START_CMD, command | 0x80, the number of
parameters, each as length (8 bits; 16 for GET_DATABUF) and bytes, END_CMD, clocked out by the
host's 0xFF bytes. The shield here is always ready (pin 7 low) and answers at once.

The network: a join (SET_PASSPHRASE / SET_NET) succeeds and GET_CONN_STATUS says connected at
once; the address is 10.0.0.5. START_SERVER opens a listening socket on 127.0.0.1 (`tcp_port`,
0: any free port; `bridge_port` tells which); one connected peer at a time is the server
socket's client, as the original shield gives."""
import socket

START_CMD, END_CMD, REPLY_FLAG = 0xE0, 0xEE, 0x80
SET_NET, SET_PASSPHRASE, GET_CONN_STATUS, GET_IPADDR = 0x10, 0x11, 0x20, 0x21
START_SERVER, GET_STATE, DATA_SENT, AVAIL_DATA, GET_DATA = 0x28, 0x29, 0x2A, 0x2B, 0x2C
STOP_CLIENT, GET_CLIENT_STATE, GET_FW_VERSION = 0x2E, 0x2F, 0x37
SEND_DATA, GET_DATABUF = 0x44, 0x45
WL_IDLE, WL_CONNECTED = 0, 3
CLOSED, LISTEN, ESTABLISHED, CLOSE_WAIT = 0, 1, 4, 7
IP = bytes([10, 0, 0, 5])


class WifiShield(object):
    def __init__(self, tcp_port=0, clock=None):
        self.tcp_port = tcp_port
        self.clock = clock or (lambda: 0)   # the virtual Due's clock (cycles), for the figures below
        self.last_rx_at = None       # when the firmware took the last byte the peer had sent
        self.replies = []            # (clock, first bytes) of every SEND_DATA
        self.bridge_port = None
        self.joined = False
        self.ssid = b""
        self.listener = None
        self.server_sock = None
        self.peer = None
        self.peer_closed = False
        self.rx = bytearray()        # from the TCP peer, for the firmware
        self.req = bytearray()
        self.reply = bytearray()
        self.commands = {}
        self.gone = False            # the shield stops answering (fault)
        self.sent = 0

    # --- SPI ------------------------------------------------------------------------
    def exchange(self, b):
        if self.gone:
            return 0xFF
        if not self.req and b == START_CMD:
            self.reply = bytearray()
            self.req = bytearray([b])
            return 0xFF
        if self.req:
            self.req.append(b)
            if self._complete():
                self._answer(bytes(self.req))
                self.req = bytearray()
            return 0xFF
        if self.reply:
            return self.reply.pop(0)
        return 0xFF

    def _complete(self):
        """Whether req holds a whole frame (it is parsed by its lengths, not by a search for 0xEE)."""
        r = self.req
        if len(r) < 3:
            return False
        cmd, n = r[1], r[2]
        wide = cmd & 0x40
        i = 3
        for _ in range(n):
            if wide:
                if len(r) < i + 2:
                    return False
                ln = r[i] << 8 | r[i + 1]
                i += 2
            else:
                if len(r) < i + 1:
                    return False
                ln = r[i]
                i += 1
            i += ln
            if len(r) < i:
                return False
        return len(r) >= i + 1 and r[i] == END_CMD

    @staticmethod
    def _params(r):
        cmd, n = r[1], r[2]
        wide = cmd & 0x40
        out, i = [], 3
        for _ in range(n):
            if wide:
                ln = r[i] << 8 | r[i + 1]
                i += 2
            else:
                ln = r[i]
                i += 1
            out.append(bytes(r[i:i + ln]))
            i += ln
        return out

    def _reply(self, cmd, params, wide=False):
        out = [START_CMD, cmd | REPLY_FLAG, len(params)]
        for p in params:
            out += [len(p) >> 8, len(p) & 0xFF] if wide else [len(p)]
            out += list(p)
        out.append(END_CMD)
        self.reply = bytearray(out)

    def _answer(self, r):
        cmd = r[1]
        p = self._params(r)
        self.commands[cmd] = self.commands.get(cmd, 0) + 1
        if cmd in (SET_NET, SET_PASSPHRASE):
            self.ssid = p[0] if p else b""
            self.joined = True
            self._reply(cmd, [b"\x01"])
        elif cmd == GET_CONN_STATUS:
            self._reply(cmd, [bytes([WL_CONNECTED if self.joined else WL_IDLE])])
        elif cmd == GET_IPADDR:
            self._reply(cmd, [IP, bytes([255, 255, 255, 0]), bytes([10, 0, 0, 1])])
        elif cmd == START_SERVER:
            port = p[0][0] << 8 | p[0][1]
            self.server_sock = p[1][0]
            self._listen(port)
            self._reply(cmd, [b"\x01"])
        elif cmd == GET_STATE:
            self._reply(cmd, [bytes([LISTEN if self.listener else CLOSED])])
        elif cmd == GET_CLIENT_STATE:
            self._reply(cmd, [bytes([self._client_state(p[0][0])])])
        elif cmd == AVAIL_DATA:
            n = len(self.rx) if p[0][0] == self.server_sock else 0
            self._reply(cmd, [bytes([n & 0xFF, n >> 8])])      # the library reads it into a uint16_t
        elif cmd == GET_DATA:
            peek = p[1][-1] if len(p) > 1 and p[1] else 0
            if self.rx:
                b = self.rx[0]
                if not peek:
                    del self.rx[0]
                    if not self.rx:
                        self.last_rx_at = self.clock()
                self._reply(cmd, [bytes([b])])
            else:
                self._reply(cmd, [b"\x00"])
        elif cmd == SEND_DATA:
            data = p[1] if len(p) > 1 else b""
            self.replies = (self.replies + [(self.clock(), bytes(data[:64]), self.last_rx_at)])[-64:]
            ok = self._send(data)
            self._reply(cmd, [b"\x01" if ok else b"\x00"])
        elif cmd == DATA_SENT:
            self._reply(cmd, [b"\x01"])
        elif cmd == STOP_CLIENT:
            self._close_peer()
            self._reply(cmd, [b"\x01"])
        elif cmd == GET_FW_VERSION:
            self._reply(cmd, [b"1.1.0\x00"])
        else:
            self._reply(cmd, [b"\x00"])

    # --- TCP ------------------------------------------------------------------------
    def _listen(self, port):
        if self.listener is not None:
            return
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind(("127.0.0.1", self.tcp_port))
        s.listen(1)
        s.setblocking(False)
        self.listener = s
        self.bridge_port = s.getsockname()[1]
        self.firmware_port = port

    def _client_state(self, sock):
        if sock != self.server_sock or self.peer is None:
            return CLOSED
        return CLOSE_WAIT if self.peer_closed else ESTABLISHED

    def _send(self, data):
        if self.peer is None or self.peer_closed:
            return False
        try:
            self.peer.setblocking(True)
            self.peer.sendall(data)
            self.peer.setblocking(False)
            self.sent += len(data)
            return True
        except OSError:
            self.peer_closed = True
            return False

    def _close_peer(self):
        if self.peer is not None:
            try:
                self.peer.close()
            except OSError:
                pass
        self.peer = None
        self.peer_closed = False
        self.rx = bytearray()

    def service(self):
        """Between slices: accept a peer, take what it sent (bounded), notice it leaving."""
        if self.listener is None or self.gone:
            return
        if self.peer is None:
            try:
                c, _ = self.listener.accept()
                c.setblocking(False)
                self.peer, self.peer_closed, self.rx = c, False, bytearray()
            except (BlockingIOError, OSError):
                return
        if not self.peer_closed and len(self.rx) < 4096:
            try:
                data = self.peer.recv(4096 - len(self.rx))
                if data:
                    self.rx += data
                else:
                    self.peer_closed = True
            except (BlockingIOError, InterruptedError):
                pass
            except OSError:
                self.peer_closed = True

    def close(self):
        self._close_peer()
        if self.listener is not None:
            self.listener.close()
            self.listener = None
