"""The plant the controllers are designed for: the one module of ``controllers/`` that reads it.

The controllers take their nominal model from the plant's own description (the MJCF
``fmus/plant/manipulator.xml`` and ``fmus/plant/model.py``: bodies, home pose, tool, hydrodynamic
coefficients, water density), as a real controller is designed from the arm's data sheet. Every
controller module asks this one for it, so that the dependence of the controllers on the project's
plant is one import, in one place (``tests/test_layout.py`` checks that no other controller
module imports ``fmus.plant``). Imported when called: building a controller that needs none of
it needs no MuJoCo.
"""

from __future__ import annotations


def plant_model():
    """``fmus.plant.model``: the MJCF's path and loader, home pose, tool and hydro parameters."""
    from fmus.plant import model

    return model
