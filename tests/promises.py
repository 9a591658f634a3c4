"""What the promise tests share (tests/test_promise_*.py): the imports their bodies use, scenario and
campaign files to refuse or run, the one-line refusal check, laws that misbehave, servers that are
not Dask schedulers."""

import json


import os


import signal


import subprocess


import sys


import time


import tomllib


import numpy as np


import pytest


from tiltquad import scenarios


from tiltquad.cli import main


def _scenario(tmp_path, name="s.toml", base="paper-stabilization", **top):
    import tomli_w

    data = tomllib.loads(scenarios.text(base))
    data.update(top)
    path = tmp_path / name
    path.write_text(tomli_w.dumps(data))
    return path


def refused(capsys, *argv):
    """Run the command in this process; assert exit 2 with exactly one line; return that line."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:  # the parser's refusal ends the process (main raises it, as argparse does)
        code = exc.code
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, err
    assert len(err) == 1 and err[0].startswith("error: ") and "Traceback" not in err[0], err
    return err[0]


CAMPAIGN = """
name = "rel"
base = "{base}"
runs = {runs}
seed = 3

[[vary]]
field = "controller.kind"
values = ["bc", "bstsmc"]

[[vary]]
field = "duration"
values = [{duration}]
"""


def _campaign(tmp_path, runs=6, duration=0.3):
    base = _scenario(tmp_path, "base.toml", duration=2.0)
    path = tmp_path / "camp.toml"
    path.write_text(CAMPAIGN.format(base=base, runs=runs, duration=duration))
    return path, base


def _children(pid):
    """PIDs whose parent is ``pid`` (Linux /proc)."""
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    if int(fh.read().rsplit(")", 1)[1].split()[1]) == pid:
                        out.append(int(entry))
            except (OSError, IndexError, ValueError):
                pass
    return out


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _start_campaign(camp, out, *extra):
    proc = subprocess.Popen([sys.executable, "-m", "tiltquad", "campaign", str(camp), "--out", str(out), *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    rows = out / "rows.jsonl"
    deadline = time.time() + 240
    while time.time() < deadline and not (rows.exists() and rows.read_text().count("\n") >= 1):
        time.sleep(0.05)
    assert rows.exists(), proc.stderr.read() if proc.poll() is not None else "no row in 240 s"
    return proc


def SimpleSurface(config):  # noqa: N802 - the record pack_surfaces reads
    from types import SimpleNamespace

    return SimpleNamespace(point=config.point, normal=config.normal, stiffness=config.stiffness,
                           dissipation=config.dissipation, friction=config.friction, slip_speed=0.05)


GRID_CAMPAIGN = """
name = "grid-files"
base = "{base}"
runs = 2
seed = 1

