"""The scenario's validation errors in one line each: :mod:`tiltquad.core.validation`, re-exported."""

from ..core.validation import _MEMBER_TAGS, _TAGS, _UNION_FIELDS, _one_member_per_field, format_validation_error  # noqa: F401
