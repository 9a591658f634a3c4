"""The Dask client of ``--dask-scheduler`` and ``--dask-local``: an address checked before it is dialled, a
scheduler that must answer in time, a local cluster started on request."""

from ..core.errors import ConfigError


#: Seconds a Dask scheduler has to answer before ``--dask-scheduler`` is refused.
DASK_CONNECT_S = 10.0
#: URL schemes of Dask's communication layers.
DASK_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx", "inproc")


def check_dask_address(address):
    """``address`` if it is a Dask scheduler URL (``tcp://host:port``); else a :class:`ConfigError` saying why."""
    from urllib.parse import urlsplit

    text = str(address).strip()
    try:
        parts = urlsplit(text)
        port = parts.port
    except ValueError as exc:
        raise ConfigError(f"--dask-scheduler: {text!r} is not a scheduler address ({exc}); give tcp://HOST:PORT") from None
    if parts.scheme not in DASK_SCHEMES or not parts.hostname or (parts.scheme != "inproc" and port is None):
        raise ConfigError(f"--dask-scheduler: {text!r} is not a scheduler address; give tcp://HOST:PORT "
                          f"(schemes: {', '.join(DASK_SCHEMES)})")
    return text


def dask_client(address=None, local_workers=None, wait_s=None):
    """A ``distributed.Client``: to the scheduler at ``address``, or to a new LocalCluster of N workers.

    The scheduler has ``wait_s`` seconds (default :data:`DASK_CONNECT_S`) to answer as one: a server
    that stays silent or answers something else is refused (:class:`ConfigError`), never waited on."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError("dask: install the 'campaign' extra (dask[distributed]) to use a Dask cluster") from None
    if address is not None:
        from ..core.interrupts import Background

        address = check_dask_address(address)
        wait = DASK_CONNECT_S if wait_s is None else float(wait_s)
        # a handshake that never ends is left behind, not waited on
        connect = Background(lambda: Client(address, timeout=f"{wait}s"), "dask-connect")
        if not connect.wait(wait + 2.0):
            raise ConfigError(f"--dask-scheduler: {address} did not answer as a Dask scheduler within {wait + 2:g} s")
        if connect.error is not None:  # whatever a server that is not a scheduler makes the client raise
            exc = connect.error
            why = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else 'no answer'}"
            if isinstance(exc, (OSError, TimeoutError)):
                raise ConfigError(f"--dask-scheduler: cannot reach {address} ({why})") from None
            raise ConfigError(f"--dask-scheduler: cannot use {address} as a Dask scheduler ({why})") from None
        return connect.result()
    import logging

    # its workers' own warnings (a task cancelled by a stop, a worker killed 4 s after) are not the
    # command's to print: the campaign says how it ended
    cluster = LocalCluster(n_workers=int(local_workers), threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=logging.ERROR)
    return Client(cluster)
