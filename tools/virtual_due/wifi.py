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
socket's client, as the original shield gives. START_SERVER in UDP mode binds a datagram
socket on 127.0.0.1 at the same port number (`udp_port`): each datagram waits whole for the
firmware (AVAIL_DATA / GET_DATA on that socket), GET_REMOTE_DATA names its sender, and
START_CLIENT + INSERT_DATABUF + SEND_DATA_UDP send one datagram back."""
import socket

START_CMD, END_CMD, REPLY_FLAG = 0xE0, 0xEE, 0x80
SET_NET, SET_PASSPHRASE, GET_CONN_STATUS, GET_IPADDR = 0x10, 0x11, 0x20, 0x21
START_SERVER, GET_STATE, DATA_SENT, AVAIL_DATA, GET_DATA = 0x28, 0x29, 0x2A, 0x2B, 0x2C
STOP_CLIENT, GET_CLIENT_STATE, GET_FW_VERSION = 0x2E, 0x2F, 0x37
START_CLIENT, SEND_DATA_UDP, GET_REMOTE_DATA = 0x2D, 0x39, 0x3A
SEND_DATA, GET_DATABUF, INSERT_DATABUF = 0x44, 0x45, 0x46
TCP_MODE, UDP_MODE = 0, 1
WL_IDLE, WL_CONNECTED = 0, 3
CLOSED, LISTEN, ESTABLISHED, CLOSE_WAIT = 0, 1, 4, 7
IP = bytes([10, 0, 0, 5])


class WifiShield(object):
    def __init__(self, tcp_port=0, clock=None):
        self.tcp_port = tcp_port
        self.clock = clock or (lambda: 0)   # the virtual Due's clock (cycles), for the figures below
        self.last_rx_at = None       # when the firmware took the last byte the peer had sent
        self.taken = 0               # bytes the firmware took from its TCP peers
        self.watch = None            # a count of taken bytes to time (say, an upload's last byte) ...
        self.watch_at = None         # ... and when the firmware took it (clock)
        self.replies = []            # (clock, first 256 bytes, last_rx_at) of the last 64 SEND_DATA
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
        self._lost = False           # power_loss() not yet applied by the virtual Due's thread
        self.sent = 0
        self.udp = None              # the datagram socket (START_SERVER in UDP mode)
        self.udp_sock = None         # the shield socket number the firmware gave it
        self.udp_port = None
        self.udp_in = []             # datagrams waiting: [(bytes, (host, port))]
        self.udp_out = bytearray()   # INSERT_DATABUF
        self.udp_to = None           # START_CLIENT's destination
        self.udp_sent = []           # datagrams the firmware sent (for tests)
        self.udp_from = None         # the sender of the datagram being read

    # --- power ----------------------------------------------------------------------
    def power_loss(self):
        """The shield dies: SPI answers 0xFF, its TCP peer's connection drops, what it knew
        (the network, its sockets) is lost. The localhost bridge stays bound (so a test can
        come back on the same port) but takes no peer until the firmware starts a server again.
        Safe from another thread: the virtual Due's thread applies it."""
        self.gone = True
        self._lost = True

    def power_back(self):
        """A fresh shield on the same pins: the firmware must join and start its server again."""
        self.gone = False

    def _apply_loss(self):
        self._lost = False
        self._close_peer()
        self.req, self.reply = bytearray(), bytearray()
        self.joined, self.ssid = False, b""
        self.server_sock = None
        self.udp_sock, self.udp_in, self.udp_out, self.udp_to, self.udp_from = None, [], bytearray(), None, None

    # --- SPI ------------------------------------------------------------------------
    def exchange(self, b):
        if self._lost:
            self._apply_loss()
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
        elif cmd == START_SERVER and len(p) > 2 and p[2] and p[2][0] == UDP_MODE:
            self.udp_sock = p[1][0]
            self._bind_udp()
            self._reply(cmd, [b"\x01"])
        elif cmd == START_SERVER:
            port = p[0][0] << 8 | p[0][1]
            self.server_sock = p[1][0]
            self._listen(port)
            self._reply(cmd, [b"\x01"])
        elif cmd == START_CLIENT and len(p) > 3 and p[3] and p[3][0] == UDP_MODE:
            ip = ".".join(str(b) for b in p[0][:4])
            self.udp_to = (ip, p[1][0] << 8 | p[1][1])
            self.udp_out = bytearray()
            self._reply(cmd, [b"\x01"])
        elif cmd == INSERT_DATABUF:
            if p and p[0] and p[0][0] == self.udp_sock:
                self.udp_out += p[1] if len(p) > 1 else b""
            self._reply(cmd, [b"\x01"])
        elif cmd == SEND_DATA_UDP:
            ok = self._send_udp()
            self._reply(cmd, [b"\x01" if ok else b"\x00"])
        elif cmd == GET_REMOTE_DATA:
            sender = self.udp_from or (self.udp_in[0][1] if self.udp_in else None)
            if sender and p and p[0] and p[0][0] == self.udp_sock:
                host, port = sender
                self._reply(cmd, [bytes(int(x) for x in host.split(".")), bytes([port >> 8, port & 0xFF])])
            else:
                self._reply(cmd, [b"\x00\x00\x00\x00", b"\x00\x00"])
        elif cmd == GET_STATE:
            self._reply(cmd, [bytes([LISTEN if self.listener else CLOSED])])
        elif cmd == GET_CLIENT_STATE:
            self._reply(cmd, [bytes([self._client_state(p[0][0])])])
        elif cmd == AVAIL_DATA and self.udp_sock is not None and p[0][0] == self.udp_sock:
            n = len(self.udp_in[0][0]) if self.udp_in else 0
            self._reply(cmd, [bytes([n & 0xFF, n >> 8])])
        elif cmd == GET_DATA and self.udp_sock is not None and p[0][0] == self.udp_sock:
            self._reply(cmd, [self._udp_byte()])
        elif cmd == AVAIL_DATA:
            n = len(self.rx) if p[0][0] == self.server_sock else 0
            self._reply(cmd, [bytes([n & 0xFF, n >> 8])])      # the library reads it into a uint16_t
        elif cmd == GET_DATA:
            peek = p[1][-1] if len(p) > 1 and p[1] else 0
            if self.rx:
                b = self.rx[0]
                if not peek:
                    del self.rx[0]
                    self.taken += 1
                    if self.taken == self.watch:
                        self.watch_at = self.clock()
                    if not self.rx:
                        self.last_rx_at = self.clock()
                self._reply(cmd, [bytes([b])])
            else:
                self._reply(cmd, [b"\x00"])
        elif cmd == SEND_DATA:
            data = p[1] if len(p) > 1 else b""
            self.replies = (self.replies + [(self.clock(), bytes(data[:256]), self.last_rx_at)])[-64:]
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

    # --- UDP ------------------------------------------------------------------------
    def _bind_udp(self):
        if self.udp is not None:
            return
        u = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        u.bind(("127.0.0.1", self.bridge_port or 0))
        u.setblocking(False)
        self.udp = u
        self.udp_port = u.getsockname()[1]

    def _udp_byte(self):
        """The next byte of the datagram at the head (the next one follows when it is used up)."""
        if not self.udp_in:
            return b"\x00"
        data, sender = self.udp_in[0]
        self.udp_from = sender           # GET_REMOTE_DATA names the datagram being read
        if len(data) > 1:
            self.udp_in[0] = (data[1:], sender)
        else:
            self.udp_in.pop(0)
        return data[:1]

    def _send_udp(self):
        if self.udp is None or self.udp_to is None:
            return False
        data = bytes(self.udp_out)
        self.udp_out = bytearray()
        try:
            self.udp.sendto(data, self.udp_to)
        except OSError:
            return False
        self.udp_sent = (self.udp_sent + [data])[-64:]
        return True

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
        """Between slices: accept a peer, take what it sent (bounded), notice it leaving;
        take waiting datagrams (bounded)."""
        if self._lost:
            self._apply_loss()
        if self.gone:
            return
        while self.udp is not None and len(self.udp_in) < 16:
            try:
                self.udp_in.append(self.udp.recvfrom(2048))
            except (BlockingIOError, InterruptedError, OSError):
                break
        if self.listener is None or self.server_sock is None:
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
        if self.udp is not None:
            self.udp.close()
            self.udp = None
        if self.listener is not None:
            self.listener.close()
            self.listener = None
