"""Files the host tools write (trajectories, logs, plots, exports): written
through a temporary file and renamed, so a failure leaves no partial file, with
the mode the user's umask gives (a key file asks for 0600 itself).
Runs on the lab's PC."""
import os
import tempfile


def umask_mode(base=0o666):
    """base with the process's umask applied (os.umask can only be read by setting it)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return base & ~mask


def write_atomic(path, data, mode=None):
    """Writes data (str or bytes) to path; mode None: 0666 minus the umask."""
    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=d, prefix="." + os.path.basename(path) + ".")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode("ascii") if isinstance(data, str) else data)
        os.chmod(tmp, umask_mode() if mode is None else mode)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
