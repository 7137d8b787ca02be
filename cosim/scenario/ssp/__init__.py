"""SSP 1.0 (System Structure and Parameterization, Modelica Association): a scenario as an SSP
package, and an SSP package as a scenario.

- :mod:`.format`: the namespaces, file names and value spellings both directions share, and
  the annotation of ours that carries what SSP 1.0 has no element for.
- :mod:`.write`: a resolved scenario -> ``.ssp`` (SystemStructure.ssd, one ``.ssv`` parameter
  set per component, the FMUs under ``resources/``).
- :mod:`.read`: ``.ssp`` -> :class:`~cosim.scenario.model.Scenario`, resolved and run like a
  scenario file; SSP features this workbench cannot run are refused one line each.
"""

from .read import load_ssp
from .write import export_ssp

__all__ = ["export_ssp", "load_ssp"]
