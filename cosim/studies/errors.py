"""Bad study input: one line, exit code 2 (a ScenarioError of one problem, which the CLI
prints as ``error: ...`` and exits with 2), raised before any run starts."""

from __future__ import annotations

from ..errors import ScenarioError


class InputError(ScenarioError):
    def __init__(self, message: str):
        super().__init__([message])
