"""How a result's signals are stored in a ``.npz``: compact, and lossless unless asked otherwise.

Logged float64 series hardly compress as they are (their low mantissa bits are noise to zlib).
Each step below is undone exactly on loading:

1. A signal equal, bit for bit, to one stored before it (the measured state without a sensor
   model, the delivered commands without actuator models) is stored as the other's name; one
   that is exactly a difference of two others (``e1 = x1d - xi``) as that difference.
2. A signal that stays close to another (:data:`RELATIVE`: the state to its reference, the
   tool to the tool's reference, the achieved force to the demanded one) is stored as its
   difference from it: in float64 the difference of the bit patterns read as integers (exact),
   in float32 the difference of the values from the base's own values (so that the tracking
   error a user computes from the loaded pair keeps 7 significant digits of its own, not those
   of the 8 m altitude; each value is then within float32 rounding of its base's magnitude).
3. Each column's bit patterns, read as integers, are differenced ``order`` times (0-2, whichever
   compresses a probe of the column best): smooth series become small integers. Integer
   arithmetic wraps, so a cumulative sum gives the bits back, NaN and inf included.
4. The bytes are grouped by significance (all first bytes, then all second bytes ...), so that
   zlib sees the long runs of equal high bytes.

``precision="float32"`` rounds the stored values to float32 (about 7 significant digits: enough
for plots, animations and error measures, for a quarter of the size); the file says so, and
loading gives float64 arrays back. Files written by :func:`numpy.savez_compressed` with plain
arrays load too.
"""

import json
import zlib

import numpy as np

FORMAT = "tiltquad-series-2"
PRECISIONS = {"float64": (np.float64, np.int64), "float32": (np.float32, np.int32)}
#: Signals stored as their difference from a close one (the second).
RELATIVE = {"xi": "x1d", "dxi": "dx1d", "xi_e": "xi_ed", "xi_meas": "xi", "dxi_meas": "dxi",
            "f_qm_achieved": "f_qm", "f_qm_delivered": "f_qm_achieved", "w_act": "w", "alpha_act": "alpha",
            "tau_act": "tau"}
#: Signals that may be exactly ``a - b`` of two others: stored as that, when it is exact.
DIFFERENCES = {"e1": ("x1d", "xi")}
_PROBE = 4096  # samples of a column compressed to choose its difference order


def _delta(u, order):
    for _ in range(order):
        u[1:] = np.diff(u)
    return u


def _undelta(u, order):
    for _ in range(order):
        np.cumsum(u, out=u)
    return u


def _grouped(u):
    """The bytes of ``u`` grouped by significance."""
    return np.ascontiguousarray(u.view(np.uint8).reshape(-1, u.itemsize).T).reshape(-1)


def _ungrouped(b, itemsize, dtype):
    return np.ascontiguousarray(b.reshape(itemsize, -1).T).reshape(-1).view(dtype)


def _best_order(column):
    probe = column[:_PROBE]
    sizes = [len(zlib.compress(_grouped(_delta(probe.copy(), k)).tobytes(), 1)) for k in range(3)]
    return int(np.argmin(sizes))


def _pack(ints):
    """Integer columns (m, n) -> (grouped bytes, difference orders)."""
    orders = [_best_order(c) if len(c) > 2 else 0 for c in ints]
    parts = [_delta(c.copy(), k) for c, k in zip(ints, orders)]
    packed = np.concatenate(parts) if parts else np.zeros(0, ints.dtype)
    return _grouped(packed), orders


def _unpack(data, orders, n, int_type):
    packed = _ungrouped(np.asarray(data, dtype=np.uint8), np.dtype(int_type).itemsize, int_type)
    return np.stack([_undelta(packed[i * n:(i + 1) * n].copy(), k) for i, k in enumerate(orders)]) if orders \
        else np.zeros((0, n), int_type)


def _columns(arr):
    """(n,) or (n, m) -> (m, n) contiguous: one row per column."""
    return np.ascontiguousarray(arr.reshape(arr.shape[0], arr.shape[1] if arr.ndim == 2 else 1).T)