[[vary]]
field = "wind.file"
values = ["a.csv", "b.csv"]
"""


def _server(reply):
    """A TCP server on the loopback that accepts and then stays silent (``reply`` None) or sends ``reply``;
    returns its port. It serves a few connections and ends by itself."""
    import socket
    import threading

    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(8)
    sock.settimeout(30.0)

    def serve():
        held = []
        try:
            for _ in range(8):
                conn, _ = sock.accept()
                held.append(conn)
                if reply is not None:
                    conn.sendall(reply)
        except OSError:
            pass
        finally:
            time.sleep(5.0)
            for c in held:
                c.close()
            sock.close()

    threading.Thread(target=serve, daemon=True).start()
    return sock.getsockname()[1]


def _parser_with(cli, func):
    real = cli.build_parser

    def build():
        parser = real()
        for action in parser._subparsers._group_actions:
            action.choices["scenario"].set_defaults(func=func)
        return parser

    return build


_RAISING_LAW = '''import numpy as np
from tiltquad.core.kernel import controller_law


@controller_law
def law(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
    for i in range(8):
        f_qm[i] = h[i]
    if params[0] == 1.0 and t >= 0.02:
        raise ValueError("a law that raises")
    if params[0] == 2.0 and t >= 0.02:
        f_qm[int(params[1])] = 0.0  # past the end of f_qm (8,)
    return 0
'''


_WRITING_LAW = '''from tiltquad.core.kernel import controller_law


@controller_law
def law(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
    for i in range(8):  # a computed-torque PD, then (params[0] = 1) a write to every input it reads
        f_qm[i] = h[i]
        for j in range(8):
            f_qm[i] += M[i, j] * (25.0 * (x1d[j] - xi[j]) + 10.0 * (dx1d[j] - dxi[j]) + ddx1d[j])
    if params[0] == 1.0:
        for i in range(8):
            xi[i] = dxi[i] = x1d[i] = dx1d[i] = ddx1d[i] = h[i] = achieved[i] = 0.0
            for j in range(8):
                M[i, j] = 0.0
        params[1] += 1.0
    return 0
'''


_FRACTION_LAW = '''import numpy as np
from tiltquad.core.kernel import controller_law


@controller_law
def law(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
    for i in range(8):
        f_qm[i] = h[i]
    return 0.5
'''


_STUCK_LAW = '''from tiltquad.core.kernel import controller_law


@controller_law
def law(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
    for i in range(8):
        f_qm[i] = h[i]
    if params[0] <= t < params[0] + Ts:  # at one sample: stuck for params[1] additions
        n = 0.0
        while n < params[1]:
            s[0] += 1.0
            n += 1.0
    return 0
'''




#: A compiled law that imports a helper module of its folder (its gain): the benchmark's hash must see both.
HELPED_LAW = '''
from tiltquad.core.kernel import controller_law

from helper import GAIN


@controller_law
def pd(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
    for i in range(8):
        f_qm[i] = h[i]
        for j in range(8):
            f_qm[i] += M[i, j] * (ddx1d[j] + GAIN * 8.0 * (dx1d[j] - dxi[j]) + GAIN * 16.0 * (x1d[j] - xi[j]))
        s[i] = 0.0
    return 0
'''

#: A compiled law that fails at every call (returns 7): a controller no run of which is scored.
FAILING_LAW = '''
from tiltquad.core.kernel import controller_law


@controller_law
def fails(t, Ts, xi, dxi, x1d, dx1d, ddx1d, M, h, achieved, contact, params, state, f_qm, s):
    for i in range(8):
        f_qm[i] = h[i]
        s[i] = 0.0
    return 7
'''


def _law_controller(tmp_path, source, name="law", function="pd", helper=None):
    """A controller file ``NAME.toml`` naming the compiled law ``source`` (written beside it, with ``helper.py``)."""
    (tmp_path / f"{name}.py").write_text(source)
    if helper is not None:
        (tmp_path / "helper.py").write_text(helper)
    path = tmp_path / f"{name}.toml"
    path.write_text(f'name = "{name}"\n[controller]\nkind = "compiled"\nlaw = "{name}.py:{function}"\n'
                    'params = []\nstate = []\n')
    return path


def _small_benchmark(out, controllers=("bc",), seeds=2, **kwargs):
    """The benchmark's hover task on its ideal tier (each run 8 s of flight, a fraction of a second here)."""
    from tiltquad.benchmark import run

    return run(list(controllers), out, tasks=["hover"], tiers=["ideal"], seeds=seeds, jobs=1, progress=False, **kwargs)


__all__ = ['CAMPAIGN', 'FAILING_LAW', 'HELPED_LAW', '_law_controller', '_small_benchmark', 'GRID_CAMPAIGN', 'SimpleSurface', '_FRACTION_LAW', '_RAISING_LAW', '_STUCK_LAW', '_WRITING_LAW', '_alive', '_campaign', '_children', '_parser_with', '_scenario', '_server', '_start_campaign', 'json', 'main', 'np', 'os', 'pytest', 'refused', 'scenarios', 'signal', 'subprocess', 'sys', 'time', 'tomllib']
