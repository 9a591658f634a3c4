"""Dotted fields of a scenario mapping (``robot.body.mass``, ``initial.xi.2``): parse, set, and a
frozen scenario's mapping made plain again (what ``with_changes`` and a campaign's ``[[vary]]`` use)."""


def parse_path(field):
    """A dotted field (``robot.body.mass``, ``initial.xi.2``) as its keys and list indices."""
    parts = []
    for part in field.split("."):
        parts.append(int(part) if part.isdigit() else part)
    return parts


def _get_plain(data, path):
    for p in path:
        data = data[p]
    return data


def set_field(data, path, value):
    """Set ``path`` to ``value``; ``plant.*`` overrides are created (from the robot's values) as needed,
    and a ``payload`` section when the base has none (its other fields keep their defaults)."""
    if path and path[0] == "payload" and data.get("payload") is None:
        data["payload"] = {}
    if path and path[0] == "plant":
        node = data.setdefault("plant", {})
        robot = data["robot"]
        for p in path[1:-1]:
            robot = robot[p]
            if p not in node:
                node[p] = thaw(robot) if not isinstance(robot, dict) else {}
            node = node[p]
        node[path[-1]] = value
        return
    for p in path[:-1]:
        data = data[p]
    data[path[-1]] = value


def thaw(obj):
    """model_dump output with tuples turned into lists, so fields can be set in place."""
    if isinstance(obj, dict):
        return {k: thaw(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [thaw(v) for v in obj]
    return obj