def _same_bits(a, b):
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def encode(signals, precision="float64"):
    """``(arrays, codec)``: the arrays to put in the ``.npz`` and the JSON-able table that decodes them."""
    if precision not in PRECISIONS:
        raise ValueError(f"precision: must be one of {sorted(PRECISIONS)}, got {precision!r}")
    float_type, int_type = PRECISIONS[precision]
    lossy = precision != "float64"
    arrays, table = {}, {}
    decoded = {}  # what loading will give back for each float signal stored so far
    originals = {}
    floats = {k: np.asarray(v) for k, v in signals.items()}
    order = []

    def visit(name):  # every signal after the ones it is stored against
        if name in order or name not in floats:
            return
        for dep in ([RELATIVE[name]] if name in RELATIVE else []) + list(DIFFERENCES.get(name, ())):
            visit(dep)
        order.append(name)

    for name in floats:
        visit(name)
    for name in order:
        arr = floats[name]
        if arr.dtype.kind != "f" or arr.ndim not in (1, 2):
            arrays[name] = arr
            table[name] = {"raw": True}
            continue
        same = next((other for other, a in originals.items() if _same_bits(a, arr)), None)
        if same is not None:
            table[name] = {"alias": same}
            decoded[name] = decoded[same]
            originals[name] = arr
            continue
        a, b = DIFFERENCES.get(name, (None, None))
        if a in originals and b in originals and _same_bits(originals[a] - originals[b], arr):
            table[name] = {"difference": [a, b]}
            decoded[name] = decoded[a] - decoded[b] if lossy else arr
            originals[name] = arr
            continue
        base = RELATIVE.get(name)
        spec = {"shape": list(arr.shape)}
        cols = _columns(arr.astype(np.float64))
        if base in decoded and decoded[base].shape == arr.shape:
            spec["relative"] = base
            base_cols = _columns(decoded[base])
            if lossy:  # the difference from the base as it was: the loaded pair keeps it to 7 digits
                diff = (cols - _columns(originals[base].astype(np.float64))).astype(float_type)
                ints = diff.view(int_type)
                back = base_cols + diff.astype(np.float64)
            else:
                ints = cols.view(np.int64) - base_cols.view(np.int64)  # wraps: exact both ways
                back = cols
        else:
            stored = cols.astype(float_type)
            ints = stored.view(int_type)
            back = stored.astype(np.float64)
        arrays[name], spec["orders"] = _pack(ints)
        table[name] = spec
        decoded[name] = back.T.reshape(arr.shape)
        originals[name] = arr
    return arrays, {"format": FORMAT, "precision": precision, "signals": table, "order": list(floats)}


def decode(arrays, codec):
    """The signals, float64, from what :func:`encode` stored."""
    if codec.get("format") != FORMAT:
        raise ValueError(f"not a {FORMAT} file (format {codec.get('format')!r})")
    float_type, int_type = PRECISIONS[codec["precision"]]
    lossy = codec["precision"] != "float64"
    table, out = codec["signals"], {}
    for name, spec in table.items():  # stored in dependency order: every base comes before its users
        if spec.get("raw"):
            out[name] = arrays[name]
        elif "alias" in spec:
            out[name] = out[spec["alias"]].copy()
        elif "difference" in spec:
            a, b = spec["difference"]
            out[name] = out[a] - out[b]
        else:
            shape = tuple(spec["shape"])
            ints = _unpack(arrays[name], spec["orders"], shape[0], int_type)
            if "relative" in spec:
                base = _columns(out[spec["relative"]])
                cols = base + ints.view(float_type).astype(np.float64) if lossy else \
                    (base.view(np.int64) + ints).view(np.float64)
            else:
                cols = ints.view(float_type).astype(np.float64)
            out[name] = np.ascontiguousarray(cols.T).reshape(shape)
    return {name: out[name] for name in codec.get("order", table)}


def save(path, signals, extra, precision="float64"):
    """Write ``signals`` (and the string entries ``extra``) to ``path`` as a compressed ``.npz``."""
    arrays, codec = encode(signals, precision)
    np.savez_compressed(path, __codec__=json.dumps(codec), **extra, **arrays)


def load(path, extra_names):
    """``(signals, extra)`` from a file :func:`save` wrote (or a plain ``numpy.savez`` of arrays)."""
    with np.load(path, allow_pickle=False) as data:
        entries = {k: data[k] for k in data.files}
    extra = {k: str(entries.pop(k)) for k in extra_names if k in entries}
    codec = entries.pop("__codec__", None)
    signals = entries if codec is None else decode(entries, json.loads(str(codec)))
    return signals, extra
