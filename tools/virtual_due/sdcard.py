"""An SD card in SPI mode on the virtual Due's SPI0, selected by pin 4 (PC26) low, backed by a
disk image file (FAT16/FAT32 without a partition table, or with one). Runs in the virtual
Due's process: the SPI model calls exchange() for every byte while the card is selected.

The card is an SDHC card (block addressing): CMD0 -> idle; CMD8 (R7 echoing 0x1AA); CMD55 +
ACMD41 -> ready on the second try; CMD58 (OCR, CCS set); CMD16; CMD9/CMD10 (CSD v2, CID with
a data token); CMD17 (token 0xFE, 512 bytes, CRC); CMD24 (the host's 0xFE token, 512 bytes, CRC;
data response 0x05, then busy); CMD13 (R2). Anything else answers R1 "illegal command".
remove() pulls it out: from then on it answers nothing (0xFF), as an empty slot.
make_image() writes a FAT16 image with files in its root folder (pyfatfs)."""
import os

BLOCK = 512
R1_IDLE, R1_ILLEGAL = 0x01, 0x04


class SdCard(object):
    def __init__(self, path):
        self.path = path
        self.f = open(path, "r+b")
        self.f.seek(0, 2)
        self.blocks = self.f.tell() // BLOCK
        self.idle = True
        self.app_cmd = False
        self.acmd41_tries = 0
        self.cmd = bytearray()
        self.out = bytearray()     # bytes the card sends next
        self.write_block = None    # block number a CMD24 is waiting to write
        self.write_buf = None      # the data of that write, once its token came
        self.removed = False
        self.reads = self.writes = 0
        self.commands = {}

    def remove(self):
        self.removed = True

    def close(self):
        self.f.close()

    # --- the wire -------------------------------------------------------------------
    def exchange(self, b):
        if self.removed:
            return 0xFF
        if self.write_block is not None:
            return self._write_byte(b)
        if not self.cmd and (b & 0xC0) == 0x40:
            self.out = bytearray()         # a new command: whatever was left unread is dropped
        if self.cmd or (b & 0xC0) == 0x40:
            self.cmd.append(b)
            if len(self.cmd) == 6:
                self._command(self.cmd[0] & 0x3F, int.from_bytes(self.cmd[1:5], "big"))
                self.cmd = bytearray()
            return 0xFF
        if self.out:
            return self.out.pop(0)
        return 0xFF

    def _r1(self):
        return R1_IDLE if self.idle else 0x00

    def _command(self, cmd, arg):
        key = ("ACMD%d" if self.app_cmd else "CMD%d") % cmd
        self.commands[key] = self.commands.get(key, 0) + 1
        out = [0xFF]               # Ncr: one byte before the response
        app, self.app_cmd = self.app_cmd, False
        if cmd == 0:
            self.idle = True
            self.acmd41_tries = 0
            out.append(R1_IDLE)
        elif cmd == 8:
            out += [self._r1(), 0x00, 0x00, (arg >> 8) & 0x0F, arg & 0xFF]
        elif cmd == 55:
            self.app_cmd = True
            out.append(self._r1())
        elif cmd == 41 and app:
            self.acmd41_tries += 1
            if self.acmd41_tries >= 2:
                self.idle = False
            out.append(self._r1())
        elif cmd == 58:
            ocr = 0x00FF8000 | (0xC0000000 if not self.idle else 0x40000000)
            out += [self._r1()] + list(ocr.to_bytes(4, "big"))
        elif cmd == 16:
            out.append(self._r1() if arg == BLOCK else self._r1() | 0x40)
        elif cmd == 13:
            out += [self._r1(), 0x00]
        elif cmd in (9, 10) and not self.idle:
            reg = self._csd() if cmd == 9 else bytes(b"\x03PSPERSEUS\x10" + bytes(5))
            out += [0x00, 0xFF, 0xFE] + list(reg) + [0xFF, 0xFF]
        elif cmd == 17 and not self.idle:
            if arg >= self.blocks:
                out.append(0x40)   # address error
            else:
                self.f.seek(arg * BLOCK)
                data = self.f.read(BLOCK)
                self.reads += 1
                out += [0x00, 0xFF, 0xFE] + list(data) + [0xFF, 0xFF]
        elif cmd == 24 and not self.idle:
            if arg >= self.blocks:
                out.append(0x40)
            else:
                out.append(0x00)
                self.write_block = arg
                self.write_buf = None
        elif cmd == 12:
            out += [0xFF, self._r1()]
        else:
            out.append(self._r1() | R1_ILLEGAL)
        self.out = bytearray(out)

    def _write_byte(self, b):
        if self.out:                       # the R1 of the CMD24 still going out
            return self.out.pop(0)
        if self.write_buf is None:
            if b == 0xFE:
                self.write_buf = bytearray()
            return 0xFF
        if len(self.write_buf) < BLOCK + 2:
            self.write_buf.append(b)
            if len(self.write_buf) == BLOCK + 2:
                self.f.seek(self.write_block * BLOCK)
                self.f.write(bytes(self.write_buf[:BLOCK]))
                self.f.flush()
                self.writes += 1
                self.write_block = None
                self.out = bytearray([0x05, 0x00, 0x00])   # data accepted, then busy, then ready
            return 0xFF
        return 0xFF

    def _csd(self):
        """CSD version 2.0 (SDHC): C_SIZE = blocks / 1024 - 1."""
        c_size = max(0, self.blocks // 1024 - 1)
        csd = bytearray(16)
        csd[0] = 0x40
        csd[1], csd[2], csd[3] = 0x0E, 0x00, 0x32
        csd[4], csd[5] = 0x5B, 0x59
        csd[7] = (c_size >> 16) & 0x3F
        csd[8] = (c_size >> 8) & 0xFF
        csd[9] = c_size & 0xFF
        csd[10], csd[11], csd[12], csd[13] = 0x7F, 0x80, 0x0A, 0x40
        csd[15] = 0x01
        return bytes(csd)


def make_image(path, files=None, size_mb=32):
    """A FAT16 image of size_mb with files {name: bytes or str} in its root folder."""
    from pyfatfs.PyFat import PyFat
    from pyfatfs.PyFatFS import PyFatFS
    if os.path.exists(path):
        raise FileExistsError("%s exists: make_image does not overwrite" % path)
    with open(path, "wb") as f:
        f.truncate(size_mb * 1024 * 1024)
    pf = PyFat()
    pf.mkfs(path, fat_type=PyFat.FAT_TYPE_FAT16, label="PERSEUS")
    pf.close()
    fs = PyFatFS(path)
    try:
        for name, data in (files or {}).items():
            if isinstance(data, str):
                data = data.encode()
            with fs.openbin("/" + name, "w") as f:
                f.write(data)
    finally:
        fs.close()
    return path


def read_files(path):
    """{name: bytes} of every file under the image's root, folders included as NAME/FILE."""
    from pyfatfs.PyFatFS import PyFatFS
    fs = PyFatFS(path, read_only=True)
    out = {}
    try:
        for p in fs.walk.files("/"):
            with fs.openbin(p) as f:
                out[p.lstrip("/")] = f.read()
    finally:
        fs.close()
    return out
