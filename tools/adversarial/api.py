"""Run a snippet of tiltquad's Python API as a command would, for the API cases.

    python api.py CODE

CODE runs with ``bench`` (tiltquad.benchmark), ``ControllerEntry`` and ``tiltquad`` bound. A value it
leaves in ``result`` is printed as JSON (a benchmark summary: its controllers, seeds, seed_start, runs).
Exit 0: it ran; 2: refused with a ConfigError, TypeError or ValueError (``error: TYPE: message`` on one
line of stderr); 3: any other exception (``error: internal: TYPE: message``); 130: interrupted.
"""

import json
import sys


def describe(result):
    if isinstance(result, dict) and "ranking" in result:
        return {"controllers": [c["name"] for c in result.get("controllers", [])], "seeds": result.get("seeds"),
                "seed_start": result.get("seed_start"), "tasks": result.get("tasks"), "tiers": result.get("tiers"),
                "runs": sum(c["runs"] for c in result.get("cells", []))}
    return result


def main(code):
    import tiltquad
    import tiltquad.benchmark as bench
    from tiltquad.benchmark import ControllerEntry

    scope = {"bench": bench, "ControllerEntry": ControllerEntry, "tiltquad": tiltquad, "result": None}
    try:
        exec(code, scope)
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    except (TypeError, ValueError) as exc:  # ConfigError is a ValueError
        print(f"error: {type(exc).__name__}: {' / '.join(str(exc).splitlines())}", file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001
        print(f"error: internal: {type(exc).__name__}: {' / '.join(str(exc).splitlines())}", file=sys.stderr)
        return 3
    print("ran: " + json.dumps(describe(scope["result"]), default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
