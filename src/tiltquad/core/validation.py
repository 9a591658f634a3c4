"""Pydantic's validation errors as the command line says them: one line per problem, naming the
file, the field's dotted path and the reason. Below the schema's own layer: a law's constructor
checks its keywords with its section's model and says a bad one the same way."""

import re


_UNION_FIELDS = ("controller", "wind", "reference", "allocation")


_TAGS = ("grid", "uniform", "normal", "scale")


#: Pydantic's names for the members of a plain union (``Union[Real, str]``) in an error's location.
_MEMBER_TAGS = ("str", "int", "float", "bool")


def format_validation_error(error, source=""):
    """One line per problem: ``source: field.path: reason``."""
    items = _one_member_per_field(error.errors())
    # a list too short "after validation" because its items failed: the items' errors say it
    deeper = [tuple(i["loc"]) for i in items]
    items = [i for i in items if not (i["type"] == "too_short" and any(
        len(d) > len(i["loc"]) and d[:len(i["loc"])] == tuple(i["loc"]) for d in deeper))]
    lines = []
    for item in items:
        loc = [p for p in item["loc"] if not str(p).startswith("function-")]
        loc = [p for p in loc if p not in _MEMBER_TAGS]  # a union member's name ('str'): not a field
        # Drop the tags pydantic adds for the member of a tagged union ('controller.bstsmc.rho1').
        loc = [p for i, p in enumerate(loc) if not (i > 0 and loc[i - 1] in _UNION_FIELDS and isinstance(p, str))]
        # ... and those of a campaign's [[vary]] entry ('vary.0.uniform.low')
        loc = [p for i, p in enumerate(loc) if not (i > 1 and loc[0] == "vary" and p in _TAGS
                                                    and isinstance(loc[i - 1], int))]
        loc = [p for p in loc if not (isinstance(p, str) and p.startswith(("tuple[", "literal[")))]
        kind, msg = item["type"], item["msg"]
        if kind in ("extra_forbidden", "unexpected_keyword_argument"):
            msg = "unknown key"
        elif kind == "union_tag_invalid":
            msg = f"unknown kind {item['ctx']['tag']!r}; expected one of {item['ctx']['expected_tags']}"
            loc = loc[:-1] if loc and loc[-1] == item["ctx"]["tag"] else loc
        elif kind == "missing" and loc and isinstance(loc[-1], int):
            msg = f"too few values (no item {loc[-1]})"
            loc = loc[:-1]
        elif kind == "missing":  # pydantic's "Field required", in the words of the other reasons
            msg = "must be given (it has no default)"
        elif msg.startswith("Value error, "):
            msg = msg[len("Value error, "):]
        elif kind in ("tuple_type", "list_type"):
            msg = "must be a list"
        elif kind in ("model_type", "dict_type", "model_attributes_type"):
            msg = "must be a table (a [section] or { key = value, ... })"
        elif msg.startswith("Input should be "):
            msg = "must be " + msg[len("Input should be "):]
        where = ".".join(str(p) for p in loc)
        # a whole-section check names its own field ('azimuth: need at least 3 rotors'): one dotted path
        named = re.match(r"([A-Za-z_]\w*(?:\.\w+)*): (.*)", msg, re.DOTALL)
        if named and kind == "value_error":
            where, msg = ".".join(filter(None, (where, named.group(1)))), named.group(2)
        line = f"{where}: {msg}" if where else msg
        if msg.startswith("too few values") and any(seen.startswith(f"{where}: too few values") for seen in lines):
            continue  # one line for a list that is short by several items
        same = next((i for i, seen in enumerate(lines) if seen.startswith(f"{where}: must be a valid ")), None)
        if same is not None and msg.startswith("must be a valid "):  # one line for a union's members
            lines[same] += " or " + msg[len("must be "):]
            continue
        # one line a field: a union's other members' reasons join it ("must be 'auto'; or must be ...")
        first = next((i for i, seen in enumerate(lines) if where and seen.startswith(f"{where}: ")), None)
        if first is not None and line not in lines:
            lines[first] += "; or " + msg
            continue
        if line not in lines:
            lines.append(line)
    prefix = f"{source}: " if source else ""
    return "\n".join(prefix + line for line in lines)


def _member_tag(part):
    """Whether a part of an error's location names a union's member (a validator, a literal), not a field."""
    return isinstance(part, str) and part.startswith(("function-", "literal["))


def _one_member_per_field(items):
    """Pydantic's errors, keeping for a field that takes a number or a list (a gain: a scalar or 8
    values) only the errors of the form the input has: a list's problems for a list, a number's for
    anything else (not both, each contradicting the other)."""
    def split(item):
        loc = list(item["loc"])
        for i, p in enumerate(loc):
            if isinstance(p, str) and p.startswith("tuple["):
                return tuple(loc[:i]), "list"
        return tuple(loc), "other"

    members = {}
    for item in items:
        root, member = split(item)
        members.setdefault(root, set()).add(member)
    kept = []
    for item in items:
        root, member = split(item)
        scalar_root = tuple(p for p in root if not _member_tag(p))
        both = {m for r, ms in members.items() if tuple(p for p in r if not _member_tag(p)) == scalar_root for m in ms}
        if both == {"list", "other"}:
            is_list = isinstance(item.get("input"), (list, tuple)) if member == "other" else None
            if member == "other" and is_list:
                continue  # the input is a list: its items' errors say what is wrong (not "must be 'auto'")
            if member == "list" and any(split(o)[1] == "other" and not isinstance(o.get("input"), (list, tuple))
                                        and tuple(p for p in split(o)[0] if not _member_tag(p)) == scalar_root for o in items):
                continue  # the input is a number: "must be a list" says nothing of it
        kept.append(item)
    return kept

