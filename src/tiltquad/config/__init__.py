"""Scenario files: the validated schema (pydantic) and its loading and saving.

A scenario is a TOML file. Unknown keys are rejected, every number is checked, and an error names
the field and the reason. Angles may be written as expressions of ``pi`` (``"3*pi/4"``).

The pieces: :mod:`.schema` (the sections, :class:`Scenario`, :func:`scenario_from_dict`),
:mod:`.files` (reading, the fields that name files, load and save), :mod:`.paths` (dotted fields),
:mod:`.errors` (validation errors in one line each). Everything is re-exported here.
"""

from .errors import (  # noqa: F401
    _UNION_FIELDS, format_validation_error
)
from .paths import (  # noqa: F401
    parse_path, set_field, thaw
)
from .schema import (  # noqa: F401
    AllocationConfig, BCConfig, BSTSMCConfig, ConfigError, ConstantWindConfig, contact_step_needs,
    contact_substeps_needed, ContactConfig, ControllerConfig, CsvWindConfig, DrydenWindConfig, ForceControlConfig,
    get_field, GroundConfig, GustWindConfig, HelixConfig, IKConfig, InitialConfig, IntegratorConfig, MAX_SAMPLES,
    NO_PAYLOAD, NoWindConfig, PayloadConfig, ReferenceConfig, Scenario, scenario_from_dict, SensingConfig,
    SetpointConfig, SinusoidWindConfig, SMCConfig, SurfaceConfig, WaypointsConfig, WindConfig
)
from .preflight import preflight  # noqa: F401
from .files import (  # noqa: F401
    check_files, code_digest, FILE_FIELDS, files_digest, files_named, read_scenario_file, module_sources, MAX_TOML_BYTES, read_toml, resolve_paths, save_scenario,
    scenario_to_toml
)
