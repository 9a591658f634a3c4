"""What this machine can hold: memory and disk, for refusing work that cannot fit before it starts."""

import os
import shutil


def available_memory():
    """Bytes of memory available to new allocations (Linux's MemAvailable; else the physical total; None unknown)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return None


def free_disk(path):
    """Bytes free on the file system holding ``path`` (its nearest existing parent); None if unknown."""
    from pathlib import Path

    p = Path(path).resolve()
    while not p.exists() and p != p.parent:
        p = p.parent
    try:
        return shutil.disk_usage(p).free
    except OSError:
        return None


def gib(n):
    """``n`` bytes as GiB, for messages."""
    return f"{n / 2**30:.3g} GiB"
