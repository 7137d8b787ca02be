"""Remake the under-flow F/T calibrations of force_estimation.yaml (all four, or one):
``python scenarios/paper/calibration/flow_calibrations.py [minus_z|plus_x SPEED]``.
The procedure is cosim/apps/paper/calibration.py (make_flow_calibration)."""
import sys

from cosim.apps.paper.calibration import main

if __name__ == "__main__":
    sys.exit(main())
