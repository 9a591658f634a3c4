"""The scenario's validation errors in one line each: :mod:`tiltquad.validation`, re-exported."""

from ..validation import _MEMBER_TAGS, _TAGS, _UNION_FIELDS, _one_member_per_field, format_validation_error  # noqa: F401
