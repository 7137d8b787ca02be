"""Remake the F/T calibrations of the paper scenarios (all five, or one):
``python scenarios/paper/calibration/flow_calibrations.py [still | minus_z|plus_x SPEED]``.
Calibration poses and seeds are held out from those force_estimation.yaml evaluates with. The
procedure is cosim/apps/paper/calibration.py (make_still_water_calibration,
make_flow_calibration); copy each new under-flow gamma into force_estimation.yaml's variant
(tests/test_paper_free.py checks that they agree)."""
import sys

from cosim.apps.paper.calibration import main

if __name__ == "__main__":
    sys.exit(main())
