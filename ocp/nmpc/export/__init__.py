"""The NMPC exported as a standalone C library (``vereniki export``).

:mod:`ocp.nmpc.export.project` writes the project (generated C of every Function the
controller calls, the driver, the build files, the solver libraries); :mod:`.library`
builds it into the codegen cache by content and runs it through ``ctypes`` as the
controller ``nmpc-c``.
"""

from .functions import EXPORTED_MODES, check_exportable, export_functions
from .project import (
    DEFAULT_SETTINGS,
    ExportInfo,
    config_summary,
    export_config,
    project_key,
    write_project,
)

__all__ = ["DEFAULT_SETTINGS", "EXPORTED_MODES", "ExportInfo", "check_exportable",
           "config_summary", "export_config", "export_functions",
           "project_key", "write_project"]
